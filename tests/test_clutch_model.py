"""Tests of the clutch wear state-space model, the conditions table and filter-based forecasts."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from test_wear_paths import _numpy_propagate  # the numpy reference of the propagation law
from wearfilter.clutch import (
    ClutchParams,
    EngagementCommand,
    EngagementTable,
    SensorModel,
    simulate_engagement,
)
from wearfilter.estimation import (
    ClutchWearModel,
    ExtendedKalmanFilter,
    GaussianBelief,
    KalmanFilter,
    LinearGaussianModel,
    ParticleBelief,
    ParticleFilter,
    UnscentedKalmanFilter,
)
from wearfilter.prognostics import forecast_rul, remaining_time
from wearfilter.wear import MonteCarloArchard, WearConditions, default_wear_parameters
from wearfilter.world import UsageProfile, simulate_run

U = {"load": 22_750.0, "sliding_distance": 11.84, "sliding_speed": 18.6, "temperature": 352.0}


@pytest.fixture(scope="module")
def run():
    return simulate_run(seed=4, n_engagements=600)


@pytest.fixture(scope="module")
def model(run):
    return ClutchWearModel.from_run(run)


def test_transition_is_the_monte_carlo_archard_process():
    m = ClutchWearModel()
    n = 1000
    rng = np.random.default_rng(0)
    x = np.column_stack([np.full(n, 1e-3), rng.lognormal(np.log(2e-4), 0.2, n)])
    eps = {p.name: p.sample((1, n), rng) for p in m.wear_model.parameters.scoped("engagement")}
    out = m.transition(x, U, eps=eps)
    # the same increment computed by the wear module with the same draws
    mc = m.archard_process()
    cond = WearConditions([U["load"]], [U["sliding_distance"]], [U["sliding_speed"]],
                          [U["temperature"]], 4, ClutchParams().face_area)
    dh, _ = mc.increments(cond, {"K": x[:, 1], "H": np.full(n, 1e9)}, eps)
    np.testing.assert_allclose(out[:, 0], x[:, 0] + dh[0], rtol=1e-14, atol=0)
    # the likelihood equals the generic Gaussian one
    from wearfilter.estimation import gaussian_loglik

    y = np.array([1.2e-3])
    np.testing.assert_allclose(m.loglik(y, out), gaussian_loglik(y, m.measure(out),
                                                                 m.measurement_cov()),
                               rtol=1e-12)
    np.testing.assert_array_equal(out[:, 1], x[:, 1])  # K is static


def _se_var(d: np.ndarray) -> float:
    """Standard error of the sample variance of i.i.d. draws: sqrt((mu_4 - sigma^4) / n),
    with the central moments estimated from the sample (no normality assumed: the
    increments are a product of factors, with excess kurtosis)."""
    c = d - d.mean()
    return math.sqrt((np.mean(c**4) - np.mean(c**2) ** 2) / d.size)


def test_increment_moments_match_the_gaussian_summary():
    m = ClutchWearModel()
    n = 200_000
    K = 2.5e-4
    x = np.column_stack([np.zeros(n), np.full(n, K)])
    d = m.transition(x, U, rng=np.random.default_rng(1))[:, 0]
    g = m.F(U)[0, 1]
    # mean: g K (mean-one multiplicative noise), within 4 standard errors
    assert abs(d.mean() - g * K) < 4 * d.std() / math.sqrt(n)
    # variance: Q[0, 0] = g^2 K^2 V_m, within 4 standard errors of a variance
    q = m.process_cov(np.array([0.0, K]), U)[0, 0]
    assert abs(d.var() - q) < 4 * _se_var(d)
    # forecast propagation: no sensor errors, only the engagement scatter
    paths = m.propagate(x[:50_000], [U] * 3, rng=np.random.default_rng(2))
    inc = np.diff(np.concatenate([x[None, :50_000, 0], paths[:, :, 0]]), axis=0)
    s2 = m._eng["scatter"].dist.var()
    assert abs(inc.var() - (g * K) ** 2 * s2) < 4 * _se_var(inc.ravel())


def test_from_run_aligns_measurements_with_the_wear_after_each_engagement():
    quiet = SensorModel(speed_rel_sd=0, load_rel_sd=0, torque_rel_sd=0, stroke_sd=0,
                        contact_time_sd=0, missing_prob=0)
    r = simulate_run(seed=2, n_engagements=120, sensors=quiet)
    m = ClutchWearModel.from_run(r, measurements=("stroke", "contact_time"))
    e = r.engagements
    np.testing.assert_allclose(m.measurements[:-1, 0], e["wear"].to_numpy()[:-1], atol=1e-15)
    assert np.isnan(m.measurements[-1]).all()
    np.testing.assert_array_equal(m.inputs["load"], e["normal_load_measured"])
    np.testing.assert_array_equal(m.measurements[:-1, 1], e["contact_time_measured"][1:])
    assert m.measurement_names == ("stroke_growth", "contact_time")
    assert not m.is_linear_gaussian


def test_kalman_filter_uses_the_exact_matrices(model):
    lg = LinearGaussianModel(model.F, model.H, model.Q, model.R,
                             model.initial_belief().mean, model.initial_belief().cov,
                             state_names=model.state_names)
    a = KalmanFilter(model).run(model.measurements, model.inputs).table
    b = KalmanFilter(lg).run(model.measurements, model.inputs).table
    np.testing.assert_allclose(a.to_numpy(dtype=float), b.to_numpy(dtype=float), rtol=1e-12,
                               atol=1e-30)


def test_all_filters_track_wear_and_coefficient(run, model):
    truth_K = run.truth["wear_coefficient"]
    wear = run.engagements["wear"].to_numpy()
    for f in (KalmanFilter(model), ExtendedKalmanFilter(model), UnscentedKalmanFilter(model),
              ParticleFilter(model, n_particles=2000, rng=0)):
        df = f.run(model.measurements, model.inputs).table
        last = df.iloc[-2]
        z_w = (last["wear_mean"] - wear[-2]) / last["wear_std"]
        z_k = (last["K_mean"] - truth_K) / last["K_std"]
        assert abs(z_w) < 4 and abs(z_k) < 4, (type(f).__name__, z_w, z_k)
        assert last["K_std"] < 0.1 * model.K_prior[1]  # the data taught it a lot


def test_contact_time_measurement_alone_tracks_wear():
    r = simulate_run(seed=8, n_engagements=500)
    m = ClutchWearModel.from_run(r, measurements=("contact_time",))
    curve = m.contact_curve
    w = np.linspace(0, 5e-3, 50)
    assert np.all(np.diff(curve(w)) > 0)  # later contact as the stroke grows
    df = ExtendedKalmanFilter(m).run(m.measurements, m.inputs).table
    z = (df["wear_mean"].iloc[-2] - r.engagements["wear"].iloc[-2]) / df["wear_std"].iloc[-2]
    assert abs(z) < 4
    # the curve matches direct simulation at an off-node wear
    p, c = ClutchParams(), EngagementCommand()
    direct = simulate_engagement(p, c, gap=p.gap_new + 1.234e-3, dt=2.5e-4).summary.contact_time
    assert float(curve(1.234e-3)) == pytest.approx(direct, rel=2e-4)


def test_conditions_table_matches_direct_simulation():
    table = EngagementTable()
    p, c = table.params, table.command
    for rpm, t0, w in [(3125.0, 410.0, 1.3e-3), (2200.0, 330.0, 3.7e-3), (4400.0, 520.0, 0.4e-3)]:
        s = simulate_engagement(p, c.replace(rpm=rpm), gap=p.gap_new + w, plate_temp=t0).summary
        row = table.lookup(rpm, t0, w).iloc[0]
        assert row["normal_load"] == pytest.approx(s.mean_normal_force, rel=5e-3)
        assert row["sliding_distance"] == pytest.approx(s.sliding_distance, rel=1e-2)
        assert row["peak_rise"] == pytest.approx(s.peak_plate_temp - t0, rel=1e-2)
        assert row["friction_work"] == pytest.approx(s.slip_energy, rel=1e-2)


def test_projection_reproduces_the_run_it_came_from(run):
    """Projecting the run's own schedule with its true K gives its operating conditions."""
    m = ClutchWearModel.from_run(run)
    e = run.engagements
    sched = run.profile.schedule(run.n)
    H_true = run.truth["parameters"]["H"]
    K_at_H0 = run.truth["wear_coefficient"]
    proj = m.table.project(sched, start_temp=300.0, wear=0.0, wear_coefficient=K_at_H0,
                           hardness=1e9)
    assert H_true > 0
    np.testing.assert_allclose(proj["normal_load"], e["normal_load"], rtol=5e-3)
    np.testing.assert_allclose(proj["sliding_distance"], e["sliding_distance"], rtol=1e-2)
    np.testing.assert_allclose(proj["temperature"], e["peak_temp"], atol=2.0)
    np.testing.assert_allclose(proj["wear"].iloc[-1], e["wear"].iloc[-2], rtol=0.05)


def _noiseless_model():
    params = default_wear_parameters().without("scatter", "load_error", "distance_error",
                                               "temp_error")
    return ClutchWearModel(wear_model=MonteCarloArchard(parameters=params))


def test_forecast_with_zero_noise_collapses_to_the_exact_crossing():
    m = _noiseless_model()
    K = 2.2e-4
    fut = pd.DataFrame([U] * 3000)
    g = m.F(U)[0, 1]
    ox = float(m._coef.mechanisms[1].value(U["temperature"], U["sliding_speed"]))
    wear0 = 1.0e-3
    steps = math.ceil((m.wear_limit - wear0) / (g * (K + ox)))
    point = GaussianBelief([wear0, K], np.zeros((2, 2)), m.state_names)
    d = forecast_rul(point, m, fut, n_samples=500, horizon=3000, rng=0)
    assert d.n_censored == 0
    np.testing.assert_array_equal(d.samples, steps)
    # particles all at the same state give the same; a short horizon censors everything
    pb = ParticleBelief(np.tile([wear0, K], (50, 1)), np.zeros(50), m.state_names)
    assert forecast_rul(pb, m, fut, n_samples=100, horizon=3000, rng=1).median == steps
    short = forecast_rul(point, m, fut, n_samples=10, horizon=steps - 1, rng=0)
    assert short.n_censored == 10 and short.censored_fraction == 1.0


def test_forecast_spread_follows_the_coefficient_uncertainty():
    m = _noiseless_model()
    fut = pd.DataFrame([U] * 4000)
    g = m.F(U)[0, 1]
    K, sK = 2.2e-4, 1.1e-5
    b = GaussianBelief([1e-3, K], np.diag([0.0, sK**2]), m.state_names)
    n = 20_000
    d = forecast_rul(b, m, fut, n_samples=n, horizon=4000, rng=3)
    # Without noise a path with coefficient k fails after f(k) = ceil(A / (k + K_ox))
    # engagements, A = (limit - wear) / g; f decreases with k, so the RUL distribution is
    # the law of f(k), k ~ N(K, sK^2), known exactly through the normal CDF.
    ox = float(m._coef.mechanisms[1].value(U["temperature"], U["sliding_speed"]))
    A = (m.wear_limit - 1e-3) / g
    assert 0.1 < A / (K + ox) % 1 < 0.9  # f(K) is far from a jump: rounding cannot move it
    f_K = math.ceil(A / (K + ox))
    steps = np.arange(1, 4001)
    lo, hi = A / steps - ox, np.r_[np.inf, A / steps[:-1] - ox]
    p = stats.norm.cdf((hi - K) / sK) - stats.norm.cdf((lo - K) / sK)  # P(f(k) = step)
    assert abs(p.sum() - 1.0) < 1e-12  # no mass beyond the horizon
    mean = float(steps @ p)
    cv = math.sqrt(float(steps**2 @ p) - mean**2) / mean
    # median: f at the sample median of k, whose standard error is sqrt(pi/2) sK / sqrt(n);
    # through |f'(K)| = A / (K + ox)^2, plus one engagement for the ceiling
    se_med = math.sqrt(math.pi / 2) * sK / math.sqrt(n) * A / (K + ox) ** 2
    assert abs(d.median - f_K) <= 4 * se_med + 1
    # coefficient of variation sd / mean: its relative standard error is at most the sum of
    # those of the sd, sqrt((kurtosis - 1) / (4 n)), and of the mean, cv / sqrt(n)
    s = np.asarray(d.samples, dtype=float)
    kurt = np.mean((s - s.mean()) ** 4) / s.var() ** 2
    se_cv = cv * (math.sqrt((kurt - 1) / (4 * n)) + cv / math.sqrt(n))
    assert abs(d.std / d.mean - cv) <= 4 * se_cv
    # unscented forecast: 2d + 1 weighted paths; the weighted median is the centre's f(K)
    du = forecast_rul(b, m, fut, horizon=4000, method="unscented", rng=0)
    assert du.n == 5 and du.median == f_K


def test_forecast_from_a_filter_covers_the_true_rul(run, model):
    k = 300
    pf = ParticleFilter(model, n_particles=2000, rng=5)
    b = pf.run(model.measurements[:k], model.inputs.iloc[:k]).belief
    e = run.engagements
    fut = model.future_inputs(run.profile, 3000, b.mean, start=k,
                              start_temp=float(e["start_temp"].iloc[k]))
    d = forecast_rul(b, model, fut, n_samples=2000, horizon=3000, rng=6)
    long = simulate_run(seed=4, n_engagements=5000)
    true_rul = long.end_of_life - k
    lo, hi = d.interval(0.99)
    assert lo <= true_rul <= hi
    assert d.interval(0.9)[1] - d.interval(0.9)[0] < 0.2 * d.median


def test_remaining_time_scales_the_distribution():
    d = forecast_rul(GaussianBelief([1e-3, 2e-4], np.diag([0.0, 1e-10]), ("wear", "K")),
                     _noiseless_model(), pd.DataFrame([U] * 3000), n_samples=200,
                     horizon=3000, rng=0)
    prof = UsageProfile.constant(3000.0, idle_time=118.3)
    rt = remaining_time(d, prof, hours_per_day=6.0)
    rate = prof.engagements_per_hour()
    np.testing.assert_allclose(rt.hours.samples, d.samples / rate)
    np.testing.assert_allclose(rt.days.samples, d.samples / rate / 6.0)
    assert rt.summary()["hours_median"] == pytest.approx(d.median / rate)
    assert remaining_time(d, 30.0).hours.median == pytest.approx(d.median / 30.0)
    with pytest.raises(ValueError, match="engagements_per_hour = -1.0 is invalid"):
        remaining_time(d, -1.0)
    with pytest.raises(ValueError, match="hours_per_day = 30.0 is invalid"):
        remaining_time(d, 10.0, hours_per_day=30.0)


def test_bad_model_inputs_are_rejected():
    m = ClutchWearModel()
    x = np.array([[0.0, 2e-4]])
    with pytest.raises(KeyError, match="missing 'temperature'"):
        m.transition(x, {"load": 1.0, "sliding_distance": 1.0, "sliding_speed": 1.0}, rng=0)
    with pytest.raises(ValueError, match=r"inputs\[0\]\['load'\] = -5.0 is invalid"):
        m.transition(x, {**U, "load": -5.0}, rng=0)
    with pytest.raises(ValueError, match="measurements = 'torque'"):
        ClutchWearModel(measurements="torque")
    with pytest.raises(ValueError, match="stroke_sd = 0.0 is invalid"):
        ClutchWearModel(stroke_sd=0.0)
    with pytest.raises(ValueError, match="n_samples = 0 is invalid"):
        forecast_rul(m.initial_belief(), m, pd.DataFrame([U]), n_samples=0)


def test_random_walk_coefficient_propagates_like_its_transition():
    m = ClutchWearModel(K_noise=1e-6)
    n, T = 20_000, 50
    x = np.column_stack([np.zeros(n), np.full(n, 2e-4)])
    p = m.propagate(x, [U] * T, rng=0)
    # K after T steps: random walk, sd K_noise sqrt(T), within 4 standard errors of an sd
    sd = p[-1, :, 1].std()
    assert abs(sd - 1e-6 * math.sqrt(T)) < 4 * sd / math.sqrt(2 * n)
    # wear mean: sum of g K over the steps (K mean unchanged), within 4 standard errors
    g = m.F(U)[0, 1]
    w = p[-1, :, 0]
    assert abs(w.mean() - T * g * 2e-4) < 4 * w.std() / math.sqrt(n)
    assert not m.static_states  # K is no longer a static parameter



def test_oxidation_check_is_the_median_rule():
    """The shortcut of the negligible-oxidation check (the median of K lies between its
    minimum and maximum) decides as the median rule itself, near the boundary as well."""
    m = ClutchWearModel()
    ox = m._coef.mechanisms[1]
    cond = WearConditions([1e4], [10.0], [18.6], [520.0], 8, 0.01)
    k_ox = float(ox.value(520.0 + 3.0 * m._temp_sd, 18.6))
    g = np.random.default_rng(2)
    for centre in (0.5, 0.99, 1.0, 1.01, 2.0):  # median of K around k_ox / 1e-4
        K = centre * k_ox / 1e-4 * g.uniform(0.5, 1.5, 301)
        want = bool(k_ox < 1e-4 * max(float(np.median(K)), 1e-300))
        assert m._oxidation_negligible(cond, K) is want
    assert m._oxidation_negligible(cond, np.array([np.nan, 1.0])) is False


def test_propagation_with_another_scatter_law_takes_the_numpy_path():
    """A scatter law the compiled path does not handle (uniform) goes through numpy."""
    from wearfilter.wear import UncertainParameter

    params = default_wear_parameters().replace(
        UncertainParameter("scatter", stats.uniform(0.9, 0.2), "-", "engagement", "scatter"))
    m = ClutchWearModel(wear_model=MonteCarloArchard(parameters=params))
    x = np.column_stack([np.zeros(500), np.full(500, 2e-4)])
    p = m.propagate(x, [U] * 20, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(p[:, :, 0],
                                  _numpy_propagate(m, x, [U] * 20, np.random.default_rng(1)))


def test_monotone_wear_search_gives_the_same_forecast(monkeypatch):
    """The wear of the clutch model never decreases (log-normal scatter), so the forecast
    looks for crossings only in blocks that end above the limit: the same RUL of every
    path as the full search (the flag off), from the same seed.  A normal scatter law
    (negative factors possible) is not monotone."""
    m = ClutchWearModel()
    assert m.monotone_threshold_state
    b = GaussianBelief([1e-3, 2e-4], np.diag([1e-10, 1e-10]), ("wear", "K"))
    us = pd.DataFrame([U] * 500)
    fast = forecast_rul(b, m, us, n_samples=300, horizon=3000, rng=5)
    monkeypatch.setattr(ClutchWearModel, "monotone_threshold_state", False)
    full = forecast_rul(b, m, us, n_samples=300, horizon=3000, rng=5)
    np.testing.assert_array_equal(fast.samples, full.samples)
    np.testing.assert_array_equal(fast.censored, full.censored)
    monkeypatch.undo()
    from wearfilter.wear import UncertainParameter

    params = default_wear_parameters().replace(
        UncertainParameter("scatter", stats.norm(1.0, 0.1), "-", "engagement", "scatter"))
    assert not ClutchWearModel(wear_model=MonteCarloArchard(parameters=params)
                               ).monotone_threshold_state


def test_prior_monte_carlo_takes_an_explicit_seed():
    """The K prior is a 40,000-draw Monte Carlo: the default seed is PRIOR_SEED (so models
    built alike agree), another seed moves it by Monte Carlo error only: the mean by about
    sd / sqrt(40,000) per seed, so two seeds differ by less than 4 sqrt(2) of that."""
    from wearfilter.estimation.clutch_parts import PRIOR_SEED, contact_curve, engagement_table

    a, b = ClutchWearModel(), ClutchWearModel(prior_rng=PRIOR_SEED)
    assert a.K_prior == b.K_prior
    c = ClutchWearModel(prior_rng=np.random.default_rng(7))
    assert c.K_prior != a.K_prior
    se = a.K_prior[1] / math.sqrt(40_000)
    assert abs(c.K_prior[0] - a.K_prior[0]) < 4 * math.sqrt(2) * se
    # the simulator tables are cached per clutch and command, in bounded caches
    assert contact_curve.cache_info().maxsize == engagement_table.cache_info().maxsize == 4


# --------------------------------------------------------------------------------------------
# the robust model of the non-exact worlds (bias, thermal growth, K(T), running-in)
# --------------------------------------------------------------------------------------------
def _robust_inputs(T: int, seed: int = 0) -> list[dict]:
    """T engagements around U with scattered temperatures and reading temperatures."""
    g = np.random.default_rng(seed)
    return [{**U, "temperature": 352.0 + 15.0 * z1, "reading_temp": 320.0 + 20.0 * z2,
             "engagement": float(t)}
            for t, (z1, z2) in enumerate(g.standard_normal((T, 2)))]


def test_robust_model_kalman_likelihood_is_the_compiled_one():
    from wearfilter.estimation import ClutchRobustModel, KalmanFilter, RobustNoise
    from wearfilter.estimation.clutch_learn import unit_loglik

    noise = RobustNoise(K_walk=2e-7, stroke_sd=20e-6, bias_walk=0.5e-6, run_in=150.0)
    m = ClutchRobustModel(noise=noise)
    us = _robust_inputs(300)
    _, ys = m.simulate(300, pd.DataFrame(us), rng=np.random.default_rng(2))
    ys[[10, 11, 50]] = np.nan  # dropouts: predict only
    ys[100] += 5e-3  # a gross outlier: the gate rejects it
    mm = ClutchRobustModel(noise=noise, inputs=pd.DataFrame(us), measurements_data=ys)
    h = KalmanFilter(mm).run(ys, us)
    assert h.logliks[10] == 0.0 and h.table["rejected"].iloc[100]
    assert unit_loglik(mm) == pytest.approx(h.loglik, rel=1e-9)


def test_learned_noise_recovers_the_simulated_intensities():
    """Maximum marginal likelihood over 3 units of 1200 readings: the reading noise sd is
    known to about sd / sqrt(2 n) = 1.2 %, the bias walk less well (a 5-sigma band)."""
    from wearfilter.estimation import ClutchRobustModel, RobustNoise, learn_noise

    true = RobustNoise(K_walk=1e-7, stroke_sd=20e-6, bias_walk=0.8e-6, run_in=200.0)
    sim = ClutchRobustModel(noise=true, temperature_dependent=False)
    units = []
    for s in range(3):
        us = pd.DataFrame(_robust_inputs(1200, seed=s))
        _, ys = sim.simulate(1200, us, rng=np.random.default_rng(10 + s))
        units.append(ClutchRobustModel(inputs=us, measurements_data=ys))
    fit = learn_noise(units, temperature_dependent=False, running_in=True).noise
    n = 3 * 1200
    assert abs(fit.stroke_sd / true.stroke_sd - 1) < 5 / math.sqrt(2 * n)
    assert 0.5 < fit.bias_walk / true.bias_walk < 2.0
    assert fit.K_walk < 2e-6  # no drift invented: 1e-7 simulated (20x below its prior scale)


def _run_in_units(taus, excess=0.5, T=900):
    from wearfilter.estimation import ClutchRobustModel, RobustNoise

    noise = RobustNoise(K_walk=0.0, stroke_sd=5e-6, bias_walk=0.2e-6, run_in=100.0)
    units = []
    for s, (tau, ex) in enumerate(zip(taus, np.broadcast_to(excess, len(taus)))):
        sim = ClutchRobustModel(noise=replace(noise, run_in=tau), temperature_dependent=False)
        us = pd.DataFrame(_robust_inputs(T, seed=s))
        k = sim.K_prior[0]
        x0 = np.array([0.0, k, 0.0, 0.0, 0.0, ex * k])
        _, ys = sim.simulate(T, us, rng=np.random.default_rng(20 + s), x0=x0)
        units.append(ClutchRobustModel(inputs=us, measurements_data=ys))
    return units, noise


def test_running_in_spread_recovers_each_units_time_constant():
    """Units simulated with running-in time constants 60...200 engagements: each unit's
    estimate lies within 4 standard errors of its own (the error from the curvature of the
    unit's log-likelihood in log run_in), and the spread is the DerSimonian-Laird
    predictive sd computed here from those estimates and errors."""
    from wearfilter.estimation import learn_run_in_spread
    from wearfilter.estimation.clutch_learn import unit_loglik

    taus = np.array([60.0, 80.0, 110.0, 150.0, 200.0])
    units, noise = _run_in_units(taus)
    spread, est = learn_run_in_spread(units, noise)
    assert est.shape == (5,)
    x, se = np.log(est), []
    for m, t_hat, t in zip(units, est, taus):
        mm = m.with_noise(noise, temperature_dependent=False, running_in=True)

        def ll(lt, mm=mm):
            return unit_loglik(mm.with_noise(replace(noise, run_in=math.exp(lt))))

        h = 0.05
        lt = math.log(t_hat)
        curv = -(ll(lt + h) - 2.0 * ll(lt) + ll(lt - h)) / h ** 2
        assert curv > 0
        se.append(1 / math.sqrt(curv))
        assert abs(lt - math.log(t)) < 4.0 * se[-1], (t_hat, t)
    w = 1 / np.square(se)
    xb = w @ x / w.sum()
    s2 = max(0.0, (w @ (x - xb) ** 2 - 4) / (w.sum() - w @ w / w.sum()))
    vc = 1 / np.sum(1 / (np.square(se) + s2))
    assert spread == pytest.approx(math.sqrt((s2 + vc) * 4 / 2), rel=1e-6)
    # the simulated log time constants have sd 0.47: the spread is of that order
    assert 0.2 < spread < 1.5
    with pytest.raises(ValueError, match="models has 1 unit"):
        learn_run_in_spread(units[:1], noise)


def test_running_in_spread_is_not_inflated_by_a_unit_without_running_in():
    """A unit with no running-in excess has a weakly identified run_in: its estimate may
    land far away (here about 11 engagements), but it is weighted by its precision, so the
    spread stays within twice that of the other four (all at 100 engagements: estimation
    error only) and far below the unweighted predictive sd of the five estimates."""
    from wearfilter.estimation import learn_run_in_spread

    units, noise = _run_in_units([100.0] * 5, excess=[0.5, 0.5, 0.5, 0.5, 0.0])
    spread, est = learn_run_in_spread(units, noise)
    ref, _ = learn_run_in_spread(units[:4], noise)
    unweighted = np.std(np.log(est), ddof=1) * math.sqrt((1 + 1 / 5) * 4 / 2)
    assert spread < 2.0 * ref
    assert spread < 0.25 * unweighted


def test_random_run_in_does_not_invent_a_drift_of_k():
    """Four units without any drift of K (K_walk = 0), one with a slow running-in (350
    engagements against 50-70): a running-in time constant shared by the fleet explains the
    slow unit by a random walk of K (which every forecast would then carry), the units' own
    time constants (random effects) do not; the profile likelihood is the higher, and each
    unit's time constant lies within 4 standard errors of its own."""
    from wearfilter.estimation import learn_noise, learn_run_in_spread
    from wearfilter.estimation.clutch_learn import _unit_log_run_in, unit_arrays
    from wearfilter.estimation.kalman_core import DEFAULT_GATE

    taus = np.array([50.0, 60.0, 70.0, 350.0])
    units, _ = _run_in_units(taus)
    shared = learn_noise(units, temperature_dependent=False, running_in=True)
    rand = learn_noise(units, temperature_dependent=False, running_in=True,
                       random_run_in=True)
    k = units[0].K_prior[0]
    assert shared.noise.K_walk > 1e-3 * k  # the drift the shared fit invents
    assert rand.noise.K_walk < 1e-5 * k
    assert rand.loglik > shared.loglik
    assert shared.unit_run_in == () and len(rand.unit_run_in) == 4
    ms = [m.with_noise(rand.noise, temperature_dependent=False, running_in=True)
          for m in units]
    xs, ses = _unit_log_run_in(ms, [unit_arrays(m) for m in ms], rand.noise, DEFAULT_GATE)
    assert np.allclose(np.exp(xs), rand.unit_run_in)
    assert np.all(np.abs(xs - np.log(taus)) < 4.0 * ses), (np.exp(xs), ses)
    # the centre lies among the units' time constants; the spread is learn_run_in_spread's
    assert min(rand.unit_run_in) < rand.noise.run_in < max(rand.unit_run_in)
    assert rand.run_in_spread == pytest.approx(
        learn_run_in_spread(units, rand.noise, temperature_dependent=False)[0], rel=1e-12)
    assert shared.run_in_spread == 0.0
    with pytest.raises(ValueError, match="random_run_in needs at least 2"):
        learn_noise(units[:1], running_in=True, random_run_in=True)
    with pytest.raises(ValueError, match="random_run_in = True needs running_in = True"):
        learn_noise(units, running_in=False, random_run_in=True)
    with pytest.raises(ValueError, match="sweeps"):
        learn_noise(units, running_in=True, random_run_in=True, sweeps=0)


def test_robust_forecast_keeps_measurement_effects_out_of_the_wear():
    from wearfilter.estimation import ClutchRobustModel, RobustNoise

    m = ClutchRobustModel(noise=RobustNoise(K_walk=0.0), temperature_dependent=False,
                          running_in=False)
    n = 4000
    x = np.zeros((n, 6))
    x[:, 1] = 2e-4
    x[:, 3] = np.linspace(-1e-3, 1e-3, n)  # bias and thermal growth: readings only
    x[:, 4] = 5e-6
    us = _robust_inputs(50)
    p = m.propagate(x, us, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(p[:, :, 3:], np.broadcast_to(x[None, :, 3:], (50, n, 3)))
    # mean wear increment g K E[s] (scatter mean 1), within 4 standard errors
    g = m._scale * U["load"] * U["sliding_distance"]
    inc = np.diff(np.concatenate([x[None, :, 0], p[:, :, 0]]), axis=0)
    se = inc.std() / math.sqrt(inc.size)
    assert abs(inc.mean() - g * 2e-4) < 4 * se + 1e-3 * g * 2e-4
    assert np.corrcoef(p[-1, :, 0], x[:, 3])[0, 1] < 0.1  # the bias does not leak


def test_robust_noise_bad_values():
    from wearfilter.estimation import RobustNoise, RobustPrior

    with pytest.raises(ValueError, match="stroke_sd = 0.0"):
        RobustNoise(stroke_sd=0.0)
    with pytest.raises(ValueError, match="K_walk = -1"):
        RobustNoise(K_walk=-1e-7)
    with pytest.raises(ValueError, match="bias_sd"):
        RobustPrior(bias_sd=-1.0)


def test_thermal_rise_regressor_in_every_view():
    """``thermal_input="rise"``: the coefficient's temperature term multiplies the peak's
    rise above the ambient minus (T_ref - 293.15 K), the same in the Kalman matrices, the
    Monte Carlo step, the forecast and the compiled likelihood's arrays; a season's warmer
    ambient with the same rise changes nothing; inputs without the ambient are refused."""
    from wearfilter.estimation import ClutchRobustModel, RobustNoise
    from wearfilter.estimation.clutch_learn import unit_arrays

    noise = RobustNoise(K_walk=0.0, run_in=150.0)
    peak = ClutchRobustModel(noise=noise)
    rise = ClutchRobustModel(noise=noise, thermal_input="rise")
    ref = rise.prior.T_ref - 293.15
    u = {**U, "temperature": 360.0, "reading_temp": 320.0, "engagement": 10.0,
         "ambient_temp": 283.15}
    g = rise._scale * U["load"] * U["sliding_distance"]
    assert rise.F(u)[0, 2] == pytest.approx(g * ((360.0 - 283.15) - ref), rel=1e-12)
    assert peak.F(u)[0, 2] == pytest.approx(g * (360.0 - peak.prior.T_ref), rel=1e-12)
    # the same rise on a day 10 K warmer: the same coefficient
    warm = {**u, "temperature": 370.0, "ambient_temp": 293.15}
    np.testing.assert_allclose(rise.F(warm), rise.F(u), rtol=1e-12)
    # the Monte Carlo step and the forecast: K = K_run = 0, so the wear grows by g K_T dT
    x = np.zeros((3, 6))
    x[:, 2] = 1e-6
    step = rise.transition(x, u, rng=np.random.default_rng(0))[:, 0]
    assert np.all(step > 0)
    at_ref = {**u, "temperature": 283.15 + ref}
    assert np.all(rise.transition(x, at_ref, rng=np.random.default_rng(0))[:, 0] == 0.0)
    p = rise.propagate(x, [at_ref, at_ref], rng=np.random.default_rng(0))
    assert np.all(p[:, :, 0] == 0.0)
    with pytest.raises(KeyError, match="ambient_temp"):
        rise.F({k: v for k, v in u.items() if k != "ambient_temp"})
    with pytest.raises(KeyError, match="ambient_temp"):
        rise.propagate(x, [{k: v for k, v in u.items() if k != "ambient_temp"}])
    with pytest.raises(ValueError, match="thermal_input = 'hot'"):
        ClutchRobustModel(thermal_input="hot")
    us = pd.DataFrame([u, warm, at_ref])
    mm = ClutchRobustModel(noise=noise, thermal_input="rise", inputs=us,
                           measurements_data=np.zeros((3, 1)))
    dT = unit_arrays(mm)[1]
    np.testing.assert_allclose(dT, [(360.0 - 283.15) - ref, (370.0 - 293.15) - ref, 0.0],
                               atol=1e-9)
    assert mm.with_noise(noise).thermal_input == "rise"
