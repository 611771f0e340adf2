r"""Jump process noise on the level: the fleet likelihood and its maximum-likelihood fit.

Overview
--------
Some degradation paths are nearly straight lines with occasional **level jumps** (the GaAs
laser currents: a reading 3-4 sd above the line, after which the path goes on from the new
level at the old rate).  A Gaussian random walk on the level is the wrong process noise for
them: to explain the few jumps it widens every step, forecasts included.  The jump form
replaces it by a compound-Poisson level noise: jumps arrive at rate :math:`\lambda`
[1/time unit] and have sizes :math:`N(0, \sigma_j^2)` [z].  Over a step :math:`\Delta t`
the filters and forecasts use its two-component form (one effective jump or none),

.. math::

    w^z = b\,J, \quad b \sim \mathrm{Bernoulli}(p), \quad p = 1 - e^{-\lambda \Delta t},
    \quad J \sim N\!\left(0,\ v_1\right), \quad v_1 = \frac{\lambda \Delta t}{p}\,\sigma_j^2,

which has the exact probability of at least one jump and the exact variance
:math:`\lambda \Delta t\,\sigma_j^2` of the compound-Poisson increment, for any step
(:func:`jump_step`); the rate stays a static parameter.  Jumps may have a mean
:math:`\mu_j` (degradation jumps are mostly upward): then :math:`J \sim N(m_1, v_1)` with
:math:`m_1 = (\lambda \Delta t / p)\,\mu_j`, and the level noise is *compensated*,
:math:`w^z = bJ - p\,m_1`, so that it has mean 0 and the rate keeps its meaning (the mean
slope of a path, as in the fleet prior): between jumps the level drifts a little slower,
at a jump it steps up.

The marginal likelihood of a path under this model is a mixture of :math:`2^n` Gaussians;
:func:`jump_path_logliks` evaluates it by the Gaussian-sum filter with one collapse per step
(GPB1: at each reading the jump and no-jump posteriors are merged into one Gaussian by
moment matching), O(readings), and :func:`fit_jump_noise` maximises it over
:math:`(\lambda, \sigma_j, s)` (type-II ML, as :func:`~wearfilter.fleet.fit_filter_noise`
does for the Gaussian forms).  The recommended import is::

    from wearfilter.fleet.jumps import fit_jump_noise, jump_path_logliks
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.optimize

__all__ = ["jump_step", "jump_path_logliks", "fit_jump_noise", "JUMP_BOUNDS"]

_LOG_2PI = math.log(2.0 * math.pi)

#: Search box of the jump fit, relative to the reference scales (see :func:`fit_jump_noise`):
#: jump rate in ``[1e-3, 0.5]`` jumps per median reading interval, jump sd in
#: ``[0.5, 100]`` times the residual sd, measurement sd in ``[0.01, 100]`` times it.
JUMP_BOUNDS = ((1e-3, 0.5), (0.5, 100.0), (1e-2, 1e2))


def jump_step(jump_rate: float, jump_std: float, dt, jump_mean: float = 0.0):
    """``(p, m1, v1)`` of a step ``dt`` [T]: the probability of at least one jump, and the
    mean [z] and variance [z^2] of the effective jump given one (module Overview); arrays
    broadcast."""
    dt = np.asarray(dt, dtype=float)
    lam_dt = float(jump_rate) * dt
    p = -np.expm1(-lam_dt)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(p > 0, lam_dt / np.where(p > 0, p, 1.0), 1.0)  # E[N | N >= 1]
    return p, ratio * float(jump_mean), ratio * float(jump_std) ** 2


@numba.njit(cache=True, nogil=True)
def _jump_logliks(t, z, r, starts, mu, P, ql2, lam, sj2, mj, out):  # pragma: no cover
    for u in range(starts.size - 1):
        x0, x1 = mu[u, 0], mu[u, 1]
        p00, p01, p11 = P[u, 0, 0], P[u, 0, 1], P[u, 1, 1]
        tp = 0.0
        ll = 0.0
        for k in range(starts[u], starts[u + 1]):
            dt = t[k] - tp
            tp = t[k]
            x0 = x0 + x1 * dt  # predict (static rate, Brownian level)
            n00 = p00 + 2.0 * dt * p01 + dt * dt * p11 + ql2 * dt
            n01 = p01 + dt * p11
            n11 = p11
            lam_dt = lam * dt
            pj = -math.expm1(-lam_dt)
            v1 = sj2 * lam_dt / pj if pj > 0.0 else 0.0
            m1 = mj * lam_dt / pj if pj > 0.0 else 0.0
            d0, d1 = -pj * m1, (1.0 - pj) * m1  # compensated: mean level noise 0
            s0 = n00 + r[k]
            if not (s0 > 0.0) or not math.isfinite(s0):
                ll = -math.inf
                break
            v = z[k] - x0
            e0, e1 = v - d0, v - d1
            l0 = -0.5 * (e0 * e0 / s0 + math.log(s0) + _LOG_2PI)
            if pj > 0.0:
                s1 = s0 + v1
                l0 += math.log1p(-pj)
                l1 = math.log(pj) - 0.5 * (e1 * e1 / s1 + math.log(s1) + _LOG_2PI)
                m = max(l0, l1)
                lse = m + math.log(math.exp(l0 - m) + math.exp(l1 - m))
                w0, w1 = math.exp(l0 - lse), math.exp(l1 - lse)
            else:
                s1 = s0
                lse = l0
                w0, w1 = 1.0, 0.0
            ll += lse
            # component posteriors: no jump (n00) and jump (n00 + v1)
            a0 = x0 + d0 + n00 / s0 * e0
            b0 = x1 + n01 / s0 * e0
            q00, q01, q11 = n00 * r[k] / s0, n01 * r[k] / s0, n11 - n01 * n01 / s0
            m00 = n00 + v1
            a1 = x0 + d1 + m00 / s1 * e1
            b1 = x1 + n01 / s1 * e1
            c00, c01, c11 = m00 * r[k] / s1, n01 * r[k] / s1, n11 - n01 * n01 / s1
            x0 = w0 * a0 + w1 * a1  # collapse by moment matching
            x1 = w0 * b0 + w1 * b1
            d0a, d1a, d0b, d1b = a0 - x0, b0 - x1, a1 - x0, b1 - x1
            p00 = w0 * (q00 + d0a * d0a) + w1 * (c00 + d0b * d0b)
            p01 = w0 * (q01 + d0a * d1a) + w1 * (c01 + d0b * d1b)
            p11 = w0 * (q11 + d1a * d1a) + w1 * (c11 + d1b * d1b)
        out[u] = ll
    return out


def jump_path_logliks(t: np.ndarray, z: np.ndarray, meas_var: np.ndarray,
                      starts: np.ndarray, mean: np.ndarray, cov: np.ndarray,
                      jump_rate: float, jump_std: float, level_noise: float = 0.0,
                      jump_mean: float = 0.0) -> np.ndarray:
    """Per-unit log-likelihood (U,) of the transformed paths under the jump model.

    Parameters
    ----------
    t, z, meas_var : (N,) ndarray
        Times [T] (>= 0, increasing within a unit), transformed readings [z] and the
        measurement variance of each reading [z^2], unit after unit.
    starts : (U + 1,) ndarray of int
        Offsets of each unit's readings.
    mean, cov : (2,), (2, 2) ndarray, or (U, 2), (U, 2, 2)
        Prior of (level, rate) at ``t = 0``.
    jump_rate : float
        :math:`\\lambda` >= 0 [1/T] (0: the static random-coefficient likelihood, exactly
        :func:`~wearfilter.fleet.stack.path_logliks` with no process noise).
    jump_std : float
        :math:`\\sigma_j` >= 0 [z].
    level_noise : float
        :math:`\\sigma_\\ell` >= 0 [z/sqrt(T)] of a Brownian level beside the jumps.
    jump_mean : float
        :math:`\\mu_j` [z], mean of a jump (the level noise is compensated, see Overview).

    Returns
    -------
    (U,) ndarray
        The Gaussian-sum (GPB1) approximation of each unit's log-likelihood (``-inf`` where
        a variance is not positive).
    """
    lam = float(jump_rate)
    sj = float(jump_std)
    if not (math.isfinite(lam) and lam >= 0):
        raise ValueError(f"jump_rate = {jump_rate!r} is invalid: expected a finite number >= 0")
    if not (math.isfinite(sj) and sj >= 0):
        raise ValueError(f"jump_std = {jump_std!r} is invalid: expected a finite number >= 0")
    if not math.isfinite(float(jump_mean)):
        raise ValueError(f"jump_mean = {jump_mean!r} is invalid: expected a finite number")
    U = len(starts) - 1
    out = np.empty(U)
    mu = np.ascontiguousarray(np.broadcast_to(np.asarray(mean, dtype=float), (U, 2)))
    P = np.ascontiguousarray(np.broadcast_to(np.asarray(cov, dtype=float), (U, 2, 2)))
    return _jump_logliks(np.ascontiguousarray(t, dtype=float),
                         np.ascontiguousarray(z, dtype=float),
                         np.ascontiguousarray(meas_var, dtype=float),
                         np.ascontiguousarray(starts, dtype=np.int64), mu, P,
                         float(level_noise) ** 2, lam, sj * sj, float(jump_mean), out)


def fit_jump_noise(t: np.ndarray, z: np.ndarray, var_unit: np.ndarray, starts: np.ndarray,
                   mean: np.ndarray, cov: np.ndarray, s_ref: float, dt_ref: float,
                   level_ref: float, level_start: float = 0.0,
                   ) -> tuple[float, float, float, float, float, float]:
    """Maximum marginal likelihood ``(jump_rate, jump_std, jump_mean, level_noise, s,
    loglik)``.

    Parameters
    ----------
    t, z, starts, mean, cov
        As for :func:`jump_path_logliks`.
    var_unit : (N,) ndarray
        Measurement variance of each reading per unit :math:`s^2` (1 for transformed
        measurements, :math:`h'(y)^2` for the delta method of the original ones).
    s_ref : float
        Reference measurement sd [measurement unit] (the fleet's residual sd): the jump sd
        and mean are searched relative to it too (in [z] it is ``s_ref`` times the median
        of ``sqrt(var_unit)``).
    dt_ref : float
        Median reading interval [T]: the jump rate is searched in jumps per interval.
    level_ref : float
        Reference level-noise scale [z/sqrt(T)]; the Brownian level beside the jumps is
        searched in ``[1e-4, 1e2]`` times it (its lower end means none: 0).
    level_start : float
        Level noise of a start point (e.g. the Gaussian form's fit).

    Returns
    -------
    tuple of float
        :math:`\\lambda` [1/T], :math:`\\sigma_j` [z], :math:`\\mu_j` [z],
        :math:`\\sigma_\\ell` [z/sqrt(T)], :math:`s` and the log-likelihood of the
        transformed readings at them.

    Notes
    -----
    Bounded Nelder-Mead over the logs of the four scales relative to the references and
    the jump mean in units of the reference (within +-100), from four starts (rare large
    jumps or frequent smaller ones, with no Brownian level or with ``level_start``, with
    mean-zero jumps); the box of the jump scales is :data:`JUMP_BOUNDS`.  Each evaluation
    is one O(readings) pass.
    """
    z_ref = float(s_ref) * float(np.median(np.sqrt(var_unit))) if var_unit.size else 1.0
    z_ref = z_ref if z_ref > 0 else 1.0
    lam_ref = 1.0 / (dt_ref if dt_ref > 0 else 1.0)
    l_ref = level_ref if level_ref > 0 else 1.0
    lo_l = math.log(1e-4)
    bnds = [tuple(math.log(b) for b in pair) for pair in JUMP_BOUNDS]
    bnds = bnds[:2] + [(lo_l, math.log(1e2))] + bnds[2:] + [(-100.0, 100.0)]

    def unpack(x):
        ql = l_ref * math.exp(x[2]) if x[2] > lo_l + 1e-3 else 0.0
        return (lam_ref * math.exp(x[0]), z_ref * math.exp(x[1]), ql, s_ref * math.exp(x[3]),
                z_ref * x[4])

    def nll(x):
        lam, sj, ql, s, mj = unpack(x)
        v = jump_path_logliks(t, z, s * s * var_unit, starts, mean, cov, lam, sj, ql,
                              mj).sum()
        return float(-v) if np.isfinite(v) else 1e300

    xl = math.log(level_start / l_ref) if level_start > 0 else lo_l + 1.0
    xl = min(max(xl, lo_l + 1.0), math.log(1e2) - 1e-3)
    best = None
    for x0 in ([math.log(0.02), math.log(4.0), lo_l + 1.0, 0.0, 0.0],
               [math.log(0.1), math.log(2.0), lo_l + 1.0, -0.3, 0.0],
               [math.log(0.02), math.log(4.0), xl - 0.3, -0.3, 0.0],
               [math.log(0.05), math.log(2.0), xl - 1.0, -0.1, 0.0]):
        res = scipy.optimize.minimize(nll, np.array(x0), method="Nelder-Mead", bounds=bnds,
                                      options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 3000})
        if best is None or res.fun < best.fun:
            best = res
    lam, sj, ql, s, mj = unpack(best.x)
    return lam, sj, mj, ql, s, -float(best.fun)
