"""Readings of a fleet concatenated unit after unit, and the O(readings) path likelihood.

Overview
--------
:class:`Stack` holds every reading of a fleet in flat arrays (``t``, ``y``, the unit of each
reading, the readings per unit), so per-unit sums are ``np.bincount`` calls and every fit
costs O(readings).  :func:`path_logliks` is the exact Gaussian log-likelihood of each unit's
transformed path under the drift model of :mod:`wearfilter.fleet` (prior N(mu, Sigma) of
level and rate at ``t = 0``, Brownian level, integrated random-walk rate, measurement noise),
computed by the scalar two-state Kalman recursion in one compiled loop: O(readings) time and
O(units) memory (the batched n x n covariances it replaces cost O(units x n^2)).

Times are the model's time axis: the data's time, or with covariates the effective
(accelerated) time of :mod:`wearfilter.fleet.covariates`.

The recommended import is::

    from wearfilter.fleet.stack import Stack, path_logliks
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["Stack", "path_logliks", "stack_arrays"]

_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True, eq=False)
class Stack:
    """Readings of a fleet concatenated unit after unit.

    Attributes
    ----------
    labels : tuple of str
        Unit labels, in order.
    t : (N,) ndarray
        Reading times on the model's time axis [time unit], unit after unit.
    y : (N,) ndarray
        Values [value unit].
    counts : (U,) ndarray of int
        Readings per unit.
    uid : (N,) ndarray of int
        Unit index of each reading.
    """

    labels: tuple
    t: np.ndarray
    y: np.ndarray
    counts: np.ndarray
    uid: np.ndarray

    @property
    def starts(self) -> np.ndarray:
        """(U + 1,) offsets of each unit's first reading (and the end)."""
        return np.concatenate([[0], np.cumsum(self.counts)]).astype(np.int64)

    @property
    def n_units(self) -> int:
        return int(self.counts.size)

    def select(self, mask: np.ndarray) -> Stack:
        """The units where the boolean (U,) ``mask`` is True (O(readings))."""
        keep = np.asarray(mask, dtype=bool)
        rows = keep[self.uid]
        counts = self.counts[keep]
        return Stack(tuple(lab for lab, k in zip(self.labels, keep, strict=True) if k),
                     self.t[rows], self.y[rows], counts,
                     np.repeat(np.arange(counts.size), counts))

    def with_times(self, t: np.ndarray) -> Stack:
        """The same readings on another time axis (same shape as :attr:`t`)."""
        return Stack(self.labels, np.asarray(t, dtype=float), self.y, self.counts, self.uid)


def stack_arrays(labels, times, values) -> Stack:
    """A :class:`Stack` from per-unit sequences of times and values."""
    ts = [np.asarray(t, dtype=float) for t in times]
    ys = [np.asarray(y, dtype=float) for y in values]
    counts = np.array([t.size for t in ts], dtype=np.int64)
    return Stack(tuple(labels), np.concatenate(ts) if ts else np.zeros(0),
                 np.concatenate(ys) if ys else np.zeros(0), counts,
                 np.repeat(np.arange(len(ts)), counts))


@numba.njit(cache=True, nogil=True)
def _logliks(t, z, r, starts, mu, P, ql2, qr2, out):  # pragma: no cover
    for u in range(starts.size - 1):
        x0, x1 = mu[u, 0], mu[u, 1]
        p00, p01, p11 = P[u, 0, 0], P[u, 0, 1], P[u, 1, 1]
        tp = 0.0
        ll = 0.0
        for k in range(starts[u], starts[u + 1]):
            dt = t[k] - tp
            tp = t[k]
            x0 = x0 + x1 * dt  # predict: level += rate dt
            n00 = p00 + 2.0 * dt * p01 + dt * dt * p11 + ql2 * dt + qr2 * dt * dt * dt / 3.0
            n01 = p01 + dt * p11 + qr2 * dt * dt / 2.0
            n11 = p11 + qr2 * dt
            s = n00 + r[k]  # innovation variance
            if not (s > 0.0) or not math.isfinite(s):
                ll = -math.inf
                break
            v = z[k] - x0
            ll += -0.5 * (v * v / s + math.log(s) + _LOG_2PI)
            k0, k1 = n00 / s, n01 / s
            x0 += k0 * v
            x1 += k1 * v
            p00, p01, p11 = n00 * r[k] / s, n01 * r[k] / s, n11 - n01 * n01 / s
        out[u] = ll
    return out


def path_logliks(t: np.ndarray, z: np.ndarray, meas_var: np.ndarray, starts: np.ndarray,
                 mean: np.ndarray, cov: np.ndarray, level_noise: float = 0.0,
                 rate_noise: float = 0.0) -> np.ndarray:
    """Per-unit log N(z; X mu, X Sigma X' + ql^2 K_l + qr^2 K_r + diag(meas_var)), (U,).

    Parameters
    ----------
    t, z, meas_var : (N,) ndarray
        Times [T] (>= 0, increasing within a unit), transformed readings [z] and the
        measurement variance of each reading [z^2], unit after unit.
    starts : (U + 1,) ndarray of int
        Offsets of each unit's readings (:attr:`Stack.starts`).
    mean, cov : (2,), (2, 2) ndarray, or (U, 2), (U, 2, 2)
        Prior of (level, rate) at ``t = 0``: one for every unit, or one per unit.
    level_noise, rate_noise : float
        Process noise scales [z/sqrt(T)], [z/T^1.5].

    Returns
    -------
    (U,) ndarray
        Log-likelihood of each unit (``-inf`` where a variance is not positive).
    """
    U = len(starts) - 1
    out = np.empty(U)
    mu = np.ascontiguousarray(np.broadcast_to(np.asarray(mean, dtype=float), (U, 2)))
    P = np.ascontiguousarray(np.broadcast_to(np.asarray(cov, dtype=float), (U, 2, 2)))
    return _logliks(np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(z, dtype=float),
                    np.ascontiguousarray(meas_var, dtype=float),
                    np.ascontiguousarray(starts, dtype=np.int64), mu, P,
                    float(level_noise) ** 2, float(rate_noise) ** 2, out)
