"""Benchmark: the real-data study's cost against the size of the CSV (issue 14).

Makes two synthetic CSVs of the user-data layout (``unit,time,value``; power-law crack-like
paths with random rates, irregular inspection times and measurement noise):

* 60 units x 100 readings: load, fleet fit (the cross-fitted :class:`FoldPlan`) and the
  study with **every** data method (kf, pf, baseline, similarity, mixed_effects);
* 20,000 units x 120 readings (about 50 MB): load and fleet fit, then the study with the
  Kalman filter and the baselines (pf left out), in memory by default (``--to-disk``: into a
  study folder, whose runner writes and fsyncs one record file per unit in the parent
  process, which then bounds the throughput).

and prints, per stage, seconds and peak memory (``resource.getrusage`` max RSS of this
process and of the worker processes), with the targets of the issue (60 x 100 under 30 s;
20,000 x 120: load + fit under 60 s, study under 600 s, under 2 GB).

Run: ``python benchmarks/bench_data.py`` (``--small-only`` for the 60 x 100 case;
``--samples`` RUL samples per forecast, default 2000 small / 500 large; ``--units N``
forecasts only the first N units of the large fleet, every one of them still trained on
all 20,000, and extrapolates the study time to the 20,000 units: a cheap measurement of
the per-unit cost).  Besides wall seconds it prints the CPU seconds per unit of the worker
processes, which do not depend on what else the machine runs.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from wearfilter.evaluation import DataSource, StudyConfig, run_study
from wearfilter.fleet import load_degradation_csv


def make_csv(path: Path, n_units: int, n_readings: int, seed: int = 0) -> float:
    """Write a synthetic fleet; returns the failure threshold used."""
    rng = np.random.default_rng(seed)
    lam = -1.5  # Box-Cox power of a Paris-type path
    z0 = (0.9**lam - 1) / lam
    rate = rng.lognormal(np.log(2.0), 0.25, n_units)
    t = np.cumsum(rng.uniform(0.5, 1.5, (n_units, n_readings)), axis=1) * 0.001
    t -= t[:, :1]
    z = z0 + rate[:, None] * t
    y = (1 + lam * z).clip(1e-9) ** (1 / lam) + 0.003 * rng.standard_normal(t.shape)
    with open(path, "w") as f:
        f.write("unit,time,value\n")
        units = np.repeat(np.arange(n_units), n_readings)
        np.savetxt(f, np.column_stack([units, t.ravel(), y.ravel()]),
                   fmt=("%d", "%.6g", "%.6g"), delimiter=",")
    return float(np.quantile(y[:, -1], 0.5))


def _rss_mb(who=resource.RUSAGE_SELF) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0


def _cpu_s(who) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def run_case(n_units: int, n_readings: int, methods, workers: int, samples: int,
             to_disk: bool = True, held_out: int | None = None) -> dict:
    with tempfile.TemporaryDirectory() as d:
        csv = Path(d) / f"fleet_{n_units}x{n_readings}.csv"
        thr = make_csv(csv, n_units, n_readings)
        size = os.path.getsize(csv) / 1e6
        t0 = time.perf_counter()
        data = load_degradation_csv(csv, threshold=thr)
        t1 = time.perf_counter()
        units = None if held_out is None else tuple(data.units[:held_out])
        src = DataSource(data, model="power", units=units)
        t2 = time.perf_counter()
        cpu0 = _cpu_s(resource.RUSAGE_CHILDREN) + (_cpu_s(resource.RUSAGE_SELF)
                                                   if workers == 1 else 0.0)
        settings = {m: {"n_samples": samples} for m in methods}
        cfg = StudyConfig(source=src, methods=tuple(methods), seed=0, settings=settings,
                          fractions=(0.3, 0.5, 0.7, 0.9))
        res = run_study(cfg, Path(d) / "study" if to_disk else None, workers=workers,
                        progress=True, report=False)
        t3 = time.perf_counter()
        cpu = (_cpu_s(resource.RUSAGE_CHILDREN) + (_cpu_s(resource.RUSAGE_SELF)
                                                   if workers == 1 else 0.0) - cpu0)
    n_fc = src.n_units
    return {"units": n_units, "readings": n_readings, "MB": size, "load_s": t1 - t0,
            "fit_s": t2 - t1, "study_s": (t3 - t2) * n_units / n_fc, "total_s": t3 - t0,
            "forecast_units": n_fc, "measured_study_s": t3 - t2,
            "cpu_ms_per_unit": 1e3 * cpu / n_fc,
            "rss_self_MB": _rss_mb(), "rss_workers_MB": _rss_mb(resource.RUSAGE_CHILDREN),
            "crps_kf": res.metrics["methods"]["kf"]["crps"]}


def main(small_only: bool = False, workers: int = 2, samples: int | None = None,
         to_disk: bool = False, units: int | None = None) -> None:
    all_methods = ("kf", "pf", "baseline", "similarity", "mixed_effects")
    run_case(12, 20, all_methods, 1, 100)  # compile the jitted loops before timing
    rows = [run_case(60, 100, all_methods, workers, samples or 2000)]
    if not small_only:
        rows.append(run_case(20_000, 120, ("kf", "baseline", "similarity", "mixed_effects"),
                             workers, samples or 500, to_disk=to_disk, held_out=units))
    print(f"\n{'case':>14} {'MB':>6} {'load s':>8} {'fit s':>7} {'study s':>8} "
          f"{'forecast':>8} {'CPU ms/unit':>11} {'RSS MB':>7} {'workers MB':>10}")
    for r in rows:
        print(f"{r['units']:>7} x {r['readings']:<4} {r['MB']:6.1f} {r['load_s']:8.2f} "
              f"{r['fit_s']:7.2f} {r['study_s']:8.1f} {r['forecast_units']:8d} "
              f"{r['cpu_ms_per_unit']:11.1f} {r['rss_self_MB']:7.0f} "
              f"{r['rss_workers_MB']:10.0f}")
    print("(study s: extrapolated to every unit when fewer were forecast; CPU ms/unit: the "
          "worker processes' CPU time per forecast unit, all methods)")
    s = rows[0]
    print(f"60 x 100, every method: {s['total_s']:.1f} s (target < 30 s: "
          f"{'met' if s['total_s'] < 30 else 'NOT met'})")
    if len(rows) > 1:
        b = rows[1]
        part = ("" if b["forecast_units"] == b["units"] else
                f" (extrapolated from {b['forecast_units']} units in "
                f"{b['measured_study_s']:.1f} s)")
        print(f"20,000 x 120: load + fit {b['load_s'] + b['fit_s']:.1f} s (target < 60 s: "
              f"{'met' if b['load_s'] + b['fit_s'] < 60 else 'NOT met'}); study "
              f"{b['study_s']:.0f} s (target < 600 s: "
              f"{'met' if b['study_s'] < 600 else 'NOT met'}){part}; peak RSS "
              f"{max(b['rss_self_MB'], b['rss_workers_MB']):.0f} MB per process (target "
              "< 2048 MB)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--small-only", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--samples", type=int, default=None)
    ap.add_argument("--to-disk", action="store_true",
                    help="large study into a folder (one fsync'd record file per unit, the "
                    "resumable layout of the CLI) instead of in memory")
    ap.add_argument("--units", type=int, default=None,
                    help="forecast only the first N units of the 20,000 (each trained on all "
                    "the others) and extrapolate the study time")
    a = ap.parse_args()
    if a.units is not None and not 1 <= a.units <= 20_000:
        ap.error(f"--units = {a.units} is invalid: expected 1 to 20000 units")
    main(a.small_only, a.workers, a.samples, a.to_disk, a.units)
