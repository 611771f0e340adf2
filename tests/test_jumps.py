"""Level-jump process noise: likelihood, fit, filters and forecasts (wearfilter.*.jumps)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from scipy.special import logsumexp
from scipy.stats import multivariate_normal

from wearfilter.estimation import ParticleFilter
from wearfilter.estimation.jumps import JumpKalmanFilter, JumpParticleFilter, is_jump_model
from wearfilter.fleet import (
    DegradationData,
    FilterNoise,
    FleetDriftModel,
    FleetPrior,
    fit_filter_noise,
    fit_fleet_prior,
    fleet_model,
)
from wearfilter.fleet.jumps import jump_path_logliks, jump_step
from wearfilter.fleet.stack import path_logliks

MU = np.array([1.0, 0.5])
SIGMA = np.array([[0.04, -0.006], [-0.006, 0.01]])


def _exact_loglik(t, z, s, mu, cov, lam, sj, ql=0.0, mj=0.0):
    """Log-likelihood of one path by enumerating every jump pattern (2^n Gaussians)."""
    n = t.size
    X = np.column_stack([np.ones(n), t])
    dt = np.diff(np.r_[0.0, t])
    p, m1, v1 = jump_step(lam, sj, dt, mj)
    base = X @ cov @ X.T + s * s * np.eye(n) + ql**2 * np.minimum.outer(t, t)
    later = np.greater_equal.outer(np.arange(n), np.arange(n)).astype(float)  # [i, k]: i >= k
    terms = []
    for b in itertools.product((0, 1), repeat=n):
        b = np.array(b, dtype=bool)
        C = base + (later[:, b] * v1[b]) @ later[:, b].T
        lp = np.sum(np.where(b, np.log(np.where(p > 0, p, 1.0)), np.log1p(-p)))
        if np.any(b & (p == 0)):
            continue
        shift = later @ (np.where(b, m1, 0.0) - p * m1)  # compensated jump means
        terms.append(lp + multivariate_normal(X @ mu + shift, C).logpdf(z))
    return float(logsumexp(terms))


def _jump_fleet(rng, n_units, n_read, lam, sj, s, ql=0.0, mj=0.0):
    model = fleet_model(FleetPrior.from_parameters(MU, SIGMA, s),
                        FilterNoise(ql, 0.0, s, jump_rate=lam, jump_std=sj, jump_mean=mj))
    u = pd.DataFrame({"dt": np.ones(n_read)})
    paths = {i: (np.arange(1.0, n_read + 1), model.simulate(n_read, u, rng=rng)[1][:, 0])
             for i in range(n_units)}
    return DegradationData(paths)


def test_without_jumps_the_likelihood_is_the_gaussian_one():
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0, 10, 30))
    starts = np.array([0, 12, 30])
    t[12:] = np.sort(t[12:])
    z = 1.0 + 0.5 * t + 0.1 * rng.standard_normal(30)
    var = np.full(30, 0.01)
    a = jump_path_logliks(t, z, var, starts, MU, SIGMA, 0.0, 0.0, level_noise=0.07)
    b = path_logliks(t, z, var, starts, MU, SIGMA, level_noise=0.07)
    np.testing.assert_allclose(a, b, rtol=1e-12)


@pytest.mark.parametrize("mj", [0.0, 0.4])
def test_gaussian_sum_likelihood_is_close_to_the_exact_mixture(mj):
    # the GPB1 collapse approximates the 2^n-component likelihood; with rare jumps that
    # stand out from the noise its error is a small fraction of a nat per path
    rng = np.random.default_rng(2)
    t = np.arange(1.0, 8.0)
    for trial in range(4):
        z = 1.0 + 0.5 * t + 0.05 * rng.standard_normal(7)
        z[3 + trial:] += 0.6  # a jump of 12 noise sd
        exact = _exact_loglik(t, z, 0.05, MU, SIGMA, 0.1, 0.5, mj=mj)
        gpb = jump_path_logliks(t, z, np.full(7, 0.05**2), np.array([0, 7]), MU, SIGMA,
                                0.1, 0.5, jump_mean=mj)[0]
        no_jump = _exact_loglik(t, z, 0.05, MU, SIGMA, 1e-12, 1e-12)
        assert exact - no_jump > 10  # the jump matters
        assert abs(gpb - exact) < 0.05


def test_jump_kalman_filter_is_the_fitted_likelihood():
    rng = np.random.default_rng(3)
    data = _jump_fleet(rng, 5, 12, 0.1, 0.4, 0.05, ql=0.02, mj=0.3)
    prior = fit_fleet_prior(data)
    noise = FilterNoise(0.02, 0.0, 0.05, jump_rate=0.1, jump_std=0.4, jump_mean=0.3)
    model = fleet_model(prior, noise)
    assert is_jump_model(model)
    for _, t, y in data:
        dt = np.diff(np.r_[0.0, t])
        run = JumpKalmanFilter(model).run(y[:, None], pd.DataFrame({"dt": dt}))
        ref = jump_path_logliks(t, y, np.full(t.size, 0.05**2), np.array([0, t.size]),
                                prior.mean, prior.cov, 0.1, 0.4, 0.02, 0.3)[0]
        assert run["loglik"].sum() == pytest.approx(ref, rel=1e-9)


def test_fit_recovers_the_jump_rate_and_size():
    # 80 units x 40 steps, about 160 jumps: the standard error of the rate is about 8 %,
    # of the jump sd about 6 %, of the jump mean sd / sqrt(160); allow 3.5 standard errors
    rng = np.random.default_rng(4)
    lam, sj, mj, s = 0.05, 0.3, 0.4, 0.05
    data = _jump_fleet(rng, 80, 40, lam, sj, s, mj=mj)
    prior = fit_fleet_prior(data)
    fit = fit_filter_noise(prior, data, jumps=True)
    n_jumps = lam * 80 * 40
    assert fit.form == "jump"
    assert abs(fit.jump_rate / lam - 1) < 3.5 / math.sqrt(n_jumps)
    assert abs(fit.jump_std / sj - 1) < 3.5 / math.sqrt(2 * n_jumps)
    assert abs(fit.jump_mean - mj) < 3.5 * sj / math.sqrt(n_jumps)
    assert fit.measurement_std == pytest.approx(s, rel=0.1)
    gauss = fit_filter_noise(prior, data)
    assert fit.loglik - fit.n_params > gauss.loglik - gauss.n_params


def test_fit_keeps_the_gaussian_form_without_jumps():
    rng = np.random.default_rng(5)
    model = fleet_model(FleetPrior.from_parameters(MU, SIGMA, 0.05),
                        FilterNoise(0.1, 0.0, 0.05))
    u = pd.DataFrame({"dt": np.ones(30)})
    data = DegradationData({i: (np.arange(1.0, 31), model.simulate(30, u, rng=rng)[1][:, 0])
                            for i in range(40)})
    fit = fit_filter_noise(fit_fleet_prior(data), data, jumps=True)
    assert fit.form == "gaussian"
    assert fit.level_noise == pytest.approx(0.1, rel=0.15)


def test_particle_filter_ess_does_not_collapse_at_a_jump():
    rng = np.random.default_rng(6)
    s = 0.05
    model = fleet_model(FleetPrior.from_parameters(MU, SIGMA, s),
                        FilterNoise(0.02, 0.0, s, jump_rate=0.05, jump_std=0.5))
    t = np.arange(1.0, 21.0)
    y = 1.1 + 0.45 * t + s * rng.standard_normal(20)
    y[10:] += 0.4  # a jump of 8 noise sd at step 11
    u = pd.DataFrame({"dt": np.ones(20)})
    n = 2000
    jump = JumpParticleFilter(model, n, rng=np.random.default_rng(7)).run(y[:, None], u)
    boot = ParticleFilter(model, n, rng=np.random.default_rng(7)).run(y[:, None], u)
    assert jump["ess"].min() > 0.1 * n
    assert boot["ess"].iloc[10] < 0.1 * n  # the bootstrap filter does collapse there
    # and the jump filter ends on the right level
    assert abs(jump["level_mean"].iloc[-1] - y[-1]) < 3 * s


def test_jump_particle_filter_likelihood_is_the_exact_one():
    # the PF likelihood is unbiased for the exact mixture likelihood (enumerated here)
    rng = np.random.default_rng(8)
    s, lam, sj, ql, mj = 0.05, 0.1, 0.5, 0.03, 0.3
    model = FleetDriftModel(MU[0], MU[1], SIGMA, level_noise=ql, rate_noise=0.0,
                            measurement_std=s, jump_rate=lam, jump_std=sj, jump_mean=mj)
    t = np.arange(1.0, 7.0)
    y = 1.0 + 0.5 * t + s * rng.standard_normal(6)
    y[3:] += 0.5
    exact = _exact_loglik(t, y, s, MU, SIGMA, lam, sj, ql, mj)
    u = pd.DataFrame({"dt": np.ones(6)})
    lls = np.array([JumpParticleFilter(model, 4000, rng=np.random.default_rng(k),
                                       static=None).run(y[:, None], u)["loglik"].sum()
                    for k in range(6)])
    se = lls.std(ddof=1) / math.sqrt(lls.size)
    assert abs(lls.mean() - exact) < 4 * se + 0.02


@pytest.mark.parametrize("mj", [0.0, 0.3])
def test_forecast_paths_carry_future_jumps(mj):
    lam, sj, T, n = 0.05, 0.5, 40, 40000
    model = FleetDriftModel(1.0, 0.5, np.zeros((2, 2)), level_noise=0.0, rate_noise=0.0,
                            measurement_std=0.05, jump_rate=lam, jump_std=sj, jump_mean=mj)
    x = np.tile([1.0, 0.5], (n, 1))
    paths = model.propagate(x, [{"dt": 1.0}] * T, rng=np.random.default_rng(9))
    dev = paths[-1, :, 0] - (1.0 + 0.5 * T)
    p, m1, v1 = model.jump_step({"dt": 1.0})
    var = T * (p * v1 + p * (1 - p) * m1**2)  # compensated Bernoulli-Gaussian steps
    if mj == 0:
        assert var == pytest.approx(lam * T * sj**2)  # the compound-Poisson variance
    assert dev.var() == pytest.approx(var, rel=3 * 4 * math.sqrt(2 / n))
    assert abs(dev.mean()) < 4 * math.sqrt(var / n)  # compensated: the rate is the mean slope
    p0 = math.exp(-lam * T)  # no jump at all in T steps: the path is the straight line
    none = np.isclose(dev, -T * p * m1, atol=1e-9)
    assert none.mean() == pytest.approx(p0, abs=4 * math.sqrt(p0 * (1 - p0) / n))
    one = model.transition(x[:5], {"dt": 1.0}, rng=np.random.default_rng(1))
    assert one.shape == (5, 2)


def test_jump_parameters_are_validated():
    with pytest.raises(ValueError, match="jump_rate"):
        FilterNoise(0.0, 0.0, 1.0, jump_rate=0.1, jump_std=0.0)
    with pytest.raises(ValueError, match="jump_rate"):
        FleetDriftModel(0.0, 1.0, np.eye(2), jump_rate=-1.0, jump_std=1.0)
    with pytest.raises(ValueError, match="jump_std"):
        jump_path_logliks(np.ones(1), np.ones(1), np.ones(1), np.array([0, 1]), MU, SIGMA,
                          0.1, -1.0)
    with pytest.raises(ValueError, match="jump_mean"):
        FilterNoise(0.0, 0.0, 1.0, jump_mean=0.5)
    with pytest.raises(TypeError, match="jump model"):
        JumpKalmanFilter(FleetDriftModel(0.0, 1.0, np.eye(2)))


def test_studies_pick_the_jump_filters_and_the_jump_form():
    from wearfilter.evaluation.methods import _make_filter
    from wearfilter.fleet.folds import FoldPlan

    rng = np.random.default_rng(10)
    data = _jump_fleet(rng, 20, 25, 0.08, 0.5, 0.05)
    plan = FoldPlan(data, process_noise="jump", n_groups=4)
    forms = [g.noise[m].form for g in plan.groups for m in ("transformed", "original")]
    assert forms == ["jump"] * len(forms)
    assert [g.noise["transformed"].form for g in FoldPlan(data, n_groups=4).groups] == [
        "gaussian"] * 4  # the default keeps the random walks

    class Prob:  # the parts of a FilterProblem _make_filter reads
        filter_options: dict = {}

    jump = Prob()
    jump.model = fleet_model(plan.prior(0), plan.noise(0, "transformed"))
    assert isinstance(_make_filter("kf", jump, {}, None), JumpKalmanFilter)
    assert isinstance(_make_filter("pf", jump, {"n_particles": 10}, 1), JumpParticleFilter)
    walk = Prob()  # a Brownian level and a static rate: the adapted level proposal too
    walk.model = fleet_model(plan.prior(0), FilterNoise(0.1, 0.0, 0.05))
    assert isinstance(_make_filter("pf", walk, {"n_particles": 10}, 1), JumpParticleFilter)
    drift = Prob()  # a random-walk rate: the bootstrap filter
    drift.model = fleet_model(plan.prior(0), FilterNoise(0.1, 0.1, 0.05))
    f = _make_filter("pf", drift, {"n_particles": 10}, 1)
    assert type(f) is ParticleFilter


def test_adapted_level_proposal_keeps_the_ess_of_a_random_walk_level():
    # a Brownian level much wider per step than the noise: the bootstrap filter's ESS falls
    # to a small share at every reading, the adapted proposal's stays high
    rng = np.random.default_rng(11)
    s = 0.02
    model = fleet_model(FleetPrior.from_parameters(MU, SIGMA, s), FilterNoise(0.3, 0.0, s))
    u = pd.DataFrame({"dt": np.ones(20)})
    y = model.simulate(20, u, rng=rng)[1]
    n = 2000
    adapted = JumpParticleFilter(model, n, rng=np.random.default_rng(1)).run(y, u)
    boot = ParticleFilter(model, n, rng=np.random.default_rng(1)).run(y, u)
    assert adapted["ess"].iloc[1:].min() > 0.3 * n
    assert boot["ess"].iloc[1:].median() < 0.2 * n
