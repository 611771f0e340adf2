"""The running-in excess as a share of the unit's coefficient (``RobustPrior.K_run_ratio``)
and its law over a training fleet (``learn_run_in_ratio``, ``RunInRatio``)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from test_clutch_model import _robust_inputs, _run_in_units


def _coupled(r=0.55, sd=0.06, **kw):
    from wearfilter.estimation import ClutchRobustModel, RobustNoise, RobustPrior

    noise = RobustNoise(K_walk=2e-7, stroke_sd=20e-6, bias_walk=0.5e-6, run_in=120.0)
    return ClutchRobustModel(noise=noise, prior=RobustPrior(K_run_ratio=r, K_run_rel_sd=sd),
                             **kw)


def test_coupled_prior_cloud_has_the_gaussian_views_moments():
    """K_run = rho K with rho ~ N(r, sd^2): the particle cloud's ratio is exactly that law
    and the cloud's mean and covariance of (K, K_run) are the Gaussian belief's, each to 5
    standard errors of its Monte Carlo estimate (n = 200,000)."""
    m = _coupled()
    n = 200_000
    x = m.sample_initial(n, rng=np.random.default_rng(3))
    rho = x[:, 5] / x[:, 1]
    se = 0.06 / math.sqrt(n)
    assert abs(rho.mean() - 0.55) < 5 * se
    assert abs(rho.std(ddof=1) / 0.06 - 1) < 5 / math.sqrt(2 * n)
    b = m.initial_belief()
    km, ks = m.K_prior
    assert b.mean[5] == pytest.approx(0.55 * km, rel=1e-12)
    assert b.cov[1, 5] == pytest.approx(0.55 * ks * ks, rel=1e-12)
    assert b.cov[5, 5] == pytest.approx(0.55 ** 2 * ks ** 2 + 0.06 ** 2 * (km ** 2 + ks ** 2),
                                        rel=1e-12)
    kr = x[:, [1, 5]]
    mean_se = kr.std(axis=0, ddof=1) / math.sqrt(n)
    assert np.all(np.abs(kr.mean(axis=0) - b.mean[[1, 5]]) < 5 * mean_se)
    c = np.cov(kr.T)
    # the sample covariance's standard error, from the fourth moments of the cloud
    d = kr - kr.mean(axis=0)
    for i, j in ((0, 0), (0, 1), (1, 1)):
        se_c = (d[:, i] * d[:, j]).std(ddof=1) / math.sqrt(n)
        assert abs(c[i, j] - b.cov[[1, 5]][:, [1, 5]][i, j]) < 5 * se_c, (i, j)
    # the uncoupled default: independent, mean 0
    from wearfilter.estimation import ClutchRobustModel

    b0 = ClutchRobustModel().initial_belief()
    assert b0.mean[5] == 0.0 and b0.cov[1, 5] == 0.0
    with pytest.raises(ValueError, match="K_run_ratio"):
        from wearfilter.estimation import RobustPrior

        RobustPrior(K_run_ratio=math.nan)


def test_coupled_prior_kalman_likelihood_is_the_compiled_one():
    """With a running-in excess of non-zero prior mean the compiled likelihood of the noise
    fit is still the Kalman filter's (its process noise at the prior mean includes the
    excess)."""
    from wearfilter.estimation import ClutchRobustModel, KalmanFilter
    from wearfilter.estimation.clutch_learn import unit_loglik

    sim = _coupled()
    us = _robust_inputs(300)
    _, ys = sim.simulate(300, pd.DataFrame(us), rng=np.random.default_rng(2))
    ys[[10, 11]] = np.nan
    mm = _coupled(inputs=pd.DataFrame(us), measurements_data=ys)
    h = KalmanFilter(mm).run(ys, us)
    assert unit_loglik(mm) == pytest.approx(h.loglik, rel=1e-9)
    un = ClutchRobustModel(noise=mm.noise, inputs=pd.DataFrame(us), measurements_data=ys)
    assert unit_loglik(un) != pytest.approx(unit_loglik(mm), rel=1e-6)  # the prior counts


def test_run_in_ratio_recovers_a_simulated_line():
    """Units simulated with excess shares rho = 0.6 - 0.25 (log tau - log 100): the fitted
    intercept (at the units' mean log tau) and slope lie within 4 of their least-squares
    standard errors of the simulated line, and ``at`` gives the line with the predictive
    sd of the formula."""
    from wearfilter.estimation import learn_run_in_ratio

    taus = np.array([50.0, 70.0, 100.0, 140.0, 200.0, 280.0])
    x = np.log(taus)
    rho = 0.6 - 0.25 * (x - math.log(100.0))
    units, noise = _run_in_units(taus, excess=rho)
    fit = learn_run_in_ratio([m.with_noise(noise, temperature_dependent=False,
                                           running_in=True) for m in units], noise, taus)
    assert fit.n_units == 6 and fit.dof == 4
    assert fit.centre == pytest.approx(x.mean(), rel=1e-12)
    want_a = 0.6 - 0.25 * (x.mean() - math.log(100.0))
    se_a = math.sqrt(fit.resid_var / 6)
    se_b = math.sqrt(fit.resid_var / fit.sxx)
    assert abs(fit.intercept - want_a) < 4 * se_a + 1e-12, (fit, se_a)
    assert abs(fit.slope + 0.25) < 4 * se_b + 1e-12, (fit, se_b)
    m, sd = fit.at(60.0)
    dx = math.log(60.0) - fit.centre
    assert m == pytest.approx(fit.intercept + fit.slope * dx, rel=1e-12)
    want_sd = math.sqrt(fit.resid_var * (1 + 1 / 6 + dx * dx / fit.sxx) * 4 / 2)
    assert sd == pytest.approx(want_sd, rel=1e-12)
    with pytest.raises(ValueError, match="run_in"):
        fit.at(-1.0)
    with pytest.raises(ValueError, match="models has 6 unit"):
        learn_run_in_ratio(units, noise, taus[:3])


def test_learn_noise_carries_the_ratio_only_with_random_run_in():
    from wearfilter.estimation import learn_noise

    units, _ = _run_in_units([60.0, 100.0, 160.0], excess=[0.7, 0.55, 0.4])
    rand = learn_noise(units, temperature_dependent=False, random_run_in=True)
    shared = learn_noise(units, temperature_dependent=False)
    assert shared.run_in_ratio is None
    r = rand.run_in_ratio
    assert r.n_units == 3 and r.slope < 0  # faster running-in, larger excess
    assert 0.4 < r.intercept < 0.7
    # the intensities refitted under the coupled prior (time constants held) are at least
    # as likely under it as the uncoupled fit's, and keep the fleet's centre
    from wearfilter.estimation.clutch_learn import unit_loglik

    assert shared.coupled_noise is None and math.isnan(shared.coupled_loglik)
    c = rand.coupled_noise
    assert c.run_in == rand.noise.run_in
    def fleet_loglik(noise):
        return sum(unit_loglik(m.with_noise(replace(noise, run_in=tau),
                                            temperature_dependent=False, running_in=True,
                                            prior=r.prior(m.prior, tau)))
                   for m, tau in zip(units, rand.unit_run_in))

    assert rand.coupled_loglik >= fleet_loglik(rand.noise) - 1e-9
    assert fleet_loglik(c) == pytest.approx(rand.coupled_loglik, rel=1e-9)
    rr, sd = r.at(100.0)
    assert r.prior(units[0].prior, 100.0) == replace(units[0].prior, K_run_ratio=rr,
                                                     K_run_rel_sd=sd)


def test_robust_problem_couples_each_time_constant_with_its_ratio():
    """In the study the variants' priors carry the fleet's ratio at their own time
    constant (the fast node a larger share where the fleet's slope is negative);
    ``coupled_run_in = false`` gives the independent prior; a non-boolean is refused."""
    from wearfilter.evaluation import ClutchSource
    from wearfilter.evaluation.clutch_source import robust_problem, training_fleet_noise
    from wearfilter.world import World, preset

    P = preset("bench")
    src = ClutchSource(n_runs=1, preset="bench", n_engagements=400,
                       world=World.named("realistic", usage=P.missions))
    case = src.case(0, seed=5, fractions=(0.5,))
    with pytest.raises(ValueError, match="coupled_run_in = 'yes'"):
        robust_problem(case, {"coupled_run_in": "yes", "training_units": 3}, "kf")
    ms = robust_problem(case, {"training_units": 3}, "kf")
    learned = training_fleet_noise(src, case.study_seed, 3)
    for name, prob in zip(ms.names, ms.problems):
        form = name.removesuffix("_fast").removesuffix("_slow")
        r, sd = learned[form].run_in_ratio.at(prob.model.noise.run_in)
        assert prob.model.prior.K_run_ratio == pytest.approx(r, rel=1e-12)
        assert prob.model.prior.K_run_rel_sd == pytest.approx(sd, rel=1e-12)
        assert prob.model.noise.K_walk == learned[form].coupled_noise.K_walk
    share = dict(zip(ms.names, (p.model.prior.K_run_ratio for p in ms.problems)))
    for form in ("running_in_K", "thermal_K"):  # the nodes' shares follow the fleet's line
        fast, mid, slow = (share[form + s] for s in ("_fast", "", "_slow"))
        assert (fast - mid) * (mid - slow) > 0
        assert (fast > slow) == (learned[form].run_in_ratio.slope < 0)
    off = robust_problem(case, {"training_units": 3, "coupled_run_in": False}, "kf")
    assert all(p.model.prior.K_run_ratio is None for p in off.problems)
    assert all(p.model.prior.K_run_rel_sd == 0.5 for p in off.problems)
    for name, prob in zip(off.names, off.problems):
        form = name.removesuffix("_fast").removesuffix("_slow")
        assert prob.model.noise.K_walk == learned[form].noise.K_walk
