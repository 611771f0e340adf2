"""Filter-based remaining-useful-life forecasts: belief samples propagated to the threshold.

Overview
--------
:func:`forecast_rul` draws samples of the current belief of any filter (particles, draws
from a Gaussian belief, or its sigma points), propagates them through the model's stochastic
process under a planned future usage and records the step at which each path first reaches
the failure threshold; the result is a :class:`~wearfilter.prognostics.RULDistribution`.
Paths that have not crossed within ``horizon`` steps are censored.

The propagation is vectorised over paths *and* steps: models that advance a block of steps
in one call (:meth:`StateSpaceModel.propagate`, e.g. the clutch model's Monte Carlo Archard
process) are called once per block.  The first block has ``block`` steps; each later one
reaches the median crossing predicted for the paths still below the threshold (each path
extrapolated at its own pace over the last block), so about half of the remaining paths
cross in every block, the horizon searched at most doubles per block, and the steps
propagated past a path's crossing stay few.

RUL is counted in steps (engagements for the clutch): a path crossing the threshold at the
``k``-th future step has RUL ``k``, matching the truth of a run
(``end_of_life - engagements so far``).  With ``interpolate=True`` the crossing is located
linearly within the step (continuous-time degradation such as crack growth), and with
``time_step`` the RUL is converted to time.

The future usage (:func:`future_inputs`, :class:`UsageScenarios`) and the conversion to
operating time (:func:`remaining_time`) live in :mod:`wearfilter.prognostics.usage` and are
re-exported here; the DXS forecaster of the paper is :mod:`wearfilter.prognostics.dxs`.

The recommended import is::

    from wearfilter.prognostics import forecast_rul
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wearfilter.estimation import GaussianBelief, ParticleBelief
from wearfilter.prognostics.rul import RULDistribution
from wearfilter.prognostics.usage import (
    RemainingTime,
    UsageScenarios,
    _TableRows,
    future_inputs,
    remaining_time,
)
from wearfilter.util import (
    RNGLike,
    as_generator,
    check_choice,
    check_finite,
    check_int,
    check_positive,
)

__all__ = [
    "forecast_rul",
    "remaining_time",
    "RemainingTime",
    "UsageScenarios",
    "future_inputs",
]


def _belief_samples(belief, n: int, method: str, rng) -> tuple[np.ndarray, np.ndarray | None]:
    """(samples (n, d), weights or None) of a belief for the chosen method."""
    if method == "unscented":
        if isinstance(belief, ParticleBelief):
            belief = GaussianBelief(belief.mean, belief.cov, belief.state_names)
        if not isinstance(belief, GaussianBelief):
            raise TypeError("method='unscented' needs a Gaussian or particle belief")
        sp = belief.sigma_points()
        return np.asarray(sp.points, dtype=float), np.asarray(sp.wm, dtype=float)
    if not hasattr(belief, "sample"):
        raise TypeError(f"belief of type {type(belief).__name__} cannot produce samples")
    return np.asarray(belief.sample(n, rng=rng), dtype=float), None


def _propagate(model, x, us, rng):
    prop = getattr(model, "propagate", None)
    if prop is not None:
        return np.asarray(prop(x, us, rng=rng), dtype=float)
    xs = np.empty((len(us),) + x.shape)
    cur = x
    for i, u in enumerate(us):  # loop over time steps, vectorised over samples
        cur = np.asarray(model.transition(cur, u, rng=rng), dtype=float)
        xs[i] = cur
    return xs


#: entries (steps x paths x states) of one block at most: 2**22 floats, 32 MB
_BLOCK_ENTRIES = 1 << 22


def forecast_rul(
    belief,
    model,
    future_usage=None,
    *,
    threshold: float | None = None,
    n_samples: int = 2000,
    horizon: int = 10_000,
    rng: RNGLike = None,
    method: str = "sample",
    interpolate: bool = False,
    time_step: float | None = None,
    block: int = 64,
    chunk: int = 8192,
    return_paths: int = 0,
):
    """RUL distribution by propagating belief samples through the process model.

    Parameters
    ----------
    belief : GaussianBelief, ParticleBelief or any object with ``sample(n, rng=)``
        The current state belief (e.g. ``filter.belief``).
    model : StateSpaceModel
        Provides the stochastic ``transition`` (or ``propagate``) and the threshold state.
    future_usage : see :func:`future_inputs`, or :class:`UsageScenarios`
        Planned usage: inputs of the future steps (or several equally likely futures).
    threshold : float, optional
        Failure level of the threshold state [unit of that state] (default:
        ``model.threshold``).
    n_samples : int
        Number of paths (ignored for ``method="unscented"``: 2d + 1 sigma points).
    horizon : int
        Maximum number of future steps [steps]; paths that have not crossed are censored.
    rng : Generator, int or None
        Random source.
    method : {"sample", "unscented"}
        ``sample``: draw ``n_samples`` states from the belief (resampling particles);
        ``unscented``: propagate the sigma points of the belief's Gaussian approximation,
        each with its own stochastic path, and weight their crossing steps with the
        unscented mean weights (a cheap 2d + 1 path forecast; negative weights are clipped).
    interpolate : bool
        Locate the crossing linearly within the step (fractional RUL).
    time_step : float, optional
        Multiply RUL (and horizon) by this step length to express them in time.
    block : int
        Steps of the first vectorised call [steps] (fewer if the block cap below requires).
        Every later block reaches the median crossing predicted for the paths still below
        the threshold (each extrapolated linearly at its pace over the last block), with at
        least ``max(1, block // 4)`` steps, at most as many steps as already done (the
        searched horizon at most doubles per block) and at most 2**22 entries (steps x paths
        x states).
    chunk : int
        Paths propagated together (fewer, larger chunks mean fewer model calls; the block
        cap bounds the memory; results do not depend on it except through the order of
        random draws).
    return_paths : int
        Also return the threshold state of the first ``k = min(return_paths, paths)`` sample
        paths, shape (steps, k): row ``i`` is the state after ``i + 1`` future steps, the
        last value of a column is its crossing step (or the horizon, if censored) and NaN
        follows; there are as many rows as the longest of these paths.

    Returns
    -------
    RULDistribution, or (RULDistribution, paths) when ``return_paths`` > 0.

    Notes
    -----
    The RUL of a path is the first step ``k`` (1-based) at which the threshold state is
    ``>= threshold``, 0 if it is there already.  A model whose threshold state never
    decreases along a path may say so with ``monotone_threshold_state = True``: a block is
    then searched for crossings only where a path ends it above the threshold (the same
    result, found faster).  The law of the result does not depend on
    ``block`` or ``chunk`` for a Markov process model (one whose next state depends only on
    the current state, the step's inputs and fresh random draws); they only change which
    random numbers go to which path.
    """
    check_choice("method", method, ("sample", "unscented"))
    n = check_int("n_samples", n_samples, 1)
    H = check_int("horizon", horizon, 1)
    block = check_int("block", block, 1)
    chunk = check_int("chunk", chunk, 1)
    n_keep = check_int("return_paths", return_paths, 0)
    g = as_generator(rng)
    i_thr, thr = _threshold(model, threshold)
    x0, w = _belief_samples(belief, n, method, g)
    m = x0.shape[0]
    x_mean = x0.mean(axis=0) if w is None else w @ x0
    if isinstance(future_usage, UsageScenarios):
        scen = [future_inputs(model, sc, H, x_mean) for sc in future_usage.scenarios]
    else:
        scen = [future_inputs(model, future_usage, H, x_mean)]
    run = _Run(model, x0, i_thr, thr, H, interpolate, g, block, _PathStore(min(n_keep, m)))
    # paths are split evenly over the usage scenarios (path j follows scenario j mod S)
    for si in range(len(scen)):
        grp = np.arange(si, m, len(scen))
        for c0 in range(0, grp.size, chunk):  # chunks keep (steps x samples) arrays small
            run.crossings(grp[c0:c0 + chunk], scen[si])
    scale = 1.0 if time_step is None else check_positive("time_step", time_step)
    if w is not None:
        w = np.clip(w, 0.0, None)
        w = w / w.sum()
    dist = RULDistribution.from_samples(run.rul * scale, censored=~run.crossed,
                                        horizon=H * scale, weights=w)
    return (dist, run.paths.array()) if n_keep else dist


def _threshold(model, threshold) -> tuple[int, float]:
    """(index of the threshold state, failure level)."""
    own = getattr(model, "threshold", None)
    if threshold is None:
        if own is None:
            raise ValueError("threshold is None and the model defines no failure threshold")
        return int(own[0]), float(own[1])
    return (int(own[0]) if own else 0), check_finite("threshold", threshold)


class _Run:
    """The crossing search of one forecast: RUL and crossing flag of every path."""

    def __init__(self, model, x0, i_thr, thr, H, interpolate, g, block, paths) -> None:
        self.model, self.x0, self.i, self.thr, self.H = model, x0, i_thr, thr, H
        self.interpolate, self.g, self.block, self.paths = interpolate, g, block, paths
        self.crossed = x0[:, i_thr] >= thr
        self.rul = np.where(self.crossed, 0.0, float(H))
        self.monotone = bool(getattr(model, "monotone_threshold_state", False))

    def crossings(self, part: np.ndarray, inputs) -> None:
        """Propagate the paths ``part`` in blocks until each has crossed (or the horizon)."""
        alive = part[~self.crossed[part]]  # paths still below the threshold
        x = self.x0[alive]
        k0, b = 0, max(1, min(self.block, _BLOCK_ENTRIES // max(x.size, 1)))
        while k0 < self.H and alive.size:
            b = min(b, self.H - k0)
            xs = _propagate(self.model, x, _StepInputs(inputs, k0, b), self.g)
            lvl = xs[:, :, self.i]  # (b, n_alive) threshold state after each step
            if self.monotone:  # nondecreasing paths: crossed in the block iff at its end
                hit = lvl[-1] >= self.thr
            else:
                hit = np.fmax.reduce(lvl, axis=0) >= self.thr  # crossed (NaN-safe)
            j = np.flatnonzero(hit)
            first = (lvl[:, j] >= self.thr).argmax(axis=0)  # index of the crossing step
            if self.paths.k:
                at = np.full(alive.size, b)
                at[j] = first
                self.paths.add(k0, alive, lvl, at)
            if j.size:
                self.rul[alive[j]] = k0 + self._step(first, lvl[:, j], x[j, self.i])
                self.crossed[alive[j]] = True
            still = ~hit
            start, x, alive = x[still, self.i], xs[-1, still], alive[still]
            k0 += b
            if alive.size:
                b = self._next_block(start, x[:, self.i], b, k0, x.size)

    def _step(self, kk: np.ndarray, lvl: np.ndarray, before: np.ndarray) -> np.ndarray:
        """Crossing step within the block: ``kk + 1``, or interpolated in the step."""
        if not self.interpolate:
            return kk + 1.0
        cols = np.arange(kk.size)
        prev = np.where(kk > 0, lvl[np.maximum(kk - 1, 0), cols], before)
        after = lvl[kk, cols]
        frac = np.clip((self.thr - prev) / np.maximum(after - prev, 1e-300), 0.0, 1.0)
        return kk + frac

    def _next_block(self, start, end, b, done, entries) -> int:
        """Steps to the median predicted crossing of the remaining paths, each extrapolated
        linearly at its pace over the last block of ``b`` steps (paths that did not rise
        never cross in this prediction); at least ``block // 4`` steps, at most ``done``
        (the steps so far: the horizon searched at most doubles per block) and at most
        ``_BLOCK_ENTRIES / entries`` (``entries`` = paths x states)."""
        pace = (end - start) / b
        rest = np.full(end.size, np.inf)
        np.divide(self.thr - end, pace, out=rest, where=pace > 0)
        lo = max(1, self.block // 4)
        hi = max(lo, min(done, _BLOCK_ENTRIES // max(entries, 1)))
        med = float(np.median(rest))
        return int(min(hi, max(lo, np.ceil(med)))) if np.isfinite(med) else hi


class _StepInputs(Sequence):
    """The input mappings of the future steps ``k0 .. k0 + b - 1`` (a sequence, built on
    access), and :meth:`as_array` for models that read the inputs as columns."""

    def __init__(self, inputs, k0: int, b: int) -> None:
        self.inputs, self.k0, self.b = inputs, k0, b

    def __len__(self) -> int:
        return self.b

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.b))]
        if not -self.b <= i < self.b:
            raise IndexError(f"step {i} out of range for {self.b} steps")
        return self.inputs(self.k0 + (i % self.b))

    def as_array(self, names) -> np.ndarray | None:
        """(b, len(names)) float array of the named inputs of the steps, or None when the
        usage is not a table with these numeric columns (then read the mappings)."""
        tab = self.inputs
        if not isinstance(tab, _TableRows) or not set(names) <= set(tab.names):
            return None
        k0, b, n = self.k0, self.b, tab.n
        cols = [tab.columns[tab.names.index(c)] for c in names]
        if k0 % n + b <= n:
            i0 = k0 % n
            vals = [c[i0:i0 + b] for c in cols]
        else:  # the table repeats cyclically
            idx = [(self.k0 + i) % n for i in range(b)]
            vals = [[c[i] for i in idx] for c in cols]
        try:
            return np.array(vals, dtype=float).T
        except (TypeError, ValueError):
            return None


class _PathStore:
    """The threshold state of the first ``k`` sample paths, up to each one's crossing."""

    def __init__(self, k: int) -> None:
        self.k = k
        self.parts: list[tuple[int, np.ndarray, np.ndarray]] = []  # (k0, paths, values)

    def add(self, k0: int, alive: np.ndarray, lvl: np.ndarray, hit_at: np.ndarray) -> None:
        """Record steps ``k0 + 1 .. k0 + b`` of the kept paths among ``alive``.

        ``lvl`` (b, n_alive) holds the threshold state, ``hit_at`` (n_alive,) the index of
        the crossing step within the block (``b`` if there is none): later steps are NaN."""
        sel = np.flatnonzero(alive < self.k)
        if sel.size == 0:
            return
        vals = lvl[:, sel].copy()
        vals[np.arange(vals.shape[0])[:, None] > hit_at[sel][None, :]] = np.nan
        self.parts.append((k0, alive[sel], vals))

    def array(self) -> np.ndarray:
        """(steps, k): row ``i`` is the state after ``i + 1`` steps, NaN after the crossing;
        as many rows as the longest kept path."""
        n = 0
        for k0, _, vals in self.parts:
            ok = ~np.isnan(vals).all(axis=1)
            if ok.any():
                n = max(n, k0 + int(np.flatnonzero(ok)[-1]) + 1)
        out = np.full((n, self.k), np.nan)
        for k0, cols, vals in self.parts:
            rows = min(vals.shape[0], max(n - k0, 0))
            out[k0:k0 + rows, cols] = vals[:rows]
        return out
