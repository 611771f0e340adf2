"""Study 07: are the filters' RUL intervals honest in a world they do not know?

Question
    In the exact world (the estimators' own model) and the realistic world (C/C friction
    and wear against temperature, the protective layer, plate spread, a stroke reading with
    thermal growth, a drifting bias, outliers and dropouts, hydraulic scatter and missions
    unknown to the forecaster), how accurate are the filters and how well do their 50 % and
    90 % intervals cover, pooled and per prediction fraction, against DXS on the stroke?

Method
    The built-in study (:func:`~wearfilter.evaluation.run_worlds`): the filters use the
    source's default model, the clutch wear model in the exact world and the robust model
    (:class:`~wearfilter.estimation.ClutchRobustModel`: bias, thermal growth, K(T),
    running-in; noise learned by maximum marginal likelihood on a seeded training fleet of
    other units; the forms averaged by marginal likelihood) in every other world.

Produces (in ``out_dir``)
    the study folders of both worlds (``worlds/<world>/``), ``calibration.csv`` (per method
    and world: RMSE, CRPS, coverage 50/90 pooled with the run-level standard error, and the
    90 % coverage per prediction fraction) and ``calibration.md`` (the same table).

Run: ``python studies/07_calibration.py --runs 48`` (about 20 minutes on two cores).
"""

# %%
from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from wearfilter.evaluation import ClutchSource, StudyConfig, run_worlds
from wearfilter.evaluation.clutch_source import TRAINING_UNITS
from wearfilter.util import atomic_write_text


# %%
def calibration_table(metrics: dict) -> pd.DataFrame:
    """One row per method and world: accuracy, pooled coverage and coverage by fraction."""
    rows = []
    for world, wm in metrics["worlds"].items():
        for method, d in wm["methods"].items():
            row = {"world": world, "method": method, "rmse": d.get("rmse"),
                   "crps": d.get("crps"), "cov50": d.get("coverage_50"),
                   "cov90": d.get("coverage_90"), "cov90_se": d.get("coverage_90_se")}
            for f, v in (d.get("coverage_90_by_fraction") or {}).items():
                row[f"cov90@{float(f):.1f}"] = v
            rows.append(row)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The table as Markdown (numbers to 3 significant digits)."""
    def cell(v):
        return "-" if v is None or (isinstance(v, float) and v != v) else (
            f"{v:.3g}" if isinstance(v, float) else str(v))
    lines = ["| " + " | ".join(table.columns) + " |",
             "|" + "|".join("---" for _ in table.columns) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |"
              for row in table.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def main(n_runs: int = 12, seed: int = 2024, worlds=("exact", "realistic"),
         methods=("dxs_stroke", "kf", "ukf", "pf"), n_particles: int = 2000,
         training_units: int = TRAINING_UNITS, workers: int = 1,
         out_dir: str | Path = "study_outputs/07_calibration") -> pd.DataFrame:
    out = Path(out_dir)
    filt = {"training_units": int(training_units)}
    settings = {m: ({**filt, "n_particles": int(n_particles)} if m == "pf" else dict(filt))
                for m in methods if m in ("kf", "ekf", "ukf", "pf")}
    config = StudyConfig(source=ClutchSource(n_runs=int(n_runs)), methods=tuple(methods),
                         seed=int(seed), settings=settings)
    metrics = run_worlds(config, worlds, out, overwrite=True, workers=int(workers),
                         progress=False)
    table = calibration_table(metrics)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "calibration.csv", table.to_csv(index=False))
    atomic_write_text(out / "calibration.md", markdown(table))
    print(table.to_string(index=False))
    return table


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default="study_outputs/07_calibration")
    a = ap.parse_args()
    main(a.runs, a.seed, n_particles=a.particles, workers=a.workers, out_dir=a.out)
