"""Fault injection: nothing lost, nothing hung, nothing silently wrong.

Each test is one trial of a hostile user or a failing environment against the command line
or the study runner: signals to a running study (its workers must die with it and its
finished units stay), outputs that would overwrite inputs or other results, malformed gate
files, impossible paths, a full disk, an unreachable scheduler, a study whose units are all
censored, and a huge requested study whose memory must not grow with the request.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from wearfilter.app import main as cli_main
from wearfilter.evaluation import ClutchSource, DataSource, StudyConfig, run_study
from wearfilter.fleet import DegradationData
from wearfilter.world import UsageProfile

FAST = ["--runs", "4", "--profiles", "constant", "--methods", "dxs_stroke", "kf", "--quiet"]


def _one_line_error(capsys, code: int, expected: int, *needles: str) -> str:
    err = capsys.readouterr().err.strip()
    assert code == expected, err
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


# ------------------------------------------------------------------ signals and workers ---
def _children(pid: int) -> set[int]:
    out = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out |= {int(x) for x in (task / "children").read_text().split()}
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    try:
        st = Path(f"/proc/{pid}/stat").read_text().split()
    except OSError:
        return False
    return st[2] != "Z"  # a zombie is dead


def _start_study(out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "wearfilter", "study", *FAST, "--workers", "2",
           "--out", str(out), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_default_sigint)


def _default_sigint() -> None:
    """A terminal's SIGINT for the child: a job started in the background by a
    non-interactive shell (``cmd &``, as a CI runner may) inherits SIGINT ignored, and
    Python then keeps ignoring it (no KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait(pred, timeout=120.0, step=0.05) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if pred():
            return True
        time.sleep(step)
    return False


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_sigkill_of_the_study_kills_its_workers(tmp_path):
    proc = _start_study(tmp_path / "s")
    assert _wait(lambda: len(_children(proc.pid)) >= 2), "no workers started"
    workers = _children(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert _wait(lambda: not any(_alive(w) for w in workers), timeout=5.0), \
        f"workers {sorted(w for w in workers if _alive(w))} survived their parent"


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_interrupt_stops_within_a_second_keeps_units_and_resumes(tmp_path, sig, code):
    out = tmp_path / "s"
    proc = _start_study(out)
    first = out / "units" / "unit_0000.json"
    assert _wait(first.exists), "the study never finished a unit"
    workers = _children(proc.pid)
    t0 = time.time()
    os.killpg(proc.pid, sig) if sig == signal.SIGINT else os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=30)
    took = time.time() - t0
    assert proc.returncode == code, err
    assert took < 3.0, f"took {took:.1f} s to stop"
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and "interrupted:" in lines[0] and "resume" in lines[0], err
    kept = sorted(p.name for p in (out / "units").glob("unit_*.json"))
    assert kept and f"{len(kept)} of 4 units kept" in lines[0]
    assert _wait(lambda: not any(_alive(w) for w in workers), timeout=5.0)
    before = {p: (out / "units" / p).read_bytes() for p in kept}
    assert cli_main(["study", *FAST, "--workers", "1", "--out", str(out)]) == 0
    for p, data in before.items():
        assert (out / "units" / p).read_bytes() == data  # kept, not recomputed


# ----------------------------------------------------------- never destroy input/results ---
def test_demo_refuses_to_overwrite_its_input_run(tmp_path, capsys):
    run = tmp_path / "r.csv"
    run.write_text("precious")
    code = cli_main(["demo", "--run", str(run), "--out", str(run)])
    _one_line_error(capsys, code, 2, "also the input")
    assert run.read_text() == "precious"


def test_bad_arguments_are_refused_before_anything_is_deleted(tmp_path, capsys):
    out = tmp_path / "S"
    assert cli_main(["study", *FAST[:-1], "--workers", "1", "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in (out / "units").iterdir()}
    metrics = (out / "metrics.json").read_bytes()
    for bad in (["--workers", "0"], ["--particles", "0", "--methods", "pf"],
                ["--dask-local", "0"], ["--runs", "-1"], ["--seed", "-3"]):
        code = cli_main(["study", *FAST, "--out", str(out), "--overwrite", *bad])
        _one_line_error(capsys, code, 2, "invalid")
        assert {p.name: p.read_bytes() for p in (out / "units").iterdir()} == before
    # a data study into a simulated study's folder is refused, its metrics untouched
    csv = tmp_path / "d.csv"
    csv.write_text("unit,time,value\n" + "".join(
        f"u{u},{t},{0.1 * (u + 1) * t + 0.01 * ((3 * u + 5 * t) % 7)}\n"
        for u in range(4) for t in range(6)))
    code = cli_main(["study", "--data", str(csv), "--threshold", "1", "--out", str(out),
                     "--quiet", "--workers", "1"])
    _one_line_error(capsys, code, 2, "different study configuration")
    assert (out / "metrics.json").read_bytes() == metrics
    # nor into a folder holding other files, nor onto the data file itself
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    code = cli_main(["study", *FAST, "--out", str(other)])
    _one_line_error(capsys, code, 2, "not empty")
    code = cli_main(["study", "--data", str(csv), "--threshold", "1", "--out", str(csv)])
    _one_line_error(capsys, code, 2, "is a file")
    assert (other / "notes.txt").read_text() == "keep me"


def test_generate_checks_existing_runs_against_the_request(tmp_path, capsys):
    out = tmp_path / "runs"
    args = ["generate", "--runs", "2", "--max-engagements", "30", "--quiet", "--out", str(out)]
    assert cli_main(args) == 0
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert cli_main(args) == 0
    said = capsys.readouterr().out
    assert "wrote 0 run(s)" in said and "kept 2 existing run(s) of the same configuration" in said
    code = cli_main([*args[:-2], "--seed", "5", "--out", str(out)])
    _one_line_error(capsys, code, 2, "another configuration", "--overwrite")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == first
    code = cli_main(["generate", "--runs", "-1", "--out", str(out)])
    _one_line_error(capsys, code, 2, "-1 is invalid")
    # a folder of something else (a study's units, notes) is not a runs folder
    study = tmp_path / "units"
    study.mkdir()
    (study / "unit_0000.json").write_text("{}")
    code = cli_main([*args[:-2], "--out", str(study)])
    _one_line_error(capsys, code, 2, "not run files", "unit_0000.json")
    assert sorted(p.name for p in study.iterdir()) == ["unit_0000.json"]


# ----------------------------------------------------------------------------- gates ---
@pytest.fixture(scope="module")
def small_metrics(tmp_path_factory):
    out = tmp_path_factory.mktemp("gates")
    assert cli_main(["study", "--runs", "2", "--profiles", "constant", "--methods", "kf",
                     "--workers", "1", "--quiet", "--out", str(out)]) == 0
    return out / "metrics.json"


@pytest.mark.parametrize("gate, needle", [
    ({"method": "kf", "metric": "rmse", "min": None}, "min = None is invalid"),
    ({"method": "kf", "metric": "rmse", "min": 5, "max": 1}, "min = 5 > max = 1"),
    ({"method": "kf", "metric": "rmse_typo", "max": 1}, "unknown for method"),
    ({"method": "pf", "metric": "rmse", "max": 1}, "did not run"),
    ({"method": "kf", "metric": "rmse"}, "needs min and/or max"),
    ({"compare": ["kf", "rmse", "<<", "kf", "crps"]}, "'compare' must be"),
])
def test_malformed_gates_are_usage_errors_naming_the_file(tmp_path, capsys, small_metrics,
                                                          gate, needle):
    gates = tmp_path / "g.json"
    gates.write_text(json.dumps({"gates": [gate]}))
    code = cli_main(["gate", str(small_metrics), str(gates)])
    _one_line_error(capsys, code, 2, str(gates), needle)


def test_gate_paths_that_are_folders_or_missing(tmp_path, capsys, small_metrics):
    gates = tmp_path / "g.json"
    gates.write_text(json.dumps({"gates": [{"method": "kf", "metric": "rmse", "max": 1e9}]}))
    assert cli_main(["gate", str(small_metrics), str(gates)]) == 0
    capsys.readouterr()
    _one_line_error(capsys, cli_main(["gate", str(tmp_path), str(gates)]), 2, "is a folder")
    _one_line_error(capsys, cli_main(["gate", str(small_metrics), str(tmp_path / "x.json")]),
                    2, "no such gates file")
    (tmp_path / "bad.json").write_text("{not json")
    _one_line_error(capsys, cli_main(["gate", str(tmp_path / "bad.json"), str(gates)]), 2,
                    "not valid JSON")


# ------------------------------------------------------------------- paths and the disk ---
def test_data_paths_that_cannot_be_read(tmp_path, capsys):
    _one_line_error(capsys, cli_main(["study", "--data", str(tmp_path / "none.csv"),
                                      "--threshold", "1"]), 2, "no such file")
    _one_line_error(capsys, cli_main(["study", "--data", str(tmp_path), "--threshold", "1"]),
                    2, "is a folder")
    f = tmp_path / "f"
    f.write_text("x")
    _one_line_error(capsys, cli_main(["study", *FAST, "--out", str(f)]), 2, "is a file")
    _one_line_error(capsys, cli_main(["engagement", "--plot", str(tmp_path)]), 2, "folder")
    _one_line_error(capsys, cli_main(["study", *FAST, "--out", str(f / "sub")]), 2,
                    "is a file, not a folder")


def test_a_full_disk_is_one_line_and_keeps_earlier_results(tmp_path, capsys, monkeypatch):
    out = tmp_path / "S"
    args = ["study", "--runs", "2", "--profiles", "constant", "--methods", "kf", "--quiet",
            "--workers", "1", "--out", str(out)]
    assert cli_main(args) == 0
    units = {p.name: p.read_bytes() for p in (out / "units").iterdir()}
    import wearfilter.util.io as io_mod

    real = io_mod.atomic_write

    def full(path, write):
        if Path(path).name == "metrics.json":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, write)

    monkeypatch.setattr(io_mod, "atomic_write", full)
    code = cli_main([*args[:2], "3", *args[3:]])
    _one_line_error(capsys, code, 1, "No space left on device", "metrics.json")
    assert {p.name: p.read_bytes() for p in (out / "units").iterdir()
            if p.name in units} == units


def test_unreachable_scheduler_is_one_line(capsys):
    pytest.importorskip("distributed")
    t0 = time.time()
    code = cli_main(["study", *FAST, "--scheduler", "tcp://127.0.0.1:9", "--out",
                     "/tmp/wearfilter-never-written"])
    _one_line_error(capsys, code, 1, "cannot reach the Dask scheduler")
    assert time.time() - t0 < 30
    assert not Path("/tmp/wearfilter-never-written/units").exists()


# ------------------------------------------------------------------- odd but valid input ---
def test_an_all_censored_study_reports_missing_metrics(tmp_path):
    rng = np.random.default_rng(2)
    paths = {f"u{i}": (np.arange(8.0), 0.1 * (1 + 0.2 * i) * np.arange(8.0)
                       + 0.01 * rng.standard_normal(8)) for i in range(5)}
    data = DegradationData(paths, threshold=50.0)  # nobody reaches it
    cfg = StudyConfig(source=DataSource(data), methods=("kf", "baseline"),
                      settings={"kf": {"n_samples": 100}, "baseline": {"n_samples": 100}})
    res = run_study(cfg, tmp_path, workers=1, progress=False)
    m = res.metrics["methods"]["kf"]
    assert res.metrics["n_failed_units"] == 0
    assert m["rmse"] is None and m["coverage_90"] is None and m["n_censored_forecasts"] > 0
    assert (tmp_path / "summary.md").read_text().count("| kf |") == 1


def test_a_huge_study_does_not_grow_memory_before_units_finish(tmp_path):
    """--runs 1000000: only a bounded window of units is submitted at a time."""
    out = tmp_path / "big"
    proc = subprocess.Popen([sys.executable, "-m", "wearfilter", "study", "--runs",
                             "1000000", "--profiles", "constant", "--methods", "dxs_stroke",
                             "--workers", "2", "--quiet", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_default_sigint)
    try:
        assert _wait(lambda: len(list((out / "units").glob("unit_*.json"))) >= 4, 180)
        status = Path(f"/proc/{proc.pid}/status").read_text()
        peak_kb = int(next(x for x in status.splitlines() if x.startswith("VmHWM")).split()[1])
        assert peak_kb < 400_000, f"peak resident memory {peak_kb / 1e3:.0f} MB"
    finally:
        os.kill(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143 and "units kept" in err


def test_library_study_interrupt_is_an_exception_not_a_hang(tmp_path):
    """KeyboardInterrupt inside run_study becomes StudyInterrupted with the kept count."""
    script = textwrap.dedent(f"""
        import os, signal, threading, time
        from wearfilter.world import UsageProfile
        from wearfilter.evaluation import ClutchSource, StudyConfig, run_study, StudyInterrupted
        src = ClutchSource(n_runs=6, profiles=(UsageProfile.constant(3500.0),))
        cfg = StudyConfig(source=src, methods=("dxs_stroke",))
        def later():
            while not os.path.exists({str(tmp_path / 'units' / 'unit_0000.json')!r}):
                time.sleep(0.02)
            os.kill(os.getpid(), signal.SIGINT)
        threading.Thread(target=later, daemon=True).start()
        try:
            run_study(cfg, {str(tmp_path)!r}, workers=1, progress=False)
        except StudyInterrupted as exc:
            print("KEPT", exc.kept, exc.total)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       preexec_fn=_default_sigint,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    kept, total = map(int, r.stdout.split()[1:3])
    assert 1 <= kept < total == 6


def test_clutch_source_validation():
    with pytest.raises(TypeError, match="profiles"):
        ClutchSource(profiles=("stepped",))
    assert ClutchSource(profiles=(UsageProfile(),)).n_units == 12
