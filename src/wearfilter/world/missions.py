"""Usage that nobody knows in advance: missions drawn from a distribution, and the usage an
estimator learns from the history it has seen.

Overview
--------
:class:`MissionUsage` is how a fleet clutch is really used: engagements come in operating
days (a Poisson number per day), minutes apart within a day and hours to days apart between
days; each day has its ambient temperature (a seasonal cycle plus weather, from cold soak to
hot day) and humidity, each engagement its commanded speed.  Its schedules are drawn
sequentially (:meth:`MissionUsage.sampler`), so the first engagements of a longer life are
those of a shorter one.

:class:`EmpiricalUsage` is what a forecaster may know: the usage distribution *learned from
the observed history* (a block bootstrap of the operating days seen so far), never the
future schedule.

Both have ``schedule(n, *, rng, start)`` returning the columns ``rpm``, ``idle_time`` [s],
``ambient_temp`` [K] (and ``humidity`` [-]), like
:meth:`~wearfilter.world.UsageProfile.schedule`.

The recommended import is::

    from wearfilter.world import MissionUsage, EmpiricalUsage
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from wearfilter.util import as_generator, check_int, check_positive, check_range

__all__ = ["MissionUsage", "EmpiricalUsage", "usage_from_dict"]

DAY = 86400.0


@dataclass(frozen=True)
class MissionUsage:
    """A distribution of operating days and engagements.

    Attributes
    ----------
    rpm_mean, rpm_sd : float [rpm]
        Commanded speed of an engagement: normal, clipped to ``[rpm_min, rpm_max]``.
    rpm_min, rpm_max : float [rpm]
    per_day : float [-]
        Mean engagements per operating day (1 + Poisson(per_day - 1)).
    gap_within : float [s]
        Median time between engagements of one day (log-normal, ``gap_within_sigma``).
    gap_within_sigma : float [-]
    gap_between : float [s]
        Median time from the last engagement of a day to the first of the next
        (log-normal, ``gap_between_sigma``): hours to days.
    gap_between_sigma : float [-]
    ambient_mean : float [K]
        Mean ambient temperature over the year.
    ambient_season : float [K]
        Amplitude of the seasonal cycle.
    ambient_sd : float [K]
        Day-to-day weather scatter; the ambient is clipped to ``[ambient_min, ambient_max]``
        (cold soak to hot day).
    ambient_min, ambient_max : float [K]
    humidity_a, humidity_b : float [-]
        Beta law of the daily relative humidity.
    name : str
    """

    rpm_mean: float = 3000.0
    rpm_sd: float = 400.0
    rpm_min: float = 2000.0
    rpm_max: float = 4000.0
    per_day: float = 4.0
    gap_within: float = 600.0
    gap_within_sigma: float = 0.8
    gap_between: float = DAY
    gap_between_sigma: float = 0.7
    ambient_mean: float = 288.15
    ambient_season: float = 12.0
    ambient_sd: float = 6.0
    ambient_min: float = 233.15
    ambient_max: float = 318.15
    humidity_a: float = 2.0
    humidity_b: float = 2.0
    name: str = "missions"

    kind = "missions"

    def __post_init__(self) -> None:
        check_range("rpm_min", self.rpm_min, 0.0, 30000.0, "rpm", lo_open=True)
        check_range("rpm_max", self.rpm_max, self.rpm_min, 30000.0, "rpm")
        check_range("rpm_mean", self.rpm_mean, self.rpm_min, self.rpm_max, "rpm")
        for name in ("rpm_sd", "ambient_season", "ambient_sd", "gap_within_sigma",
                     "gap_between_sigma"):
            check_range(name, getattr(self, name), 0.0, 1e4)
        check_range("per_day", self.per_day, 1.0, 1e3, "-")
        check_positive("gap_within", self.gap_within, "s")
        check_positive("gap_between", self.gap_between, "s")
        check_range("ambient_min", self.ambient_min, 150.0, 500.0, "K")
        check_range("ambient_max", self.ambient_max, self.ambient_min, 500.0, "K")
        check_range("ambient_mean", self.ambient_mean, self.ambient_min, self.ambient_max, "K")
        check_positive("humidity_a", self.humidity_a, "-")
        check_positive("humidity_b", self.humidity_b, "-")

    @property
    def ambient_temp(self) -> float:
        """Starting plate temperature of a new clutch [K] (the mean ambient)."""
        return self.ambient_mean

    def sampler(self, rng) -> _MissionSampler:
        """A sequential schedule drawer (prefix-stable)."""
        return _MissionSampler(self, as_generator(rng))

    def schedule(self, n: int, *, rng=None, start: int = 0) -> pd.DataFrame:
        """``n`` engagements from the start of a life (``start`` must be 0: a mission
        schedule is drawn sequentially, see :meth:`sampler`)."""
        if start != 0:
            raise ValueError(f"start = {start} is invalid for MissionUsage: schedules are "
                             "drawn from the start of life (use sampler())")
        return self.sampler(rng).take(check_int("n", n, 0))

    def mean_rpm(self) -> float:
        return self.rpm_mean

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["kind"] = self.kind
        return d

    @classmethod
    def from_dict(cls, d: dict) -> MissionUsage:
        return cls(**{k: v for k, v in d.items() if k != "kind"})


class _MissionSampler:
    """Draws engagements in order; keeps the state of the current day."""

    def __init__(self, usage: MissionUsage, rng: np.random.Generator) -> None:
        self.u, self.rng = usage, rng
        self.day = -1
        self.left = 0  # engagements left in the current day
        self.season0 = float(rng.uniform(0.0, 2.0 * math.pi))
        self.amb = self.hum = 0.0

    def _new_day(self) -> None:
        u, g = self.u, self.rng
        self.day += 1
        self.left = 1 + int(g.poisson(u.per_day - 1.0))
        season = u.ambient_season * math.sin(2.0 * math.pi * self.day / 182.0 + self.season0)
        self.amb = float(np.clip(u.ambient_mean + season + u.ambient_sd * g.standard_normal(),
                                 u.ambient_min, u.ambient_max))
        self.hum = float(g.beta(u.humidity_a, u.humidity_b))

    def take(self, n: int) -> pd.DataFrame:
        u, g = self.u, self.rng
        rows = np.empty((n, 4))
        for i in range(n):  # sequential by nature: each day's state carries over
            if self.left == 0:
                self._new_day()
            self.left -= 1
            rpm = float(np.clip(u.rpm_mean + u.rpm_sd * g.standard_normal(), u.rpm_min,
                                u.rpm_max))
            if self.left > 0:
                gap = u.gap_within * math.exp(u.gap_within_sigma * g.standard_normal())
            else:
                gap = u.gap_between * math.exp(u.gap_between_sigma * g.standard_normal())
            rows[i] = (rpm, gap, self.amb, self.hum)
        return pd.DataFrame(rows, columns=["rpm", "idle_time", "ambient_temp", "humidity"])


@dataclass(frozen=True, eq=False)
class EmpiricalUsage:
    """The usage distribution learned from an observed history: future schedules are a
    block bootstrap of the observed operating days (a day ends at an idle time longer than
    ``day_break``), so speeds, gaps, ambient temperatures and their daily structure are
    those seen so far.

    Attributes
    ----------
    history : pandas.DataFrame
        Observed engagements with ``rpm_cmd`` (or ``rpm``), ``idle_time`` [s],
        ``ambient_temp`` [K].
    day_break : float [s]
        Idle time that separates two operating days.
    ambient : object, optional
        The future's ambient temperatures: anything with ``draw(n_days, rng)`` returning
        ``n_days`` daily values [K] (e.g. a
        :class:`~wearfilter.prognostics.climate.SeasonalAmbient`, which turns the seasons);
        each drawn day's engagements get its value.  None: the drawn days keep their own.
    """

    history: pd.DataFrame
    day_break: float = 6 * 3600.0
    ambient: object = None

    kind = "empirical"

    def __post_init__(self) -> None:
        h = self.history
        rpm = h["rpm_cmd"] if "rpm_cmd" in h else h["rpm"]
        table = np.column_stack([rpm.to_numpy(float), h["idle_time"].to_numpy(float),
                                 h["ambient_temp"].to_numpy(float)])
        if table.shape[0] == 0 or not np.isfinite(table).all():
            raise ValueError("history must hold at least one engagement with finite rpm, "
                             "idle_time and ambient_temp")
        ends = np.flatnonzero(table[:, 1] >= self.day_break)
        bounds = np.r_[0, ends + 1]
        days = [table[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
        if bounds[-1] < len(table):  # the day still going on at the prediction point
            days.append(table[bounds[-1]:])
        object.__setattr__(self, "_days", days)
        object.__setattr__(self, "ambient_temp", float(table[-1, 2]))

    def schedule(self, n: int, *, rng=None, start: int = 0) -> pd.DataFrame:
        """``n`` future engagements: whole observed days drawn with replacement."""
        g = as_generator(rng)
        n = check_int("n", n, 0)
        out, total = [], 0
        days = self._days
        while total < n:
            k = max(1, (n - total) // max(1, int(np.mean([len(d) for d in days]))) + 1)
            for j in g.integers(0, len(days), size=k):
                out.append(days[j])
                total += len(days[j])
        if self.ambient is not None:  # the seasons turn: each future day its own ambient
            amb = self.ambient.draw(len(out), g)
            out = [np.column_stack([d[:, :2], np.full(len(d), a)]) for d, a in zip(out, amb)]
        t = np.vstack(out)[:n]
        return pd.DataFrame({"rpm": t[:, 0], "idle_time": t[:, 1], "ambient_temp": t[:, 2]})

    def mean_rpm(self) -> float:
        return float(np.mean(np.vstack(self._days)[:, 0]))


def usage_from_dict(d: dict):
    """A usage object from its ``as_dict()`` (a UsageProfile or a MissionUsage)."""
    from wearfilter.world.usage import UsageProfile

    if d.get("kind") == MissionUsage.kind:
        return MissionUsage.from_dict(d)
    return UsageProfile.from_dict(d)
