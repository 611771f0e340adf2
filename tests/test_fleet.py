"""Tests of wearfilter.fleet: transforms, fleet priors, filter noise, the conjugate baseline."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from wearfilter.estimation import KalmanFilter, StateSpaceModel, UnscentedKalmanFilter
from wearfilter.fleet import (
    DegradationData,
    FilterNoise,
    FleetDriftModel,
    FleetPrior,
    FleetWarning,
    Transform,
    TransformedDriftModel,
    baseline_posterior,
    baseline_rul,
    fit_filter_noise,
    fit_fleet_prior,
    fleet_marginal_loglik,
    fleet_model,
    no_process_noise,
)
from wearfilter.fleet.transforms import _KIND  # noqa: E402

MU = np.array([1.0, 0.5])
SIGMA = np.array([[0.04, -0.006], [-0.006, 0.01]])


def _linear_fleet(rng, n_units, *, noise=0.05, n_range=(2, 12), t_max=10.0, mu=MU,
                  sigma=SIGMA) -> DegradationData:
    """Units with random-coefficient linear paths at irregular times, some with 2-3 readings."""
    theta = rng.multivariate_normal(mu, sigma, size=n_units)
    paths = {}
    for i, (a, b) in enumerate(theta):
        n = int(rng.integers(n_range[0], n_range[1] + 1))
        t = np.sort(rng.choice(np.arange(0.0, t_max + 0.25, 0.25), size=n, replace=False))
        paths[f"u{i}"] = (t, a + b * t + noise * rng.standard_normal(n))
    return DegradationData(paths)


# ---------------------------------------------------------------------------------------------
# transforms
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("tr", [Transform(), Transform("log", -0.5), Transform("log", 0.3),
                                Transform("boxcox", -1.6), Transform("boxcox", 0.0),
                                Transform("boxcox", 0.7)])
def test_transform_roundtrip_and_derivatives(tr):
    y = np.linspace(0.9, 1.7, 9)
    z = tr.forward(y)
    assert_allclose(tr.inverse(z), y, rtol=1e-12)
    h = 1e-6
    assert_allclose(tr.derivative(y), (tr.forward(y + h) - tr.forward(y - h)) / (2 * h),
                    rtol=1e-6)
    assert_allclose(tr.inverse_derivative(z), 1.0 / tr.derivative(y), rtol=1e-10)
    assert np.all(np.diff(z) > 0)  # increasing: failure is z >= h(threshold)


def test_transform_domain_errors():
    with pytest.raises(ValueError, match="outside the domain"):
        Transform("boxcox", -1.0).check([1.0, 0.0], "unit 'A'")
    with pytest.raises(ValueError, match="values > offset"):
        Transform("log", 0.5).check([0.4])
    with pytest.raises(ValueError, match="expected one of"):
        Transform("cubic")
    assert np.isinf(Transform("boxcox", -2.0).inverse(0.6))  # beyond the blow-up


# ---------------------------------------------------------------------------------------------
# fleet prior
# ---------------------------------------------------------------------------------------------


def test_fleet_prior_recovers_population_mean_and_covariance():
    rng = np.random.default_rng(1)
    n, s = 400, 0.05
    data = _linear_fleet(rng, n, noise=s)
    prior = fit_fleet_prior(data, covariance="moments")
    est = prior.unit_params[["intercept", "slope"]].to_numpy()
    # the per-unit estimates scatter with Sigma + s^2 (X'X)^-1: standard errors from that
    spread = np.cov(est.T)
    se_mean = np.sqrt(np.diag(spread) / n)
    assert np.all(np.abs(prior.mean - MU) < 4 * se_mean)
    se_cov = np.sqrt((spread**2 + np.outer(np.diag(spread), np.diag(spread))) / (n - 1))
    assert np.all(np.abs(prior.cov - SIGMA) < 4 * se_cov)
    dof = int((prior.unit_params["n"] - 2).sum())
    assert abs(prior.noise_std - s) < 4 * s / math.sqrt(2 * dof)
    assert prior.units == tuple(data.units) and prior.n_units == n


def test_sample_covariance_is_the_plain_covariance_of_per_unit_fits():
    rng = np.random.default_rng(2)
    data = _linear_fleet(rng, 12)
    prior = fit_fleet_prior(data)  # MATLAB style
    coef = np.array([np.polyfit(t, y, 1)[::-1] for _, t, y in data])
    assert_allclose(prior.mean, coef.mean(axis=0), rtol=1e-10)
    assert_allclose(prior.cov, np.cov(coef.T), rtol=1e-9)
    rss = sum(np.sum((y - np.polyval(np.polyfit(t, y, 1), t)) ** 2) for _, t, y in data)
    dof = sum(t.size - 2 for _, t, _ in data)
    assert prior.noise_std == pytest.approx(math.sqrt(rss / dof), rel=1e-10)
    # moments subtracts the estimation covariance: never wider than the sample covariance
    mom = fit_fleet_prior(data, covariance="moments")
    assert np.all(np.linalg.eigvalsh(prior.cov - mom.cov) >= -1e-12)


def test_profile_likelihood_recovers_shapes():
    rng = np.random.default_rng(3)
    lam = -1.5
    tr = Transform("boxcox", lam)
    paths = {}
    for i in range(20):  # Paris-type growth: z = h(a) linear in t
        z0, c = tr.forward(0.9), rng.normal(3.0, 0.4)
        t = np.arange(0.0, 0.09, 0.01)
        paths[i] = (t, tr.inverse(z0 + c * t) + 0.002 * rng.standard_normal(t.size))
    prior = fit_fleet_prior(DegradationData(paths), model="power")
    assert prior.transform.shape == pytest.approx(lam, abs=0.15)
    assert prior.transform.exponent == pytest.approx(1 - lam, abs=0.15)
    phi = 0.4
    tr = Transform("log", phi)
    paths = {i: (np.linspace(0, 1, 9), phi + np.exp(-1.0 + rng.normal(2, 0.2) *
                 np.linspace(0, 1, 9)) * np.exp(0.01 * rng.standard_normal(9)))
             for i in range(20)}
    prior = fit_fleet_prior(DegradationData(paths), model="exponential")
    assert prior.transform.shape == pytest.approx(phi, abs=0.05)


def test_fit_fleet_prior_errors():
    rng = np.random.default_rng(4)
    data = _linear_fleet(rng, 5)
    with pytest.raises(ValueError, match="model = 'quadratic' is invalid"):
        fit_fleet_prior(data, model="quadratic")
    one = DegradationData({"a": ([0, 1], [0, 1]), "b": ([0], [0.2]), "c": ([0, 2], [0, 1])})
    with pytest.raises(ValueError, match="unit 'b' has 1 reading"):
        fit_fleet_prior(one)
    with pytest.raises(ValueError, match="at least 2 units"):
        fit_fleet_prior(data.subset([data.units[0]]))
    two = DegradationData({"a": ([0, 1], [0, 1]), "b": ([0, 2], [0.1, 1.2])})
    with pytest.raises(ValueError, match="pass noise_std"):
        fit_fleet_prior(two)
    assert fit_fleet_prior(two, noise_std=0.1).noise_std == pytest.approx(0.1)
    neg = DegradationData({"a": ([-1, 1], [0, 1]), "b": ([0, 2], [0.1, 1.2])})
    with pytest.raises(ValueError, match="times >= 0"):
        fit_fleet_prior(neg, noise_std=0.1)
    # values at 0: the power model shifts its origin below the smallest value
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FleetWarning)
        shifted = fit_fleet_prior(DegradationData({"a": ([0, 1, 2], [0, 1, 2]),
                                                   "b": ([0, 1, 2], [0.5, 1, 2.2])}),
                                  model="power")
    assert shifted.transform.offset < 0 and shifted.transform.valid([0.0]).all()
    with pytest.raises(ValueError, match="shape = 1.0 is invalid for model='linear'"):
        fit_fleet_prior(data, shape=1.0)
    with pytest.raises(TypeError, match="expected a DegradationData"):
        fit_fleet_prior({"a": ([0, 1], [0, 1])})


# ---------------------------------------------------------------------------------------------
# baseline
# ---------------------------------------------------------------------------------------------


def _prior(**kw) -> FleetPrior:
    args = {"threshold": 3.0, "t_max": 10.0}
    args.update(kw)
    return FleetPrior.from_parameters(MU, SIGMA, 0.1, **args)


def test_baseline_posterior_equals_brute_force_grid():
    prior = _prior()
    t = np.array([0.0, 1.5, 2.0, 4.5])
    y = np.array([1.1, 1.7, 2.05, 3.1])
    post = baseline_posterior(prior, t, y)
    # brute force: log prior + log likelihood on a fine grid around the posterior
    sd = np.sqrt(np.diag(post.cov))
    a = post.mean[0] + sd[0] * np.linspace(-8, 8, 801)
    b = post.mean[1] + sd[1] * np.linspace(-8, 8, 801)
    A, B = np.meshgrid(a, b, indexing="ij")
    d = np.stack([A - MU[0], B - MU[1]], axis=-1)
    logp = -0.5 * np.einsum("...i,ij,...j->...", d, np.linalg.inv(SIGMA), d)
    for ti, yi in zip(t, y):
        logp += -0.5 * ((yi - A - B * ti) / 0.1) ** 2
    w = np.exp(logp - logp.max())
    w /= w.sum()
    m = np.array([np.sum(w * A), np.sum(w * B)])
    c = np.array([[np.sum(w * (A - m[0]) ** 2), np.sum(w * (A - m[0]) * (B - m[1]))],
                  [0.0, np.sum(w * (B - m[1]) ** 2)]])
    c[1, 0] = c[0, 1]
    assert_allclose(post.mean, m, rtol=1e-6, atol=1e-9)
    assert_allclose(post.cov, c, rtol=1e-4, atol=1e-10)
    # and the information form (Sigma^-1 + X'X / s^2)^-1
    X = np.column_stack([np.ones_like(t), t])
    P = np.linalg.inv(np.linalg.inv(SIGMA) + X.T @ X / 0.01)
    assert_allclose(post.cov, P, rtol=1e-10)
    assert_allclose(post.mean, P @ (np.linalg.solve(SIGMA, MU) + X.T @ y / 0.01), rtol=1e-10)
    empty = baseline_posterior(prior, [], [])
    assert_allclose(empty.mean, MU)
    assert empty.n_readings == 0


def test_kalman_filter_without_process_noise_equals_the_baseline_posterior():
    """Two independent implementations: wearfilter's KF and the numpy conjugate update."""
    prior = _prior()
    t = np.array([0.3, 1.0, 2.5, 2.75, 6.0])
    y = np.array([1.2, 1.45, 2.3, 2.4, 4.1])
    post = baseline_posterior(prior, t, y)
    kf = KalmanFilter(fleet_model(prior, no_process_noise(prior)))
    prev = 0.0
    for ti, yi in zip(t, y):
        kf.step([yi], {"dt": ti - prev})
        prev = ti
    A = np.array([[1.0, t[-1]], [0.0, 1.0]])  # (level at t_n, rate) = A theta
    assert_allclose(kf.belief.mean, A @ post.mean, rtol=1e-10)
    assert_allclose(kf.belief.cov, A @ post.cov @ A.T, rtol=1e-8, atol=1e-14)


@pytest.mark.parametrize("model,shape", [("linear", 0.0), ("power", -1.6), ("exponential", 0.5)])
def test_baseline_rul_on_noiseless_unit_collapses_to_the_exact_crossing(model, shape):
    tr = Transform(_KIND[model], shape)
    theta = np.array([tr.forward(0.9), 2.0])
    thr = 1.6
    prior = FleetPrior.from_parameters(theta + [0.3, -0.5], np.diag([0.1, 1.0]), 1e-9,
                                       model=model, shape=shape, threshold=thr, t_max=1.0)
    t = np.linspace(0.0, 0.1, 6)
    y = tr.inverse(theta[0] + theta[1] * t)  # noiseless readings
    rul = baseline_rul(prior, t, y, n_samples=500, rng=0)
    exact = (tr.forward(thr) - theta[0]) / theta[1] - t[-1]
    assert rul.n_censored == 0
    assert_allclose(rul.samples, exact, rtol=1e-6)


def test_baseline_rul_censoring_truncation_and_errors():
    prior = FleetPrior.from_parameters([0.0, 0.0], np.diag([1e-4, 1.0]), 0.01, threshold=1.0,
                                       t_max=2.0)
    rul = baseline_rul(prior, [], [], n_samples=4000, horizon=50.0, rng=1)
    # slope ~ N(0, 1): half never cross (censored at the horizon), the others after 1/slope
    assert rul.censored_fraction == pytest.approx(0.5, abs=4 * 0.5 / math.sqrt(4000))
    assert rul.horizon == 50.0
    # truncation: a unit observed below the threshold keeps only paths not yet crossed
    prior = _prior()
    r = baseline_rul(prior, [0.0, 3.0], [1.0, 2.9], n_samples=500, rng=2)
    assert np.all(r.samples > 0)
    with pytest.raises(ValueError, match="threshold is missing"):
        baseline_rul(_prior(threshold=None), [0.0], [1.0])
    with pytest.raises(ValueError, match="outside the domain"):
        baseline_rul(FleetPrior.from_parameters([0, 1], np.eye(2), 0.1, model="power",
                                                shape=-1.0, threshold=2.0), [0.0], [-1.0])
    r1 = baseline_rul(prior, [0.0, 1.0], [1.0, 1.5], n_samples=50, rng=7)
    r2 = baseline_rul(prior, [0.0, 1.0], [1.0, 1.5], n_samples=50, rng=7)
    assert_allclose(r1.samples, r2.samples)


# ---------------------------------------------------------------------------------------------
# filter noise and models
# ---------------------------------------------------------------------------------------------


def test_marginal_loglik_equals_kalman_innovation_loglik():
    rng = np.random.default_rng(5)
    data = _linear_fleet(rng, 6)
    prior = fit_fleet_prior(data)
    noise = FilterNoise(0.05, 0.03, 0.04)
    model = fleet_model(prior, noise)
    total = 0.0
    for _, t, y in data:
        dt = np.diff(np.concatenate([[0.0], t]))
        run = KalmanFilter(model).run(y[:, None], pd.DataFrame({"dt": dt}))
        total += run["loglik"].sum()
    assert fleet_marginal_loglik(prior, data, noise) == pytest.approx(total, rel=1e-10)


def test_fit_filter_noise_is_at_least_as_likely_as_the_truth():
    rng = np.random.default_rng(6)
    truth = FilterNoise(0.08, 0.1, 0.05)
    model = fleet_model(FleetPrior.from_parameters(MU, SIGMA, 0.05), truth)
    paths = {}
    for i in range(30):
        states, ys = model.simulate(15, pd.DataFrame({"dt": np.full(15, 0.5)}), rng=rng)
        paths[i] = (np.arange(15) * 0.5 + 0.5, ys[:, 0])
    data = DegradationData(paths)
    prior = fit_fleet_prior(data)
    ml = fit_filter_noise(prior, data, lr_critical=0.0)  # plain maximum likelihood
    assert ml.loglik >= fleet_marginal_loglik(prior, data, truth) - 1e-6
    assert ml.loglik >= ml.loglik_static - 1e-6
    fit = fit_filter_noise(prior, data)  # LR-pruned: loses at most 2.71 / 2 per dropped scale
    assert fit.loglik >= ml.loglik - 2 * 1.355 - 1e-6
    assert fit.rate_noise > 0  # clearly supported (the level noise is weakly identified)
    # a fleet without process noise: the rate and level scales are pruned to exactly 0
    quiet = fleet_model(FleetPrior.from_parameters(MU, SIGMA, 0.05), FilterNoise(0, 0, 0.05))
    paths = {i: (np.arange(1, 16) * 0.5, quiet.simulate(15, pd.DataFrame(
        {"dt": np.full(15, 0.5)}), rng=rng)[1][:, 0]) for i in range(30)}
    quiet_data = DegradationData(paths)
    pruned = fit_filter_noise(fit_fleet_prior(quiet_data), quiet_data)
    assert pruned.rate_noise == 0.0
    static = fit_filter_noise(prior, data, process_noise=False)
    assert static.level_noise == 0.0 and static.rate_noise == 0.0
    assert static.loglik == pytest.approx(fit.loglik_static)


def test_transformed_drift_model_is_vectorised_and_consistent():
    tr = Transform("boxcox", -1.5)
    m = TransformedDriftModel(tr, float(tr.forward(0.9)), 3.0, np.diag([1e-4, 0.1]),
                              level_noise=0.01, rate_noise=0.0, measurement_std=0.01,
                              threshold=1.6)
    x = np.column_stack([tr.forward(np.linspace(0.9, 1.5, 7)), np.full(7, 3.0)])
    u = {"dt": 0.01}
    assert m.transition_mean(x, u).shape == (7, 2)
    assert_allclose(m.transition_mean(x, u)[:, 0], x[:, 0] + 0.03)
    assert_allclose(m.measure(x, u)[:, 0], np.linspace(0.9, 1.5, 7), rtol=1e-12)
    J = m.measurement_jacobian(x[2], u)
    J_fd = StateSpaceModel.measurement_jacobian(m, x[2], u)  # the base class's finite diff.
    assert_allclose(J, J_fd, rtol=1e-6)
    assert m.threshold == (0, pytest.approx(float(tr.forward(1.6))))
    assert m.static_states == (1,)
    blown = np.array([[10.0, 3.0]])  # beyond the blow-up: clipped, finite
    assert np.isfinite(m.measure(blown)).all()


def test_ukf_on_identity_transform_equals_kalman():
    prior = _prior()
    noise = FilterNoise(0.05, 0.02, 0.1, "original")
    lin = fleet_model(prior, FilterNoise(0.05, 0.02, 0.1))
    nl = TransformedDriftModel(Transform(), *prior.mean, prior.cov, level_noise=0.05,
                               rate_noise=0.02, measurement_std=0.1, threshold=3.0)
    assert isinstance(fleet_model(prior, noise), FleetDriftModel)  # linear: one model
    kf, ukf = KalmanFilter(lin), UnscentedKalmanFilter(nl)
    for yi in (1.3, 1.5, 2.1):
        kf.step([yi], {"dt": 0.5})
        ukf.step([yi], {"dt": 0.5})
    assert_allclose(ukf.belief.mean, kf.belief.mean, rtol=1e-10)
    assert_allclose(ukf.belief.cov, kf.belief.cov, rtol=1e-8)
