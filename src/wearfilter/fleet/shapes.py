"""The fleet-wide shape of a path model's transform, by profile likelihood.

Overview
--------
Every path model but ``linear`` has a shape common to the fleet: the offset :math:`\\varphi`
of ``exponential``, the power :math:`\\lambda` (and, for paths that start at or below 0, the
offset :math:`c`) of ``power``, the asymptote :math:`D` of ``saturating``.  It is chosen by
the pooled Box-Cox profile likelihood of the training units (per-unit straight lines in the
transformed value, with the Jacobian :math:`\\sum \\log h'(y)`), on a grid and then refined
(:func:`profile_shape`).  Each evaluation is O(readings); a fleet of more than
:data:`SHAPE_UNITS` units is profiled on that many units evenly spread through it (a
single fleet-level number does not need twenty thousand units), so the cost stays bounded.

The recommended import is::

    from wearfilter.fleet.shapes import profile_shape
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from wearfilter.fleet.stack import Stack
from wearfilter.fleet.transforms import Transform

__all__ = ["profile_shape", "profile_negll", "SHAPE_UNITS", "subsample"]

#: Largest number of units the shape (and the covariate coefficients) are profiled on.
SHAPE_UNITS = 400


def subsample(s: Stack, n_max: int = SHAPE_UNITS) -> Stack:
    """At most ``n_max`` units of ``s``, evenly spread (deterministic)."""
    if s.n_units <= n_max:
        return s
    mask = np.zeros(s.n_units, dtype=bool)
    mask[np.unique(np.linspace(0, s.n_units - 1, n_max).round().astype(int))] = True
    return s.select(mask)


def _ols_rss(s: Stack, z: np.ndarray) -> float:
    n = s.counts.astype(float)
    U = n.size
    tm = np.bincount(s.uid, s.t, U) / n
    zm = np.bincount(s.uid, z, U) / n
    tc = s.t - tm[s.uid]
    zc = z - zm[s.uid]
    stt = np.bincount(s.uid, tc * tc, U)
    stz = np.bincount(s.uid, tc * zc, U)
    szz = np.bincount(s.uid, zc * zc, U)
    with np.errstate(divide="ignore", invalid="ignore"):
        rss = szz - np.where(stt > 0, stz * stz / stt, 0.0)
    return float(np.sum(np.maximum(rss, 0.0)))


def profile_negll(tr: Transform, s: Stack) -> float:
    """Concentrated negative log-likelihood (Box-Cox form) of a transform, pooled over units."""
    if not tr.valid(s.y).all():
        return np.inf
    z = tr.forward(s.y)
    rss = _ols_rss(s, z)
    n = s.y.size
    if not np.isfinite(rss) or rss <= 0:
        return np.inf
    # -l(shape) = N/2 log(RSS/N) - sum log h'(y)   (constants dropped)
    return 0.5 * n * math.log(rss / n) - tr.log_jacobian(s.y)


def _parametrisation(kind: str, s: Stack, threshold: float | None):
    """(grid of search parameters, parameter -> Transform) for a transform kind."""
    ymin, ymax = float(s.y.min()), float(s.y.max())
    span = float(np.ptp(s.y)) or max(abs(ymin), 1.0)
    logg = np.linspace(-2.0 * math.log(10), 2.0 * math.log(10), 41)  # g in [1e-2, 1e2]
    if kind == "log":
        return logg[:, None], lambda p: Transform("log", ymin - span * math.exp(p[0]))
    if kind == "saturating":
        top = ymax if threshold is None else max(ymax, float(threshold))
        return logg[:, None], lambda p: Transform("saturating", top + span * math.exp(p[0]))
    lam = np.linspace(-6.0, 6.0, 61)
    if ymin > 0:
        return lam[:, None], lambda p: Transform("boxcox", float(p[0]))
    # values at or below 0 (a path from the origin): shifted power, offset c < min(y)
    logc = np.linspace(-2.0 * math.log(10), math.log(10), 13)
    grid = np.array([(a, b) for a in lam for b in logc])
    return grid, lambda p: Transform("boxcox", float(p[0]), ymin - span * math.exp(p[1]))


def profile_shape(kind: str, s: Stack, threshold: float | None = None
                  ) -> tuple[Transform, bool]:
    """The transform of ``kind`` maximising the pooled profile likelihood of ``s``.

    Parameters
    ----------
    kind : {"log", "boxcox", "saturating"}
        Transform kind (see :class:`~wearfilter.fleet.Transform`).
    s : Stack
        Training readings (times on the model's time axis).
    threshold : float, optional
        Failure level [value unit]: the asymptote of ``saturating`` is kept above it (and
        above every reading), so the threshold stays reachable.

    Returns
    -------
    (Transform, bool)
        The transform and whether the search ended at a bound of its grid.
    """
    s = subsample(s)
    grid, make = _parametrisation(kind, s, threshold)

    def f(p) -> float:
        return profile_negll(make(p), s)

    vals = np.array([f(p) for p in grid])
    if not np.isfinite(vals).any():
        raise ValueError(f"no shape of the {kind!r} transform gives a finite likelihood")
    i = int(np.nanargmin(vals))
    p0 = grid[i]
    if grid.shape[1] == 1:
        g = grid[:, 0]
        lo, hi = g[max(i - 1, 0)], g[min(i + 1, g.size - 1)]
        res = scipy.optimize.minimize_scalar(lambda p: f([p]), bounds=(lo, hi),
                                             method="bounded", options={"xatol": 1e-6})
        p = np.array([res.x]) if res.fun <= vals[i] else p0
    else:
        res = scipy.optimize.minimize(f, p0, method="Nelder-Mead",
                                      bounds=list(zip(grid.min(0), grid.max(0), strict=True)),
                                      options={"xatol": 1e-5, "fatol": 1e-8})
        p = res.x if res.fun <= vals[i] else p0
    at_bound = bool(np.any(np.isclose(p0, grid.min(0)) | np.isclose(p0, grid.max(0))))
    return make(p), at_bound
