"""Estimation: beliefs, resampling, state-space models and the Kalman-family and particle
filters.

The recommended import is::

    from wearfilter.estimation import ...
"""

from __future__ import annotations

from wearfilter.estimation.beliefs import (
    Belief,
    GaussianBelief,
    SigmaPoints,
    default_state_names,
)
from wearfilter.estimation.clutch_learn import (
    LearnedNoise,
    RunInRatio,
    learn_noise,
    learn_run_in_ratio,
    learn_run_in_spread,
)
from wearfilter.estimation.clutch_model import WEAR_INPUTS, ClutchWearModel
from wearfilter.estimation.clutch_robust import ClutchRobustModel, RobustNoise, RobustPrior
from wearfilter.estimation.covariance import check_cov, psd_sqrt
from wearfilter.estimation.filter_base import Filter, StepInfo
from wearfilter.estimation.growth import (
    ExponentialGrowthModel,
    LinearDriftModel,
    PowerLawGrowthModel,
)
from wearfilter.estimation.history import FilterHistory, quantile_label
from wearfilter.estimation.kalman import (
    ExtendedKalmanFilter,
    KalmanFilter,
    ekf_predict,
    ekf_update,
    kf_predict,
    kf_update,
)
from wearfilter.estimation.likelihood import gaussian_loglik, student_t_loglik
from wearfilter.estimation.linear import LinearGaussianModel
from wearfilter.estimation.particle import (
    ParticleFilter,
    liu_west_move,
    pf_predict,
    pf_resample,
    pf_update,
    roughen,
)
from wearfilter.estimation.particle_belief import ParticleBelief
from wearfilter.estimation.rbpf import ConditionalGaussianBelief, RaoBlackwellParticleFilter
from wearfilter.estimation.resampling import (
    RESAMPLERS,
    ess,
    log_normalize,
    multinomial,
    resample,
    residual,
    stratified,
    systematic,
)
from wearfilter.estimation.ssm import Inputs, StateSpaceModel, input_dt, step_inputs
from wearfilter.estimation.unscented import UnscentedKalmanFilter, ukf_predict, ukf_update

__all__ = [
    "Belief",
    "GaussianBelief",
    "ParticleBelief",
    "SigmaPoints",
    "check_cov",
    "psd_sqrt",
    "default_state_names",
    "systematic",
    "stratified",
    "multinomial",
    "residual",
    "resample",
    "ess",
    "log_normalize",
    "RESAMPLERS",
    "Inputs",
    "StateSpaceModel",
    "LinearGaussianModel",
    "LinearDriftModel",
    "ExponentialGrowthModel",
    "PowerLawGrowthModel",
    "gaussian_loglik",
    "student_t_loglik",
    "input_dt",
    "step_inputs",
    "ClutchWearModel",
    "ClutchRobustModel",
    "RobustNoise",
    "RobustPrior",
    "learn_noise",
    "learn_run_in_spread",
    "learn_run_in_ratio",
    "RunInRatio",
    "LearnedNoise",
    "WEAR_INPUTS",
    "kf_predict",
    "kf_update",
    "ekf_predict",
    "ekf_update",
    "ukf_predict",
    "ukf_update",
    "pf_predict",
    "pf_update",
    "pf_resample",
    "liu_west_move",
    "roughen",
    "quantile_label",
    "Filter",
    "FilterHistory",
    "StepInfo",
    "KalmanFilter",
    "ExtendedKalmanFilter",
    "UnscentedKalmanFilter",
    "ParticleFilter",
    "RaoBlackwellParticleFilter",
    "ConditionalGaussianBelief",
]
