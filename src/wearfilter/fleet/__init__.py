r"""Fleet data: degradation data sets, fleet priors, filter noise fits and a baseline.

Overview
--------
A *fleet* is a set of units of one kind (crack specimens, lasers, clutches) whose degradation
was measured over time (a :class:`~wearfilter.fleet.DegradationData`).  To forecast the
remaining useful life (RUL) of one unit from its first few readings, the *other* units supply
the prior.  This subpackage does it in three layers, each usable on its own.

**1. Per-unit fits and the fleet prior** (:func:`fit_fleet_prior`).  Every training unit's
path is a straight line in time after a monotone transform :math:`h` of the value,

.. math::

    z_{ij} = h(y_{ij}) = \theta_{0i} + \theta_{1i}\, t_{ij} + e_{ij}, \qquad
    e_{ij} \sim N(0, \sigma^2) \ \text{i.i.d.}, \qquad
    (\theta_{0i}, \theta_{1i}) \sim N(\mu, \Sigma),

with :math:`t` the time since the start of life (readings may be irregular).  Each unit is
fitted by ordinary least squares (2 readings suffice; dips from measurement scatter are kept
as measured and simply enter the residuals), then, as MATLAB's Predictive Maintenance
Toolbox does for ``linearDegradationModel`` / ``exponentialDegradationModel``, the prior is
the sample mean and covariance of the per-unit estimates and :math:`\sigma^2` the pooled
residual variance :math:`\sum_i \mathrm{RSS}_i / \sum_i (n_i - 2)`.
``covariance="moments"`` instead uses the two-stage moment estimator of mixed-effects
degradation models (Lu & Meeker 1993), which subtracts the average estimation covariance
:math:`\sigma^2 (X_i^T X_i)^{-1}` from the sample covariance (eigenvalues clipped at 0).

The transform is the model:

=================  ===================================  =====================================
``model``          transform :math:`h(y)`               path :math:`y(t)`
=================  ===================================  =====================================
``"linear"``       :math:`y`                            :math:`\theta_0 + \theta_1 t`
``"exponential"``  :math:`\log(y - \varphi)`            :math:`\varphi + e^{\theta_0}
                                                        e^{\theta_1 t}` (Gebraeel et al.
                                                        2005; MATLAB's exponential model)
``"power"``        :math:`(y^\lambda - 1)/\lambda`      solves :math:`dy/dt = \theta_1
                   (Box-Cox; :math:`\log y` at 0)       y^{m}` with :math:`m = 1 - \lambda`
=================  ===================================  =====================================

``"power"`` is the power-law (Paris-type) growth law: for a crack, Paris' law
:math:`da/dN = C_P (\Delta\sigma\sqrt{\pi a})^{m_P}` is :math:`m = m_P/2`.  The shape
(:math:`\varphi` or :math:`\lambda`) is common to the fleet and chosen by profile likelihood
over the training units (the Box-Cox likelihood, including the Jacobian
:math:`\sum \log h'(y)`), unless given.  (Measured fits of the shared data sets: ``docs/fleet.md``.)

**2. Filter models and their noise** (:func:`fit_filter_noise`, :func:`fleet_model`).  The
state is :math:`x = [z, r]` (transformed level and its rate) with the dynamics of
:class:`~wearfilter.estimation.LinearDriftModel`: :math:`z` diffuses (``level_noise``) and the
rate follows a random walk (``rate_noise``), so a filter can track a unit that drifts away
from a straight line (an accelerating crack under the linear model), which the random-
coefficient model cannot.  The prior of :math:`x` at :math:`t = 0` is
:math:`N(\mu, \Sigma)`.  Two measurement models share these dynamics:

* ``measurement="transformed"``: :math:`h(y) = z + v`, :math:`v \sim N(0, s^2)`, a linear
  Gaussian model (:class:`FleetDriftModel`, a ``LinearDriftModel`` with the full prior
  covariance) for the exact Kalman filter;
* ``measurement="original"``: :math:`y = h^{-1}(z) + v` in the value unit
  (:class:`TransformedDriftModel`), nonlinear for the EKF, UKF and particle filter.  For the
  linear model both are the same.

The noise scales are fitted by type-II maximum likelihood over the training units: the path
of a unit is Gaussian, :math:`z \sim N(X\mu,\ X\Sigma X^T + \sigma_\ell^2 K_\ell +
\sigma_r^2 K_r + D)` with :math:`K_\ell = \min(t_i, t_j)` (Brownian level),
:math:`K_r = a^2 b/2 - a^3/6` with :math:`a = \min, b = \max` (integrated rate random walk)
and :math:`D = s^2 I` (transformed) or :math:`D = \mathrm{diag}(s^2 h'(y_i)^2)` (original,
delta method), so the marginal likelihood is closed form (:func:`fleet_marginal_loglik`; it
equals the Kalman filter's summed innovation log-likelihood on the transformed model).

**3. Baseline** (:func:`baseline_posterior`, :func:`baseline_rul`): the Bayesian
random-coefficient update of Gebraeel, Lawley, Li & Ryan (2005), written here with numpy
only, independent of :mod:`wearfilter.estimation.filters`.  Given the unit's readings so far, the
conjugate Gaussian posterior of :math:`\theta` is

.. math::

    \Sigma_n = \Sigma - \Sigma X^T (X \Sigma X^T + \sigma^2 I)^{-1} X \Sigma, \qquad
    \mu_n = \mu + \Sigma X^T (X \Sigma X^T + \sigma^2 I)^{-1} (z - X\mu),

and the RUL is the first-passage time of the noiseless path :math:`\theta_0 + \theta_1 t`
through :math:`h(\text{threshold})` after :math:`t_{now}`, sampled from the posterior and
conditioned on no crossing before :math:`t_{now}` (Gebraeel's truncation); a slope
:math:`\le 0` never crosses (censored at the horizon).

**4. Real data at scale** (:mod:`wearfilter.fleet.folds`, :mod:`wearfilter.fleet.covariates`,
:mod:`wearfilter.fleet.mixed`): the model families ``linear``, ``exponential``, ``power``
(shifted through the origin for paths from 0) and ``saturating`` (:math:`h(y) = -\log(1 -
y/D)`, a path that levels off at :math:`D`); covariates as a log-linear acceleration of the
time scale (linear, log or Arrhenius features); :class:`~wearfilter.fleet.folds.FoldPlan`,
the leave-one-unit-out study at linear cost (hyper-parameters cross-fitted on the units
outside a group, priors downdated exactly, ``model="auto"`` by leave-one-unit-out predictive
score); and two more baselines, a maximum-likelihood mixed-effects fit (Lu & Meeker 1993)
and trajectory similarity (Wang et al. 2008).  See ``docs/fleet.md``.

Time must be measured from the start of life (``t >= 0``): the prior describes the state at
``t = 0`` and the prognostic horizon scales with the end of life.  Times and values are in
the units of the data; RUL is in the time unit.

The recommended import is::

    from wearfilter.fleet import load_degradation_csv, fit_fleet_prior, fleet_model

References
----------
.. [1] C. J. Lu, W. Q. Meeker, "Using degradation measures to estimate a time-to-failure
   distribution", Technometrics 35(2), 161-174, 1993.
.. [2] N. Gebraeel, M. Lawley, R. Li, J. Ryan, "Residual-life distributions from component
   degradation signals: a Bayesian approach", IIE Transactions 37(6), 543-557, 2005.
.. [3] N. Gebraeel, "Sensory-updated residual life distributions for components with
   exponential degradation patterns", IEEE Trans. Automation Science and Engineering 3(4),
   382-393, 2006.
.. [4] G. E. P. Box, D. R. Cox, "An analysis of transformations", JRSS B 26(2), 1964.
.. [5] MathWorks, Predictive Maintenance Toolbox, ``linearDegradationModel``,
   ``exponentialDegradationModel`` (``fit`` from the histories of a fleet).
"""

from __future__ import annotations

from wearfilter.fleet.baselines import (
    CoefficientPosterior,
    baseline_posterior,
    baseline_rul,
)
from wearfilter.fleet.data import (
    DegradationData,
    DegradationDataWarning,
    load_degradation_csv,
    real_data_dir,
)
from wearfilter.fleet.noise import (
    FilterNoise,
    fit_filter_noise,
    fleet_marginal_loglik,
    no_process_noise,
)
from wearfilter.fleet.priors import (
    FleetFits,
    FleetPrior,
    check_fleet,
    fit_fleet_prior,
    fleet_fits,
)
from wearfilter.fleet.ssm import (
    FleetDriftModel,
    TransformedDriftModel,
    fleet_model,
)
from wearfilter.fleet.transforms import (
    MODELS,
    FleetWarning,
    Transform,
)

__all__ = [
    "DegradationData",
    "DegradationDataWarning",
    "load_degradation_csv",
    "real_data_dir",
    "MODELS",
    "FleetWarning",
    "Transform",
    "FleetPrior",
    "FleetFits",
    "fit_fleet_prior",
    "fleet_fits",
    "check_fleet",
    "FilterNoise",
    "fleet_marginal_loglik",
    "fit_filter_noise",
    "no_process_noise",
    "FleetDriftModel",
    "TransformedDriftModel",
    "fleet_model",
    "CoefficientPosterior",
    "baseline_posterior",
    "baseline_rul",
]
