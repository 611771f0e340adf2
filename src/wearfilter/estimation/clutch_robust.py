"""A clutch wear model for a world the estimator does not know: bias, thermal growth, K(T).

Overview
--------
:class:`ClutchRobustModel` tracks ``x = [wear, K, K_T, bias, expansion]`` over engagements:

* ``wear`` [m] -- the stack-thickness loss;
* ``K`` [-] -- the wear coefficient at the reference temperature ``T_ref``, a random walk
  with standard deviation ``noise.K_walk`` per engagement (drift of the wear rate: a
  protective layer, a changing friction regime);
* ``K_T`` [1/K] -- the linear temperature sensitivity of the wear coefficient, a static
  parameter: the coefficient of engagement ``k`` is ``K + K_T dT_k`` with ``dT_k = T_k -
  T_ref``, ``T_k`` the virtual peak plate temperature of the engagement (``thermal_input=
  "peak"``), or ``dT_k = (T_k - T_amb,k) - (T_ref - 293.15 K)``, the peak's rise above the
  day's ambient ``T_amb,k`` (``thermal_input="rise"``: the engagement's own heating, not
  the season's; the studies' choice, see ``docs/estimation.md``) (0 and no variance in
  the constant-``K`` form, ``temperature_dependent=False``);
* ``bias`` [m] -- the stroke sensor's calibration offset, a random walk with standard
  deviation ``noise.bias_walk`` per engagement;
* ``expansion`` [m/K] -- the thermal growth of the stack per kelvin of plate temperature at
  the reading, a static parameter;
* ``K_run`` [-] -- the excess coefficient of running-in (before a protective layer has
  formed), decaying as ``exp(-n / run_in)`` with the engagement count ``n``, a static
  parameter (0 and no variance without running-in, ``running_in=False``); by default
  independent of ``K`` with mean 0, or a share of the unit's own coefficient (``K_run =
  rho K``, ``RobustPrior.K_run_ratio``: the studies' choice, the share's law learned on
  the training fleet at each time constant, see ``docs/estimation.md``).

Transition (engagement ``k``, Archard gain ``g_k = N_if W L / (3 H0 A_face)``)::

    wear' = wear + g_k (K + K_T dT_k + K_run exp(-k / run_in)) s_k (1 + e_W) (1 + e_L)
    K'    = K + q_K eps,      bias' = bias + q_b eps,      K_T, expansion static

Measurement (the stroke growth read at the next contact, plate temperature ``T_r`` then)::

    y = wear + bias - expansion (T_r - T_cal) + v,     v ~ N(0, stroke_sd^2)

The model is linear in the state, so the Kalman filter is exact on its two-moment summary
(``F(u)``, ``H(u)``, ``Q(u)`` at the prior mean of ``K``, ``R``); the particle filter uses the
multiplicative Monte Carlo increment, a floor of the coefficient at zero and (by default in
the studies) a Student-t likelihood for the outliers.  Forecasts (:meth:`propagate`)
continue the random walk of ``K`` into the future and never see the bias or the thermal
growth: those are measurement effects.  ``T_r`` is the step input ``reading_temp``
(:func:`reading_temperatures`: the virtual peak temperature cooled over the idle time).

The noise intensities are not set by hand: :mod:`wearfilter.estimation.clutch_learn` learns
them from a training fleet by maximum marginal likelihood.

The recommended import is::

    from wearfilter.estimation import ClutchRobustModel, RobustNoise
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from wearfilter.estimation.beliefs import GaussianBelief
from wearfilter.estimation.clutch_parts import (
    PRIOR_SEED,
    engagement_table,
    future_inputs,
    relative_variance,
    run_data,
    wear_conditions,
)
from wearfilter.estimation.ssm import Inputs, StateSpaceModel
from wearfilter.util import (
    RNGLike,
    as_generator,
    check_finite,
    check_int,
    check_nonnegative,
    check_positive,
)

__all__ = ["ClutchRobustModel", "RobustNoise", "RobustPrior", "reading_temperatures",
           "ROBUST_STATES", "THERMAL_INPUTS"]

#: the states of :class:`ClutchRobustModel`, in order
ROBUST_STATES = ("wear", "K", "K_T", "bias", "expansion", "K_run")
#: what ``K_T`` multiplies: the peak plate temperature, or its rise above the ambient
THERMAL_INPUTS = ("peak", "rise")
#: the ambient temperature [K] at which the ``"rise"`` regressor's rise is ``T_ref - 293.15``
_AMBIENT_REF = 293.15


@dataclass(frozen=True)
class RobustNoise:
    """Noise intensities of :class:`ClutchRobustModel` (learned, see ``clutch_learn``).

    Attributes
    ----------
    K_walk : float [-]
        Standard deviation of the random walk of ``K`` per engagement.
    stroke_sd : float [m]
        Standard deviation of the stroke reading noise.
    bias_walk : float [m]
        Standard deviation of the random walk of the sensor bias per engagement.
    K_scale : float [-]
        Prior mean of ``K`` relative to the wear model's prior mean (a fleet-level level
        shift of the coefficient, e.g. a wear-rate multiplier the model does not have).
    run_in : float [engagements]
        Time constant of the running-in transient ``K_run exp(-n / run_in)``.
    """

    K_walk: float = 0.0
    stroke_sd: float = 20e-6
    bias_walk: float = 0.0
    K_scale: float = 1.0
    run_in: float = 200.0

    def __post_init__(self) -> None:
        check_nonnegative("K_walk", self.K_walk, "-")
        check_positive("stroke_sd", self.stroke_sd, "m")
        check_nonnegative("bias_walk", self.bias_walk, "m")
        check_positive("K_scale", self.K_scale, "-")
        check_positive("run_in", self.run_in, "engagements")

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class RobustPrior:
    """Prior of the augmented states (what an engineer knows before any reading).

    Attributes
    ----------
    K_T_rel_sd : float [1/K]
        Prior sd of ``K_T`` relative to the prior mean of ``K`` (0.01: a coefficient that may
        change by about 1 % per kelvin).
    K_run_rel_sd : float [-]
        Prior sd of the running-in excess ``K_run`` relative to the prior mean of ``K``
        (with ``K_run_ratio``: the sd of the ratio ``K_run / K``).
    K_run_ratio : float or None [-]
        None (the default): ``K_run`` is independent of ``K``, mean 0.  A value ``r``: the
        excess is a share of the unit's own coefficient, ``K_run = rho K`` with ``rho ~
        N(r, K_run_rel_sd^2)`` independent of ``K`` (a unit that wears faster runs in with a
        larger excess); the Gaussian view carries its two moments, ``E K_run = r E K``,
        ``cov(K, K_run) = r var K``, ``var K_run = r^2 var K + K_run_rel_sd^2 E K^2``
        (the value a training fleet gives: :func:`~wearfilter.estimation.learn_noise`'s
        ``run_in_ratio``).
    bias_sd : float [m]
        Prior sd of the initial calibration offset.
    expansion_mean, expansion_sd : float [m/K]
        Prior mean and sd of the thermal growth of the stroke per kelvin.
    T_ref : float [K]
        Reference temperature of ``K``.
    T_cal : float [K]
        Temperature at which the stroke sensor was calibrated.
    """

    K_T_rel_sd: float = 0.01
    K_run_rel_sd: float = 0.5
    K_run_ratio: float | None = None
    bias_sd: float = 50e-6
    expansion_mean: float = 0.0
    expansion_sd: float = 3e-6
    T_ref: float = 350.0
    T_cal: float = 293.15

    def __post_init__(self) -> None:
        check_nonnegative("K_T_rel_sd", self.K_T_rel_sd, "1/K")
        check_nonnegative("K_run_rel_sd", self.K_run_rel_sd, "-")
        if self.K_run_ratio is not None:
            check_finite("K_run_ratio", self.K_run_ratio, "-")
        check_nonnegative("bias_sd", self.bias_sd, "m")
        check_finite("expansion_mean", self.expansion_mean, "m/K")
        check_nonnegative("expansion_sd", self.expansion_sd, "m/K")
        check_positive("T_ref", self.T_ref, "K")
        check_positive("T_cal", self.T_cal, "K")


def reading_temperatures(run, params) -> np.ndarray:
    """Estimated plate temperature [K] at each reading of :func:`run_data` (row ``k``: the
    contact of engagement ``k + 1``): the virtual peak temperature of engagement ``k`` cooled
    over its idle time toward the ambient temperature (the last row repeats the one
    before)."""
    from wearfilter.clutch import cool_down

    e = run.engagements
    t = cool_down(params, e["peak_temp_virtual"].to_numpy(float),
                  e["ambient_temp"].to_numpy(float), e["idle_time"].to_numpy(float))
    return np.asarray(t, dtype=float)


class ClutchRobustModel(StateSpaceModel):
    """The augmented clutch wear model of the module Overview.

    Parameters
    ----------
    params : ClutchParams, optional
        The clutch (interfaces, face area).
    wear_model : MonteCarloArchard, optional
        Its path laws give the prior of ``K`` (:func:`wear_coefficient_prior`), its
        engagement laws the multiplicative noise.
    noise : RobustNoise, optional
        The noise intensities (learned ones in the studies).
    prior : RobustPrior, optional
        Prior of the augmented states.
    temperature_dependent : bool
        Whether ``K_T`` is free (prior sd ``prior.K_T_rel_sd`` times the mean of ``K``) or 0.
    running_in : bool
        Whether ``K_run`` is free (prior sd ``prior.K_run_rel_sd`` times the mean of ``K``)
        or 0.
    thermal_input : {"peak", "rise"}
        What ``K_T`` multiplies (module Overview): the peak plate temperature ``temperature``
        [K] of the inputs, or its rise above their ``ambient_temp`` [K] (which the inputs
        must then carry; :meth:`from_run` and :meth:`future_inputs` give it).
    wear_limit : float [m]
        Failure threshold on the wear state.
    hardness : float [Pa]
        Nominal hardness H0.
    K_prior : (mean, sd), optional
        Prior mean and sd of ``K`` before ``noise.K_scale`` (default: the wear model's).
    command : EngagementCommand, optional
        Valve command (conditions table of the forecasts).
    inputs, measurements_data, truth : optional
        The run's inputs (with ``reading_temp`` and ``engagement``), readings and truth
        (:meth:`from_run`).
    """

    def __init__(self, params=None, wear_model=None, *, noise: RobustNoise | None = None,
                 prior: RobustPrior | None = None, temperature_dependent: bool = True,
                 running_in: bool = True, thermal_input: str = "peak",
                 wear_limit: float = 3.5e-3,
                 hardness: float = 1.0e9, K_prior: tuple[float, float] | None = None,
                 command=None, inputs: pd.DataFrame | None = None,
                 measurements_data: np.ndarray | None = None, truth: dict | None = None,
                 prior_rng: RNGLike = PRIOR_SEED, _engagement: tuple | None = None) -> None:
        from wearfilter.clutch import ClutchParams, EngagementCommand
        from wearfilter.estimation.clutch_parts import wear_coefficient_prior
        from wearfilter.wear import MonteCarloArchard

        self.params = ClutchParams() if params is None else params
        self.command = EngagementCommand() if command is None else command
        self.wear_model = MonteCarloArchard() if wear_model is None else wear_model
        self.noise = RobustNoise() if noise is None else noise
        self.prior = RobustPrior() if prior is None else prior
        self.temperature_dependent = bool(temperature_dependent)
        self.running_in = bool(running_in)
        if thermal_input not in THERMAL_INPUTS:
            raise ValueError(f"thermal_input = {thermal_input!r}: expected one of "
                             f"{', '.join(THERMAL_INPUTS)}")
        self.thermal_input = thermal_input
        self.wear_limit = check_positive("wear_limit", wear_limit, "m")
        self.hardness = check_positive("hardness", hardness, "Pa")
        self.inputs, self.measurements, self.truth = inputs, measurements_data, dict(truth or {})
        if _engagement is None:  # the engagement noise and its relative variance V_m
            eng = {p.name: p for p in self.wear_model.parameters.scoped("engagement")
                   if p.name in ("scatter", "load_error", "distance_error")}
            _engagement = (eng, relative_variance(eng))
        self._eng, self._vm = _engagement
        self._scale = self.params.n_interfaces / (3.0 * self.hardness * self.params.face_area)
        if K_prior is None:
            K_prior = wear_coefficient_prior(self.wear_model, self.params, self.hardness,
                                             rng=prior_rng)
        self._K_base = (check_positive("K_prior mean", K_prior[0], "-"),
                        check_positive("K_prior sd", K_prior[1], "-"))
        km, ks = (v * self.noise.K_scale for v in self._K_base)
        self.K_prior = (km, ks)
        pr = self.prior
        kt_sd = pr.K_T_rel_sd * km if self.temperature_dependent else 0.0
        coupled = self.running_in and pr.K_run_ratio is not None
        kr_sd = pr.K_run_rel_sd * km if self.running_in and not coupled else 0.0
        mean = np.array([0.0, km, 0.0, 0.0, pr.expansion_mean, 0.0])
        cov = np.diag(np.square([0.0, ks, kt_sd, pr.bias_sd, pr.expansion_sd, kr_sd]))
        if coupled:  # K_run = rho K, rho ~ N(r, sd^2) independent of K: its two moments
            r, sr = pr.K_run_ratio, pr.K_run_rel_sd
            mean[5] = r * km
            cov[1, 5] = cov[5, 1] = r * ks * ks
            cov[5, 5] = r * r * ks * ks + sr * sr * (km * km + ks * ks)
        self._belief0 = GaussianBelief(mean, cov, ROBUST_STATES)
        # K is regularised with the static parameters too: its random walk is slow (the
        # learned ~1e-7 per engagement), and without the Liu-West kernel the particle
        # filter's cloud of K collapses onto a few ancestors (too narrow a forecast)
        static = ["K", "K_T", "expansion", "K_run"]
        super().__init__(state_names=ROBUST_STATES,
                         state_units=("m", "-", "1/K", "m", "m/K", "-"),
                         measurement_names=("stroke_growth",), measurement_units=("m",),
                         static_states=static, threshold=("wear", self.wear_limit))

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def from_run(cls, run, *, params=None, wear_model=None, **kw) -> ClutchRobustModel:
        """The model with a run's measured inputs (plus ``reading_temp`` and the
        ``engagement`` count) and stroke readings attached (see
        :func:`~wearfilter.estimation.clutch_parts.run_data`)."""
        from wearfilter.clutch import ClutchParams

        p = params or ClutchParams(gap_new=float(run.truth.get("gap_new", 2e-3)))
        inputs, data = run_data(run, ("stroke",), p)
        inputs = inputs.assign(reading_temp=reading_temperatures(run, p),
                               engagement=np.arange(len(inputs), dtype=float),
                               ambient_temp=run.engagements["ambient_temp"].to_numpy(float))
        kw.setdefault("wear_limit", run.truth.get("wear_limit", 3.5e-3))
        return cls(p, wear_model, inputs=inputs, measurements_data=data, truth=run.truth,
                   **kw)

    def with_noise(self, noise: RobustNoise, *, temperature_dependent: bool | None = None,
                   running_in: bool | None = None,
                   prior: RobustPrior | None = None) -> ClutchRobustModel:
        """The same model and data with other noise intensities (or model form, or prior);
        the wear model's engagement noise and its moments are reused (the noise fit builds
        one model per likelihood evaluation)."""
        td = self.temperature_dependent if temperature_dependent is None else temperature_dependent
        ri = self.running_in if running_in is None else running_in
        prior = self.prior if prior is None else prior
        return ClutchRobustModel(self.params, self.wear_model, noise=noise, prior=prior,
                                 temperature_dependent=td, running_in=ri,
                                 thermal_input=self.thermal_input,
                                 wear_limit=self.wear_limit, hardness=self.hardness,
                                 K_prior=self._K_base, command=self.command,
                                 inputs=self.inputs, measurements_data=self.measurements,
                                 truth=self.truth, _engagement=(self._eng, self._vm))

    # -- prior ------------------------------------------------------------------------------
    def initial_belief(self) -> GaussianBelief:
        return self._belief0

    def sample_initial(self, n: int, *, rng: RNGLike = None) -> np.ndarray:
        """Initial cloud: wear 0, log-normal ``K`` with the prior mean and sd, Gaussian
        ``K_T``, bias, expansion and ``K_run`` (with ``prior.K_run_ratio``: ``K_run = rho K``,
        ``rho`` Gaussian)."""
        g = as_generator(rng)
        n = check_int("n", n, 1)
        km, ks = self.K_prior
        s = math.sqrt(math.log1p((ks / km) ** 2))
        sd = np.sqrt(np.diag(self._belief0.cov))
        z = g.standard_normal((n, 4))
        K = g.lognormal(math.log(km) - 0.5 * s * s, s, n)
        if self.running_in and self.prior.K_run_ratio is not None:
            k_run = (self.prior.K_run_ratio + self.prior.K_run_rel_sd * z[:, 3]) * K
        else:
            k_run = sd[5] * z[:, 3]
        return np.column_stack([np.zeros(n), K, sd[2] * z[:, 0], sd[3] * z[:, 1],
                                self.prior.expansion_mean + sd[4] * z[:, 2], k_run])

    # -- process ----------------------------------------------------------------------------
    def _gain(self, u: Inputs) -> float:
        """g = N_if W L / (3 H0 A_face) [m] per unit K."""
        if not u:
            return 0.0
        return self._scale * float(u["load"]) * float(u["sliding_distance"])

    def thermal_regressor(self, temps, ambient=None) -> np.ndarray:
        """``dT`` [K] of the module Overview at peak temperatures ``temps`` [K]: ``T - T_ref``,
        or with ``thermal_input="rise"`` the rise above the ``ambient`` [K] minus
        ``T_ref - 293.15 K``."""
        dT = np.asarray(temps, dtype=float) - self.prior.T_ref
        if self.thermal_input == "rise":
            dT = dT - (np.asarray(ambient, dtype=float) - _AMBIENT_REF)
        return dT

    def _ambient(self, us: Sequence[Inputs]) -> np.ndarray | None:
        """The inputs' ``ambient_temp`` [K] where the thermal regressor needs it, else None."""
        if not (self.temperature_dependent and self.thermal_input == "rise"):
            return None
        try:
            return np.array([u["ambient_temp"] for u in us], dtype=float)
        except KeyError:
            raise KeyError("inputs lack 'ambient_temp' [K], which thermal_input='rise' "
                           "needs") from None

    def _features(self, temps, engagements, ambient=None) -> tuple:
        """(``dT`` [K] of the module Overview or 0, exp(-n / run_in) or 0) of engagements
        (arrays; ``ambient`` [K] needed with ``thermal_input="rise"``)."""
        dT = self.thermal_regressor(temps, ambient) if self.temperature_dependent else 0.0
        ph = (np.exp(-np.asarray(engagements, dtype=float) / self.noise.run_in)
              if self.running_in else 0.0)
        return dT, ph

    def _u_features(self, u: Inputs) -> tuple[float, float]:
        if not u:
            return 0.0, 0.0
        amb = self._ambient([u])
        dT, ph = self._features(u["temperature"], u.get("engagement", 0.0),
                                None if amb is None else amb[0])
        return float(dT), float(ph)

    def F(self, u: Inputs = None) -> np.ndarray:
        """Transition matrix: identity with ``wear += g (K + K_T (T - T_ref) + K_run
        exp(-n / run_in))``."""
        F = np.eye(6)
        g = self._gain(u)
        dT, ph = self._u_features(u)
        F[0, 1], F[0, 2], F[0, 5] = g, g * dT, g * ph
        return F

    def transition_mean(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return self._states(x) @ self.F(u).T

    def transition_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return self.F(u)

    def process_cov(self, x_mean: np.ndarray, u: Inputs = None) -> np.ndarray:
        """diag(g^2 K_u^2 V_m, K_walk^2, 0, bias_walk^2, 0, 0), ``K_u`` the coefficient of
        the engagement at the prior mean of ``K`` and the mean ``K_T`` and ``K_run``."""
        g = self._gain(u)
        dT, ph = self._u_features(u)
        xm = np.asarray(x_mean, dtype=float)
        k = max(self.K_prior[0] + float(xm[2]) * dT + float(xm[5]) * ph, 0.0)
        return np.diag([g * g * k * k * self._vm, self.noise.K_walk ** 2, 0.0,
                        self.noise.bias_walk ** 2, 0.0, 0.0])

    def Q(self, u: Inputs = None) -> np.ndarray:
        """Process covariance at the prior mean (the Kalman filter's view)."""
        return self.process_cov(self._belief0.mean, u)

    def _multiplier(self, shape, g, measured: bool) -> np.ndarray:
        """The multiplicative engagement noise ``s (1 + e_W) (1 + e_L)`` (sensor errors only
        for measured inputs)."""
        out = np.ones(shape)
        for name, p in self._eng.items():
            if name == "scatter":
                out *= p.sample(shape, g)
            elif measured:
                out *= np.maximum(1.0 + p.sample(shape, g), 0.0)
        return out

    def _coefficient(self, x: np.ndarray, u: Inputs) -> np.ndarray:
        """Each particle's wear coefficient ``max(K + K_T dT + K_run ph, 0)`` [-] at the
        engagement with inputs ``u``."""
        dT, ph = self._u_features(u)
        return np.maximum(x[:, 1] + x[:, 2] * dT + x[:, 5] * ph, 0.0)

    def transition(self, x: np.ndarray, u: Inputs = None, *, rng: RNGLike = None,
                   eps=None) -> np.ndarray:
        """Monte Carlo step of the cloud: multiplicative wear increment (coefficient
        floored at 0), random walks of ``K`` and the bias."""
        x = self._states(x)
        g = as_generator(rng)
        out = x.copy()
        n = x.shape[0]
        if u:
            out[:, 0] += self._gain(u) * self._coefficient(x, u) * self._multiplier(n, g, True)
        if self.noise.K_walk > 0:
            out[:, 1] += self.noise.K_walk * g.standard_normal(n)
        if self.noise.bias_walk > 0:
            out[:, 3] += self.noise.bias_walk * g.standard_normal(n)
        return out

    def propagate(self, x: np.ndarray, inputs: Sequence[Inputs], *,
                  rng: RNGLike = None) -> np.ndarray:
        """Forecast of ``T`` steps at once (T, n, 6): predicted conditions (no sensor
        errors), the random walk of ``K`` continued, the measurement states held.  The
        inputs carry ``engagement`` (the running-in transient); without it the transient
        is taken as over."""
        x = self._states(x)
        us = list(inputs)
        g = as_generator(rng)
        n, T = x.shape[0], len(us)
        out = np.repeat(x[None], T, axis=0)
        if not T:
            return out
        cond = wear_conditions(us, self.params)
        gain = self._scale * cond.load * cond.sliding_distance
        eng = np.array([u.get("engagement", np.inf) for u in us], dtype=float)
        dT, ph = self._features(cond.temperature, eng, self._ambient(us))
        if self.noise.K_walk > 0:
            steps = self.noise.K_walk * g.standard_normal((T, n))
            out[:, :, 1] = x[None, :, 1] + np.cumsum(steps, axis=0)
            k = out[:, :, 1] - steps  # K before each engagement
        else:
            k = np.broadcast_to(x[None, :, 1], (T, n))
        k = k + x[None, :, 2] * np.reshape(dT, (-1, 1)) + x[None, :, 5] * np.reshape(ph, (-1, 1))
        dh = gain[:, None] * np.maximum(k, 0.0) * self._multiplier((T, n), g, False)
        out[:, :, 0] = x[None, :, 0] + np.cumsum(dh, axis=0)
        return out

    # -- conditionally linear view (Rao-Blackwellised particle filter) ----------------------
    #: wear, bias and thermal growth are linear-Gaussian given K, K_T and K_run
    rb_linear = (0, 3, 4)

    def rb_predict(self, x: np.ndarray, u: Inputs, rng: RNGLike = None):
        """``(x_new, Q)`` of :mod:`wearfilter.estimation.rbpf`: the wear's conditional mean
        advanced by ``g max(K + K_T dT + K_run ph, 0)`` (the multiplicative engagement noise
        as variance ``(g k)^2 V_m`` of each particle, the Kalman view's form with the
        particle's own coefficient), the bias's walk as variance, the walk of ``K`` drawn."""
        x = self._states(x)
        g = as_generator(rng)
        out = x.copy()
        n = x.shape[0]
        Q = np.zeros((n, 3, 3))
        if u:
            inc = self._gain(u) * self._coefficient(x, u)
            out[:, 0] += inc
            Q[:, 0, 0] = inc * inc * self._vm
        Q[:, 1, 1] = self.noise.bias_walk ** 2
        if self.noise.K_walk > 0:
            out[:, 1] += self.noise.K_walk * g.standard_normal(n)
        return out, Q

    # -- measurement ------------------------------------------------------------------------
    def _h_row(self, u: Inputs) -> np.ndarray:
        tr = float(u.get("reading_temp", np.nan)) if u else np.nan
        dt = 0.0 if not math.isfinite(tr) else tr - self.prior.T_cal
        return np.array([[1.0, 0.0, 0.0, 1.0, -dt, 0.0]])

    def H(self, u: Inputs = None) -> np.ndarray:
        """Measurement matrix ``[1, 0, 0, 1, -(T_r - T_cal), 0]``."""
        return self._h_row(u)

    def measure(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return self._states(x) @ self._h_row(u).T

    def measurement_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return self._h_row(u)

    def measurement_cov(self, u: Inputs = None) -> np.ndarray:
        return np.array([[self.noise.stroke_sd ** 2]])

    def R(self, u: Inputs = None) -> np.ndarray:
        return self.measurement_cov(u)

    @property
    def is_linear_gaussian(self) -> bool:
        """The two-moment summary is linear-Gaussian (the Kalman filter is exact on it)."""
        return True

    # -- future usage -----------------------------------------------------------------------
    @property
    def table(self):
        """The engagement-conditions table (cached per clutch)."""
        return engagement_table(self.params, self.command, max(6e-3, 1.2 * self.wear_limit))

    def future_inputs(self, usage, n_steps: int, x_mean=None, *, start: int = 0,
                      start_temp: float | None = None, seed: int = 0) -> pd.DataFrame:
        """Inputs of ``n_steps`` future engagements under a usage profile, walked through the
        conditions table from the mean wear and the coefficient at ``T_ref``; the column
        ``engagement`` counts on from ``start``."""
        xm = self._belief0.mean if x_mean is None else np.asarray(x_mean, dtype=float)
        out = future_inputs(self.table, usage, n_steps, xm[:2], self.hardness, start=start,
                            start_temp=start_temp, seed=seed)
        return out.assign(engagement=float(start) + np.arange(len(out), dtype=float))
