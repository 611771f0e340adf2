"""Tests of wearfilter.fleet: transforms, fleet priors, filter noise, the conjugate baseline."""

from __future__ import annotations

import dataclasses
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
                                Transform("boxcox", 0.7), Transform("boxcox", 0.5, -0.2),
                                Transform("boxcox", 0.0, 0.1), Transform("saturating", 2.5)])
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


def _profile_se(s, make, p_hat: float) -> float:
    """Standard error of a shape from the curvature of the profile negative log-likelihood
    (observed information) at its estimate."""
    from wearfilter.fleet.shapes import profile_negll

    h = 1e-3 * max(abs(p_hat), 1.0)
    f = [profile_negll(make(p_hat + d), s) for d in (-h, 0.0, h)]
    d2 = (f[0] - 2 * f[1] + f[2]) / h**2
    assert d2 > 0
    return 1.0 / math.sqrt(d2)


def test_profile_likelihood_recovers_shapes():
    """Shapes within 4 standard errors (curvature of the profile likelihood) of the truth."""
    from wearfilter.fleet.priors import _stack

    rng = np.random.default_rng(3)
    cases = []
    lam = -1.5
    tr = Transform("boxcox", lam)
    paths = {}
    for i in range(20):  # Paris-type growth: z = h(a) linear in t, noise in z (the model)
        z0, c = tr.forward(0.9), rng.normal(3.0, 0.4)
        t = np.arange(0.0, 0.09, 0.01)
        paths[i] = (t, tr.inverse(z0 + c * t + 0.002 * rng.standard_normal(t.size)))
    cases.append(("power", paths, lam, lambda p: Transform("boxcox", p)))
    phi = 0.4
    paths = {i: (np.linspace(0, 1, 9), phi + np.exp(-1.0 + rng.normal(2, 0.2) *
                 np.linspace(0, 1, 9)) * np.exp(0.01 * rng.standard_normal(9)))
             for i in range(20)}
    cases.append(("exponential", paths, phi, lambda p: Transform("log", p)))
    D = 2.0
    tr = Transform("saturating", D)
    paths = {}
    for i in range(20):  # D (1 - exp(-R t)): z = R t, noise in z
        t = np.linspace(0.0, 3.0, 10)
        paths[i] = (t, tr.inverse(rng.normal(0.8, 0.15) * t + 0.01 * rng.standard_normal(10)))
    cases.append(("saturating", paths, D, lambda p: Transform("saturating", p)))
    for model, paths, truth, make in cases:
        data = DegradationData(paths)
        prior = fit_fleet_prior(data, model=model)
        se = _profile_se(_stack(data), make, prior.transform.shape)
        assert abs(prior.transform.shape - truth) < 4 * se, (model, prior.transform.shape, se)
    assert prior.model == "saturating" and prior.transform.kind == "saturating"


def test_shifted_power_fits_paths_from_the_origin():
    """Wear from 0 (a power law through the origin): the power model shifts its origin."""
    rng = np.random.default_rng(31)
    paths = {}
    for i in range(12):
        t = np.sort(rng.uniform(0, 10, 8))
        t[0] = 0.0
        paths[i] = (t, rng.lognormal(0, 0.2) * t**0.5 + 0.01 * rng.standard_normal(8))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FleetWarning)
        prior = fit_fleet_prior(DegradationData(paths), model="power")
    assert prior.transform.offset < 0 and prior.transform.shape > 1  # concave in t
    for _, _, y in DegradationData(paths):
        assert prior.transform.valid(y).all()


def test_downdated_leave_one_out_priors_equal_refits():
    from wearfilter.fleet.priors import _stack, fleet_fits

    rng = np.random.default_rng(32)
    data = _linear_fleet(rng, 9, n_range=(3, 9))
    for cov in ("sample", "moments"):
        fits = fleet_fits(_stack(data), covariance=cov)
        m, S, s2 = fits.loo_moments()
        for j, u in enumerate(data.units):
            ref = fit_fleet_prior(data.leave_one_out(u)[0], covariance=cov)
            got = fits.prior([j])
            assert_allclose(got.mean, ref.mean, rtol=1e-12, atol=1e-14)
            assert_allclose(got.cov, ref.cov, rtol=1e-10, atol=1e-14)
            assert got.noise_std == pytest.approx(ref.noise_std, rel=1e-12)
            assert got.measurement_std == pytest.approx(ref.measurement_std, rel=1e-12)
            assert got.n_units == ref.n_units == data.n_units - 1
            assert_allclose(m[j], ref.mean, rtol=1e-12, atol=1e-14)
            assert_allclose(S[j], ref.cov, rtol=1e-10, atol=1e-14)
            assert s2[j] == pytest.approx(ref.noise_std**2, rel=1e-12)


def test_large_fleet_downdated_priors_equal_direct_sums(monkeypatch):
    """In a large fleet, leave-one-out priors subtract the unit from cached totals; they
    equal the direct sums over the other units (and a unit with an infinite value residual
    is handled)."""
    from wearfilter.fleet import priors as P

    rng = np.random.default_rng(34)
    data = _linear_fleet(rng, 40, n_range=(3, 9))
    for cov in ("sample", "moments"):
        fits = P.fleet_fits(P._stack(data), covariance=cov)
        monkeypatch.setattr(P, "_DOWNDATE_UNITS", 10**9)  # direct sums
        ref = [fits.prior([j]) for j in range(0, 40, 7)] + [fits.prior([1, 5, 9])]
        monkeypatch.setattr(P, "_DOWNDATE_UNITS", 2)  # downdating
        got = [fits.prior([j]) for j in range(0, 40, 7)] + [fits.prior([1, 5, 9])]
        for a, b in zip(got, ref):
            assert a.n_units == b.n_units
            assert_allclose(a.mean, b.mean, rtol=1e-12, atol=1e-14)
            assert_allclose(a.cov, b.cov, rtol=1e-10, atol=1e-14)
            assert a.noise_std == pytest.approx(b.noise_std, rel=1e-12)
            assert a.measurement_std == pytest.approx(b.measurement_std, rel=1e-12)
    ry2 = fits.ry2.copy()
    ry2[3] = np.inf
    bad = dataclasses.replace(fits, ry2=ry2)
    monkeypatch.setattr(P, "_DOWNDATE_UNITS", 2)
    a = bad.prior([3])
    monkeypatch.setattr(P, "_DOWNDATE_UNITS", 10**9)
    assert a.measurement_std == pytest.approx(bad.prior([3]).measurement_std, rel=1e-12)


def test_path_logliks_equal_the_dense_gaussian():
    from wearfilter.fleet.stack import path_logliks, stack_arrays

    rng = np.random.default_rng(33)
    data = _linear_fleet(rng, 5, n_range=(1, 7))
    s = stack_arrays(data.units, [t for _, t, _ in data], [y for _, _, y in data])
    means = rng.normal(size=(5, 2))
    covs = np.array([SIGMA * rng.uniform(0.5, 2) for _ in range(5)])
    ql, qr = 0.07, 0.04
    var = rng.uniform(0.001, 0.01, s.y.size)
    got = path_logliks(s.t, s.y, var, s.starts, means, covs, ql, qr)
    for u in range(5):
        sl = slice(s.starts[u], s.starts[u + 1])
        t, y = s.t[sl], s.y[sl]
        X = np.column_stack([np.ones_like(t), t])
        a, b = np.minimum.outer(t, t), np.maximum.outer(t, t)
        K = X @ covs[u] @ X.T + ql**2 * a + qr**2 * (a * a * b / 2 - a**3 / 6) + np.diag(
            var[sl])
        r = y - X @ means[u]
        ref = -0.5 * (r @ np.linalg.solve(K, r) + np.linalg.slogdet(K)[1]
                      + t.size * math.log(2 * math.pi))
        assert got[u] == pytest.approx(ref, rel=1e-10)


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


# ---------------------------------------------------------------------------------------------
# covariates, the cross-fit plan, model choice and the data baselines
# ---------------------------------------------------------------------------------------------


def _arrhenius_fleet(rng, ea=0.7, n_per=8, temps=(150.0, 200.0, 250.0)):
    """Saturating paths D (1 - exp(-R a(T) t)) at three temperatures (Device-B-like)."""
    from wearfilter.fleet.covariates import _EV

    D = 1.0
    f_ref = np.mean([_EV / (T + 273.15) for T in temps])
    paths = {}
    for T in temps:
        a = math.exp(-ea * (_EV / (T + 273.15) - f_ref))
        for i in range(n_per):
            t = np.linspace(0.0, 4.0, 9)
            z = rng.lognormal(math.log(0.25), 0.15) * a * t + 0.01 * rng.standard_normal(9)
            paths[f"T{T:.0f}-{i}"] = (t, D * -np.expm1(-z), np.full((9, 1), T))
    return DegradationData(paths, covariate_names=("temp_C",))


def test_covariates_recover_an_activation_energy():
    """Ea within 4 standard errors (curvature of the marginal likelihood in beta)."""
    from wearfilter.fleet.covariates import _static_loglik, effective_times, fit_covariates
    from wearfilter.fleet.priors import _stack

    rng = np.random.default_rng(41)
    data = _arrhenius_fleet(rng)
    s = _stack(data)
    x = np.concatenate([data.covariates(u) for u in data.units])
    tr = Transform("saturating", 1.0)
    cm = fit_covariates(s, x, tr, ("temp_C",), ("arrhenius",))
    z = tr.forward(s.y)

    def ll(b):
        c = dataclasses.replace(cm, coef=(b,))
        return _static_loglik(s, effective_times(s, c.acceleration(x)), z)

    b, h = cm.coef[0], 1e-3
    se = 1.0 / math.sqrt(-(ll(b + h) - 2 * ll(b) + ll(b - h)) / h**2)
    assert abs(-b - 0.7) < 4 * se, (-b, se)
    assert "activation energy" in cm.describe()
    # constant covariates: the effective time is a(x) t
    tau = effective_times(s, cm.acceleration(x))
    assert_allclose(tau, s.t * cm.acceleration(x), rtol=1e-12)


def test_time_varying_covariates_accumulate_piecewise():
    from wearfilter.fleet.covariates import effective_times
    from wearfilter.fleet.stack import stack_arrays

    s = stack_arrays(["a"], [np.array([1.0, 2.0, 4.0])], [np.zeros(3)])
    tau = effective_times(s, np.array([2.0, 3.0, 5.0]))  # a held from each reading on
    assert_allclose(tau, [2.0, 2.0 + 2.0, 4.0 + 3.0 * 2.0])


def test_fold_plan_hyper_parameters_never_see_the_held_out_unit():
    from wearfilter.fleet.folds import FoldPlan

    rng = np.random.default_rng(42)
    data = _arrhenius_fleet(rng, n_per=4)
    u0 = data.units[0]
    t, y = data.unit(u0)
    wild = {u: (tt, yy, data.covariates(u)) for u, tt, yy in data}
    wild[u0] = (t, np.minimum(y * 1.5, 0.99), data.covariates(u0))  # a very different unit
    kw = dict(model="auto", threshold=0.8, covariates=("temp_C",), forms=("arrhenius",),
              n_groups=4)
    a = FoldPlan(data, **kw)
    b = FoldPlan(DegradationData(wild, covariate_names=("temp_C",)), **kw)
    ga, gb = a.group(0), b.group(0)
    assert ga.model == gb.model and ga.transform == gb.transform
    assert ga.covariates == gb.covariates and ga.scores == gb.scores
    for m in ("transformed", "original"):  # equal to rounding (the sums are centred on all)
        na, nb = ga.noise[m], gb.noise[m]
        assert_allclose([na.level_noise, na.rate_noise, na.measurement_std],
                        [nb.level_noise, nb.rate_noise, nb.measurement_std], rtol=1e-7)
    pa, pb = a.prior(0), b.prior(0)  # the leave-one-out prior of unit 0 leaves it out
    assert_allclose(pa.mean, pb.mean, rtol=1e-9)
    assert_allclose(pa.cov, pb.cov, rtol=1e-8)
    n1a, n1b = a.group(1).noise["original"], b.group(1).noise["original"]
    assert abs(n1a.loglik - n1b.loglik) > 1e-3  # other groups do train on unit 0


def test_auto_chooses_the_generating_family():
    from wearfilter.fleet.folds import FoldPlan

    rng = np.random.default_rng(43)
    sat = _arrhenius_fleet(rng, n_per=6)
    sat = DegradationData({u: (t, y) for u, t, y in sat})
    sat_plan = FoldPlan(sat, model="auto", threshold=0.8, n_groups=3, process_noise="none")
    assert sat_plan.summary()["model"] == "saturating"
    lin = _linear_fleet(rng, 15, n_range=(6, 10))
    lin_plan = FoldPlan(lin, model="auto", threshold=3.0, n_groups=3, process_noise="none")
    # on straight paths every family may win (each nests the line), but its transform must
    # then be a straight line over the data: auto does not bend linear data
    tr = lin_plan.group(0).transform
    y = np.concatenate([yy for _, _, yy in lin])
    assert np.corrcoef(y, tr.forward(y))[0, 1] > 0.999


def test_similarity_rul_is_exact_on_a_noiseless_library():
    from wearfilter.fleet.mixed import SimilarityLibrary, similarity_rul

    lib = SimilarityLibrary(np.array([[0.0, 1.0], [0.0, 2.0], [0.5, 1.0]]),
                            np.array([10.0, 5.0, 9.5]), 0.01)
    t = np.array([1.0, 2.0, 3.0])
    z = 0.2 + 1.0 * t  # slope 1: matches paths 0 and 2 exactly, not path 1
    d = similarity_rul(lib, t, z, horizon=100.0)
    # path 0: at z = 3.2 -> t = 3.2, RUL 6.8; path 2: t = 2.7, RUL 6.8; path 1 ~ weight 0
    assert_allclose(np.sort(d.samples)[-2:], [6.8, 6.8], rtol=1e-12)
    assert d.mean == pytest.approx(6.8, rel=1e-9)
    d1 = similarity_rul(lib, t, z, exclude=0, horizon=100.0)
    assert d1.mean == pytest.approx(6.8, rel=1e-9)


def test_mixed_effects_ml_is_at_least_as_likely_as_the_two_stage_prior():
    from wearfilter.fleet.mixed import fit_mixed_effects
    from wearfilter.fleet.priors import _stack
    from wearfilter.fleet.stack import path_logliks

    rng = np.random.default_rng(44)
    data = _linear_fleet(rng, 40, n_range=(3, 10))
    start = fit_fleet_prior(data)
    ml = fit_mixed_effects(_stack(data), start)
    s = _stack(data)

    def ll(p):
        return path_logliks(s.t, s.y, np.full(s.y.size, p.noise_std**2), s.starts, p.mean,
                            p.cov).sum()

    assert ll(ml) >= ll(start) - 1e-9
    # and it estimates the truth: mean within 4 standard errors of the per-unit scatter
    se = np.sqrt(np.diag(np.cov(start.unit_params[["intercept", "slope"]].to_numpy().T)) / 40)
    assert np.all(np.abs(ml.mean - MU) < 4 * se)


@pytest.mark.parametrize("tr", [Transform("saturating", 2.0), Transform("boxcox", 0.6, -0.1)])
def test_every_filter_runs_the_new_families(tr):
    """Saturating and shifted-power fleet models work in the KF (transformed), EKF, UKF and
    PF (values); with no process noise the EKF/UKF posterior of the rate agrees with the
    exact transformed-space Kalman filter to the delta-method's accuracy."""
    from wearfilter.estimation import ExtendedKalmanFilter, ParticleFilter

    prior = FleetPrior.from_parameters([float(tr.forward(0.05)), 0.4], np.diag([1e-4, 0.01]),
                                       0.01, model="saturating" if tr.kind == "saturating"
                                       else "power", shape=tr.shape, offset=tr.offset,
                                       threshold=1.2)
    t = np.linspace(0.5, 3.0, 6)
    y = tr.inverse(prior.mean[0] + 0.45 * t)
    u = pd.DataFrame({"dt": np.diff(np.r_[0.0, t])})
    kf = KalmanFilter(fleet_model(prior, measurement="transformed"))
    kf.run(tr.forward(y)[:, None], u)
    noise = FilterNoise(0.0, 0.0, float(prior.measurement_std * np.median(
        tr.inverse_derivative(tr.forward(y)))), "original")
    for cls in (ExtendedKalmanFilter, UnscentedKalmanFilter):
        f = cls(fleet_model(prior, noise))
        f.run(y[:, None], u)
        assert np.all(np.isfinite(f.belief.mean))
        assert f.belief.mean[1] == pytest.approx(kf.belief.mean[1], rel=0.05)
    pf = ParticleFilter(fleet_model(prior, noise), n_particles=500, rng=1)
    pf.run(y[:, None], u)
    assert np.all(np.isfinite(pf.belief.mean))
