"""Tests for wearfilter.fleet.data: strict CSV loading, failure/censoring logic, real data sets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from wearfilter.fleet import DegradationData, DegradationDataWarning, load_degradation_csv


def _write(tmp_path: Path, text: str, name: str = "d.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


GOOD = """unit,time,value
A,0,0.0
A,1,0.5
A,3,1.2
B,0,0.1
B,2,0.4
B,2.5,0.45
7,0,0.0
7,10,2.0
"""


# ---------------------------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------------------------


def test_load_good_file(tmp_path):
    data = load_degradation_csv(_write(tmp_path, GOOD), threshold=1.0)
    assert data.units == ["A", "B", "7"]
    assert data.n_units == len(data) == 3 and data.n_readings == 8
    t, v = data.unit("A")
    assert_array_equal(t, [0.0, 1.0, 3.0])  # irregular spacing is fine
    assert_array_equal(v, [0.0, 0.5, 1.2])
    assert_array_equal(data.unit(7)[0], data.unit("7")[0])  # int and str labels agree
    assert 7 in data and "B" in data and "Z" not in data
    assert data.threshold == 1.0
    assert data.source.endswith("d.csv")
    frame = data.frame
    assert list(frame.columns) == ["unit", "time", "value"]
    assert len(frame) == 8 and frame["unit"].tolist()[:3] == ["A", "A", "A"]
    with pytest.raises(KeyError, match="'Z' not in the data set"):
        data.unit("Z")


def test_header_case_blanks_extra_columns_blank_lines_and_bom(tmp_path):
    text = "\ufeff Unit , TIME,value,note\n1,0,0.5,x\n\n1,1,0.7,y\n2,0,0.1,\n2,1,0.2,\n"
    data = load_degradation_csv(_write(tmp_path, text))
    assert data.units == ["1", "2"]
    assert_array_equal(data.unit(1)[1], [0.5, 0.7])


def test_missing_column(tmp_path):
    p = _write(tmp_path, "unit,time,val\n1,0,0.5\n", "nocol.csv")
    with pytest.raises(ValueError, match=r"nocol\.csv.*missing required column 'value'"):
        load_degradation_csv(p)


@pytest.mark.parametrize(
    ("body", "pattern"),
    [
        ("1,0,0.5\n1,1,abc\n", r"line 3: value is 'abc': expected a number"),
        ("1,zero,0.5\n", r"line 2: time is 'zero': expected a number"),
        ("1,0,0.5\n1,1,\n", r"line 3: value is an empty cell"),
        ("1,0,0.5\n1,1,NaN\n", r"line 3: value is nan: expected a finite number"),
        ("1,0,0.5\n1,inf,1\n", r"line 3: time is inf: expected a finite number"),
        ("1,0,0.5\n1,1\n", r"line 3: 2 fields, expected 3"),
        (",0,0.5\n", r"line 2: unit is empty"),
    ],
)
def test_bad_rows_name_file_and_line(tmp_path, body, pattern):
    p = _write(tmp_path, "unit,time,value\n" + body, "bad.csv")
    with pytest.raises(ValueError, match=r"bad\.csv") as exc:
        load_degradation_csv(p)
    assert exc.match(pattern)


def test_duplicate_time_rejected(tmp_path):
    p = _write(tmp_path, "unit,time,value\n1,0,0.5\n1,1,0.6\n1,1,0.7\n", "dup.csv")
    with pytest.raises(ValueError, match=r"dup\.csv' line 4: time repeats within unit '1'.*"
                                         r"line 3.*duplicate readings"):
        load_degradation_csv(p)


def test_decreasing_time_rejected(tmp_path):
    p = _write(tmp_path, "unit,time,value\n1,0,0.5\n1,2,0.6\n2,0,0\n1,1,0.7\n", "dec.csv")
    with pytest.raises(ValueError, match=r"dec\.csv' line 5: time decreases within unit '1'"):
        load_degradation_csv(p)


def test_same_time_in_different_units_is_fine(tmp_path):
    text = "unit,time,value\n1,0,1\n2,0,2\n1,1,3\n2,1,4\n"
    data = load_degradation_csv(_write(tmp_path, text))
    assert_array_equal(data.unit(1)[1], [1.0, 3.0])  # non-contiguous rows of a unit


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("", "is empty"),
        ("\n\n  \n", "is empty"),
        ("unit,time,value\n", "no data rows"),
    ],
)
def test_empty_files(tmp_path, text, pattern):
    p = _write(tmp_path, text, "empty.csv")
    with pytest.raises(ValueError, match=rf"empty\.csv.*{pattern}"):
        load_degradation_csv(p)


def test_corrupt_files(tmp_path):
    p = tmp_path / "bin.csv"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe\xfa")
    with pytest.raises(ValueError, match=r"bin\.csv.*corrupt"):
        load_degradation_csv(p)
    p2 = tmp_path / "nul.csv"
    p2.write_bytes(b"unit,time,value\n1,0,\x000\n")
    with pytest.raises(ValueError, match=r"nul\.csv.*corrupt"):
        load_degradation_csv(p2)
    with pytest.raises(FileNotFoundError):
        load_degradation_csv(tmp_path / "absent.csv")


def test_single_reading_unit_allowed_but_flagged(tmp_path):
    p = _write(tmp_path, "unit,time,value\n1,0,0.5\n1,1,0.6\n2,5,0.9\n")
    with pytest.warns(DegradationDataWarning, match="single reading"):
        data = load_degradation_csv(p, threshold=0.8)
    assert data.single_reading_units == ["2"]
    assert data.failure_time(2) == 5.0
    assert data.failure_time(2, interpolate=True) == 5.0  # nothing to interpolate from


def test_bad_threshold(tmp_path):
    with pytest.raises(ValueError, match="threshold = nan"):
        load_degradation_csv(_write(tmp_path, GOOD), threshold=float("nan"))


# ---------------------------------------------------------------------------------------------
# failure and censoring on a hand-made set
# ---------------------------------------------------------------------------------------------


def _hand_made(threshold=10.0):
    return DegradationData(
        {
            "up": ([0, 1, 2, 3], [0.0, 4.0, 8.0, 12.0]),  # crosses 10 between t=2 and t=3
            "exact": ([0, 5], [1.0, 10.0]),  # reaches exactly the threshold
            "dip": ([0, 2, 4, 6], [2.0, 11.0, 9.0, 13.0]),  # crosses, then dips below
            "low": ([0, 1, 7], [0.0, 3.0, 9.99]),  # never reaches: censored at 7
            "start": ([1, 2], [15.0, 16.0]),  # already failed at the first reading
        },
        threshold=threshold,
    )


def test_failure_and_censoring():
    d = _hand_made()
    assert d.failed_units == ["up", "exact", "dip", "start"]
    assert d.censored_units == ["low"]
    assert d.failure_time("up") == 3.0
    assert d.failure_time("up", interpolate=True) == pytest.approx(2.5)  # 2 + (10-8)/(12-8)
    assert d.failure_time("exact") == 5.0  # "at or above"
    assert d.failure_time("exact", interpolate=True) == pytest.approx(5.0)
    assert d.failure_time("dip") == 2.0  # first passage; the later dip does not undo it
    assert d.failure_time("dip", interpolate=True) == pytest.approx(2 * 8 / 9)
    assert d.failure_time("low") is None
    assert d.failure_time("low", interpolate=True) is None
    assert d.failure_time("start", interpolate=True) == 1.0
    assert d.censoring_time("low") == 7.0
    assert d.censoring_time("up") is None
    assert d.non_monotone_units == ["dip"]  # kept as measured


def test_threshold_required_and_with_threshold():
    d = _hand_made(threshold=None)
    with pytest.raises(ValueError, match="threshold is None"):
        d.failure_time("up")
    with pytest.raises(ValueError, match="threshold is None"):
        d.failed_units  # noqa: B018
    d2 = d.with_threshold(5.0)
    assert d2.failed_units == ["up", "exact", "dip", "low", "start"]
    assert d2.failure_time("low", interpolate=True) == pytest.approx(1 + 6 * 2 / 6.99)
    assert d2.failure_time("exact", interpolate=True) == pytest.approx(5 * 4 / 9)
    assert d.with_threshold(100.0).censored_units == d.units


def test_leave_one_out_and_subset():
    d = _hand_made()
    train, test = d.leave_one_out("dip")
    assert train.units == ["up", "exact", "low", "start"]
    assert test.units == ["dip"]
    assert train.threshold == test.threshold == 10.0
    assert test.failure_time("dip") == 2.0
    assert_array_equal(test.unit("dip")[1], d.unit("dip")[1])
    assert d.n_units == 5  # the original is unchanged
    with pytest.raises(KeyError):
        d.leave_one_out("nope")
    with pytest.raises(ValueError, match="at least 2 units"):
        test.leave_one_out("dip")
    assert d.subset(["low", "up"]).units == ["low", "up"]


def test_immutability_and_equality():
    src_t = np.array([0.0, 1.0])
    src_v = np.array([1.0, 2.0])
    d = DegradationData({1: (src_t, src_v)}, threshold=1.5)
    src_v[0] = 99.0  # the object holds its own copy
    t, v = d.unit(1)
    assert v[0] == 1.0
    with pytest.raises(ValueError):
        v[0] = 5.0  # read-only
    with pytest.raises(AttributeError, match="immutable"):
        d.threshold = 3.0
    units = d.units
    units.append("x")
    assert d.units == ["1"]
    assert d == DegradationData({"1": ([0, 1], [1, 2])}, threshold=1.5)
    assert d != d.with_threshold(2.0)
    assert d == DegradationData.from_frame(d.frame, threshold=1.5)
    labels = [(lab, tt.size) for lab, tt, _ in d]
    assert labels == [("1", 2)]


def test_constructor_validation():
    with pytest.raises(ValueError, match="no units"):
        DegradationData({})
    with pytest.raises(ValueError, match="time repeats"):
        DegradationData({"a": ([0, 0], [1, 2])})
    with pytest.raises(ValueError, match="time decreases"):
        DegradationData({"a": ([1, 0], [1, 2])})
    with pytest.raises(ValueError, match="same length"):
        DegradationData({"a": ([0, 1], [1])})
    with pytest.raises(ValueError, match="finite"):
        DegradationData({"a": ([0, 1], [1, np.nan])})
    with pytest.raises(ValueError, match="appears twice"):
        DegradationData({1: ([0], [1]), "1": ([0], [1])})
    with pytest.raises(ValueError, match="missing column 'time'"):
        DegradationData.from_frame(DegradationData({"a": ([0], [1])}).frame.drop(columns="time"))


# ---------------------------------------------------------------------------------------------
# the published data sets (optional: they are not shipped with the project)
# ---------------------------------------------------------------------------------------------




def test_real_alloy_a_crack(real_data):
    d = load_degradation_csv(real_data / "alloy_a_crack.csv", threshold=1.6)
    assert d.n_units == 21 and d.n_readings == 262
    assert len(d.failed_units) == 12
    assert len(d.censored_units) == 9
    assert all(d.censoring_time(u) == pytest.approx(0.12) for u in d.censored_units)
    for u in d.failed_units:  # each failing path stops at its first reading >= 1.6
        t, v = d.unit(u)
        assert d.failure_time(u) == t[-1]
        assert d.failure_time(u, interpolate=True) <= t[-1]
        assert d.failure_time(u, interpolate=True) > t[-2]
    assert_allclose([d.unit(u)[1][0] for u in d.units], 0.9)


def test_real_gaas_laser(real_data):
    d = load_degradation_csv(real_data / "gaas_laser.csv", threshold=10.0)
    assert d.n_units == 15 and d.n_readings == 255
    assert set(d.failed_units) == {"110", "106", "101"}
    assert all(d.censoring_time(u) == 4000.0 for u in d.censored_units)
    times = sorted(d.failed_units, key=d.failure_time)
    assert times == ["110", "106", "101"]  # the order of failure


def test_real_metal_wear_scatter_kept(real_data):
    d = load_degradation_csv(real_data / "metal_wear.csv", threshold=50.0)
    assert d.n_units == 12 and d.n_readings == 96
    assert d.failed_units == []
    assert d.non_monotone_units == ["104", "105"]


# ---------------------------------------------------------------------------------------------
# covariates, left-out units, the fast and the strict reader
# ---------------------------------------------------------------------------------------------

COVS = """unit,time,value,temp_C,load_g
a,0,0.0,150,10
a,1.5,0.4,150,10
a,4,0.9,160,10
b,0,0.0,200,20
b,2,1.1,200,20
"""


def test_covariate_columns_constant_or_varying(tmp_path):
    d = load_degradation_csv(_write(tmp_path, COVS), covariates=["temp_C", "LOAD_G"])
    assert d.covariate_names == ("temp_C", "LOAD_G")
    assert_array_equal(d.covariates("a"), [[150, 10], [150, 10], [160, 10]])
    assert list(d.frame.columns) == ["unit", "time", "value", "temp_C", "LOAD_G"]
    sub = d.subset(["b"])
    assert sub.covariate_names == d.covariate_names and sub.covariates("b").shape == (2, 2)
    with pytest.raises(ValueError, match="missing covariate column 'humidity'"):
        load_degradation_csv(_write(tmp_path, COVS), covariates=["humidity"])
    bad = COVS.replace("160,10", "hot,10")
    with pytest.raises(ValueError, match=r"line 4: covariate 'temp_C' is 'hot'"):
        load_degradation_csv(_write(tmp_path, bad), covariates=["temp_C"])
    with pytest.raises(ValueError, match="no covariates"):
        load_degradation_csv(_write(tmp_path, COVS)).covariates("a")


def test_fast_and_strict_readers_agree(tmp_path):
    from wearfilter.fleet.csvio import _fast_read, _strict_read

    text = GOOD.replace("B,2.5,0.45\n", "") + "B,2.5,0.45\n"  # a unit's rows not contiguous
    p = _write(tmp_path, text)
    fast = _fast_read(p, 1.0, ())
    strict = _strict_read(p, "f", 1.0, ())
    assert fast is not None and fast == strict and fast.units == strict.units
    pc = _write(tmp_path, COVS, "c.csv")
    assert _fast_read(pc, None, ("temp_C",)) == _strict_read(pc, "f", None, ("temp_C",))
    dup = _write(tmp_path, GOOD.replace("A,3,1.2", "A,1,1.2"), "dup.csv")
    assert _fast_read(dup, None, ()) is None  # the strict reader names the problem
    with pytest.raises(ValueError, match=r"line 4: time repeats within unit 'A'"):
        load_degradation_csv(dup)


def test_drop_short_and_the_study_leaves_units_out_with_one_warning(tmp_path):
    from wearfilter.evaluation import DataSource

    rng = np.random.default_rng(5)
    paths = {f"u{i}": (np.arange(6.0), 0.3 * rng.uniform(0.5, 1.5) * np.arange(6.0))
             for i in range(5)}
    paths["one"] = ([0.0], [0.0])
    paths["two"] = ([0.0, 1.0], [0.0, 0.2])
    d = DegradationData(paths, threshold=1.0)
    kept, short = d.drop_short(3)
    assert short == ["one", "two"] and kept.units == [f"u{i}" for i in range(5)]
    with pytest.raises(ValueError, match="min_readings = 0 is invalid"):
        d.drop_short(0)
    with pytest.warns(DegradationDataWarning) as rec:
        src = DataSource(d, min_readings=3, process_noise="none")
    msgs = [str(w.message) for w in rec if issubclass(w.category, DegradationDataWarning)]
    assert len(msgs) == 1 and "'one', 'two'" in msgs[0]
    assert src.excluded == ("one", "two")
    assert "left out (fewer than 3 readings): one, two" in src.describe()
    assert src.as_dict()["excluded_units"] == ["one", "two"]


def test_cli_runs_a_tool_wear_like_csv_with_zeros_and_a_single_reading_unit(tmp_path):
    """Wear from 0 at irregular times and one unit with a single reading: the study runs
    with --model power (shifted through the origin) and auto, and says what it left out."""
    from wearfilter.app.cli import main as cli_main

    rng = np.random.default_rng(6)
    rows = ["unit,time,value"]
    for u in range(7):
        t = np.r_[0.0, np.sort(rng.uniform(1, 30, 7))]
        v = rng.lognormal(np.log(0.12), 0.2) * t**0.6 + np.r_[0.0, 0.01 * rng.random(7)]
        rows += [f"{u + 1},{a:.3f},{b:.4f}" for a, b in zip(t, v, strict=True)]
    rows.append("8,0,0")
    csv = _write(tmp_path, "\n".join(rows) + "\n")
    for model in ("power", "auto"):
        out = tmp_path / model
        with pytest.warns(DegradationDataWarning, match="left out of the study: '8'"):
            assert cli_main(["study", "--data", str(csv), "--threshold", "0.7", "--model",
                             model, "--out", str(out), "--quiet", "--workers", "1",
                             "--methods", "kf", "baseline", "similarity"]) == 0
        assert "left out (fewer than 2 readings): 8" in (out / "summary.md").read_text()


def test_real_metal_wear_load_covariate_speeds_wear(real_data):
    """The heavier load wears faster: the fitted log-linear coefficient is positive in every
    cross-fit group."""
    from wearfilter.fleet.folds import FoldPlan

    d = load_degradation_csv(real_data / "metal_wear_load.csv", threshold=20.0,
                             covariates=["weight_g"])
    plan = FoldPlan(d, model="power", threshold=20.0, covariates=("weight_g",), n_groups=4,
                    process_noise="none")
    assert all(g.covariates.coef[0] > 0 for g in plan.groups)


def test_real_data_auto_chooses_a_curved_model_for_cracks(real_data):
    """Alloy-A cracks accelerate: auto prefers power (Paris) or exponential to a line."""
    from wearfilter.fleet.folds import FoldPlan

    d = load_degradation_csv(real_data / "alloy_a_crack.csv", threshold=1.6)
    plan = FoldPlan(d, model="auto", threshold=1.6, n_groups=3, process_noise="none")
    sc = plan.summary()["loo_scores"]
    assert plan.summary()["model"] in ("power", "exponential")
    assert sc["power"] > sc["linear"] + 100  # hundreds of log-likelihood units


def test_data_study_pickles_for_executors_and_gives_the_same_results():
    """A data study sent to another process (as Dask does) equals the in-process study."""
    import concurrent.futures as cf
    import multiprocessing as mp
    import pickle

    from wearfilter.evaluation import DataSource, StudyConfig, run_study

    rng = np.random.default_rng(8)
    paths = {f"u{i}": (np.arange(8.0), rng.uniform(0.2, 0.5) * np.arange(8.0) + 0.01 * rng.
                       standard_normal(8), np.full((8, 1), 10.0 * (1 + i % 2)))
             for i in range(6)}
    d = DegradationData(paths, threshold=2.0, covariate_names=("load",))
    assert pickle.loads(pickle.dumps(d)) == d
    src = DataSource(d, model="auto", covariates=("load",), n_groups=3)
    cfg = StudyConfig(source=src, methods=("kf", "baseline", "similarity"), seed=1,
                      fractions=(0.5,), settings={m: {"n_samples": 100}
                                                  for m in ("kf", "baseline", "similarity")})
    local = run_study(cfg, None, workers=1, progress=False, report=False)
    with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
        remote = run_study(cfg, None, executor=ex, progress=False, report=False)
    cols = [c for c in local.forecasts.columns if c != "seconds"]
    pd.testing.assert_frame_equal(local.forecasts[cols], remote.forecasts[cols])
