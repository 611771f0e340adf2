"""Tests for wearfilter.estimation.beliefs and wearfilter.estimation.filters.

Order (STYLE points 10-11): exact identities first (beliefs, KF = closed-form posterior,
UKF = EKF = KF on linear models, zero-noise PF = deterministic propagation, missing steps),
then seeded statistical checks whose tolerances are derived from Monte Carlo standard errors.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from wearfilter.estimation import (
    Belief,
    ExponentialGrowthModel,
    ExtendedKalmanFilter,
    GaussianBelief,
    KalmanFilter,
    LinearDriftModel,
    LinearGaussianModel,
    ParticleBelief,
    ParticleFilter,
    SigmaPoints,
    StateSpaceModel,
    StepInfo,
    UnscentedKalmanFilter,
    ekf_predict,
    input_dt,
    kf_predict,
    kf_update,
    liu_west_move,
    pf_predict,
    pf_resample,
    pf_update,
    quantile_label,
    roughen,
    ukf_update,
)
from wearfilter.util import as_generator, child_seeds

K_SIGMA = 4.0


# --------------------------------------------------------------------------------------------
# fixtures
# --------------------------------------------------------------------------------------------
def lg_model(R=((0.3, 0.05), (0.05, 0.2))):
    """2 states (position, velocity), 2 correlated measurements, dt-dependent F and Q."""

    def F(u):
        dt = input_dt(u)
        return np.array([[1.0, dt], [0.0, 1.0]])

    def Q(u):
        dt = input_dt(u)
        q = 0.2**2
        return q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]) + np.diag([0.01 * dt, 0])

    return LinearGaussianModel(
        F,
        np.array([[1.0, 0.0], [1.0, 2.0]]),
        Q,
        np.array(R),
        [1.0, 0.5],
        np.array([[1.0, 0.2], [0.2, 0.5]]),
        state_names=("pos", "vel"),
        measurement_names=("y_pos", "y_mix"),
    )


class GenericWrapper(StateSpaceModel):
    """The same linear model seen through the generic interface (finite-difference Jacobians)."""

    def __init__(self, lg: LinearGaussianModel):
        self.lg = lg
        super().__init__(state_names=lg.state_names, measurement_names=lg.measurement_names)

    def initial_belief(self):
        return self.lg.initial_belief()

    def transition_mean(self, x, u=None):
        return self.lg.transition_mean(x, u)

    def process_cov(self, x_mean, u=None):
        return self.lg.Q(u)

    def measure(self, x, u=None):
        return self.lg.measure(x, u)

    def measurement_cov(self, u=None):
        return self.lg.R(u)


def record(model, T=12, seed=1):
    """Irregular inspection times, one partly missing and one missing measurement."""
    dts = np.random.default_rng(seed).uniform(0.2, 3.0, T)
    inputs = pd.DataFrame({"dt": dts})
    _, ys = model.simulate(T, inputs, rng=seed)
    ys[3] = np.nan
    if T > 5:
        ys[5, 1] = np.nan
    return ys, inputs


def batch_posterior(model: LinearGaussianModel, ys: np.ndarray, inputs: pd.DataFrame):
    """Exact filtering posteriors and log-likelihoods by batch Gaussian conditioning.

    Latent z = [x_0, w_1, ..., w_T] ~ N(mu_z, blockdiag(P0, Q_1, ..., Q_T)); x_t = A_t z with
    A_t = F_t A_{t-1} + E_t; the observed components of y_t = H x_t + v_t are stacked.  The
    posterior of x_t given y_1..y_t and log p(y_1..y_t) follow from one joint Gaussian.
    """
    d, T = model.n_states, ys.shape[0]
    us = inputs.to_dict("records")
    b0 = model.initial_belief()
    nz = d * (T + 1)
    mu_z = np.zeros(nz)
    mu_z[:d] = b0.mean
    Sz = np.zeros((nz, nz))
    Sz[:d, :d] = b0.cov
    A = np.zeros((d, nz))
    A[:, :d] = np.eye(d)
    rows, noise, yobs, t_of_row = [], [], [], []
    out = []
    for t in range(T):
        u = us[t]
        Sz[d * (t + 1) : d * (t + 2), d * (t + 1) : d * (t + 2)] = model.Q(u)
        E = np.zeros((d, nz))
        E[:, d * (t + 1) : d * (t + 2)] = np.eye(d)
        A = model.F(u) @ A + E  # x_t = F x_{t-1} + w_t
        obs = ~np.isnan(ys[t])
        H = model.H(u)[obs]
        for i in range(H.shape[0]):
            rows.append(H[i] @ A)
            t_of_row.append(t)
        noise.append(model.R(u)[np.ix_(obs, obs)])
        yobs.extend(ys[t][obs].tolist())
        B = np.array(rows).reshape(-1, nz)
        Rb = np.zeros((B.shape[0], B.shape[0]))
        k = 0
        for Rk in noise:
            Rb[k : k + Rk.shape[0], k : k + Rk.shape[0]] = Rk
            k += Rk.shape[0]
        mx = A @ mu_z
        Px = A @ Sz @ A.T
        if B.shape[0] == 0:
            out.append((mx, Px, 0.0))
            continue
        my = B @ mu_z
        Syy = B @ Sz @ B.T + Rb
        Sxy = A @ Sz @ B.T
        r = np.array(yobs) - my
        mean = mx + Sxy @ np.linalg.solve(Syy, r)
        cov = Px - Sxy @ np.linalg.solve(Syy, Sxy.T)
        logml = stats.multivariate_normal(my, Syy).logpdf(np.array(yobs))
        out.append((mean, cov, float(logml)))
    return out


# --------------------------------------------------------------------------------------------
# beliefs
# --------------------------------------------------------------------------------------------
def test_gaussian_belief_is_frozen_and_copies_inputs():
    m = np.array([1.0, 2.0])
    P = np.array([[1.0, 0.1], [0.1, 2.0]])
    b = GaussianBelief(m, P, ("a", "b"))
    m[0] = 99.0
    P[0, 0] = 99.0
    assert b.mean[0] == 1.0 and b.cov[0, 0] == 1.0
    with pytest.raises(ValueError):
        b.mean[0] = 5.0  # read-only
    with pytest.raises(dataclasses.FrozenInstanceError):
        b.mean = np.zeros(2)
    assert isinstance(b, Belief) and b.state_names == ("a", "b")
    assert GaussianBelief([0.0, 0.0], np.eye(2)).state_names == ("x0", "x1")


@pytest.mark.parametrize(
    "mean, cov, match",
    [
        ([0.0, 0.0], np.eye(3), r"cov has shape \(3, 3\)"),
        ([0.0, 0.0], np.ones((2, 3)), r"cov has shape \(2, 3\)"),
        ([0.0, 0.0], [[1.0, 0.5], [0.4, 1.0]], "not symmetric"),
        ([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]], "not positive semi-definite"),
        ([0.0, np.nan], np.eye(2), "mean has a non-finite"),
        (np.zeros((2, 1)), np.eye(2), "mean has shape"),
    ],
)
def test_gaussian_belief_validation(mean, cov, match):
    with pytest.raises(ValueError, match=match):
        GaussianBelief(mean, cov)


def test_gaussian_belief_accepts_singular_psd_and_rounding_asymmetry():
    b = GaussianBelief([0.0, 1.0], [[1.0, 0.0], [0.0, 0.0]])  # known second state
    np.testing.assert_array_equal(b.std, [1.0, 0.0])
    P = np.array([[2.0, 0.3], [0.3 + 1e-15, 1.0]])  # asymmetry at rounding level is fine
    assert np.array_equal(GaussianBelief([0, 0], P).cov, GaussianBelief([0, 0], P).cov.T)


def test_gaussian_quantile_sample_logpdf():
    b = GaussianBelief([1.0, -2.0], [[4.0, 1.0], [1.0, 9.0]])
    q = [0.05, 0.5, 0.95]
    expect = np.array([stats.norm(1.0, 2.0).ppf(q), stats.norm(-2.0, 3.0).ppf(q)]).T
    np.testing.assert_allclose(b.quantile(q), expect, rtol=1e-14)
    eps = np.random.default_rng(0).standard_normal((4, 2))
    L = np.linalg.cholesky(b.cov)
    np.testing.assert_allclose(b.sample(4, eps=eps), b.mean + eps @ L.T, rtol=1e-15)
    np.testing.assert_array_equal(b.sample(3, rng=4), b.sample(3, rng=4))
    x = np.array([[0.0, 0.0], [3.0, -1.0]])
    ref = stats.multivariate_normal(b.mean, b.cov).logpdf(x)
    np.testing.assert_allclose(b.logpdf(x), ref, rtol=1e-13)
    assert b.logpdf(x[0]) == pytest.approx(ref[0], rel=1e-13)
    with pytest.raises(ValueError, match="q = "):
        b.quantile([1.5])


def test_sigma_points_reconstruct_the_gaussian():
    b = GaussianBelief([1.0, -2.0, 0.5], [[4.0, 1.0, 0.0], [1.0, 9.0, 0.0], [0.0, 0.0, 0.0]])
    for alpha, beta, kappa in [(1.0, 2.0, 0.0), (0.5, 2.0, 1.0), (0.1, 0.0, 0.0)]:
        sp = b.sigma_points(alpha, beta, kappa)
        assert isinstance(sp, SigmaPoints) and sp.points.shape == (7, 3)
        g = sp.to_gaussian()
        # the mean weights sum to 1; the rounding of W0 ~ 1 - 1/alpha^2 scales the error
        tol = 1e-13 / alpha**2
        np.testing.assert_allclose(g.mean, b.mean, atol=tol)
        np.testing.assert_allclose(g.cov, b.cov, atol=tol * 10)
    with pytest.raises(ValueError, match="kappa"):
        b.sigma_points(1.0, 2.0, -3.0)


def test_particle_belief_weights_moments_and_quantiles():
    x = np.array([[0.0, 10.0], [1.0, 20.0], [2.0, 30.0], [3.0, 40.0]])
    lw = np.log([0.1, 0.2, 0.3, 0.4]) + 5000.0  # huge offsets must not overflow
    b = ParticleBelief(x, lw, ("a", "b"))
    np.testing.assert_allclose(b.weights, [0.1, 0.2, 0.3, 0.4], rtol=1e-12)
    assert b.ess == pytest.approx(1.0 / 0.3, rel=1e-12)
    np.testing.assert_allclose(b.mean, np.average(x, axis=0, weights=b.weights), rtol=1e-14)
    ref = np.cov(x.T, aweights=b.weights, bias=True)
    np.testing.assert_allclose(b.cov, ref, rtol=1e-13)
    # weighted ECDF of column a at 0, 1, 2, 3: 0.1, 0.3, 0.6, 1.0
    # (probabilities kept off the ECDF steps, which are only known to rounding here)
    np.testing.assert_array_equal(
        b.quantile([0.05, 0.09, 0.11, 0.5, 0.59, 0.95])[:, 0], [0, 0, 1, 2, 2, 3]
    )
    np.testing.assert_array_equal(b.normalized().weights, b.weights)
    assert abs(b.normalized().log_norm) < 1e-12
    s = b.sample(1000, rng=3)
    assert s.shape == (1000, 2)
    np.testing.assert_array_equal(b.sample(8, rng=3), b.sample(8, rng=3))
    np.testing.assert_array_equal(b.sample(4, u=0.5)[:, 0], [1, 2, 3, 3])  # systematic u = 0.5
    assert isinstance(b, Belief)


def test_particle_belief_zero_weights_and_validation():
    b = ParticleBelief(np.array([[0.0], [5.0], [9.0]]), [-np.inf, 0.0, -np.inf])
    np.testing.assert_array_equal(b.weights, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(b.quantile([0.0, 0.5, 1.0])[:, 0], [5.0, 5.0, 5.0])
    with pytest.raises(ValueError, match="-inf everywhere"):
        ParticleBelief(np.zeros((2, 1)), [-np.inf, -np.inf])
    with pytest.raises(ValueError, match="NaN"):
        ParticleBelief(np.zeros((2, 1)), [0.0, np.nan])
    with pytest.raises(ValueError, match="x has a non-finite"):
        ParticleBelief(np.array([[np.nan], [1.0]]))
    with pytest.raises(ValueError, match=r"logw has shape \(3,\)"):
        ParticleBelief(np.zeros((2, 1)), np.zeros(3))


# --------------------------------------------------------------------------------------------
# Kalman filter: exact
# --------------------------------------------------------------------------------------------
def test_kalman_equals_batch_conditioning_and_marginal_likelihood():
    m = lg_model()
    ys, inputs = record(m, T=10)
    hist = KalmanFilter(m).run(ys, inputs, keep="all")
    df = hist.table
    exact = batch_posterior(m, ys, inputs)
    assert hist.steps == tuple(range(1, 11))
    for t, (b, (mean, cov, logml)) in enumerate(zip(hist.beliefs, exact)):
        scale = max(1.0, np.abs(mean).max())
        np.testing.assert_allclose(b.mean, mean, rtol=1e-10, atol=1e-10 * scale, err_msg=f"{t}")
        np.testing.assert_allclose(b.cov, cov, rtol=1e-10, atol=1e-12, err_msg=f"{t}")
        # sum of predictive log-likelihoods = log p(y_1..y_t)
        assert df.loglik.iloc[: t + 1].sum() == pytest.approx(logml, abs=1e-9)
    assert df.loglik.iloc[3] == 0.0  # missing step


def test_kalman_requires_linear_gaussian_model():
    with pytest.raises(TypeError, match="ExtendedKalmanFilter or UnscentedKalmanFilter"):
        KalmanFilter(ExponentialGrowthModel())
    with pytest.raises(TypeError, match="LinearGaussianModel"):
        kf_predict(GaussianBelief([0.0, 0.0], np.eye(2)), ExponentialGrowthModel())


def _compare_runs(ref, other, tol):
    assert ref.steps == other.steps and len(ref.beliefs) == ref.n_steps
    for a, b in zip(ref.beliefs, other.beliefs):
        scale = max(1.0, np.abs(a.mean).max())
        np.testing.assert_allclose(b.mean, a.mean, atol=tol * scale)
        np.testing.assert_allclose(b.cov, a.cov, atol=tol * np.abs(a.cov).max())
    np.testing.assert_allclose(other.logliks, ref.logliks, atol=tol)


@pytest.mark.parametrize(
    "alpha, beta, kappa", [(1.0, 2.0, 0.0), (0.5, 2.0, 1.0), (0.3, 0.0, 0.0), (1.0, 2.0, 3.0)]
)
def test_ukf_equals_kf_on_linear_model(alpha, beta, kappa):
    m = lg_model()
    ys, inputs = record(m, T=60, seed=2)
    kf, ukf = KalmanFilter(m), UnscentedKalmanFilter(m, alpha=alpha, beta=beta, kappa=kappa)
    dk = kf.run(ys, inputs, keep="all")
    du = ukf.run(ys, inputs, keep="all")
    _compare_runs(dk, du, 1e-9)
    # the generic interface (no matrices exposed) gives the same
    ug = UnscentedKalmanFilter(GenericWrapper(m), alpha=alpha, beta=beta, kappa=kappa)
    _compare_runs(dk, ug.run(ys, inputs, keep="all"), 1e-9)


def test_ukf_tiny_alpha_loses_digits_to_cancellation():
    """Documents the default alpha = 1: alpha = 1e-3 gives W0 ~ -1e6 and ~1e-8 log-lik errors."""
    m = lg_model()
    ys, inputs = record(m, T=60, seed=2)
    kf, ukf = KalmanFilter(m), UnscentedKalmanFilter(m, alpha=1e-3)
    dk = kf.run(ys, inputs, keep="all")
    du = ukf.run(ys, inputs, keep="all")
    _compare_runs(dk, du, 1e-6)  # still exact in theory, six digits lost


def test_ekf_equals_kf_analytic_and_finite_difference_jacobians():
    m = lg_model()
    ys, inputs = record(m, T=60, seed=3)
    kf = KalmanFilter(m)
    dk = kf.run(ys, inputs, keep="all")
    ekf = ExtendedKalmanFilter(m)  # analytic Jacobians F(u), H(u)
    _compare_runs(dk, ekf.run(ys, inputs, keep="all"), 1e-12)
    efd = ExtendedKalmanFilter(GenericWrapper(m))  # central finite differences
    _compare_runs(dk, efd.run(ys, inputs, keep="all"), 1e-9)


def test_kalman_covariances_stay_symmetric_psd_over_long_runs():
    m = lg_model(R=((1e-6, 0.0), (0.0, 1e-6)))  # nearly noise-free: stresses the update
    ys, inputs = record(m, T=300, seed=4)
    for F in (KalmanFilter(m), ExtendedKalmanFilter(m), UnscentedKalmanFilter(m)):
        for b in F.run(ys, inputs, keep="all").beliefs:
            assert np.array_equal(b.cov, b.cov.T)
            assert np.linalg.eigvalsh(b.cov)[0] > 0.0


# --------------------------------------------------------------------------------------------
# missing measurements, determinism, run table
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "make",
    [
        lambda m: KalmanFilter(m),
        lambda m: ExtendedKalmanFilter(m),
        lambda m: UnscentedKalmanFilter(m),
        lambda m: ParticleFilter(m, 200, rng=0),
    ],
)
def test_missing_measurement_is_predict_only(make):
    m = lg_model()
    f = make(m)
    b, _ = f.update(f.predict(f.initial_belief(), {"dt": 1.0}), [1.2, 2.0], {"dt": 1.0})
    predicted = f.predict(b, {"dt": 2.0})
    out, info = f.update(predicted, [np.nan, np.nan], {"dt": 2.0})
    assert info.loglik == 0.0 and out is predicted
    assert dataclasses.is_dataclass(info) and isinstance(info, StepInfo)
    with pytest.raises(dataclasses.FrozenInstanceError):
        info.loglik = 1.0


def test_run_missing_row_equals_prediction():
    m = lg_model()
    ys, inputs = record(m, T=6)
    hist = KalmanFilter(m).run(ys, inputs, keep=[3, 4])
    pred = kf_predict(hist.belief_at(3), m, {"dt": inputs.dt[3]})
    np.testing.assert_array_equal(hist.belief_at(4).mean, pred.mean)
    np.testing.assert_array_equal(hist.belief_at(4).cov, pred.cov)


def test_partial_measurement_updates_observed_components():
    m = lg_model()
    b = kf_predict(m.initial_belief(), m, {})
    b1, ll1 = kf_update(b, [0.7, np.nan], m, {})
    sub = LinearGaussianModel(np.eye(2), m.H()[:1], np.zeros((2, 2)), m.R()[:1, :1], b.mean, b.cov)
    b2, ll2 = kf_update(b, [0.7], sub, {})
    np.testing.assert_allclose(b1.mean, b2.mean, rtol=1e-14)
    np.testing.assert_allclose(b1.cov, b2.cov, rtol=1e-14)
    assert ll1 == pytest.approx(ll2, rel=1e-14)


def test_run_table_layout_and_inputs():
    m = lg_model()
    ys, inputs = record(m, T=5)
    meas = pd.DataFrame(ys, columns=list(m.measurement_names))
    df = ParticleFilter(m, 100, rng=1).run(meas, inputs, quantiles=(0.025, 0.5, 0.975)).table
    assert df.index.name == "step" and list(df.index) == list(range(5))
    assert list(df.columns) == [
        "pos_mean",
        "pos_std",
        "pos_q02p5",
        "pos_q50",
        "pos_q97p5",
        "vel_mean",
        "vel_std",
        "vel_q02p5",
        "vel_q50",
        "vel_q97p5",
        "loglik",
        "ess",
        "resampled",
        "rejected",
    ]
    assert not df.drop(columns="resampled").isna().any().any()
    dk = KalmanFilter(m).run(ys, inputs).table
    assert list(dk.columns)[-2:] == ["loglik", "rejected"] and "pos_q05" in dk.columns
    bare = KalmanFilter(m).run(ys, inputs, quantiles=None).table
    assert list(bare.columns) == ["pos_mean", "pos_std", "vel_mean", "vel_std", "loglik",
                                  "rejected"]
    pd.testing.assert_frame_equal(bare, dk[bare.columns])
    assert [quantile_label(q) for q in (0.05, 0.5, 0.95, 0.025, 1.0, 0.0)] == [
        "q05",
        "q50",
        "q95",
        "q02p5",
        "q100",
        "q00",
    ]


def test_particle_filter_same_seed_same_output():
    m = lg_model()
    ys, inputs = record(m, T=8)
    a = ParticleFilter(m, 300, rng=42, resampler="residual").run(ys, inputs).table
    b = ParticleFilter(m, 300, rng=42, resampler="residual").run(ys, inputs).table
    pd.testing.assert_frame_equal(a, b)
    c = ParticleFilter(m, 300, rng=43, resampler="residual").run(ys, inputs).table
    assert not np.allclose(a.pos_mean, c.pos_mean)


# --------------------------------------------------------------------------------------------
# particle filter: exact special cases
# --------------------------------------------------------------------------------------------
def const_accel_model(dt_noise=0.0):
    """pos, vel and a known constant acceleration (static state with zero variance)."""

    def F(u):
        dt = input_dt(u)
        return np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])

    return LinearGaussianModel(
        F,
        np.array([[1.0, 0.0, 0.0]]),
        np.zeros((3, 3)),
        np.array([[0.5]]),
        [0.0, 1.0, 0.2],
        np.diag([1.0, 0.3, 0.0]),
        state_names=("pos", "vel", "acc"),
        static_states=("acc",),
    )


@pytest.mark.parametrize("static", [None, "liu-west", "roughening"])
def test_zero_noise_pf_reproduces_deterministic_propagation(static):
    m = const_accel_model()
    T = 15
    dts = np.linspace(0.5, 2.0, T)
    ys = np.array([[0.2 * t] for t in range(T)])
    pf = ParticleFilter(m, 400, rng=7, static=static, ess_threshold=1.0)
    b0 = pf.initial_belief()
    X = b0.x.copy()
    for t in range(T):
        X = X @ m.F({"dt": dts[t]}).T  # deterministic propagation of every initial particle
    hist = pf.run(ys, pd.DataFrame({"dt": dts}), initial=b0)
    assert hist.n_steps == T and hist.steps == (T,)
    x = hist.belief.x
    np.testing.assert_array_equal(x[:, 2], 0.2)  # the known static state is untouched
    known = {tuple(r) for r in X}
    assert all(tuple(r) in known for r in x), "every particle is an exact deterministic path"
    assert len({tuple(r) for r in x}) < 400  # resampling did happen


def test_pf_predict_with_zero_noise_is_transition_mean():
    m = const_accel_model()
    x = np.random.default_rng(0).standard_normal((50, 3))
    b = ParticleBelief(x)
    out = pf_predict(b, m, {"dt": 0.3}, rng=1)
    np.testing.assert_array_equal(out.x, m.transition_mean(x, {"dt": 0.3}))
    np.testing.assert_array_equal(out.logw, b.logw)


# --------------------------------------------------------------------------------------------
# particle filter versus the exact Kalman filter
# --------------------------------------------------------------------------------------------
def _replicates(m, ys, inputs, n, reps, seed, **kw):
    """Final means (R, d) and marginal variances (R, d) of R independent particle filters."""
    out = [ParticleFilter(m, n, rng=s, **kw).run(ys, inputs, quantiles=()).belief
           for s in child_seeds(seed, reps)]
    return np.array([b.mean for b in out]), np.array([np.diag(b.cov) for b in out])


def _agrees(estimates: np.ndarray, exact: np.ndarray) -> bool:
    """Whether the replicate average is within K_SIGMA standard errors of ``exact``.

    The standard error of one particle-filter estimate is not sigma / sqrt(ESS): resampling
    correlates the particles along their history.  Independent replicates give it honestly:
    their sample sd s, and the average of R of them has standard error s / sqrt(R).  The
    filter's own bias is O(1/N), far below that here.
    """
    se = estimates.std(axis=0, ddof=1) / math.sqrt(estimates.shape[0])
    return bool(np.all(np.abs(estimates.mean(axis=0) - exact) <= K_SIGMA * se))


def test_pf_mean_and_variance_match_kalman_within_mc_error():
    m = lg_model()
    ys, inputs = record(m, T=12, seed=5)
    kb = KalmanFilter(m).run(ys, inputs).belief
    means, variances = _replicates(m, ys, inputs, 2000, 20, 5)
    assert _agrees(means, kb.mean), (means.mean(axis=0), kb.mean)
    assert _agrees(variances, np.diag(kb.cov)), (variances.mean(axis=0), np.diag(kb.cov))
    # and the comparison has power: one run's Monte Carlo sd is below a fifth of the
    # posterior sd (an effective sample size above 25; it is about 80 here)
    assert np.all(means.std(axis=0, ddof=1) < 0.2 * kb.std)


def test_pf_loglik_matches_exact_marginal_likelihood():
    m = lg_model()
    ys, inputs = record(m, T=12, seed=6)
    exact = KalmanFilter(m).run(ys, inputs).loglik
    reps = 25
    ll = np.array(
        [
            ParticleFilter(m, 1500, rng=s).run(ys, inputs, quantiles=()).loglik
            for s in child_seeds(11, reps)
        ]
    )
    # log of an unbiased likelihood estimate: bias ~ -var/2, negligible against the SE
    se = ll.std(ddof=1) / np.sqrt(reps)
    assert abs(ll.mean() - exact) <= K_SIGMA * se + 0.5 * ll.var(ddof=1), (ll.mean(), exact, se)
    assert ll.std() < 0.5  # the estimator is informative at all


@pytest.mark.parametrize("resampler", ["systematic", "stratified", "residual", "multinomial"])
def test_pf_all_resamplers_track_kalman(resampler):
    m = lg_model()
    ys, inputs = record(m, T=10, seed=8)
    kb = KalmanFilter(m).run(ys, inputs).belief
    means, _ = _replicates(m, ys, inputs, 1500, 10, 3, resampler=resampler, ess_threshold=0.8)
    assert _agrees(means, kb.mean), (resampler, means.mean(axis=0), kb.mean)
    hist = ParticleFilter(m, 300, rng=3, resampler=resampler, ess_threshold=0.8).run(ys, inputs)
    assert hist.table.resampled.any()


# --------------------------------------------------------------------------------------------
# static parameters
# --------------------------------------------------------------------------------------------
def test_liu_west_move_exact_with_predrawn_noise():
    g = np.random.default_rng(0)
    th = g.standard_normal((1000, 2)) @ np.array([[1.0, 0.0], [0.5, 2.0]])
    mu = th.mean(axis=0)
    V = np.cov(th.T, bias=True)
    a = 0.9
    out = liu_west_move(th, mu, V, a, eps=np.zeros_like(th))
    np.testing.assert_allclose(out.mean(axis=0), mu, atol=1e-13)
    np.testing.assert_allclose(np.cov(out.T, bias=True), a * a * V, rtol=1e-12)
    np.testing.assert_array_equal(liu_west_move(th, mu, V, 1.0, rng=1), th)  # a = 1: identity


def test_liu_west_move_preserves_mean_and_covariance():
    g = np.random.default_rng(1)
    n = 20000
    th = g.standard_normal((n, 2)) @ np.array([[1.0, 0.0], [0.5, 2.0]])
    mu = th.mean(axis=0)
    V = np.cov(th.T, bias=True)
    out = liu_west_move(th, mu, V, 0.95, rng=g)
    sd = np.sqrt(np.diag(V))
    # the jitter sqrt(1 - a^2) L eps adds mean noise of sd sqrt(1 - a^2) sigma / sqrt(n)
    assert np.all(
        np.abs(out.mean(axis=0) - mu)
        <= K_SIGMA * sd * np.sqrt(1 - 0.95**2 + 1e-12) / np.sqrt(n) + 1e-12
    )
    se_var = np.diag(V) * np.sqrt(2.0 / n)
    assert np.all(np.abs(np.diag(np.cov(out.T, bias=True)) - np.diag(V)) <= K_SIGMA * se_var)


def test_roughen_formula():
    th = np.zeros((8, 2))
    eps = np.ones((8, 2))
    out = roughen(th, np.array([2.0, 4.0]), 0.2, eps=eps)
    np.testing.assert_allclose(out, np.tile(0.2 * np.array([2.0, 4.0]) * 8**-0.5, (8, 1)))


def test_pf_resample_liu_west_keeps_weighted_moments():
    g = np.random.default_rng(2)
    n = 20000
    x = np.column_stack([g.standard_normal(n), 1.0 + 0.3 * g.standard_normal(n)])
    lw = -0.5 * (x[:, 1] - 1.2) ** 2 / 0.2**2  # informative weights on the static state
    b = ParticleBelief(x, lw)
    out, done = pf_resample(b, rng=g, ess_threshold=1.0, static_states=(1,), shrinkage=0.9)
    assert done
    mu, var, ess = b.mean[1], b.cov[1, 1], b.ess
    assert abs(out.x[:, 1].mean() - mu) <= K_SIGMA * math.sqrt(var / ess)
    assert abs(out.x[:, 1].var() - var) <= K_SIGMA * var * math.sqrt(2.0 / ess)
    np.testing.assert_array_equal(out.weights, np.full(n, 1.0 / n))


@pytest.mark.parametrize("static", ["liu-west", "roughening"])
def test_static_regularisation_prevents_collapse(static):
    m = LinearDriftModel(
        0.0, 1.0, level0_std=0.5, rate0_std=0.5, level_noise=0.05, measurement_std=0.3
    )
    _, ys = m.simulate(80, rng=9)
    kb = KalmanFilter(m).run(ys).belief
    n = 1000
    bare = ParticleFilter(m, n, rng=1, static=None).run(ys).belief
    reg = ParticleFilter(m, n, rng=1, static=static).run(ys).belief
    assert len(np.unique(bare.x[:, 1])) < n / 10  # static rate has degenerated
    assert len(np.unique(reg.x[:, 1])) > n / 2
    # the regularised posterior of the rate agrees with the exact one: mean and sd averaged
    # over independent replicates, within their standard errors (see _agrees)
    means, variances = _replicates(m, ys, None, 2000, 12, 9, static=static)
    assert _agrees(means[:, 1], kb.mean[1]), (means[:, 1].mean(), kb.mean[1])
    assert _agrees(np.sqrt(variances[:, 1]), kb.std[1]), (np.sqrt(variances[:, 1]), kb.std[1])


# --------------------------------------------------------------------------------------------
# robustness: outliers and degenerate clouds
# --------------------------------------------------------------------------------------------
def test_student_t_likelihood_resists_an_outlier():
    m = LinearDriftModel(
        0.0,
        1.0,
        level0_std=0.5,
        rate0_std=0.2,
        level_noise=0.1,
        rate_noise=0.02,
        measurement_std=0.3,
    )
    _, ys = m.simulate(20, rng=4)
    clean = ys.copy()
    clean[10] = np.nan
    ys[10] += 30 * 0.3  # a 30-sigma outlier
    ref = KalmanFilter(m).run(clean[:11]).belief
    # without the innovation gate (which rejects this reading: tests/test_gate.py), so that
    # the likelihoods meet the outlier
    gauss = ParticleFilter(m, 3000, rng=5, gate=None).run(ys[:11]).belief
    robust = ParticleFilter(m, 3000, rng=5, robust_df=3.0, gate=None).run(ys[:11]).belief
    shift_g = abs(gauss.mean[0] - ref.mean[0])
    shift_t = abs(robust.mean[0] - ref.mean[0])
    assert shift_t < shift_g / 5, (shift_t, shift_g)


class ZeroLikelihoodAbove(LinearGaussianModel):
    """Measurements above 100 are impossible under every particle (log-likelihood -inf)."""

    def loglik(self, y, x, u=None):
        ll = super().loglik(y, x, u)
        return np.full_like(ll, -np.inf) if np.nanmax(y) > 100 else ll


def test_degenerate_cloud_warns_with_step_and_ignores_measurement():
    m = ZeroLikelihoodAbove(np.eye(1), np.eye(1), np.eye(1) * 0.1, np.eye(1), [0.0], np.eye(1))
    ys = np.array([0.1, 0.2, 1e6, 0.3])
    pf = ParticleFilter(m, 200, rng=0, gate=None)  # (the default gate rejects 1e6 first)
    with pytest.warns(RuntimeWarning, match="step 2: degenerate cloud"):
        hist = pf.run(ys, keep="all")
    df = hist.table
    assert df.loglik[2] == -np.inf
    assert np.isfinite(df.drop(columns="loglik").astype(float).to_numpy()).all()
    assert np.isfinite(df.loglik.drop(2)).all()
    assert all(np.isfinite(b.weights).all() for b in hist.beliefs)
    gated = ParticleFilter(m, 200, rng=0).run(ys).table  # no warning: rejected, as missing
    assert list(gated.rejected) == [False, False, True, False] and gated.loglik[2] == 0.0


class NaNTransition(LinearGaussianModel):
    """Returns NaN for some (or all) particles at chosen steps."""

    def __init__(self, *a, nan_when=lambda x, u: np.zeros(len(x), bool), **k):
        super().__init__(*a, **k)
        self.nan_when = nan_when

    def transition(self, x, u=None, *, rng=None, eps=None):
        out = super().transition(x, u, rng=rng, eps=eps)
        out[self.nan_when(out, u)] = np.nan
        return out


def test_nan_transition_for_some_particles_warns_and_kills_them():
    m = NaNTransition(
        np.eye(1),
        np.eye(1),
        np.eye(1),
        np.eye(1),
        [0.0],
        np.eye(1),
        nan_when=lambda x, u: (x[:, 0] < 0) & (u.get("t") == 1),
    )
    ys = np.zeros(3)
    with pytest.warns(RuntimeWarning, match=r"step 1: model.transition returned non-finite"):
        df = ParticleFilter(m, 500, rng=1).run(ys, pd.DataFrame({"t": [0, 1, 2]})).table
    assert np.isfinite(df.to_numpy(dtype=float)).all()


def test_nan_transition_for_all_particles_skips_prediction():
    m = NaNTransition(
        np.eye(1),
        np.eye(1),
        np.eye(1),
        np.eye(1),
        [0.0],
        np.eye(1),
        nan_when=lambda x, u: np.full(len(x), u.get("t") == 2),
    )
    pf = ParticleFilter(m, 100, rng=2)
    before = pf.run([0.0, 0.0], pd.DataFrame({"t": [0, 1]})).belief
    with pytest.warns(RuntimeWarning, match="particle filter: .*every live particle"):
        assert pf.predict(before, {"t": 2}) is before
    with pytest.warns(RuntimeWarning, match="step 2: .*every live particle"):
        hist = pf.run([0.0, 0.0, 0.0], pd.DataFrame({"t": [0, 1, 2]}), keep=[2, 3])
    assert hist.belief_at(3).x is hist.belief_at(2).x


def test_nan_loglik_warns_and_gives_zero_weight():
    class NaNLik(LinearGaussianModel):
        def loglik(self, y, x, u=None):
            ll = super().loglik(y, x, u)
            ll[::2] = np.nan
            return ll

    m = NaNLik(np.eye(1), np.eye(1), np.eye(1), np.eye(1), [0.0], np.eye(1))
    b = ParticleBelief(np.linspace(-1, 1, 10)[:, None])
    with pytest.warns(RuntimeWarning, match="step 4: the measurement log-likelihood is NaN"):
        out, ll = pf_update(b, [0.0], m, {}, step=4)
    np.testing.assert_array_equal(out.weights[::2], 0.0)
    assert np.isfinite(ll) and np.isclose(out.weights.sum(), 1.0)


# --------------------------------------------------------------------------------------------
# models that override transition / sample_initial
# --------------------------------------------------------------------------------------------
class MultiplicativeWear(StateSpaceModel):
    """Wear w grows by a log-normal multiplicative factor of an unknown positive rate k."""

    def __init__(self):
        super().__init__(
            state_names=("wear", "rate"),
            measurement_names=("wear_meas",),
            static_states=("rate",),
            threshold=("wear", 5.0),
        )

    def initial_belief(self):
        return GaussianBelief([0.0, 0.1], np.diag([1e-4, 0.03**2]))

    def sample_initial(self, n, *, rng=None):
        g = as_generator(rng)
        return np.column_stack([np.zeros(n), 0.1 * np.exp(0.3 * g.standard_normal(n))])

    def transition(self, x, u=None, *, rng=None):
        out = np.array(x, dtype=float)
        out[:, 0] += out[:, 1] * np.exp(0.2 * rng.standard_normal(len(x)) - 0.02)
        return out

    def transition_mean(self, x, u=None):
        out = np.array(x, dtype=float)
        out[:, 0] += out[:, 1]
        return out

    def measure(self, x, u=None):
        return np.asarray(x)[:, :1]

    def measurement_cov(self, u=None):
        return np.array([[0.05**2]])


def test_particle_filter_with_custom_transition_and_initial_sampler():
    m = MultiplicativeWear()
    states, ys = m.simulate(30, rng=3)
    pf = ParticleFilter(m, 2000, rng=4)
    assert np.all(pf.initial_belief().x[:, 1] > 0)  # the log-normal initial sampler
    hist = pf.run(ys)
    assert np.isfinite(hist.logliks).all()
    b = hist.belief
    # the wear is measured (std 0.05) and the rate is learned from 30 increments
    assert abs(b.mean[0] - states[-1, 0]) <= K_SIGMA * b.std[0]
    assert abs(b.mean[1] - states[-1, 1]) <= K_SIGMA * b.std[1]
    assert b.std[1] < 0.03  # narrower than the prior spread of the rate (~0.03)
    assert m.failed(b.x).dtype == bool


# --------------------------------------------------------------------------------------------
# nonlinear model: tracking and interval coverage of the static parameter
# --------------------------------------------------------------------------------------------
def exact_log_rate_posterior(m, ys):
    """Exact posterior of the log growth rate on a grid (tests/test_calibration.py)."""
    from test_calibration import exact_log_rate_posterior as exact_posterior

    return exact_posterior(m, ys)


def _coverage(n_runs, n_particles, seed=7, T=30, exact=False):
    m = ExponentialGrowthModel()
    hits = {"ekf": 0, "ukf": 0, "pf": 0}
    z = {k: [] for k in hits}
    per_run = {k: [] for k in (*hits, "exact")}
    for ss in child_seeds(seed, n_runs):
        g = np.random.default_rng(ss)
        states, ys = m.simulate(T, rng=g)  # truth drawn from the prior: Bayesian coverage
        theta = states[-1, 1]
        for key, f in (
            ("ekf", ExtendedKalmanFilter(m)),
            ("ukf", UnscentedKalmanFilter(m)),
            ("pf", ParticleFilter(m, n_particles, rng=g)),
        ):
            last = f.run(ys).table.iloc[-1]
            hit = bool(last.log_rate_q05 <= theta <= last.log_rate_q95)
            hits[key] += hit
            per_run[key].append(hit)
            z[key].append((last.level_mean - states[-1, 0]) / last.level_std)
        if exact:
            grid, w = exact_log_rate_posterior(m, ys)
            c = np.cumsum(w)
            per_run["exact"].append(bool(grid[np.searchsorted(c, 0.05)] <= theta
                                         <= grid[np.searchsorted(c, 0.95)]))
    if exact:
        return hits, {k: np.asarray(v) for k, v in z.items()}, {
            k: np.asarray(v) for k, v in per_run.items()}
    return hits, {k: np.asarray(v) for k, v in z.items()}


def _check_coverage(hits, z, n_runs, check_upper):
    # binomial band: 90 % nominal, K_SIGMA binomial standard deviations of the hit count
    # (tests/test_calibration.py compares the filters with the exact posterior, paired)
    sd = math.sqrt(n_runs * 0.9 * 0.1)
    for key, h in hits.items():
        assert h >= 0.9 * n_runs - K_SIGMA * sd, (key, h, n_runs)
        if check_upper:
            assert h <= 0.9 * n_runs + K_SIGMA * sd, (key, h, n_runs)
        # level tracking: standardised errors have mean ~0 and RMS ~1
        assert abs(z[key].mean()) <= K_SIGMA / math.sqrt(n_runs), key
        rms2 = np.mean(z[key] ** 2)
        assert abs(rms2 - 1.0) <= 3 * math.sqrt(2.0 / n_runs), (key, rms2)


def test_nonlinear_growth_interval_coverage_fast():
    n = 40
    hits, z = _coverage(n, 400)
    _check_coverage(hits, z, n, check_upper=False)


@pytest.mark.slow
def test_nonlinear_growth_interval_coverage_slow():
    """300 runs of seed 8: the filters cover 86-88 %, but so does the exact posterior of the
    same runs (88.3 %; 90.5 % over 1,000 runs): the shortfall is mostly the Monte Carlo error
    of these 300 truths.  So the exact posterior is checked against the nominal band, and
    each filter against the exact posterior, paired (McNemar: the hit counts may differ by
    K_SIGMA sqrt(discordant runs) only)."""
    n = 300
    hits, z, per_run = _coverage(n, 1000, seed=8, exact=True)
    _check_coverage(hits, z, n, check_upper=True)
    ex = per_run["exact"]
    assert abs(ex.sum() - 0.9 * n) <= K_SIGMA * math.sqrt(n * 0.9 * 0.1)
    for key in hits:
        f = per_run[key]
        assert abs(int(f.sum()) - int(ex.sum())) <= K_SIGMA * math.sqrt(
            max(int(np.sum(f != ex)), 1)), key


# --------------------------------------------------------------------------------------------
# bad inputs
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kw, err, match",
    [
        (dict(n_particles=0), ValueError, "n_particles = 0"),
        (dict(ess_threshold=0.0), ValueError, "ess_threshold = 0.0"),
        (dict(ess_threshold=1.5), ValueError, "ess_threshold = 1.5"),
        (dict(resampler="bogus"), ValueError, "resampler = 'bogus'"),
        (dict(static="jitter"), ValueError, "static = 'jitter'"),
        (dict(shrinkage=0.0), ValueError, "shrinkage = 0.0"),
        (dict(roughening_k=-1.0), ValueError, "roughening_k = -1.0"),
        (dict(robust_df=0.0), ValueError, "robust_df = 0.0"),
        (dict(rng="seed"), TypeError, "rng"),
    ],
)
def test_particle_filter_bad_arguments(kw, err, match):
    with pytest.raises(err, match=match):
        ParticleFilter(lg_model(), **kw)


def test_filter_bad_arguments():
    m = lg_model()
    with pytest.raises(TypeError, match="StateSpaceModel"):
        ExtendedKalmanFilter(object())
    with pytest.raises(ValueError, match="alpha = 0.0"):
        UnscentedKalmanFilter(m, alpha=0.0)
    with pytest.raises(ValueError, match="kappa = -2.0"):
        UnscentedKalmanFilter(m, kappa=-2.0)
    kf = KalmanFilter(m)
    with pytest.raises(ValueError, match=r"measurements has shape \(5,\)"):
        kf.run(np.zeros(5))
    with pytest.raises(ValueError, match=r"measurements has shape \(5, 3\)"):
        kf.run(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="measurements has columns"):
        kf.run(pd.DataFrame({"a": [1.0], "b": [2.0], "c": [3.0]}))
    with pytest.raises(ValueError, match="inputs has 3 rows"):
        kf.run(np.zeros((5, 2)), pd.DataFrame({"dt": [1.0, 1.0, 1.0]}))
    b = kf.initial_belief()
    with pytest.raises(ValueError, match=r"y has shape \(3,\)"):
        kf.update(b, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="non-finite"):
        kf.update(b, [np.inf, 1.0])
    with pytest.raises(TypeError, match="u = "):
        kf.predict(b, 2.0)
    with pytest.raises(TypeError, match="belief is a ParticleBelief: expected a GaussianBelief"):
        kf.predict(ParticleBelief(np.zeros((3, 2))), {})
    with pytest.raises(ValueError, match="keep contains 9"):
        kf.run(np.zeros((2, 2)), keep=[1, 9])
    with pytest.raises(ValueError, match="keep = 'every'"):
        kf.run(np.zeros((2, 2)), keep="every")
    with pytest.raises(ValueError, match=r"k = 1 is not a kept step.*\[0, 2\]"):
        kf.run(np.zeros((3, 2)), keep=[0, 2]).belief_at(1)
    with pytest.raises(ValueError, match="quantiles"):
        kf.run(np.zeros((2, 2)), quantiles=(0.5, 1.2))
    with pytest.raises(TypeError, match="GaussianBelief"):
        ekf_predict(ParticleBelief(np.zeros((3, 2))), m)


def test_non_psd_model_covariances_raise_clear_errors():
    class BadQ(ExponentialGrowthModel):
        def process_cov(self, x_mean, u=None):
            return np.array([[1.0, 2.0], [2.0, 1.0]])

    b = ExponentialGrowthModel().initial_belief()
    with pytest.raises(ValueError, match="process_cov is not positive semi-definite"):
        ekf_predict(b, BadQ())
    with pytest.raises(ValueError, match="process_cov is not positive semi-definite"):
        UnscentedKalmanFilter(BadQ()).predict(b)

    class AsymR(ExponentialGrowthModel):
        def measurement_cov(self, u=None):
            return np.array([[1.0, 0.0]])

    with pytest.raises(ValueError, match=r"measurement_cov has shape \(1, 2\)"):
        ukf_update(b, [1.0], AsymR())
    # zero prior variance and zero measurement noise: S = 0 cannot be inverted
    m = LinearGaussianModel(
        np.eye(1), np.eye(1), np.zeros((1, 1)), np.zeros((1, 1)), [0.0], np.zeros((1, 1))
    )
    with pytest.raises(ValueError, match="innovation covariance S is not positive definite"):
        kf_update(m.initial_belief(), [0.5], m)


@pytest.mark.parametrize("static, name", [("liu-west", "liu_west_move"), ("roughening", "roughen")])
def test_pf_resample_moves_static_states_with_the_tested_functions(monkeypatch, static, name):
    """One code path: pf_resample calls liu_west_move / roughen (spied), and its result is
    exactly that function applied to the resampled static states with the same draws."""
    import wearfilter.estimation.particle as particle

    calls = []
    real = getattr(particle, name)

    def spy(theta, *args, **kw):
        out = real(theta, *args, **kw)
        calls.append((np.array(theta), args, kw, out))
        return out

    monkeypatch.setattr(particle, name, spy)
    g = np.random.default_rng(4)
    x = np.column_stack([g.standard_normal(500), 1.0 + 0.3 * g.standard_normal(500)])
    b = ParticleBelief(x, -0.5 * (x[:, 1] - 1.2) ** 2 / 0.2**2)
    out, done = pf_resample(b, rng=5, ess_threshold=1.0, static_states=(1,), static=static)
    assert done and len(calls) == 1
    theta, args, kw, moved = calls[0]
    np.testing.assert_array_equal(out.x[:, 1:], moved)
    np.testing.assert_array_equal(real(theta, *args, **kw), moved)  # eps passed explicitly
