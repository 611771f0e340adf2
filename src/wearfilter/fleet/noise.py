"""Noise scales of the fleet filter models by type-II maximum likelihood over training units.

Overview
--------
The path of a unit under the drift model is Gaussian with a closed-form covariance, so the
marginal likelihood of the noise scales is exact (:func:`fleet_marginal_loglik`) and
:func:`fit_filter_noise` maximises it (see :mod:`wearfilter.fleet`).

The recommended import is::

    from wearfilter.fleet import fit_filter_noise, FilterNoise
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from wearfilter.fleet.data import DegradationData
from wearfilter.fleet.priors import FleetPrior, check_fleet
from wearfilter.fleet.stack import Stack, path_logliks, stack_arrays
from wearfilter.util import (
    check_choice,
    check_finite,
    check_positive,
)

__all__ = ['FilterNoise', 'fleet_marginal_loglik', 'fit_filter_noise', 'no_process_noise']

# --------------------------------------------------------------------------------------------
# filter noise: closed-form marginal likelihood and type-II ML
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FilterNoise:
    """Noise scales of the filter models (see :func:`fleet_model`).

    Attributes
    ----------
    level_noise : float
        :math:`\\sigma_\\ell` [z / sqrt(time unit)], diffusion of the transformed level.
    rate_noise : float
        :math:`\\sigma_r` [z / time unit^1.5], random walk of the rate (0: static rate).
    measurement_std : float
        :math:`s`: [z] for ``measurement="transformed"``, [value unit] for ``"original"``.
    measurement : {"transformed", "original"}
        The measurement model the scales belong to.
    loglik : float
        Summed marginal log-likelihood of the training units at these scales (density of the
        measurements in the measurement space).
    loglik_static : float
        The same with no process noise (measurement scale re-fitted): the gain
        ``loglik - loglik_static`` says how much the data support a drifting state.
    jump_rate : float
        :math:`\\lambda` [1/time unit] of the compound-Poisson level jumps
        (:mod:`wearfilter.fleet.jumps`; 0: no jumps).
    jump_std : float
        :math:`\\sigma_j` [z], sd of a level jump.
    jump_mean : float
        :math:`\\mu_j` [z], mean of a level jump (the level noise is compensated: mean 0).
    """

    level_noise: float
    rate_noise: float
    measurement_std: float
    measurement: str = "transformed"
    loglik: float = float("nan")
    loglik_static: float = float("nan")
    jump_rate: float = 0.0
    jump_std: float = 0.0
    jump_mean: float = 0.0

    def __post_init__(self) -> None:
        for name in ("level_noise", "rate_noise", "jump_rate", "jump_std"):
            v = check_finite(name, getattr(self, name))
            if v < 0:
                raise ValueError(f"{name} = {v!r} is invalid: expected a finite number >= 0")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "measurement_std",
                           check_positive("measurement_std", self.measurement_std))
        check_choice("measurement", self.measurement, ("transformed", "original"))
        if (self.jump_rate > 0) != (self.jump_std > 0):
            raise ValueError(f"jump_rate = {self.jump_rate!r} and jump_std = "
                             f"{self.jump_std!r} are invalid: expected both > 0 or both 0")
        mj = check_finite("jump_mean", self.jump_mean)
        if mj != 0 and self.jump_rate == 0:
            raise ValueError(f"jump_mean = {mj!r} is invalid without jumps (jump_rate = 0): "
                             "expected 0")
        object.__setattr__(self, "jump_mean", mj)

    @property
    def form(self) -> str:
        """``"jump"``, ``"gaussian"`` (a random walk on level or rate) or ``"none"``."""
        if self.jump_rate > 0:
            return "jump"
        return "gaussian" if (self.level_noise > 0 or self.rate_noise > 0) else "none"

    @property
    def n_params(self) -> int:
        """Number of fitted scales (the measurement sd included), for Akaike's criterion."""
        return 1 + sum(v != 0 for v in (self.level_noise, self.rate_noise, self.jump_rate,
                                        self.jump_std, self.jump_mean))


@dataclass(frozen=True, eq=False)
class _Prepared:
    """Transformed readings of a fleet for the O(readings) likelihood."""

    t: np.ndarray  # (N,) times
    z: np.ndarray  # (N,) h(y)
    dz2: np.ndarray  # (N,) h'(y)^2 (delta method of the original measurement)
    starts: np.ndarray  # (U + 1,) offsets
    log_jac: float  # sum log h'(y) over all readings
    durations: np.ndarray  # (U,) last reading time of each unit


def _prepared(prior: FleetPrior, data: DegradationData | Stack) -> _Prepared:
    if isinstance(data, Stack):
        s = data
    else:
        s = stack_arrays(data.units, [t for _, t, _ in data], [y for _, _, y in data])
    tr = prior.transform
    bad = ~tr.valid(s.y)
    if bad.any():
        tr.check(s.y[bad][:1], f"unit {s.labels[int(s.uid[np.flatnonzero(bad)[0]])]!r}")
    d = tr.derivative(s.y)
    starts = s.starts
    return _Prepared(s.t, tr.forward(s.y), d * d, starts, float(np.sum(np.log(np.abs(d)))),
                     s.t[starts[1:] - 1] if s.n_units else np.zeros(0))


def _marginal(p: _Prepared, prior: FleetPrior, level_noise: float, rate_noise: float,
              meas_std: float, measurement: str) -> np.ndarray:
    """Per-unit log N(z; X mu, X Sigma X' + ql K_l + qr K_r + D) (U,), -inf if not PD."""
    var = meas_std**2 * (p.dz2 if measurement == "original" else np.ones_like(p.z))
    return path_logliks(p.t, p.z, var, p.starts, prior.mean, prior.cov, level_noise,
                        rate_noise)


def fleet_marginal_loglik(
    prior: FleetPrior,
    data: DegradationData,
    noise: FilterNoise,
) -> float:
    """Summed marginal log-likelihood of the units of ``data`` under the filter model.

    Parameters
    ----------
    prior : FleetPrior
        Prior of the state at ``t = 0`` and the transform.
    data : DegradationData
        Units to evaluate (times >= 0).
    noise : FilterNoise
        Noise scales and measurement model.

    Returns
    -------
    float
        :math:`\\sum_i \\log p(y_i)`; for ``measurement="transformed"`` the density of the
        transformed readings (equal to the Kalman filter's summed innovation log-likelihood
        on :func:`fleet_model`), for ``"original"`` the delta-method density of the values
        (transformed density plus :math:`\\sum \\log h'(y)`).

    Notes
    -----
    With :math:`X = [1, t]` and :math:`a = \\min(t_i, t_j)`, :math:`b = \\max(t_i, t_j)`,

    .. math::

        z \\sim N\\big(X\\mu,\\ X\\Sigma X^T + \\sigma_\\ell^2 a + \\sigma_r^2
        (a^2 b / 2 - a^3/6) + D\\big),

    the covariance of a level that starts from the prior at ``t = 0``, diffuses as a
    Brownian motion and drifts at a rate that is itself a Brownian motion (the continuous-time
    form of :class:`~wearfilter.estimation.LinearDriftModel`'s ``Q``).
    """
    p = _prepared(prior, check_fleet(data, min_units=1))
    ll = float(_marginal(p, prior, noise.level_noise, noise.rate_noise,
                         noise.measurement_std, noise.measurement).sum())
    return ll + (p.log_jac if noise.measurement == "original" else 0.0)


def no_process_noise(prior: FleetPrior, measurement: str = "transformed") -> FilterNoise:
    """Noise scales with no process noise and the fleet's residual scale.

    With these, the Kalman filter on ``fleet_model(prior, ...)`` computes exactly the
    random-coefficient posterior of :func:`baseline_posterior` (for any model, since the
    transformed measurement model is then the baseline's model).
    """
    measurement = check_choice("measurement", measurement, ("transformed", "original"))
    s = prior.noise_std if measurement == "transformed" else prior.measurement_std
    return FilterNoise(0.0, 0.0, s, measurement)


def fit_filter_noise(
    prior: FleetPrior,
    data: DegradationData | Stack,
    *,
    measurement: str = "transformed",
    process_noise: bool = True,
    lr_critical: float = 2.71,
    start: FilterNoise | None = None,
    jumps: bool = False,
) -> FilterNoise:
    """Type-II maximum-likelihood noise scales of the filter model over a fleet.

    Parameters
    ----------
    prior : FleetPrior
        Fitted from the same units (the prior of the state at ``t = 0`` is held fixed).
    data : DegradationData or Stack
        The training units (never the unit to be forecast).
    measurement : {"transformed", "original"}
        Measurement model of the filter (see :func:`fleet_model`).
    process_noise : bool
        False: fit the measurement scale only, with no process noise.
    lr_critical : float
        Keep a process scale only if the likelihood-ratio statistic
        :math:`2(\\ell_{full} - \\ell_{without})` reaches this value (default 2.71, the 5 %
        point of the :math:`\\tfrac12\\chi^2_0 + \\tfrac12\\chi^2_1` law of a variance on its
        boundary); scales are dropped one at a time (backward elimination).  0 keeps the
        plain ML values.
    start : FilterNoise, optional
        A fit of similar data (e.g. another cross-fit group of the same fleet): the full
        fit then starts there only, instead of from three generic starts.

    Returns
    -------
    FilterNoise

    Notes
    -----
    Maximises :func:`fleet_marginal_loglik` over
    :math:`(\\log\\sigma_\\ell, \\log\\sigma_r, \\log s)` with bounded Nelder-Mead from three
    starts.  The scales are searched within :math:`[10^{-4}, 10^{2}]` times reference scales
    (residual sd over sqrt of the median unit duration for the level, prior slope sd over
    sqrt of the duration for the rate); a process scale that ends at the lower bound is set
    to exactly 0.  A scale the likelihood-ratio test does not support is set to 0 too: a
    tiny but non-zero rate noise would make the rate a dynamic state that the particle
    filter cannot regularise (its cloud collapses), whereas a rate with no noise is a static
    parameter (Liu-West regularised).  Every likelihood evaluation is one O(readings) pass
    (:func:`~wearfilter.fleet.stack.path_logliks`), memory O(units).
    """
    measurement = check_choice("measurement", measurement, ("transformed", "original"))
    if not isinstance(data, Stack):
        data = check_fleet(data, min_units=1)
    p = _prepared(prior, data)
    obj = _Objective(p, prior, measurement)
    st = scipy.optimize.minimize_scalar(obj.static, bounds=(_LO_S, _HI_S), method="bounded",
                                        options={"xatol": 1e-5})
    ll_static = -float(st.fun) + obj.jac
    if not process_noise:
        return FilterNoise(0.0, 0.0, obj.s_ref * math.exp(float(st.x)), measurement,
                           ll_static, ll_static)
    starts = None
    if start is not None and start.measurement == measurement:
        def lg(v: float, ref: float) -> float:
            return math.log(v / ref) if v > 0 else _LO_P + 1.0
        starts = ([lg(start.level_noise, obj.l_ref), lg(start.rate_noise, obj.r_ref),
                   float(st.x)],)
    x, free = _backward_elimination(obj, float(st.x), ll_static, float(lr_critical), starts)
    ql = obj.l_ref * math.exp(x[0]) if free[0] and x[0] > _LO_P + 1e-3 else 0.0
    qr = obj.r_ref * math.exp(x[1]) if free[1] and x[1] > _LO_P + 1e-3 else 0.0
    s = obj.s_ref * math.exp(x[2])
    ll = float(_marginal(p, prior, ql, qr, s, measurement).sum()) + obj.jac
    out = FilterNoise(ql, qr, s, measurement, ll, ll_static)
    if jumps and p.z.size:
        out = _with_jumps(out, p, prior, obj)
    return out


def _with_jumps(gauss: FilterNoise, p: _Prepared, prior: FleetPrior,
                obj: _Objective) -> FilterNoise:
    """The jump form's ML fit, if its Akaike criterion beats the Gaussian form's."""
    from wearfilter.fleet.jumps import fit_jump_noise

    var_unit = p.dz2 if gauss.measurement == "original" else np.ones_like(p.z)
    first = np.zeros(p.t.size, dtype=bool)
    first[p.starts[:-1]] = True
    gaps = np.diff(p.t)[~first[1:]]
    dt_ref = float(np.median(gaps)) if gaps.size else 1.0
    lam, sj, mj, ql, s, ll = fit_jump_noise(p.t, p.z, var_unit, p.starts, prior.mean,
                                            prior.cov, obj.s_ref, dt_ref, obj.l_ref,
                                            gauss.level_noise)
    jump = FilterNoise(ql, 0.0, s, gauss.measurement, ll + obj.jac, gauss.loglik_static,
                       lam, sj, mj)
    if jump.loglik - jump.n_params > gauss.loglik - gauss.n_params:
        return jump
    return gauss


_LO_P, _HI_P = math.log(1e-4), math.log(1e2)
_LO_S, _HI_S = math.log(1e-2), math.log(1e2)


class _Objective:
    """Negative log-likelihood of log noise scales relative to reference scales."""

    def __init__(self, p: _Prepared, prior: FleetPrior, measurement: str) -> None:
        dur = float(np.median(p.durations)) if p.durations.size else 1.0
        dur = dur if dur > 0 else 1.0
        self.p, self.prior, self.measurement = p, prior, measurement
        self.s_ref = prior.noise_std if measurement == "transformed" else prior.measurement_std
        self.l_ref = prior.noise_std / math.sqrt(dur)
        r_sd = math.sqrt(prior.cov[1, 1]) or abs(prior.mean[1]) or 1.0
        self.r_ref = r_sd / math.sqrt(dur)
        self.jac = p.log_jac if measurement == "original" else 0.0

    def __call__(self, x: np.ndarray) -> float:
        ql = self.l_ref * math.exp(x[0]) if x[0] > _LO_P + 1e-9 else 0.0
        qr = self.r_ref * math.exp(x[1]) if x[1] > _LO_P + 1e-9 else 0.0
        v = _marginal(self.p, self.prior, ql, qr, self.s_ref * math.exp(x[2]),
                      self.measurement).sum()
        return float(-v) if np.isfinite(v) else 1e300

    def static(self, x: float) -> float:
        return self(np.array([_LO_P, _LO_P, x]))

    def fit(self, free: tuple[bool, bool], starts) -> tuple[np.ndarray, float]:
        """ML with the process scales in ``free`` fitted, the others 0: (x, loglik)."""
        k = [i for i in range(2) if free[i]] + [2]
        base = np.array([_LO_P, _LO_P, 0.0])
        bnds = [(_LO_P, _HI_P), (_LO_P, _HI_P), (_LO_S, _HI_S)]

        def obj(xk: np.ndarray) -> float:
            x = base.copy()
            x[k] = xk
            return self(x)

        best = None
        for x0 in starts:
            res = scipy.optimize.minimize(obj, np.asarray(x0, dtype=float)[k],
                                          method="Nelder-Mead", bounds=[bnds[i] for i in k],
                                          options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 1000})
            if best is None or res.fun < best.fun:
                best = res
        x = base.copy()
        x[k] = best.x
        return x, -float(best.fun)


def _backward_elimination(obj: _Objective, s0: float, ll_static: float,
                          crit: float, starts=None) -> tuple[np.ndarray, list[bool]]:
    """Full ML fit, then drop process scales the likelihood-ratio test does not support."""
    cur = obj.fit((True, True), starts or ([math.log(0.1), math.log(0.1), s0],
                                           [0.0, 0.0, s0 - 0.5], [_LO_P + 1.0, _LO_P + 1.0, s0]))
    free = [True, True]
    while crit > 0 and any(free):
        cands = []
        for i in (0, 1):
            if free[i]:
                f = list(free)
                f[i] = False
                res = (obj.fit(tuple(f), (cur[0],)) if any(f)
                       else (np.array([_LO_P, _LO_P, s0]), ll_static - obj.jac))
                cands.append((res, f))
        res, f = max(cands, key=lambda c: c[0][1])
        if 2.0 * (cur[1] - res[1]) >= crit:
            break  # every remaining scale is supported by the data
        cur, free = res, f
    return cur[0], free
