"""The backtest of the clutch usage projection on a training fleet.

Overview
--------
At each prediction point of each training unit (other units, run to their end) the run's
actual future schedule is projected through the conditions table from the wear then
(:func:`backtest_points`, once); the projection is corrected by the calibration of that
unit's history (:meth:`~wearfilter.evaluation.clutch_source.ClutchCase.projection_calibration`,
with a temperature ``slope``), and the log of the measured over the projected summed
load-distance of the rest of the life is the point's error (:func:`_backtest_errors`).
The errors give the fleet's temperature slope of the projection (:func:`ratio_slope`) and
the learned error of the projection (:func:`projection_error`, a
:class:`~wearfilter.evaluation.projection.ProjectionError`).

The recommended import is::

    from wearfilter.evaluation.clutch_backtest import backtest_points, ratio_slope
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from wearfilter.evaluation.projection import ProjectionError, fit_projection_error

__all__ = ["T_SLOPE_REF", "PROJECTION_FRACTIONS", "slope_factor", "ratio_slope",
           "backtest_points", "projection_error"]

#: reference plate temperature [K] of the projection's temperature slope
T_SLOPE_REF = 293.15


def slope_factor(slope: float, start_temp) -> np.ndarray | float:
    """``exp(slope (T_s - T_SLOPE_REF))`` [-]: the projection's load-distance factor of
    engagements starting at the table's plate temperatures ``start_temp`` [K] (1 at
    ``slope = 0``)."""
    if not slope:
        return 1.0
    return np.exp(slope * (np.asarray(start_temp, dtype=float) - T_SLOPE_REF))


def ratio_slope(points, bound: float = 0.02) -> float:
    """The training fleet's temperature slope [1/K] of the projection's load-distance (see
    :meth:`ClutchCase.projection_calibration`): the one whose backtest projections of the
    fleet's future load-distance (the errors of :func:`_backtest_errors` at the
    :func:`backtest_points`, the run's actual future schedule projected from each
    prediction point) have the least mean squared log error, within ``[-bound, bound]``.
    Chosen on what the forecasts need, the summed load-distance of a future of hundreds of
    engagements, not on the per-engagement scatter: within a day the plate's start
    temperature follows the idle times, over a life the season, and the friction answers
    the two differently."""
    from scipy.optimize import minimize_scalar

    if not points:
        return 0.0

    def mse(b):
        return float(np.mean(np.square(_backtest_errors(points, float(b))[1])))

    res = minimize_scalar(mse, bounds=(-bound, bound), method="bounded",
                          options={"xatol": 1e-5})
    return float(res.x) if mse(res.x) < mse(0.0) else 0.0


#: the prediction points (fractions of life) of the projection backtest on the training fleet
PROJECTION_FRACTIONS = (0.2, 0.4, 0.6, 0.8, 0.9)


def projection_error(points, slope: float = 0.0) -> ProjectionError:
    """The :class:`ProjectionError` of the calibrated projection on a training fleet, fitted
    to the errors of :func:`_backtest_errors` at the :func:`backtest_points` (with the
    temperature ``slope`` [1/K]).  The forecasts draw one log-normal factor of ``sd(k)``
    per usage scenario, so the table's own error enters the RUL distribution."""
    return fit_projection_error(*_backtest_errors(points, slope))


def backtest_points(cases, models) -> list[tuple]:
    """The projection backtest's points on a training fleet: at each prediction point ``k``
    of each case (10 or more engagements before its end), the run's actual future schedule
    projected through the conditions table from the wear then; per point ``(log k, unit,
    case, model, k, start_temp, wl_p, wl)``: the table's start temperatures [K] and
    projected load-distances [N m] of the future engagements and the measured summed
    load-distance of the rest of the life [N m].  Projected once, whatever the slope."""
    points = []
    for u, (case, model) in enumerate(zip(cases, models)):
        e = case.run.engagements
        life = int(case.life)
        for k in case.steps:
            if life - k < 10:
                continue
            fut = e.iloc[k:life]
            sched = pd.DataFrame({"rpm": fut["rpm_cmd"].to_numpy(float),
                                  "idle_time": fut["idle_time"].to_numpy(float),
                                  "ambient_temp": fut["ambient_temp"].to_numpy(float)})
            seen = model.measurements[:k, 0]
            seen = seen[np.isfinite(seen)][-20:]  # the last readings (dropouts skipped)
            wear = max(float(np.median(seen)), 0.0) if seen.size else 0.0
            proj = model.table.project(sched, start_temp=float(fut["start_temp"].iloc[0]),
                                       wear=wear, wear_coefficient=float(model.K_prior[0]),
                                       hardness=model.hardness)
            uu = model.inputs.iloc[k:life]
            points.append((math.log(k), u, case, model, int(k),
                           proj["start_temp"].to_numpy(float),
                           (proj["normal_load"] * proj["sliding_distance"]).to_numpy(float),
                           float(np.sum(uu["load"] * uu["sliding_distance"]))))
    return points


def _backtest_errors(points, slope: float = 0.0):
    """``(log k, error, unit)`` of the projection backtest: at each of the
    :func:`backtest_points` the projection corrected by
    :meth:`ClutchCase.projection_calibration` of its history (with ``slope``), and the log
    of the measured over the projected summed ``W L`` of the rest of the life the error."""
    log_k, errs, unit = [], [], []
    for lk, u, case, model, k, st, wl_p, wl in points:
        ratio, _, _ = case.projection_calibration(model, k, slope)
        log_k.append(lk)
        errs.append(math.log(wl / (ratio * float(np.sum(slope_factor(slope, st) * wl_p)))))
        unit.append(u)
    return log_k, errs, unit
