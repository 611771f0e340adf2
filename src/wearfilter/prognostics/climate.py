r"""A seasonal climate learned from a fleet, and a unit's season inferred from its history.

Overview
--------
A unit's future ambient temperature is not its past one: the seasons turn.  A forecaster
that bootstraps the days it has seen (:class:`~wearfilter.world.EmpiricalUsage`) projects the
season of the history into the whole future.  :class:`SeasonalClimate` is what a fleet
shows: the daily ambient temperature of operating day ``d`` of a unit

.. math:: a_d = m + A \sin(2\pi d / P + \varphi_u) + \sigma\,\varepsilon_d,

with the fleet's mean ``m``, amplitude ``A``, period ``P`` (operating days) and weather sd
``sigma`` learned by least squares from the full histories of training units
(:func:`fit_climate`: for every period of a grid, each unit's phase and level by linear least
squares on ``sin``, ``cos``, 1; the period of the least pooled residual), and each unit's
phase ``phi_u`` its own.  For a unit in service, :meth:`SeasonalClimate.phase_posterior`
gives the posterior of its phase on a grid from the days it has seen (flat prior), and
:class:`SeasonalAmbient` draws future days: a phase from that posterior, then the seasonal
curve plus the weather, so the forecast carries the uncertainty of the phase.

Units: kelvin and operating days (a day ends at an idle time longer than the usage's
``day_break``).

The recommended import is::

    from wearfilter.prognostics.climate import SeasonalClimate, SeasonalAmbient, fit_climate
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wearfilter.util import as_generator, check_int, check_positive, check_range

__all__ = ["SeasonalClimate", "SeasonalAmbient", "fit_climate", "daily_ambient"]

#: phase grid of :meth:`SeasonalClimate.phase_posterior` [rad]
_PHASES = np.linspace(0.0, 2.0 * math.pi, 360, endpoint=False)


def daily_ambient(idle_time, ambient_temp, day_break: float = 6 * 3600.0) -> np.ndarray:
    """The ambient temperature [K] of each operating day of a history: the engagements'
    ``ambient_temp`` [K] averaged per day, a day ending at an ``idle_time`` [s] of at least
    ``day_break`` [s]."""
    idle = np.asarray(idle_time, dtype=float).ravel()
    amb = np.asarray(ambient_temp, dtype=float).ravel()
    if idle.size != amb.size or idle.size == 0:
        raise ValueError(f"idle_time and ambient_temp have {idle.size} and {amb.size} "
                         "entries: expected the same, at least one")
    check_positive("day_break", day_break, "s")
    day = np.r_[0, np.cumsum(idle[:-1] >= day_break)]
    return np.bincount(day, weights=amb) / np.bincount(day)


@dataclass(frozen=True)
class SeasonalClimate:
    """The fleet's seasonal climate (see the module Overview).

    Attributes
    ----------
    mean : float [K]
        ``m``.
    amplitude : float [K]
        ``A`` >= 0.
    period : float [operating days]
        ``P`` > 1.
    weather_sd : float [K]
        ``sigma`` > 0, the day-to-day scatter about the seasonal curve.
    """

    mean: float
    amplitude: float
    period: float
    weather_sd: float

    def __post_init__(self) -> None:
        check_range("mean", self.mean, 150.0, 500.0, "K")
        check_range("amplitude", self.amplitude, 0.0, 200.0, "K")
        check_range("period", self.period, 1.0, 1e5, "operating days", lo_open=True)
        check_positive("weather_sd", self.weather_sd, "K")

    def curve(self, days, phase) -> np.ndarray:
        """The seasonal curve ``m + A sin(2 pi d / P + phase)`` [K] at ``days``, broadcast
        against ``phase`` [rad]."""
        d = np.asarray(days, dtype=float)
        return self.mean + self.amplitude * np.sin(2.0 * math.pi * d / self.period
                                                   + np.asarray(phase, dtype=float))

    def phase_posterior(self, daily: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(phases [rad], probabilities)`` of a unit's phase on a grid of 360 given its
        ``daily`` ambient temperatures [K] of days 0, 1, ... (flat prior)."""
        a = np.asarray(daily, dtype=float).ravel()
        d = np.arange(a.size, dtype=float)
        r = a[None, :] - self.curve(d[None, :], _PHASES[:, None])
        ll = -0.5 * np.sum(r * r, axis=1) / self.weather_sd ** 2
        p = np.exp(ll - ll.max())
        return _PHASES.copy(), p / p.sum()


def fit_climate(histories, periods=None) -> SeasonalClimate:
    """A :class:`SeasonalClimate` from the ``histories`` of training units (each an array of
    daily ambient temperatures [K] of days 0, 1, ..., e.g. from :func:`daily_ambient`):
    for each period of ``periods`` [operating days] (default a log grid from 30 to 1,000
    days), every unit's level, ``sin`` and ``cos`` coefficients by least squares; the period
    with the least pooled residual sum of squares; ``mean`` and ``amplitude`` the units'
    averages at it, ``weather_sd`` the pooled residual sd."""
    hs = [np.asarray(h, dtype=float).ravel() for h in histories]
    if not hs or any(h.size < 4 or not np.isfinite(h).all() for h in hs):
        raise ValueError("histories must be a non-empty list of finite daily ambient series "
                         "with at least 4 days each")
    grid = (np.geomspace(30.0, 1000.0, 240) if periods is None
            else np.asarray(periods, dtype=float).ravel())
    if grid.size == 0 or not np.all(grid > 1.0):
        raise ValueError("periods must be a non-empty list of periods > 1 operating day")
    best = None
    for P in grid:
        ss, amp, lev = 0.0, [], []
        for h in hs:
            d = np.arange(h.size, dtype=float)
            X = np.column_stack([np.ones_like(d), np.sin(2 * math.pi * d / P),
                                 np.cos(2 * math.pi * d / P)])
            c, *_ = np.linalg.lstsq(X, h, rcond=None)
            ss += float(np.sum((h - X @ c) ** 2))
            lev.append(c[0])
            amp.append(math.hypot(c[1], c[2]))
        if best is None or ss < best[0]:
            best = (ss, P, float(np.mean(lev)), float(np.mean(amp)))
    n = sum(h.size for h in hs)
    dof = max(n - 3 * len(hs), 1)
    ss, P, m, A = best
    return SeasonalClimate(mean=m, amplitude=A, period=float(P),
                           weather_sd=max(math.sqrt(ss / dof), 1e-3))


@dataclass(frozen=True)
class SeasonalAmbient:
    """The future daily ambient of a unit that has seen ``daily`` (its days 0 ... D-1):
    :meth:`draw` gives days D, D+1, ... of one future.

    Attributes
    ----------
    climate : SeasonalClimate
    daily : tuple of float [K]
        The unit's observed daily ambient temperatures.
    lo, hi : float [K]
        Bounds of a drawn day (the fleet's observed range).
    """

    climate: SeasonalClimate
    daily: tuple
    lo: float = 150.0
    hi: float = 500.0

    def __post_init__(self) -> None:
        if len(self.daily) == 0:
            raise ValueError("daily is empty: give the observed days' ambient temperatures")
        phases, p = self.climate.phase_posterior(np.asarray(self.daily))
        object.__setattr__(self, "_phases", phases)
        object.__setattr__(self, "_p", p)

    def draw(self, n_days: int, rng=None) -> np.ndarray:
        """``n_days`` future daily ambient temperatures [K] of one future: one phase from
        the posterior, the seasonal curve and independent weather."""
        g = as_generator(rng)
        n_days = check_int("n_days", n_days, 0)
        phase = self._phases[g.choice(self._p.size, p=self._p)]
        d = len(self.daily) + np.arange(n_days, dtype=float)
        c = self.climate
        a = c.curve(d, phase) + c.weather_sd * g.standard_normal(n_days)
        return np.clip(a, self.lo, self.hi)
