"""The clutch wear state-space model driven by the Monte Carlo Archard process.

Overview
--------
:class:`ClutchWearModel` tracks ``x = [wear, K]`` over engagements: the transition is the
Monte Carlo Archard wear increment of :mod:`wearfilter.wear` with per-particle draws, the
measurements are the stroke growth (linear) and/or the contact time (nonlinear, tabulated
from the simulator).

The recommended import is::

    from wearfilter.estimation import ClutchWearModel
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from wearfilter.estimation.beliefs import GaussianBelief
from wearfilter.estimation.clutch_parts import (
    PRIOR_SEED,
    WEAR_INPUTS,
    ClutchKalmanView,
    ClutchReadings,
    check_kinds,
    engagement_table,
    future_inputs,
    relative_variance,
    run_data,
    wear_coefficient_prior,
    wear_conditions,
)
from wearfilter.estimation.ssm import Inputs, StateSpaceModel
from wearfilter.estimation.wear_paths import (
    normal_form,
    substream_key,
    wear_paths,
)
from wearfilter.util import RNGLike, as_generator, check_int, check_nonnegative, check_positive

__all__ = ["ClutchWearModel", "WEAR_INPUTS"]

class ClutchWearModel(ClutchKalmanView, StateSpaceModel):
    """State-space model of clutch plate wear driven by the Monte Carlo Archard process.

    State ``x = [wear, K]``: the stack-thickness loss [m] (the growth of the engagement
    stroke) and the athermal wear coefficient ``K`` [-], expressed at the nominal hardness
    ``H0`` (only ``K / H`` is observable from wear, so the filters estimate
    ``K_true H0 / H_true``).  ``K`` is a static parameter.

    Transition for engagement ``k`` with measured inputs ``u_k`` (normal load ``W``, sliding
    distance ``L``, sliding speed ``v``, virtual plate temperature ``T``), exactly the Monte
    Carlo Archard model of :class:`wearfilter.wear.MonteCarloArchard` with per-particle draws
    of the engagement-scoped parameters (load and distance sensor errors, temperature error,
    engagement scatter ``s``)::

        K_k   = K s_k + K_ox(T + e_T, v)                      (fused coefficient)
        wear' = wear + N_if K_k W (1 + e_W) L (1 + e_L) / (3 H0 A_face)     (eq. 16)

    Measurements (each usable alone or together, NaN = missing):

    * ``stroke``: the engagement-stroke growth ``stroke - gap_new`` [m] read at the next
      contact, linear: ``y = wear + v``, ``v ~ N(0, stroke_sd^2)``;
    * ``contact_time``: the time to contact [s], nonlinear: ``y = t_c(wear) + v`` with
      ``t_c`` tabulated from the simulator (:func:`wearfilter.clutch.contact_time_curve`).

    For the Gaussian filters the process is summarised by its first two moments:
    ``F(u) = [[1, g], [0, 1]]`` with ``g = N_if W L / (3 H0 A_face)``, the additive oxidative
    term in :meth:`transition_mean`, and ``Q = diag(g^2 (K^2 V_m + ...), q_K)`` with the
    relative variance ``V_m = E[s^2] E[(1+e_W)^2] E[(1+e_L)^2] - 1`` of the multiplicative
    noise.  With stroke measurements only the model is linear-Gaussian in this summary
    (``is_linear_gaussian``): the Kalman filter uses ``F``, ``H``, ``R`` exactly and ``Q`` at
    the prior mean of ``K`` and ignores the oxidative offset (negligible below ~500 K).

    Parameters
    ----------
    params : ClutchParams, optional
        The clutch (gap_new, face area, interfaces).
    wear_model : MonteCarloArchard, optional
        Its parameter laws give the prior of ``K`` (athermal mechanisms, scaled to ``H0``)
        and the engagement-scoped noise; its oxidative mechanism (if any) is kept.
    measurements : tuple of {"stroke", "contact_time"}
        Which readings the model explains.
    stroke_sd : float [m], contact_time_sd : float [s]
        Measurement noise.
    wear_limit : float [m]
        Failure threshold on the wear state.
    K_prior : (mean, sd), optional
        Override the prior of ``K`` (log-normal with this mean and sd).
    K_noise : float [-]
        Standard deviation of an optional random walk of ``K`` per engagement (0: static).
    hardness : float [Pa]
        Nominal hardness H0.
    command : EngagementCommand, optional
        Valve command template (for the contact-time curve and the conditions table).
    inputs, measurements_data : optional
        The run's inputs table and measurement array (set by :meth:`from_run`).
    truth : dict, optional
        The run's truth record (kept for studies).
    prior_rng : numpy.random.Generator, int or None
        Random source of the 40,000-draw Monte Carlo prior of ``K`` when ``K_prior`` is not
        given (:func:`~wearfilter.estimation.clutch_parts.wear_coefficient_prior`); default
        the fixed seed :data:`~wearfilter.estimation.clutch_parts.PRIOR_SEED`, so that
        models built alike have the same prior.
    """

    def __init__(
        self,
        params=None,
        wear_model=None,
        *,
        measurements: Sequence[str] = ("stroke",),
        stroke_sd: float = 20e-6,
        contact_time_sd: float = 1e-3,
        wear_limit: float = 3.5e-3,
        K_prior: tuple[float, float] | None = None,
        K_noise: float = 0.0,
        hardness: float = 1.0e9,
        command=None,
        inputs: pd.DataFrame | None = None,
        measurements_data: np.ndarray | None = None,
        truth: dict | None = None,
        prior_rng: RNGLike = PRIOR_SEED,
    ) -> None:
        from wearfilter.clutch import ClutchParams, EngagementCommand
        from wearfilter.wear import Adhesive, FusedWearCoefficient, MonteCarloArchard

        self.params = ClutchParams() if params is None else params
        self.command = EngagementCommand() if command is None else command
        self.wear_model = MonteCarloArchard() if wear_model is None else wear_model
        self.readings = ClutchReadings(measurements, stroke_sd, contact_time_sd, self.params,
                                       self.command)
        self.wear_limit = check_positive("wear_limit", wear_limit, "m")
        self.K_noise = check_nonnegative("K_noise", K_noise, "-")
        self.hardness = check_positive("hardness", hardness, "Pa")
        self.inputs = inputs
        self.measurements = measurements_data
        self.truth = dict(truth or {})
        # process: the fused coefficient keeps the oxidative mechanism of the wear model and
        # replaces the athermal mechanisms by the estimated K
        mechs = [Adhesive(param="K", name="athermal")]
        mechs += [m for m in getattr(self.wear_model.coefficient, "mechanisms", ())
                  if m.name == "oxidative"]
        self._coef = FusedWearCoefficient(tuple(mechs))
        self._eng = {p.name: p for p in self.wear_model.parameters.scoped("engagement")}
        # (per-law constants of the forecast propagation, computed once)
        scatter = self._eng.get("scatter")
        self._scatter_law = None if scatter is None else normal_form(scatter.dist)
        temp = self._eng.get("temp_error")
        self._temp_sd = None if temp is None else float(temp.dist.std())
        self._scale = self.params.n_interfaces / (3.0 * self.hardness * self.params.face_area)
        self._vm = relative_variance(self._eng)
        if K_prior is None:
            K_prior = wear_coefficient_prior(self.wear_model, self.params, self.hardness,
                                             rng=prior_rng)
        km = check_positive("K_prior mean", K_prior[0], "-")
        ks = check_positive("K_prior sd", K_prior[1], "-")
        self.K_prior = (km, ks)
        self._log_sigma = math.sqrt(math.log1p((ks / km) ** 2))
        self._log_mu = math.log(km) - 0.5 * self._log_sigma**2
        super().__init__(
            state_names=("wear", "K"),
            state_units=("m", "-"),
            measurement_names=self.readings.names,
            measurement_units=self.readings.units,
            static_states=("K",) if self.K_noise == 0 else (),
            threshold=("wear", self.wear_limit),
        )
        self._belief0 = GaussianBelief([0.0, km], np.diag([0.0, ks * ks]), self.state_names)

    @property
    def measurement_kinds(self) -> tuple[str, ...]:
        """The readings the model explains, in measurement order."""
        return self.readings.kinds

    @property
    def stroke_sd(self) -> float:
        """Stroke reading noise sd [m]."""
        return self.readings.stroke_sd

    @property
    def contact_time_sd(self) -> float:
        """Contact-time reading noise sd [s]."""
        return self.readings.contact_time_sd

    def archard_process(self):
        """The :class:`~wearfilter.wear.MonteCarloArchard` process that :meth:`transition`
        reproduces: ``K`` (its prior law) and ``H0`` replace the wear model's path laws."""
        from scipy import stats

        from wearfilter.wear import MonteCarloArchard, UncertainParameter

        path = [p.name for p in self.wear_model.parameters.scoped("path")]
        prior = stats.lognorm(s=self._log_sigma, scale=math.exp(self._log_mu))
        return MonteCarloArchard(
            self._coef,
            self.wear_model.parameters.without(*path).replace(
                UncertainParameter("K", prior, "-", "path",
                                   "athermal wear coefficient at H0 (prior)"),
                UncertainParameter("H", stats.norm(self.hardness, 1e-9 * self.hardness), "Pa",
                                   "path", "nominal hardness H0"),
            ),
            n_samples=self.wear_model.n_samples,
        )

    # -- construction from a run ----------------------------------------------------------
    @classmethod
    def from_run(cls, run, *, measurements: Sequence[str] = ("stroke",), wear_model=None,
                 params=None, **kw) -> ClutchWearModel:
        """The model with a run's measured inputs and measurements attached.

        ``model.inputs`` (DataFrame, one row per engagement: :data:`WEAR_INPUTS` from the
        measured operating data and the virtual temperature) and ``model.measurements``
        ((T, m) array: the stroke growth and/or contact time read at the *next* engagement's
        contact, which sees the wear after this engagement; the last row is NaN).  Noise
        levels default to the run's sensor model.  Use
        ``filter.run(model.measurements, model.inputs)``.
        """
        from wearfilter.clutch import ClutchParams

        p = params or ClutchParams(gap_new=float(run.truth.get("gap_new", 2e-3)))
        meas = check_kinds(measurements)
        inputs, data = run_data(run, meas, p)
        kw.setdefault("stroke_sd", run.sensors.stroke_sd or 1e-9)
        kw.setdefault("contact_time_sd", run.sensors.contact_time_sd or 1e-9)
        kw.setdefault("wear_limit", run.truth.get("wear_limit", 3.5e-3))
        return cls(p, wear_model, measurements=meas, inputs=inputs, measurements_data=data,
                   truth=run.truth, **kw)

    # -- prior ------------------------------------------------------------------------------
    def sample_initial(self, n: int, *, rng: RNGLike = None) -> np.ndarray:
        """Initial cloud: wear 0 (new plates) and log-normal K with the prior mean and sd."""
        g = as_generator(rng)
        n = check_int("n", n, 1)
        return np.column_stack([np.zeros(n), g.lognormal(self._log_mu, self._log_sigma, n)])

    def initial_belief(self) -> GaussianBelief:
        return self._belief0

    # -- process ---------------------------------------------------------------------------
    def _gain(self, u: Inputs) -> float:
        """g = N_if W L / (3 H0 A_face) [m] per unit K."""
        if not u:
            return 0.0
        return self._scale * float(u["load"]) * float(u["sliding_distance"])

    def _oxidative(self, u: Inputs) -> float:
        """The oxidative coefficient K_ox(T, v) of one engagement [-] (0 without one)."""
        if not u or len(self._coef.mechanisms) == 1:
            return 0.0
        ox = self._coef.mechanisms[1]
        return float(ox.value(float(u["temperature"]), float(u["sliding_speed"])))

    def transition_mean(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        x = self._states(x)
        g = self._gain(u)
        out = x.copy()
        out[:, 0] = x[:, 0] + g * (x[:, 1] + self._oxidative(u))  # wear' = wear + g K
        return out

    def process_cov(self, x_mean: np.ndarray, u: Inputs = None) -> np.ndarray:
        """diag(g^2 (K + K_ox)^2 V_m, K_noise^2) at the mean state."""
        g = self._gain(u)
        k = float(np.asarray(x_mean)[1]) + self._oxidative(u)
        return np.array([[g * g * k * k * self._vm, 0.0], [0.0, self.K_noise**2]])

    def increments(self, K: np.ndarray, us: Sequence[Inputs], *, rng: RNGLike = None,
                   eps: Mapping[str, np.ndarray] | None = None,
                   measured_inputs: bool = True) -> np.ndarray:
        """Monte Carlo Archard wear increments (T, n) [m] for coefficients K (n,).

        Parameters
        ----------
        K : (n,) or (T, n) ndarray
            Wear coefficients of the particles / sample paths (per engagement if 2-D).
        us : sequence of T input mappings
            Engagement conditions.
        eps : mapping of (T, n) arrays, optional
            Pre-drawn engagement-scoped parameters (exact tests).
        measured_inputs : bool
            True when ``us`` are *measured* operating data (filtering): the load, distance
            and temperature sensor errors are sampled.  False for predicted conditions
            (forecasting from the conditions table): only the physical engagement scatter
            and the virtual-temperature model error apply.

        Notes
        -----
        The temperature error only acts through the oxidative term; when that term is below
        1e-4 of the median K even at the hottest engagement plus three error standard
        deviations, it is evaluated at the nominal temperature without drawing the error
        (a saving of one random draw per particle and step; the relative effect on the wear
        increment is below 1e-4 times the bias factor E[exp(Q e / R T^2)] - 1, itself below
        1 for temperature errors of 10 K at 450 K).
        """
        K = np.maximum(np.asarray(K, dtype=float), 0.0)
        n = K.shape[-1]
        cond = wear_conditions(us, self.params)
        if eps is None:
            g = as_generator(rng)
            skip = set() if measured_inputs else {"load_error", "distance_error"}
            if "temp_error" in self._eng and self._oxidation_negligible(cond, K):
                skip.add("temp_error")
            eps = {name: p.sample((cond.n, n), g) for name, p in self._eng.items()
                   if name not in skip}
        return self._archard(K, cond, eps)

    def _gain_kox(self, cond, eps):
        """``(g (T,) [m], K_ox (T, 1) or (T, n), or None)``: the Archard gain per unit
        coefficient and the oxidative coefficient of each engagement (and path)."""
        from wearfilter.wear import archard_volume

        gain = self._scale * 3.0 * self.hardness * archard_volume(
            1.0, cond.load, cond.sliding_distance, self.hardness
        )
        if len(self._coef.mechanisms) == 1:
            return gain, None
        T = cond.temperature[:, None]
        if "temp_error" in eps:
            T = np.maximum(T + eps["temp_error"], 1.0)
        return gain, self._coef.mechanisms[1].value(T, cond.sliding_speed[:, None])

    def _archard(self, K, cond, eps) -> np.ndarray:
        """The Monte Carlo Archard increment of :class:`wearfilter.wear.MonteCarloArchard`,
        factored for speed (one pass over the (T, n) draws)::

            dh = s N_if (K + K_ox(T + e_T, v)) W (1 + e_W) L (1 + e_L) / (3 H0 A_face)
        """
        gain, kox = self._gain_kox(cond, eps)
        gain = gain[:, None]
        dh = np.atleast_2d(K) * gain if kox is None else (np.atleast_2d(K) + kox) * gain
        if "load_error" in eps:
            dh = dh * np.maximum(1.0 + eps["load_error"], 0.0)
        if "distance_error" in eps:
            dh = dh * np.maximum(1.0 + eps["distance_error"], 0.0)
        if "scatter" in eps:
            dh = dh * eps["scatter"]
        return np.broadcast_to(dh, (cond.n, K.shape[-1]))

    def _forecast_wear(self, K, us, g, wear0, out, kcol) -> bool:
        """Fill ``out[:, :, 0]`` with the forecast wear paths (and ``out[:, :, 1]`` with
        ``kcol`` (n,) unless it is empty), compiled; False (nothing drawn) when the
        engagement laws are not the ones it handles.

        The law and the arithmetic of ``cumsum(increments(K, us, measured_inputs=False))``:
        the temperature error (when drawn) from ``g`` first, then the scatter, normal or
        log-normal (as :meth:`wearfilter.wear.UncertainParameter.sample` forms it), from the
        per-block substreams of :func:`~wearfilter.estimation.wear_paths.wear_paths` keyed by
        one draw of ``g``: the same seed gives the same paths, whatever the number of threads.
        """
        law = self._scatter_law
        if law is None or not set(self._eng) <= {"temp_error", "load_error",
                                                  "distance_error", "scatter"}:
            return False
        K = np.maximum(np.asarray(K, dtype=float), 0.0)
        cond = wear_conditions(us, self.params)
        n = K.shape[-1]
        names = [k for k in self._eng if k not in ("load_error", "distance_error")]
        if "temp_error" in names and self._oxidation_negligible(cond, K):
            names.remove("temp_error")
        if names[-1] != "scatter":  # the scatter must be the last law drawn
            return False
        eps = {k: self._eng[k].sample((cond.n, n), g) for k in names[:-1]}
        gain, kox = self._gain_kox(cond, eps)
        kox = np.empty((0, 0)) if kox is None else np.ascontiguousarray(kox, dtype=float)
        kcol = np.ascontiguousarray(kcol, dtype=float)
        wear0 = np.ascontiguousarray(wear0, dtype=float)
        wear_paths(substream_key(g), law[0] == "lognorm", law[1], law[2], law[3],
                   np.atleast_2d(K), gain, kox, wear0, kcol, out)
        return True

    def _oxidation_negligible(self, cond, K) -> bool:
        """True when the oxidative coefficient at the hottest engagement plus three
        temperature-error sd is below 1e-4 of the median of ``K``."""
        if len(self._coef.mechanisms) == 1:
            return True
        ox = self._coef.mechanisms[1]
        sd = self._temp_sd
        t_hot = float(np.max(cond.temperature)) + 3.0 * sd
        v_min = float(np.min(cond.sliding_speed))
        k_ox = float(ox.value(t_hot, max(v_min, 1e-3)))
        if K.size:  # the median of K lies within [min, max]: decide from these if they do
            if k_ox < 1e-4 * max(float(K.min()), 1e-300):
                return True
            if k_ox >= 1e-4 * max(float(K.max()), 1e-300):
                return False
        k_ref = float(np.median(K)) if K.size else 0.0
        return bool(k_ox < 1e-4 * max(k_ref, 1e-300))

    def transition(self, x: np.ndarray, u: Inputs = None, *, rng: RNGLike = None,
                   eps: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """Monte Carlo Archard step of the whole cloud (per-particle parameter draws)."""
        x = self._states(x)
        out = x.copy()
        if u:
            e1 = None if eps is None else {k: np.atleast_2d(v) for k, v in eps.items()}
            out[:, 0] = x[:, 0] + self.increments(x[:, 1], [u], rng=rng, eps=e1)[0]
        if self.K_noise > 0:
            out[:, 1] = x[:, 1] + self.K_noise * as_generator(rng).standard_normal(x.shape[0])
        return out

    def propagate(self, x: np.ndarray, inputs: Sequence[Inputs], *,
                  rng: RNGLike = None) -> np.ndarray:
        """Forecast propagation, all steps at once: wear = wear + cumsum of (T, n) increments.

        The inputs are *predicted* conditions of future engagements (from the conditions
        table), so no sensor errors are sampled (``measured_inputs=False``); the physical
        engagement scatter and the uncertainty of K (the spread of the cloud) remain.  The
        draws and the running sum are compiled
        (:mod:`wearfilter.estimation.wear_paths`): the law of the vectorised numpy
        evaluation, the scatter drawn from deterministic per-block substreams (shared out
        over threads; the numbers depend only on the seed).
        """
        x = self._states(x)
        us = inputs if hasattr(inputs, "as_array") else list(inputs)  # (forecast steps)
        g = as_generator(rng)
        if self.K_noise > 0:
            # random-walk coefficient: K before engagement t is K_0 + K_noise * (sum of t
            # standard normals), the same law as stepping transition() (vectorised)
            steps = self.K_noise * g.standard_normal((len(us), x.shape[0]))
            K_path = x[None, :, 1] + np.cumsum(steps, axis=0) - steps
            K, K_after = K_path, K_path[-1] + steps[-1]
        else:
            K, K_path = x[:, 1], None
        out = np.empty((len(us),) + x.shape)
        kcol = x[:, 1] if K_path is None else np.empty(0)
        if us and self._forecast_wear(K, us, g, x[:, 0], out, kcol):
            if K_path is None:
                return out
        else:
            dh = self.increments(K, us, rng=g, measured_inputs=False)
            np.cumsum(dh, axis=0, out=out[:, :, 0])
            out[:, :, 0] += x[None, :, 0]
        if K_path is None:
            out[:, :, 1] = x[None, :, 1]
        else:
            out[:-1, :, 1] = K_path[1:]
            out[-1, :, 1] = K_after
        return out

    @property
    def monotone_threshold_state(self) -> bool:
        """True when the wear never decreases along a forecast path: every increment
        ``(K + K_ox) g s`` is >= 0 (``K`` is clipped at 0, the sensor-error factors at 0)
        when the engagement scatter ``s`` cannot be negative (its law's support starts at
        0 or above); :func:`~wearfilter.prognostics.forecast_rul` then finds crossings from
        the end of each block."""
        scatter = self._eng.get("scatter")
        return scatter is None or bool(scatter.dist.support()[0] >= 0.0)

    # -- measurement (delegated to the readings) ---------------------------------------------
    @property
    def contact_curve(self):
        """The tabulated contact time vs wear (built on first use, cached per clutch)."""
        return self.readings.curve

    def measure(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return self.readings.measure(self._states(x)[:, 0])

    def measurement_cov(self, u: Inputs = None) -> np.ndarray:
        return self.readings.cov()

    def loglik(self, y: np.ndarray, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """Gaussian log-likelihood with independent readings (NaN components dropped)."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        if y.shape != (self.n_measurements,):
            return super().loglik(y, x, u)
        return self.readings.loglik(y, self._states(x)[:, 0])

    def measurement_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return self.readings.jacobian(x)

    # -- future usage -------------------------------------------------------------------------
    @property
    def table(self):
        """The engagement-conditions table (built on first use, cached per clutch)."""
        return engagement_table(self.params, self.command,
                                max(6e-3, 1.2 * self.wear_limit))

    def future_inputs(self, usage, n_steps: int, x_mean=None, *, start: int = 0,
                      start_temp: float | None = None, seed: int = 0) -> pd.DataFrame:
        """Inputs of ``n_steps`` future engagements under a usage profile.

        The profile's schedule from engagement ``start`` is walked through the conditions
        table from the current mean wear and K (``x_mean``, default the prior mean) and
        plate temperature (``start_temp``, default the ambient temperature); see
        :func:`~wearfilter.estimation.clutch_parts.future_inputs`.
        """
        xm = self._belief0.mean if x_mean is None else np.asarray(x_mean, dtype=float)
        return future_inputs(self.table, usage, n_steps, xm, self.hardness, start=start,
                             start_temp=start_temp, seed=seed)
