"""The parts of the clutch wear model: prior, run data, readings, Kalman view, future usage.

Overview
--------
:class:`~wearfilter.estimation.ClutchWearModel` is assembled from these pieces:

* :func:`wear_coefficient_prior` -- the prior mean and sd of ``K`` from the wear model's
  path laws (a seeded Monte Carlo with an explicit ``rng``);
* :func:`relative_variance` -- the relative variance of the multiplicative engagement noise;
* :func:`run_data` -- the measured inputs and readings of a run (construction from a run);
* :class:`ClutchReadings` -- the stroke and contact-time measurements (the contact-time
  curve is tabulated from the simulator once per clutch and command, in a bounded cache);
* :class:`ClutchKalmanView` -- the linear-Gaussian summary ``F, H, Q, R`` of the process;
* :func:`engagement_table` and :func:`future_inputs` -- conditions of future engagements.

The recommended import is::

    from wearfilter.estimation.clutch_parts import ClutchReadings, wear_coefficient_prior
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from wearfilter.estimation.ssm import Inputs
from wearfilter.util import RNGLike, check_array, check_positive
from wearfilter.world import wear_inputs

__all__ = [
    "WEAR_INPUTS",
    "PRIOR_SEED",
    "wear_coefficient_prior",
    "relative_variance",
    "wear_conditions",
    "run_data",
    "ClutchReadings",
    "ClutchKalmanView",
    "engagement_table",
    "contact_curve",
    "future_inputs",
]

#: Step inputs of the clutch wear model (one engagement), with units.
WEAR_INPUTS = {
    "load": "N",
    "sliding_distance": "m",
    "sliding_speed": "m/s",
    "temperature": "K",
}

#: Readings the model explains: kind -> (measurement name, unit).
MEASUREMENTS = {"stroke": ("stroke_growth", "m"), "contact_time": ("contact_time", "s")}

#: Default seed of the Monte Carlo prior of ``K`` (:func:`wear_coefficient_prior`).
PRIOR_SEED = 20240601


# --------------------------------------------------------------------------------------------
# prior and noise moments
# --------------------------------------------------------------------------------------------
def wear_coefficient_prior(wear_model, params, hardness: float, *, rng: RNGLike = PRIOR_SEED,
                           n_samples: int = 40_000) -> tuple[float, float]:
    """Mean and sd of the athermal wear coefficient at the nominal hardness, ``K H0 / H``.

    Monte Carlo over the wear model's path laws: ``n_samples`` parameter paths are drawn
    with ``rng`` (default :data:`PRIOR_SEED`, so models built alike share one prior), the
    athermal mechanisms' coefficients summed at unit conditions and scaled by ``H0 / H``.

    Parameters
    ----------
    wear_model : MonteCarloArchard
        Supplies the path laws and the coefficient.
    params : ClutchParams
        The clutch (interfaces, face area).
    hardness : float
        Nominal hardness ``H0`` [Pa].
    rng : numpy.random.Generator, int or None, keyword-only
        Random source of the draws.
    n_samples : int, keyword-only
        Number of draws.

    Returns
    -------
    (float, float)
        Mean and standard deviation [-].
    """
    from wearfilter.wear import WearConditions

    theta = wear_model.sample_paths(n_samples, rng=rng)
    cond = WearConditions([1.0], [1.0], [1.0], [300.0], params.n_interfaces, params.face_area)
    contrib = wear_model.coefficient.contributions(cond, theta)
    k = sum(np.ravel(v) for name, v in contrib.items() if name != "oxidative")
    k = np.broadcast_to(k, theta["H"].shape) * hardness / theta["H"]
    return float(np.mean(k)), float(np.std(k))


def relative_variance(engagement: dict) -> float:
    """:math:`V_m = E[s^2]\\,E[(1 + e_W)^2]\\,E[(1 + e_L)^2] - 1` of the multiplicative noise.

    Parameters
    ----------
    engagement : dict of name -> UncertainParameter
        The engagement-scoped parameters (``scatter``, ``load_error``, ``distance_error``;
        absent ones count as exact).
    """
    m2 = 1.0
    if "scatter" in engagement:
        d = engagement["scatter"].dist
        m2 *= float(d.var() + d.mean() ** 2)
    for name in ("load_error", "distance_error"):
        if name in engagement:
            d = engagement[name].dist
            m2 *= float(d.var() + (1.0 + d.mean()) ** 2)
    return m2 - 1.0


def wear_conditions(us: Sequence[Inputs], params):
    """The :class:`~wearfilter.wear.WearConditions` of engagements with inputs ``us``.

    ``us`` is a sequence of mappings; one with an ``as_array(names)`` method (the steps of
    a forecast, :func:`wearfilter.prognostics.forecast_rul`) may give the (T, 4) values of
    :data:`WEAR_INPUTS` directly (None: read the mappings).  Raises a ``KeyError`` naming
    missing :data:`WEAR_INPUTS` keys and a ``ValueError`` for a negative or non-finite value
    (or a temperature <= 0).
    """
    from wearfilter.wear import WearConditions

    as_array = getattr(us, "as_array", None)  # steps that give their inputs as columns
    a = None if as_array is None else as_array(tuple(WEAR_INPUTS))
    try:
        if a is None:
            a = np.array([[u[k] for k in WEAR_INPUTS] for u in us], dtype=float)
    except KeyError as exc:
        raise KeyError(
            f"clutch wear inputs need the keys {list(WEAR_INPUTS)}; missing {exc}"
        ) from None
    bad = ~np.isfinite(a) | (a < 0)
    bad[:, 3] |= a[:, 3] <= 0  # absolute temperature
    if bad.any():
        i, j = np.argwhere(bad)[0]
        name = list(WEAR_INPUTS)[j]
        raise ValueError(
            f"inputs[{i}][{name!r}] = {float(a[i, j])!r} is invalid: expected a finite "
            f"value >= 0 [{WEAR_INPUTS[name]}] (temperature > 0)"
        )
    return WearConditions.unchecked(a[:, 0], a[:, 1], a[:, 2], a[:, 3], params.n_interfaces,
                                    params.face_area)


# --------------------------------------------------------------------------------------------
# construction from a run
# --------------------------------------------------------------------------------------------
def run_data(run, kinds: Sequence[str], params) -> tuple[pd.DataFrame, np.ndarray]:
    """A run's measured inputs (one row per engagement, :data:`WEAR_INPUTS`) and readings.

    The readings (T, m) are the stroke growth ``stroke - gap_new`` [m] and/or the contact
    time [s] read at the *next* engagement's contact, which sees the wear after this
    engagement; the last row is NaN.
    """
    e = run.engagements
    cols = []
    for m in kinds:
        if m == "stroke":
            col = e["stroke_measured"].to_numpy(float) - params.gap_new
        elif m == "contact_time":
            col = e["contact_time_measured"].to_numpy(float)
        else:
            raise ValueError(f"measurements: unknown measurement {m!r}")
        cols.append(np.r_[col[1:], np.nan])
    return run.wear_inputs(measured=True), np.column_stack(cols)


# --------------------------------------------------------------------------------------------
# readings
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def contact_curve(params, command):
    """The contact time vs wear curve of a clutch and valve command (tabulated by
    simulation; cached for the 4 most recent (params, command) pairs)."""
    from wearfilter.clutch import contact_time_curve

    return contact_time_curve(params, command)


@functools.lru_cache(maxsize=4)
def engagement_table(params, command, wear_top: float = 6e-3):
    """The engagement-conditions table of a clutch and command, tabulated over wear from 0
    to ``wear_top`` [m] every 1.5 mm (cached, 4 most recent)."""
    from wearfilter.clutch import EngagementTable

    n = max(2, int(round(wear_top / 1.5e-3)) + 1)
    return EngagementTable(params, command, wear=np.linspace(0.0, wear_top, n))


def check_kinds(measurements: object) -> tuple[str, ...]:
    """The measurement kinds as a tuple of distinct names from :data:`MEASUREMENTS`."""
    meas = (measurements,) if isinstance(measurements, str) else tuple(measurements)
    if not meas or any(m not in MEASUREMENTS for m in meas) or len(set(meas)) != len(meas):
        raise ValueError(
            f"measurements = {measurements!r} is invalid: expected a non-empty tuple of "
            f"distinct names from {list(MEASUREMENTS)}"
        )
    return meas


class ClutchReadings:
    """The measurement part of the clutch model: stroke growth and/or contact time.

    Parameters
    ----------
    kinds : tuple of {"stroke", "contact_time"}
        The readings, in measurement order.
    stroke_sd : float
        Stroke noise sd [m].
    contact_time_sd : float
        Contact-time noise sd [s].
    params, command : ClutchParams, EngagementCommand
        Clutch and valve command of the contact-time curve.

    Notes
    -----
    ``stroke``: :math:`y = w + v`; ``contact_time``: :math:`y = t_c(w) + v` with the
    tabulated curve :math:`t_c`; independent Gaussian noise.
    """

    def __init__(self, kinds, stroke_sd: float, contact_time_sd: float, params, command):
        self.kinds = check_kinds(kinds)
        self.stroke_sd = check_positive("stroke_sd", stroke_sd, "m")
        self.contact_time_sd = check_positive("contact_time_sd", contact_time_sd, "s")
        self.params, self.command = params, command
        self.names = tuple(MEASUREMENTS[m][0] for m in self.kinds)
        self.units = tuple(MEASUREMENTS[m][1] for m in self.kinds)

    @property
    def curve(self):
        """The tabulated contact time vs wear (built on first use)."""
        return contact_curve(self.params, self.command)

    def _sd(self, kind: str) -> float:
        return self.stroke_sd if kind == "stroke" else self.contact_time_sd

    def _h(self, kind: str, wear: np.ndarray) -> np.ndarray:
        return wear if kind == "stroke" else self.curve(wear)

    def measure(self, wear: np.ndarray) -> np.ndarray:
        """Noise-free readings (n, m) of wear values (n,) [m]."""
        return np.column_stack([self._h(k, wear) for k in self.kinds])

    def cov(self) -> np.ndarray:
        """Measurement covariance (m, m), diagonal (one read-only array per readings)."""
        c = self.__dict__.get("_cov")
        if c is None:
            c = np.diag(np.square([self._sd(k) for k in self.kinds]))
            c.setflags(write=False)
            self._cov = c
        return c

    def loglik(self, y: np.ndarray, wear: np.ndarray) -> np.ndarray:
        """:math:`\\log p(y \\mid w_i)` (n,) of readings ``y`` (m,); NaN readings dropped."""
        out = np.zeros(wear.shape[0])
        for j, k in enumerate(self.kinds):  # at most two readings
            if np.isnan(y[j]):
                continue
            sd = self._sd(k)
            z = (y[j] - self._h(k, wear)) / sd
            out += -0.5 * z * z - math.log(sd) - 0.5 * math.log(2.0 * math.pi)
        return out

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """:math:`\\partial h / \\partial [w, K]` (m, 2) at a state ``x`` (2,)."""
        xa = check_array("x", x, shape=(2,))
        return np.array([[1.0, 0.0] if k == "stroke"
                         else [float(self.curve.derivative(xa[0])), 0.0] for k in self.kinds])


# --------------------------------------------------------------------------------------------
# the Kalman view
# --------------------------------------------------------------------------------------------
_H_STROKE = np.array([[1.0, 0.0]])
_H_STROKE.setflags(write=False)


class ClutchKalmanView:
    """The linear-Gaussian summary of the clutch process for the Kalman filters (a mixin).

    ``F(u) = [[1, g(u)], [0, 1]]``, ``H = [[1, 0]]`` (stroke readings only), ``Q(u)`` the
    process covariance at the prior mean of ``K`` and ``R`` the reading covariance.  The
    host class provides ``_gain(u)``, ``process_cov``, ``measurement_cov``, ``K_prior`` and
    ``readings``.
    """

    def F(self, u: Inputs = None) -> np.ndarray:
        """Transition matrix [[1, g(u)], [0, 1]] (the Kalman filter's view)."""
        return np.array([[1.0, self._gain(u)], [0.0, 1.0]])

    def H(self, u: Inputs = None) -> np.ndarray:
        """Measurement matrix of the linear (stroke-only) model."""
        if self.readings.kinds != ("stroke",):
            raise TypeError("H(u) exists only for stroke measurements (contact time is "
                            "nonlinear: use the extended or unscented Kalman filter)")
        return _H_STROKE

    def Q(self, u: Inputs = None) -> np.ndarray:
        """Process covariance at the prior mean of K (the Kalman filter's view)."""
        return self.process_cov(np.array([0.0, self.K_prior[0]]), u)

    def R(self, u: Inputs = None) -> np.ndarray:
        """Measurement covariance."""
        return self.measurement_cov(u)

    @property
    def is_linear_gaussian(self) -> bool:
        """True with stroke readings only."""
        return self.readings.kinds == ("stroke",)

    def transition_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """``F(u)`` (the transition is linear in the state)."""
        return self.F(u)


# --------------------------------------------------------------------------------------------
# future usage
# --------------------------------------------------------------------------------------------
def future_inputs(table, usage, n_steps: int, x_mean: np.ndarray, hardness: float, *,
                  start: int = 0, start_temp: float | None = None, seed: int = 0
                  ) -> pd.DataFrame:
    """Inputs of ``n_steps`` future engagements under a usage profile.

    The profile's schedule from engagement ``start`` (drawn with ``seed``) is walked
    through the conditions ``table`` from the mean wear and K ``x_mean`` and the plate
    temperature ``start_temp`` [K] (default: the schedule's ambient temperature).  The
    columns are those of :func:`~wearfilter.world.wear_inputs` plus ``start_temp`` [K], the
    table's plate temperature before each engagement, and the schedule's ``ambient_temp``
    [K].
    """
    sched = usage.schedule(int(n_steps), rng=seed, start=start)
    t0 = float(sched["ambient_temp"].iloc[0]) if start_temp is None else float(start_temp)
    proj = table.project(sched, start_temp=t0, wear=max(float(x_mean[0]), 0.0),
                         wear_coefficient=max(float(x_mean[1]), 0.0), hardness=hardness)
    return wear_inputs(proj).assign(start_temp=proj["start_temp"].to_numpy(float),
                                    ambient_temp=sched["ambient_temp"].to_numpy(float))
