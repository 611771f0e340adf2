"""The world apart from the estimators: effects, missions, presets, and studies over worlds."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from wearfilter.clutch import EngagementCommand, simulate_engagement, surface_temperature_rise
from wearfilter.clutch import simulate_engagement_reference as reference
from wearfilter.evaluation import (
    ClutchSource,
    StudyConfig,
    evaluate_unit,
    robustness_table,
    run_worlds,
)
from wearfilter.evaluation.methods import MethodContext
from wearfilter.world import (
    EFFECTS,
    WORLD_COLUMNS,
    WORLD_NAMES,
    CarbonFriction,
    CarbonWear,
    EmpiricalUsage,
    Hydraulics,
    InterfaceHeat,
    MissionUsage,
    StrokeEffects,
    UsageProfile,
    World,
    load_run,
    preset,
    simulate_run,
)


# ----------------------------------------------------------------------- the named worlds ---
def test_named_worlds_switch_exactly_their_effects():
    assert World.exact().is_exact and World.exact().effects == ()
    assert set(World.realistic().effects) == set(EFFECTS)
    for e in EFFECTS:
        assert World.only(e).effects == (e,), e
        assert World.named(e).name == e
    assert set(WORLD_NAMES) == {"exact", "realistic", *EFFECTS}
    with pytest.raises(ValueError, match="world = 'mars' is unknown"):
        World.named("mars")
    json.dumps(World.realistic().as_dict())


def test_the_exact_world_is_the_estimators_model_bit_for_bit():
    a = simulate_run(seed=3, n_engagements=150)
    b = simulate_run(seed=3, n_engagements=150, world=World.exact())
    pd.testing.assert_frame_equal(a.engagements, b.engagements)
    assert not set(WORLD_COLUMNS) & set(b.engagements.columns)


def test_measurement_effects_leave_the_truth_alone():
    """The stroke world corrupts only the reading: the usage, the wear and the true stroke
    are those of the exact world (the effects draw from their own generator)."""
    kw = dict(seed=5, n_engagements=300)
    ex = simulate_run(**kw).engagements
    st = simulate_run(**kw, world=World.only("stroke")).engagements
    for c in ("rpm_cmd", "idle_time", "wear", "stroke_true", "friction_work"):
        np.testing.assert_array_equal(ex[c], st[c])
    assert not np.allclose(ex["stroke_measured"], st["stroke_measured"], equal_nan=True)
    ok = st["stroke_measured"].notna() & ex["stroke_measured"].notna()
    d = (st["stroke_measured"] - ex["stroke_measured"])[ok]
    eff = StrokeEffects()
    expected = st["stroke_bias"][ok] - eff.expansion * (st["start_temp"][ok]
                                                       - eff.reference_temp)
    good = (d - expected).abs() < 1e-12
    # everything else is an outlier, whose rate is the configured one (binomial, 4 sd)
    n = int(ok.sum())
    bad = n - int(good.sum())
    p = eff.outlier_prob
    assert abs(bad - n * p) <= 4 * math.sqrt(n * p * (1 - p)) + 1


def test_friction_and_wear_effects_change_the_truth_not_the_readings_model():
    kw = dict(seed=7, n_engagements=400)
    ex = simulate_run(**kw).engagements
    fr = simulate_run(**kw, world=World.only("friction")).engagements
    np.testing.assert_array_equal(ex["rpm_cmd"], fr["rpm_cmd"])
    assert fr["mu_k"].between(CarbonFriction().mu_low, CarbonFriction().mu_high).all()
    assert (fr["wear_factor"] >= 1.0).all()
    # a cold clutch starts in the low-friction, high-wear regime
    assert fr["mu_k"].iloc[:3].max() < 0.2 and fr["wear_factor"].iloc[0] > 1.4
    # per unit Archard load-distance, the increment is the exact world's times the world's
    # factor (same wear scatter draws); what is left is the model's own small oxidative term,
    # which follows the bulk temperature (under 2 % here)
    wl = lambda e: e["normal_load"] * e["sliding_distance"]  # noqa: E731
    r = (fr["wear_increment"] / (fr["wear_factor"] * wl(fr))) / (ex["wear_increment"] / wl(ex))
    assert np.allclose(r, 1.0, atol=0.02)


# ----------------------------------------------------------------------------- effects ---
def test_carbon_friction_regimes_and_humidity():
    f = CarbonFriction()
    T = np.linspace(250.0, 700.0, 200)
    mu = f.kinetic(T, 0.5)
    assert np.all(np.diff(mu) >= 0)
    assert mu[0] == pytest.approx(f.mu_low, abs=1e-6) and mu[-1] == pytest.approx(f.mu_high,
                                                                                  abs=1e-6)
    mid = 0.5 * (f.mu_low + f.mu_high)
    assert f.kinetic(f.transition, 0.5) == pytest.approx(mid, rel=1e-12)
    # wetter air moves the transition up by humidity_shift per unit humidity
    assert f.kinetic(f.transition + 0.5 * f.humidity_shift, 1.0) == pytest.approx(mid)
    with pytest.raises(ValueError, match="mu_high"):
        CarbonFriction(mu_low=0.3, mu_high=0.2)


def test_carbon_wear_factor_cold_excess_arrhenius_and_cap():
    w = CarbonWear()
    assert w.factor(0.0, 300.0) == pytest.approx(1.0 + w.cold_excess, abs=1e-9)
    assert w.factor(1.0, w.t_oxidative) == pytest.approx(1.0 + w.oxidative)
    t1, t2 = 700.0, 800.0
    r = (w.factor(1.0, t2) - 1) / (w.factor(1.0, t1) - 1)
    assert r == pytest.approx(math.exp(-w.activation / 8.314462618 * (1 / t2 - 1 / t1)))
    assert w.factor(1.0, 2000.0) == w.factor(1.0, w.t_cap)  # diffusion-limited


def test_interface_flash_is_the_sensor_formula():
    h = InterfaceHeat()
    P, ts, A, n = 1.0e6, 0.6, 0.0393, 4
    q0 = P / (2 * n * A)
    assert h.flash(P, ts, A, n) == pytest.approx(surface_temperature_rise(q0, ts, h.effusivity))
    np.testing.assert_array_equal(h.shares(4), [h.outer_share, 1, 1, h.outer_share])


def test_stroke_drift_has_the_configured_scatter():
    eff = StrokeEffects(outlier_prob=0.0, burst_prob=0.0, expansion=0.0)
    n = 20000
    meas, bias = eff.apply(np.zeros(n), np.full(n, 293.15), np.random.default_rng(1))
    np.testing.assert_array_equal(meas, bias)
    steps = np.diff(bias)
    # sample sd of n - 1 normal steps: relative standard error 1/sqrt(2(n - 1)); 5 SE band
    assert steps.std(ddof=1) == pytest.approx(eff.drift_sd, rel=5 / math.sqrt(2 * (n - 1)))


def test_hydraulics_density_and_bulk_modulus():
    h = Hydraulics(pressure_sd=0.0)
    p, rho, beta = h.draw(np.array([288.15 - h.oil_offset, 300.0]), 2e7, 850.0, 1e9,
                          np.random.default_rng(0))
    np.testing.assert_allclose(p, 2e7)
    assert rho[0] == pytest.approx(850.0) and beta[0] == pytest.approx(1e9)
    dT = 300.0 + h.oil_offset - 288.15
    assert rho[1] == pytest.approx(850.0 * (1 - h.expansion * dT))


# ---------------------------------------------------------------------------- missions ---
def test_missions_days_gaps_and_ambient():
    u = MissionUsage()
    s = u.schedule(20000, rng=np.random.default_rng(2))
    day_end = s["idle_time"] > 6 * 3600
    n_days = int(day_end.sum())
    per_day = len(s) / n_days
    # engagements per day: 1 + Poisson(per_day - 1), mean per_day, sd sqrt(per_day - 1)
    se = math.sqrt(u.per_day - 1) / math.sqrt(n_days)
    assert abs(per_day - u.per_day) < 5 * se
    within = s.loc[~day_end, "idle_time"]
    assert np.median(within) == pytest.approx(u.gap_within, rel=0.05)
    assert s["ambient_temp"].between(u.ambient_min, u.ambient_max).all()
    assert s["rpm"].between(u.rpm_min, u.rpm_max).all()


def test_mission_schedules_are_prefix_stable():
    u = MissionUsage()
    one = u.sampler(np.random.default_rng(4))
    a = pd.concat([one.take(37), one.take(50)], ignore_index=True)
    b = u.sampler(np.random.default_rng(4)).take(87)
    pd.testing.assert_frame_equal(a, b)
    with pytest.raises(ValueError, match="start = 5 is invalid"):
        u.schedule(3, start=5)


def test_empirical_usage_only_replays_observed_days():
    hist = MissionUsage().schedule(300, rng=np.random.default_rng(5)).rename(
        columns={"rpm": "rpm_cmd"})
    emp = EmpiricalUsage(hist)
    fut = emp.schedule(1000, rng=np.random.default_rng(6))
    seen = set(map(tuple, hist[["rpm_cmd", "idle_time", "ambient_temp"]].to_numpy()))
    assert len(fut) == 1000
    assert all(tuple(r) in seen for r in fut[["rpm", "idle_time", "ambient_temp"]].to_numpy())


def test_the_forecaster_never_sees_the_future_schedule():
    """In a world with missions, a case's future usage depends only on the past."""
    src = ClutchSource(n_runs=1, world=World.only("usage"), n_engagements=400)
    case = src.case(0, seed=0, fractions=(0.5,))
    ctx = MethodContext(case, {"usage_scenarios": 4}, np.random.default_rng(0))
    prob = ctx.problem("kf")
    k = case.steps[0]
    prob = getattr(prob, "problems", (prob,))[0]  # one form of a model set
    belief = prob.model.initial_belief()
    a = prob.future(k, belief, np.random.default_rng(1))
    e = case.run.engagements
    e.loc[e.index >= k, ["rpm_cmd", "idle_time", "ambient_temp"]] = [9999.0, 1.0, 400.0]
    b = prob.future(k, belief, np.random.default_rng(1))
    for x, y in zip(a.scenarios, b.scenarios):
        pd.testing.assert_frame_equal(x, y)


def test_world_runs_save_and_load(tmp_path):
    run = simulate_run(seed=1, n_engagements=60, world=World.realistic())
    back = load_run(run.save(tmp_path / "r.csv.gz"))
    pd.testing.assert_frame_equal(back.engagements, run.engagements)
    assert isinstance(back.profile, MissionUsage) and back.truth["world"]["name"] == "realistic"


# ------------------------------------------------------------------------------ presets ---
def test_full_scale_engagement_matches_the_lift_fan_class():
    """About 12.7 MJ and 9-12 s of engagement at the lift-fan clutch (Aviation Week 2011):
    the preset gives 11-13 MJ and 5-14 s of slip at 6,000 rpm over the C/C friction range,
    and the fast integrator agrees with the reference solver to 1e-4."""
    P = preset("full")
    for mu, slip in ((0.33, (4.5, 6.5)), (0.18, (9.0, 12.0))):
        p = P.params.replace(mu_k=mu, mu_s=1.2 * mu)
        s = simulate_engagement(p, P.command).summary
        assert 11e6 < s.slip_energy < 13.5e6 and slip[0] < s.slip_time < slip[1] and s.locked
    r = reference(P.params, P.command)
    f = simulate_engagement(P.params, P.command).summary
    for k in ("lock_time", "slip_energy", "sliding_distance", "mean_normal_force"):
        assert getattr(f, k) == pytest.approx(getattr(r, k), rel=1e-4), k


def test_presets_and_their_defaults():
    src = ClutchSource(preset="full", n_runs=1)
    assert src.wear_limit == 10e-3 and src.world.usage == preset("full").missions
    assert ClutchSource().wear_limit == 3.5e-3
    with pytest.raises(ValueError, match="preset = 'huge' is unknown"):
        ClutchSource(preset="huge")
    with pytest.raises(TypeError, match="world is a str"):
        ClutchSource(world="realistic")
    cmd = EngagementCommand(rpm=6000.0)
    assert cmd.rpm == 6000.0


# ------------------------------------------------------------------------------ studies ---
def test_a_study_over_worlds_writes_the_robustness_table(tmp_path):
    src = ClutchSource(n_runs=2, profiles=(UsageProfile.constant(3500.0),), n_engagements=2000)
    cfg = StudyConfig(source=src, methods=("dxs_stroke", "kf"),
                      settings={"kf": {"n_samples": 200}, "dxs_stroke": {"n_samples": 200}})
    m = run_worlds(cfg, ("exact", "stroke"), tmp_path, workers=1, progress=False)
    assert list(m["worlds"]) == ["exact", "stroke"]
    for w in ("exact", "stroke"):
        assert set(m["worlds"][w]["methods"]) == {"dxs_stroke", "kf"}
        assert (tmp_path / "worlds" / w / "metrics.json").exists()
    back = json.loads((tmp_path / "metrics.json").read_text())
    assert back["worlds"]["stroke"]["methods"]["kf"]["rmse"] == pytest.approx(
        m["worlds"]["stroke"]["methods"]["kf"]["rmse"])
    table = robustness_table(m)
    assert table.count("| kf |") == 2 and "| kf | stroke |" in table
    assert (tmp_path / "figures" / "robustness.png").stat().st_size > 0
    # the exact world in it is the plain exact study
    one = evaluate_unit(StudyConfig(source=ClutchSource(
        n_runs=2, profiles=src.profiles, n_engagements=2000, world=World.exact()),
        methods=cfg.methods, settings=cfg.settings), 0)
    first = json.loads((tmp_path / "worlds" / "exact" / "units" / "unit_0000.json").read_text())
    assert [f["median"] for f in first["forecasts"]] == [f["median"] for f in one["forecasts"]]
