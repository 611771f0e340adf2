"""Tests of the Rao-Blackwellised particle filter against the exact Kalman filter."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

U = {"load": 2.0e4, "sliding_distance": 0.7}


def _inputs(T: int, seed: int = 0) -> list[dict]:
    g = np.random.default_rng(seed)
    return [{**U, "temperature": 352.0 + 15.0 * z1, "reading_temp": 320.0 + 20.0 * z2,
             "engagement": float(t)}
            for t, (z1, z2) in enumerate(g.standard_normal((T, 2)))]


def _unit(T=400, seed=0, **kw):
    from wearfilter.estimation import ClutchRobustModel, RobustNoise

    noise = RobustNoise(K_walk=0.0, stroke_sd=20e-6, bias_walk=0.5e-6, run_in=100.0)
    m = ClutchRobustModel(noise=noise, **kw)
    us = _inputs(T, seed)
    _, ys = m.simulate(T, pd.DataFrame(us), rng=np.random.default_rng(seed + 1))
    return m, us, ys


def test_rbpf_with_known_coefficients_is_the_kalman_filter():
    """K known (prior sd 1e-9 of its mean), no K(T), no running-in: every particle is the
    same Kalman filter over wear, bias and thermal growth, so the means, the covariances
    and the log-likelihood are the Kalman filter's (to rounding)."""
    from wearfilter.estimation import (
        ClutchRobustModel,
        KalmanFilter,
        RaoBlackwellParticleFilter,
    )

    base, us, ys = _unit(temperature_dependent=False, running_in=False)
    km = base.K_prior[0]
    m = ClutchRobustModel(noise=base.noise, temperature_dependent=False, running_in=False,
                          K_prior=(km, 1e-9 * km))
    ys[[20, 21]] = np.nan  # dropouts: predict-only steps in both
    hk = KalmanFilter(m).run(ys, us, keep="all")
    hr = RaoBlackwellParticleFilter(m, 50, rng=0).run(ys, us, keep="all")
    assert hr.loglik == pytest.approx(hk.loglik, rel=1e-9)
    for k in (1, 100, 400):
        bk, br = hk.belief_at(k), hr.belief_at(k)
        lin = [0, 3, 4]
        np.testing.assert_allclose(br.mean[lin], bk.mean[lin], rtol=1e-7, atol=1e-12)
        np.testing.assert_allclose(br.cov[np.ix_(lin, lin)], bk.cov[np.ix_(lin, lin)],
                                   rtol=1e-6, atol=1e-20)


def test_rbpf_posterior_of_the_coefficient_matches_the_kalman_filter():
    """Uncertain K and running-in excess, the engagement scatter switched off (``_vm = 0``),
    so the model is linear-Gaussian and the Kalman filter exact (up to the log-normal prior
    of K the particles are drawn from, negligible after 600 readings).  The particle
    estimates of the posterior means lie within 4 Monte Carlo standard errors
    ``sd / sqrt(ESS)`` (the smallest ESS of the run), the posterior sd within 4 relative
    standard errors ``1 / sqrt(2 ESS)``."""
    from wearfilter.estimation import KalmanFilter, RaoBlackwellParticleFilter

    m, us, ys = _unit(T=600, seed=3, temperature_dependent=False, running_in=True)
    m._vm = 0.0
    hk = KalmanFilter(m).run(ys, us)
    hr = RaoBlackwellParticleFilter(m, 2000, rng=np.random.default_rng(7)).run(ys, us)
    bk, br = hk.belief, hr.belief
    n_eff = float(np.nanmin(hr.ess))
    assert n_eff > 100
    for j in (0, 1, 3, 5):  # wear, K, bias, K_run
        sd = math.sqrt(bk.cov[j, j])
        assert abs(br.mean[j] - bk.mean[j]) < 4 * sd / math.sqrt(n_eff), j
        assert abs(math.sqrt(br.cov[j, j]) / sd - 1) < 4 / math.sqrt(2 * n_eff), j


def test_rbpf_student_t_moves_less_on_an_outlier():
    from wearfilter.estimation import RaoBlackwellParticleFilter

    m, us, ys = _unit(T=200, seed=5, temperature_dependent=False, running_in=False)
    ys = ys.copy()
    ys[150] += 6 * m.noise.stroke_sd  # within the 8-sd gate
    g = RaoBlackwellParticleFilter(m, 500, rng=1).run(ys[:151], us[:151])
    t = RaoBlackwellParticleFilter(m, 500, rng=1, robust_df=4.0).run(ys[:151], us[:151])
    ref = RaoBlackwellParticleFilter(m, 500, rng=1).run(ys[:150], us[:150])
    lin = [0, 3]
    shift_g = np.abs(g.belief.mean[lin] - ref.belief.mean[lin]).sum()
    shift_t = np.abs(t.belief.mean[lin] - ref.belief.mean[lin]).sum()
    assert shift_t < 0.5 * shift_g


def test_rbpf_sample_and_quantile_follow_the_mixture():
    from wearfilter.estimation import RaoBlackwellParticleFilter

    m, us, ys = _unit(T=100, seed=9, temperature_dependent=False, running_in=True)
    b = RaoBlackwellParticleFilter(m, 400, rng=2).run(ys, us).belief
    s = b.sample(200_000, rng=np.random.default_rng(4))
    sd = np.sqrt(np.diag(b.cov))
    se = sd / math.sqrt(s.shape[0])
    ok = sd > 0
    assert np.all(np.abs(s.mean(axis=0) - b.mean)[ok] < 5 * se[ok])
    q = b.quantile([0.1, 0.5, 0.9])
    emp = np.quantile(s, [0.1, 0.5, 0.9], axis=0)
    assert np.all(np.abs(q - emp)[:, ok] < 0.02 * sd[ok] + 5 * 1.8 * se[ok])


def test_rbpf_refuses_a_model_without_the_linear_split():
    from wearfilter.estimation import LinearDriftModel, RaoBlackwellParticleFilter

    with pytest.raises(ValueError, match="not conditionally linear"):
        RaoBlackwellParticleFilter(LinearDriftModel(), 10)
    m, _, _ = _unit(T=5)
    with pytest.raises(ValueError, match="n_particles = 0"):
        RaoBlackwellParticleFilter(m, 0)


def test_study_particle_filter_rao_blackwellises_a_conditionally_linear_model():
    from wearfilter.estimation import ParticleFilter, RaoBlackwellParticleFilter
    from wearfilter.evaluation import METHODS, FilterProblem
    from wearfilter.evaluation.methods import _make_filter

    m, us, ys = _unit(T=5)
    prob = FilterProblem(model=m, measurements=ys, inputs=us, future=None,
                         filter_options={"robust_df": 4.0})
    st = {**METHODS["pf"].defaults}
    f = _make_filter("pf", prob, st, np.random.default_rng(0))
    assert isinstance(f, RaoBlackwellParticleFilter) and f.robust_df == 4.0
    assert f.n_particles == st["n_particles"] and f.shrinkage == st["shrinkage"]
    f = _make_filter("pf", prob, {**st, "rao_blackwell": False}, np.random.default_rng(0))
    assert type(f) is ParticleFilter


def test_rbpf_sample_of_a_singular_covariance():
    """A belief whose linear covariance is singular (perfectly correlated wear and bias)
    still samples, with that correlation."""
    from wearfilter.estimation import ConditionalGaussianBelief

    n = 3
    P = np.zeros((n, 3, 3))
    P[:, :2, :2] = [[1.0, 1.0], [1.0, 1.0]]
    b = ConditionalGaussianBelief(np.zeros((n, 6)), P, np.zeros(n), (0, 3, 4))
    s = b.sample(20_000, rng=np.random.default_rng(0))
    assert np.allclose(s[:, 0], s[:, 3], atol=1e-5)
    assert abs(s[:, 0].std() - 1.0) < 5 / math.sqrt(2 * 20_000)
    assert np.all(s[:, 4] == 0.0)
