"""Study 06: RUL forecasts on measured degradation data with fleet priors (leave-one-unit-out).

Question
    On three published degradation data sets that no simulator produced, how well do
    wearfilter's filters forecast the remaining useful life of a unit from its first readings
    when everything they know comes from the *other* units of the fleet, and do they beat the
    baselines a reliability engineer would use -- the Bayesian random-coefficient model of
    Gebraeel et al. (2005), a similarity-based (trajectory-matching) RUL and a maximum-
    likelihood mixed-effects model with Bayesian updating (Lu & Meeker 1993)?  Which path
    model does the data choose (``model="auto"``)?

Data (read from ``../shared/data/real/`` or ``$WEARFILTER_REAL_DATA``; GPL-3.0, not copied)
    * Alloy-A fatigue cracks (Lu & Meeker 1993), failure at 1.6 in: 21 units, 12 fail;
    * GaAs lasers at 80 deg C (Meeker & Escobar 1998), failure at 10 % current increase:
      15 units, 3 fail;
    * sliding metal wear with the applied load (10, 50, 100 g) as a covariate
      (``metal_wear_load.csv``), at a threshold of **20 microns** chosen here (none reaches
      the SMRD example's 50 microns; at 20 microns 6 of 12 units fail).

Methods (per held-out unit, at 30, 50, 70 and 90 % of its failure time, or of its last
reading for censored units; :func:`wearfilter.evaluation.run_study` on a
:class:`~wearfilter.evaluation.DataSource` with ``model="auto"``)
    ``kf``            Kalman filter on the transformed measurements (level + rate, random-walk
                      noise fitted by type-II ML on the training units);
    ``ukf/pf``        the same dynamics measured in the original unit (nonlinear; the PF
                      draws the level noise from its posterior at each reading,
                      :class:`~wearfilter.estimation.jumps.JumpParticleFilter`);
    ``baseline``      conjugate random-coefficient update (Gebraeel), first-passage RUL;
    ``similarity``    trajectory matching against the other units' fitted paths;
    ``mixed_effects`` ML random-coefficient fit, Bayesian update, first-passage RUL.

Produces (in ``out_dir``)
    ``model_fits.csv``                 per data set and model: shape, residual sd, profile
                                       log-likelihood (comparable within a data set);
    ``<dataset>_<model>/``             the study folder of each configuration
                                       (``forecasts.csv``, ``metrics.json``, ``summary.md``,
                                       ``figures/``);
    ``summary.md``, ``metrics.json``   all metric tables together, with the model chosen by
                                       ``auto`` and the leave-one-unit-out scores of the others.

Run: ``python studies/06_real_data.py`` (a few minutes on 2 cores).
"""

# %%
from __future__ import annotations

import argparse
import math
import os
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from wearfilter.evaluation import DataSource, StudyConfig, run_study
from wearfilter.fleet import FleetWarning, fit_fleet_prior, load_degradation_csv
from wearfilter.fleet import real_data_dir as _find_real_data
from wearfilter.util import atomic_write_json, atomic_write_text

ALL = ("kf", "ukf", "pf", "baseline", "similarity", "mixed_effects")
#: (name, file, threshold [value unit], model, covariates, covariate forms, methods)
CONFIGS = (
    ("alloy_a_crack", "alloy_a_crack.csv", 1.6, "auto", (), (), ALL),
    ("gaas_laser", "gaas_laser.csv", 10.0, "auto", (), (), ALL),
    ("metal_wear", "metal_wear_load.csv", 20.0, "auto", ("weight_g",), ("linear",), ALL),
    ("alloy_a_crack", "alloy_a_crack.csv", 1.6, "linear", (), (), ("kf", "pf", "baseline")),
    ("metal_wear", "metal_wear.csv", 20.0, "auto", (), (), ("kf", "pf", "baseline")),
)
TABLE = ["n_failed_forecasts", "n_censored_forecasts", "rmse", "bias", "ra",
         "alpha_lambda_pass_rate", "coverage_50", "coverage_90", "width_90", "crps"]


def real_data_dir(data_dir: str | os.PathLike | None = None) -> Path | None:
    """The folder of the published data sets, or None if it is absent."""
    return _find_real_data(data_dir)


def model_fits(data, name: str) -> list[dict]:
    """Full-fleet fit of every model: shape, residual sd and the Box-Cox profile likelihood."""
    rows = []
    for model in ("linear", "exponential", "power", "saturating"):
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", FleetWarning)
                p = fit_fleet_prior(data, model=model)
        except ValueError as exc:
            rows.append({"dataset": name, "model": model, "note": str(exc)[:120]})
            continue
        n = int(p.unit_params["n"].sum())
        s2 = float(p.unit_params["rss"].sum()) / n
        y = np.concatenate([v for _, _, v in data])
        # profile log-likelihood of the values: N(z; fit, s2) plus the Jacobian sum log h'(y)
        ll = -0.5 * n * (math.log(2 * math.pi * s2) + 1.0) + p.transform.log_jacobian(y)
        rows.append({
            "dataset": name, "model": model, "shape": p.transform.shape,
            "transform": p.transform.describe(), "residual_sd_value": p.measurement_std,
            "residual_sd_z": p.noise_std, "profile_loglik": ll,
            "shape_at_bound": p.shape_at_bound,
            "note": "; ".join(str(w.message)[:80] for w in caught),
        })
    return rows


# %%
def main(
    seed: int = 0,
    out_dir: str | os.PathLike = "study_outputs/06_real_data",
    n_particles: int = 2000,
    n_samples: int = 2000,
    prediction_fractions=(0.3, 0.5, 0.7, 0.9),
    configs=CONFIGS,
    data_dir: str | os.PathLike | None = None,
    workers: int | None = None,
) -> dict | None:
    """Run every configuration, print the metric tables and write the reports.

    Returns ``{"<dataset>_<model>": summary}``, or None (with a message) if the data folder
    is absent.
    """
    src = real_data_dir(data_dir)
    if src is None:
        print("study 06: real degradation data not found (../shared/data/real or "
              "WEARFILTER_REAL_DATA); skipping")
        return None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fits, summaries, md = [], {}, ["# Study 06: real-data RUL forecasts with fleet priors", ""]
    seen = set()
    for name, fname, thr, model, covs, forms, methods in configs:
        data = load_degradation_csv(src / fname, threshold=thr, covariates=covs)
        if name not in seen:
            seen.add(name)
            fits += model_fits(data, name)
        t0 = time.perf_counter()
        settings = {m: {"n_samples": n_samples, **({"n_particles": n_particles}
                                                    if m == "pf" else {})} for m in methods}
        key = f"{name}_{model}" + ("_" + "_".join(covs) if covs else "")
        source = DataSource(data, model=model, name=name, covariates=covs,
                            covariate_forms=forms or None)
        cfg = StudyConfig(source=source, methods=methods,
                          fractions=tuple(prediction_fractions), settings=settings, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FleetWarning)  # shape bounds: reported in fits
            res = run_study(cfg, out / key, workers=workers, progress=False, overwrite=True)
        summ = res.metrics
        summaries[key] = summ
        tab = pd.DataFrame(summ["methods"]).T[TABLE]
        print(f"\n== {source.describe()}; {time.perf_counter() - t0:.1f} s")
        with pd.option_context("display.width", 200, "display.precision", 4):
            print(tab.to_string())
        md += [f"## {key} (threshold {thr:g})", "", source.describe(), "",
               (out / key / "summary.md").read_text().split("\n", 2)[2], ""]
    ft = pd.DataFrame(fits)
    atomic_write_text(out / "model_fits.csv", ft.to_csv(index=False))
    print("\n== model fits on the whole fleet (profile log-likelihood comparable within a "
          "data set)")
    with pd.option_context("display.width", 200, "display.max_colwidth", 70):
        print(ft.drop(columns=["transform"], errors="ignore").to_string(index=False))
    atomic_write_json(out / "metrics.json", summaries)
    atomic_write_text(out / "summary.md", "\n".join(md))
    print(f"\nreports written to {out}")
    return summaries


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="study_outputs/06_real_data")
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--samples", type=int, default=2000)
    args = ap.parse_args()
    main(seed=args.seed, out_dir=args.out, n_particles=args.particles, n_samples=args.samples)
