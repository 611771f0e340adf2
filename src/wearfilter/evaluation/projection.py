r"""The learned error of a usage projection, as a function of the history length.

Overview
--------
A forecaster projects the future load-distance of a unit from its history; a backtest on a
training fleet (other units, run to their end) gives, at each prediction point ``j`` with
``k_j`` engagements seen, the log error ``e_j`` of the projected against the measured
future load-distance.  :class:`ProjectionError` turns those points into a log-normal factor
of the projection for a new unit after ``k`` engagements, with a kernel in ``log k``

.. math:: w_j(k) = \exp\!\left(-\tfrac12 \left(\frac{\log k - \log k_j}{h}\right)^2\right),

either **zero-mean** (the projection is taken as unbiased; the sd is the weighted
root-mean-square ``sqrt(sum w e^2 / sum w)``) or **bias-corrected** (mean
:math:`m(k) = \sum w e / \sum w`, sd the weighted sd about it plus the variance of
:math:`m` with the effective number of points :math:`n_e = (\sum w)^2 / \sum w^2`).  The
bandwidth ``h`` (among :data:`PROJECTION_BANDWIDTHS`; ``inf`` gives one constant mean and
sd) and the form are chosen by the leave-one-unit-out Gaussian log score of the points, so
a bias is corrected only where the training fleet shows one that holds for units it has not
seen.  :func:`fit_projection_error` does the choice.

The recommended import is::

    from wearfilter.evaluation.projection import ProjectionError, fit_projection_error
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ProjectionError", "fit_projection_error", "PROJECTION_BANDWIDTHS"]

#: candidate bandwidths [log engagements] of :class:`ProjectionError` (inf: one constant sd)
PROJECTION_BANDWIDTHS = (0.15, 0.25, 0.4, 0.7, math.inf)


@dataclass(frozen=True)
class ProjectionError:
    """The log error of a usage projection as a function of the history length ``k``
    (see the module Overview).

    Attributes
    ----------
    log_k : tuple of float
        ``log k_j`` of the backtest points [log engagements].
    errors : tuple of float
        ``e_j``, log of measured over projected future load-distance [-].
    bandwidth : float
        ``h`` [log engagements] (``inf``: constant in ``k``).
    biased : bool
        True: the projection's mean error ``m(k)`` is corrected (bias-corrected form);
        False: zero-mean form.
    """

    log_k: tuple = ()
    errors: tuple = ()
    bandwidth: float = math.inf
    biased: bool = False

    @property
    def pooled(self) -> float:
        """The root-mean-square error over all backtest points [-]."""
        e = np.asarray(self.errors, dtype=float)
        return float(np.sqrt(np.mean(e * e))) if e.size else 0.0

    def moments(self, k: int) -> tuple[float, float]:
        """``(mean, sd)`` [-] of the log error after ``k`` >= 1 observed engagements (the
        mean 0 in the zero-mean form): the forecast multiplies the projected load-distance
        by ``exp(mean)`` and by a log-normal factor of that sd."""
        return _kernel_moments(np.asarray(self.log_k), np.asarray(self.errors),
                               math.log(max(int(k), 1)), self.bandwidth, self.biased)

    def mean(self, k: int) -> float:
        """The mean of :meth:`moments`."""
        return self.moments(k)[0]

    def sd(self, k: int) -> float:
        """The sd of :meth:`moments`."""
        return self.moments(k)[1]


def _kernel_moments(log_k: np.ndarray, e: np.ndarray, at: float, h: float,
                    biased: bool) -> tuple[float, float]:
    """(mean, sd) of the log error at ``at`` = log k (see the module Overview)."""
    if e.size == 0:
        return 0.0, 0.0
    if math.isinf(h):
        w = np.ones_like(e)
    else:
        d = np.abs(at - log_k)
        w = np.exp(-0.5 * np.square(d / h))
        if w.sum() <= 1e-300:  # far from every training point: the nearest ones'
            w = (d == d.min()).astype(float)
    sw = float(w.sum())
    if not biased:
        return 0.0, float(np.sqrt(w @ (e * e) / sw))
    m = float(w @ e / sw)
    var = float(w @ np.square(e - m) / sw)
    n_eff = sw * sw / float(w @ w)
    return m, float(np.sqrt(var * (1.0 + 1.0 / n_eff)))


def fit_projection_error(log_k, errors, units) -> ProjectionError:
    """A :class:`ProjectionError` from backtest points: ``log_k`` [log engagements] and log
    ``errors`` [-] of the points, ``units`` the training unit of each; the bandwidth and the
    form (zero-mean or bias-corrected) are chosen by the leave-one-unit-out Gaussian log
    score (the zero-mean constant form when there is one unit only)."""
    lk, er, un = (np.asarray(v, dtype=float).ravel() for v in (log_k, errors, units))
    if not lk.size == er.size == un.size:
        raise ValueError(f"log_k, errors and units have {lk.size}, {er.size} and {un.size} "
                         "entries: expected the same number")
    if not (np.isfinite(lk).all() and np.isfinite(er).all()):
        raise ValueError("log_k and errors must be finite")
    best, best_score = (math.inf, False), -math.inf
    if np.unique(un).size > 1:
        for biased in (False, True):
            for h in PROJECTION_BANDWIDTHS:
                score = _louo_score(lk, er, un, h, biased)
                if score > best_score + 1e-9:
                    best, best_score = (h, biased), score
    return ProjectionError(tuple(lk.tolist()), tuple(er.tolist()), float(best[0]),
                           bool(best[1]))


def _louo_score(lk, er, un, h: float, biased: bool) -> float:
    """Leave-one-unit-out Gaussian log score of the points under (h, biased)."""
    score = 0.0
    for v in np.unique(un):
        out, keep = un == v, un != v
        for x, e in zip(lk[out], er[out]):
            m, sd = _kernel_moments(lk[keep], er[keep], float(x), h, biased)
            sd = max(sd, 1e-6)
            score += -math.log(sd) - 0.5 * ((e - m) / sd) ** 2
    return score
