"""Tests of the one study runner: both sources, one schema, determinism, resume, registry,
report and gates."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest

from wearfilter.app import main as cli_main
from wearfilter.evaluation import (
    FORECAST_COLUMNS,
    METHODS,
    ClutchSource,
    DataSource,
    StudyConfig,
    StudyConfigMismatch,
    check_gates,
    register_method,
    run_study,
)
from wearfilter.fleet import DegradationData, DegradationDataWarning
from wearfilter.prognostics import RULDistribution
from wearfilter.world import UsageProfile

FAST_SOURCE = ClutchSource(n_runs=3, profiles=(UsageProfile.constant(3500.0),))
FAST = dict(source=FAST_SOURCE, seed=7, methods=("dxs_stroke", "kf"), fractions=(0.5, 0.8),
            settings={"kf": {"n_samples": 300}, "dxs_stroke": {"n_samples": 300}})
TIMING = ["seconds"]


def _frames(res):
    return res.forecasts.drop(columns=TIMING), res.trajectories.drop(columns=TIMING)


def _with(**kw):
    return StudyConfig(**{**FAST, **kw})


def _fast(n_runs):
    return ClutchSource(n_runs=n_runs, profiles=FAST_SOURCE.profiles)


# --------------------------------------------------------------------------- clutch runs ---
def test_results_do_not_depend_on_workers(tmp_path):
    cfg = StudyConfig(**FAST)
    one = run_study(cfg, tmp_path / "w1", workers=1, progress=False, report=False)
    two = run_study(cfg, tmp_path / "w2", workers=2, progress=False, report=False)
    for a, b in zip(_frames(one), _frames(two)):
        pd.testing.assert_frame_equal(a, b)
    mem = run_study(cfg, None, workers=1, progress=False)
    pd.testing.assert_frame_equal(_frames(mem)[0], _frames(one)[0])
    assert set(one.forecasts["method"]) == {"dxs_stroke", "kf"}
    assert len(one.forecasts) == 3 * 2 * 2
    # the true RUL is the end of life minus the prediction time (engagements)
    f = one.forecasts.merge(one.units[["unit", "life"]], on="unit")
    np.testing.assert_array_equal(f["rul_true"], f["life"] - f["t_pred"])
    np.testing.assert_array_equal(f["error"], f["rul_true"] - f["median"])


def test_a_method_gives_the_same_numbers_whatever_else_runs():
    """Each (unit, method) has its own generator: running kf alone changes nothing."""
    both = run_study(StudyConfig(**FAST), None, workers=1, progress=False, report=False)
    alone = run_study(_with(methods=("kf",), settings={"kf": {"n_samples": 300}}), None,
                      workers=1, progress=False, report=False)
    a = both.forecasts[both.forecasts["method"] == "kf"].drop(columns=TIMING)
    pd.testing.assert_frame_equal(a.reset_index(drop=True),
                                  alone.forecasts.drop(columns=TIMING))


def test_interrupted_study_resumes_with_identical_results(tmp_path):
    """Kill a study process after its first unit file appears, resume, compare."""
    out = tmp_path / "killed"
    script = textwrap.dedent(f"""
        from wearfilter.world import UsageProfile
        from wearfilter.evaluation import ClutchSource, StudyConfig, run_study
        src = ClutchSource(n_runs=3, profiles=(UsageProfile.constant(3500.0),))
        cfg = StudyConfig(source=src, seed=7, methods=("dxs_stroke", "kf"),
                          fractions=(0.5, 0.8),
                          settings={{"kf": {{"n_samples": 300}},
                                     "dxs_stroke": {{"n_samples": 300}}}})
        run_study(cfg, {str(out)!r}, workers=1, progress=False)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    deadline = time.time() + 120
    first = out / "units" / "unit_0000.json"
    while time.time() < deadline and not first.exists():
        time.sleep(0.05)
    assert first.exists(), "the study never wrote its first unit"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in (out / "units").glob("unit_*.json"))
    assert 1 <= len(done) < 3, done  # interrupted part-way
    assert not list((out / "units").glob(".*.tmp"))  # no half-written files
    before = {p: (out / "units" / p).read_bytes() for p in done}
    resumed = run_study(StudyConfig(**FAST), out, workers=1, progress=False, report=False)
    for p, data in before.items():  # nothing already written was lost or recomputed
        assert (out / "units" / p).read_bytes() == data
    fresh = run_study(StudyConfig(**FAST), tmp_path / "fresh", workers=1, progress=False,
                      report=False)
    for a, b in zip(_frames(resumed), _frames(fresh)):
        pd.testing.assert_frame_equal(a, b)


def test_config_mismatch_is_refused(tmp_path):
    run_study(_with(source=_fast(1)), tmp_path, workers=1, progress=False, report=False)
    with pytest.raises(StudyConfigMismatch, match="different study configuration"):
        run_study(_with(source=_fast(1), seed=8), tmp_path, workers=1, progress=False,
                  report=False)
    # more units of the same configuration resume (the run key ignores the number of runs)
    res = run_study(_with(source=_fast(2)), tmp_path, workers=1, progress=False, report=False)
    assert res.metrics["n_units"] == 2


def oracle_method(ctx):
    """A user method: the true RUL as a point mass (tests registration and scoring)."""
    return [RULDistribution.point_mass(float(r)) for r in ctx.case.rul_lower]


def test_user_registered_method_is_scored_exactly(tmp_path):
    register_method("oracle", oracle_method, {}, "knows the truth")
    try:
        res = run_study(_with(source=_fast(2), methods=("oracle",), settings={}), tmp_path,
                        workers=1, progress=False)
        m = res.metrics["methods"]["oracle"]
        assert m["rmse"] == 0.0 and m["mae"] == 0.0 and m["crps"] == 0.0
        assert m["coverage_90"] == 1.0 and m["alpha_lambda_pass_rate"] == 1.0
        assert m["ra"] == 1.0 and m["bias"] == 0.0
    finally:
        METHODS.pop("oracle", None)


def test_report_files_and_gates(tmp_path):
    run_study(_with(source=_fast(2)), tmp_path, workers=1, progress=False)
    for name in ("metrics.json", "summary.md", "forecasts.csv", "trajectories.csv",
                 "units.csv", "figures/fig5_parameter_distributions.png",
                 "figures/fig6_wear_forecast.png", "figures/alpha_lambda.png",
                 "figures/coverage.png"):
        assert (tmp_path / name).exists(), name
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    kf = metrics["methods"]["kf"]
    for key in ("coverage_50", "coverage_90", "coverage_95", "rmse", "ra", "bias",
                "alpha_lambda_pass_rate", "prognostic_horizon", "crps", "seconds_per_unit"):
        assert key in kf
    gates = tmp_path / "gates.json"
    gates.write_text(json.dumps({"gates": [
        {"method": "kf", "metric": "rmse", "max": kf["rmse"] + 1, "why": "ok"},
        {"method": "kf", "metric": "rmse", "max": kf["rmse"] / 2 - 1e-9},
        {"compare": ["kf", "rmse", "<", "dxs_stroke", "rmse"]},
    ]}))
    failures, lines = check_gates(tmp_path / "metrics.json", gates)
    assert lines[0].startswith("PASS kf.rmse")
    assert lines[1].startswith("FAIL kf.rmse = ") and "gate [-inf," in lines[1]
    kf_below = kf["rmse"] < metrics["methods"]["dxs_stroke"]["rmse"]
    assert lines[2].startswith("PASS" if kf_below else "FAIL")
    assert len(failures) == 1 + (not kf_below)
    assert cli_main(["gate", str(tmp_path / "metrics.json"), str(gates)]) == 1


def test_bad_study_configs():
    with pytest.raises(ValueError, match=r"methods \['magic'\] are unknown"):
        StudyConfig(methods=("magic",))
    with pytest.raises(ValueError, match="fractions"):
        StudyConfig(fractions=(0.8, 0.4))
    with pytest.raises(ValueError, match="n_runs = 0 is invalid"):
        ClutchSource(n_runs=0)
    with pytest.raises(ValueError, match=r"methods \['baseline'\] do not work on 'clutch'"):
        StudyConfig(methods=("kf", "baseline"))
    with pytest.raises(ValueError, match="settings for method 'pf', which is not in"):
        StudyConfig(methods=("kf",), settings={"pf": {}})
    assert cli_main(["study", "--methods", "magic", "--runs", "1"]) == 2


# ------------------------------------------------------------------- degradation data ---
MU = np.array([1.0, 0.5])
SIGMA = np.array([[0.04, -0.006], [-0.006, 0.01]])


def _study_fleet(seed=7) -> DegradationData:
    """Six linear units, some fail (threshold 3), u5 has only 3 readings."""
    rng = np.random.default_rng(seed)
    paths = {}
    for i in range(6):
        a, b = rng.multivariate_normal(MU, SIGMA)
        b = abs(b) + 0.2
        t = np.arange(0.0, 8.0, 0.5) if i < 5 else np.array([0.0, 1.0, 2.5])
        paths[f"u{i}"] = (t, a + b * t + 0.03 * rng.standard_normal(t.size))
    return DegradationData(paths, threshold=3.0)


def _data_config(data=None, **kw):
    src = DataSource(data or _study_fleet(), **kw.pop("source_kw", {}))
    kw.setdefault("methods", ("kf", "ukf", "pf", "baseline"))
    kw.setdefault("settings", {m: {"n_samples": 200, **({"n_particles": 200} if m == "pf"
                                                        else {})} for m in kw["methods"]})
    return StudyConfig(source=src, fractions=kw.pop("fractions", (0.3, 0.6)), seed=3, **kw)


def test_data_study_rows_and_the_same_schema_as_the_simulated_study():
    data = _study_fleet()
    res = run_study(_data_config(data), None, workers=1, progress=False)
    sim = run_study(StudyConfig(**FAST), None, workers=1, progress=False, report=False)
    core = list(FORECAST_COLUMNS)
    assert list(res.forecasts.columns[:len(core)]) == core
    assert list(sim.forecasts.columns[:len(core)]) == core
    assert list(res.metrics) == list(sim.metrics)  # one metrics.json layout
    failed = set(data.failed_units)
    assert failed and set(data.censored_units)
    for _, r in res.forecasts.iterrows():
        assert r["censored"] == (r["unit"] not in failed)
        if r["censored"]:
            assert np.isnan(r["rul_true"]) and np.isnan(r["error"])
            t_last = data.unit(r["unit"])[0][-1]
            assert r["rul_lower"] == pytest.approx(t_last - r["t_pred"])
        else:
            tf = data.failure_time(r["unit"], interpolate=True)
            assert r["rul_true"] == pytest.approx(tf - r["t_pred"])
            assert r["t_pred"] <= r["fraction"] * tf + 1e-12
            assert r["covered_90"] in (0.0, 1.0)
            assert r["error"] == pytest.approx(r["rul_true"] - r["median"])
        assert r["lower_90"] <= r["lower_50"] <= r["median"] + 1e-9 <= r["upper_50"] + 2e-9
        assert r["upper_50"] <= r["upper_90"]
    # the 3-reading unit u5 yields the predictions its readings allow
    assert set(res.forecasts.loc[res.forecasts["unit"] == "u5", "k"]) <= {1, 2}
    for m in ("kf", "ukf", "pf", "baseline"):
        s = res.metrics["methods"][m]
        fr = res.forecasts[(res.forecasts["method"] == m) & ~res.forecasts["censored"]]
        assert s["n_failed_forecasts"] == len(fr)
        assert s["rmse"] == pytest.approx(float(np.sqrt(np.mean(fr["error"] ** 2))))
        assert s["coverage_90"] == pytest.approx(fr["covered_90"].mean())
    assert res.forecasts.loc[res.forecasts["method"] == "pf", "diag_min_ess"].notna().all()
    json.dumps(res.metrics, default=str)


def test_data_study_of_one_unit_equals_its_rows_in_the_full_study():
    data = _study_fleet()
    full = run_study(_data_config(data), None, workers=1, progress=False, report=False)
    one = run_study(_data_config(data, source_kw={"units": ("u1",)}), None, workers=1,
                    progress=False, report=False)
    a = full.forecasts[full.forecasts["unit"] == "u1"].drop(columns=TIMING)
    pd.testing.assert_frame_equal(a.reset_index(drop=True), one.forecasts.drop(columns=TIMING))


def test_leave_one_out_never_uses_the_held_out_unit(monkeypatch):
    from wearfilter.fleet import folds

    data = _study_fleet()
    seen_fit, seen_noise = [], []
    orig_fit, orig_noise = folds.family_fit, folds.fit_filter_noise

    def spy_fit(s, *a, **kw):
        seen_fit.append(set(s.labels))
        return orig_fit(s, *a, **kw)

    def spy_noise(prior, s, **kw):
        seen_noise.append(set(s.labels))
        return orig_noise(prior, s, **kw)

    monkeypatch.setattr(folds, "family_fit", spy_fit)
    monkeypatch.setattr(folds, "fit_filter_noise", spy_noise)
    cfg = _data_config(data, methods=("kf", "baseline"), fractions=(0.5,),
                       source_kw={"model": "auto", "n_groups": 3})
    res = run_study(cfg, None, workers=1, progress=False, report=False)
    plan = cfg.source.plan
    for i, u in enumerate(data.units):  # every hyper-parameter of u's group is fitted without u
        g = int(plan.group_of[i])
        assert u not in set().union(*seen_fit[g * 4:(g + 1) * 4])  # 4 candidate models
        assert plan.prior(i).n_units == data.n_units - 1
    assert seen_noise and all(len(s) == data.n_units - 2 for s in seen_noise)
    assert (res.units["n_train_units"] == data.n_units - 1).all()


def test_data_source_errors():
    data = _study_fleet()
    with pytest.raises(ValueError, match="threshold is missing"):
        DataSource(data.with_threshold(None))
    with pytest.raises(ValueError, match="model = 'cubic' is invalid"):
        DataSource(data, model="cubic")
    with pytest.raises(ValueError, match=r"methods \['dxs_mc'\] do not work on 'data'"):
        StudyConfig(source=DataSource(data), methods=("dxs_mc",))
    bad = DegradationData({**{u: data.unit(u) for u in data.units}, "x": ([0.0], [1.0])},
                          threshold=3.0)
    with pytest.warns(DegradationDataWarning, match="fewer than 2 readings left out .*'x'"):
        assert DataSource(bad).excluded == ("x",)
    with pytest.raises(KeyError, match="not in the data set"):
        DataSource(data, units=("nope",))


def test_data_study_report_and_cli(tmp_path):
    data = _study_fleet()
    cfg = _data_config(data, methods=("kf", "baseline"), fractions=(0.3, 0.7),
                       source_kw={"process_noise": "none"})
    run_study(cfg, tmp_path / "rep", workers=1, progress=False)
    for name in ("metrics.json", "summary.md", "forecasts.csv", "units.csv",
                 "figures/paths_forecast.png", "figures/rul_vs_time.png",
                 "figures/alpha_lambda.png", "figures/coverage.png"):
        assert (tmp_path / "rep" / name).stat().st_size > 0, name
    m = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert set(m["methods"]) == {"kf", "baseline"} and m["source"]["kind"] == "data"
    assert "| kf |" in (tmp_path / "rep" / "summary.md").read_text()
    csv = tmp_path / "d.csv"
    data.frame.to_csv(csv, index=False)
    assert cli_main(["study", "--data", str(csv), "--threshold", "3", "--out",
                     str(tmp_path / "cli"), "--quiet", "--workers", "1"]) == 0
    m2 = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    assert set(m2["methods"]) == {"kf", "pf", "baseline", "similarity", "mixed_effects"}


def test_real_alloy_a_smoke(real_data):
    from wearfilter.fleet import load_degradation_csv

    data = load_degradation_csv(real_data / "alloy_a_crack.csv", threshold=1.6)
    cfg = StudyConfig(source=DataSource(data, model="power", units=("8", "17")),
                      methods=("kf", "pf", "baseline"), fractions=(0.5,),
                      settings={"kf": {"n_samples": 200}, "baseline": {"n_samples": 200},
                                "pf": {"n_samples": 200, "n_particles": 200}})
    res = run_study(cfg, None, workers=1, progress=False, report=False)
    fc = res.forecasts
    assert set(fc["unit"]) == {"8", "17"}
    assert fc.loc[fc["unit"] == "17", "censored"].all()  # unit 17 ends at 1.38 in
    assert not fc.loc[fc["unit"] != "17", "censored"].any()
    assert (res.units["n_train_units"] == 20).all()
    assert res.units["shape"].between(-2.5, -1.0).all()  # Paris exponent m = 1 - lambda
    fr = fc[~fc["censored"]]
    assert (fr["abs_error"] / fr["rul_true"] < 0.5).all()  # the power model forecasts well


def test_unit_level_coverage_error_and_pit_distance():
    from wearfilter.evaluation.scoring import _pit_ks, _unit_se

    # two units, two forecasts each: shares 1 and 0, pooled 0.5; weights 1/2 each
    f = pd.DataFrame({"unit": ["a", "a", "b", "b"], "c": [1.0, 1.0, 0.0, 0.0]})
    # n/(n-1) sum w^2 (p_i - p)^2 = 2 * (0.25 * 0.25 + 0.25 * 0.25) = 0.25 -> se 0.5
    assert _unit_se(f, "c") == pytest.approx(0.5)
    assert _unit_se(f.iloc[:2], "c") is None  # one unit: no spread to measure
    assert _pit_ks([0.5]) == pytest.approx(0.5)
    u = (np.arange(1000) + 0.5) / 1000  # the most uniform sample: distance 1/(2n)
    assert _pit_ks(u) == pytest.approx(0.5 / 1000)


def test_unit_records_keep_infinities_through_their_file():
    """A unit file gives back what was written: +-inf survive (a resumed study equals a
    fresh one, e.g. a constant-form projection error's infinite bandwidth), NaN is null
    (missing) and the metrics' form (infinities as null) is unchanged."""
    import json
    import math

    from wearfilter.evaluation.runner import _decode_floats, clean_json

    rec = {"a": float("inf"), "b": [np.float64(-np.inf), 1.5, float("nan")], "c": "inf",
           "d": {"__float__": 2}}
    back = json.loads(json.dumps(clean_json(rec, keep_inf=True)), object_hook=_decode_floats)
    assert back["a"] == math.inf and back["b"][0] == -math.inf and back["b"][1] == 1.5
    assert back["b"][2] is None and back["c"] == "inf" and back["d"] == {"__float__": 2}
    assert clean_json(rec)["a"] is None and clean_json(rec)["b"][0] is None
