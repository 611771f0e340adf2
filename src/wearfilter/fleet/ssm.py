"""State-space models of a unit drawn from the fleet prior, for the filters.

Overview
--------
:class:`FleetDriftModel` (transformed measurements, linear Gaussian) and
:class:`TransformedDriftModel` (measurements in the value unit); :func:`fleet_model` builds either
(see :mod:`wearfilter.fleet`).

The recommended import is::

    from wearfilter.fleet import fleet_model
"""

from __future__ import annotations

import numpy as np

from wearfilter.estimation import (
    GaussianBelief,
    Inputs,
    LinearDriftModel,
    StateSpaceModel,
    check_cov,
    input_dt,
)
from wearfilter.estimation.growth import _drift_paths
from wearfilter.estimation.jumps import step_jumps
from wearfilter.estimation.ssm import _noise_factor
from wearfilter.fleet.jumps import jump_step
from wearfilter.fleet.noise import FilterNoise, no_process_noise
from wearfilter.fleet.priors import FleetPrior
from wearfilter.fleet.transforms import _VALUE_CAP, Transform
from wearfilter.util import (
    as_generator,
    check_choice,
    check_finite,
    check_nonnegative,
    check_positive,
)

__all__ = ['FleetDriftModel', 'TransformedDriftModel', 'fleet_model']

# --------------------------------------------------------------------------------------------
# state-space models built from the prior
# --------------------------------------------------------------------------------------------
class _LevelJumps:
    """Compound-Poisson jumps of the level (state 0) for the fleet models
    (:mod:`wearfilter.fleet.jumps`, :mod:`wearfilter.estimation.jumps`)."""

    jump_state = 0

    def _set_jumps(self, jump_rate: float, jump_std: float, jump_mean: float = 0.0) -> None:
        self.jump_rate = check_nonnegative("jump_rate", jump_rate, "1/time unit")
        self.jump_std = check_nonnegative("jump_std", jump_std, "z")
        self.jump_mean = check_finite("jump_mean", jump_mean, "z")
        if (self.jump_rate > 0) != (self.jump_std > 0):
            raise ValueError(f"jump_rate = {jump_rate!r} and jump_std = {jump_std!r} are "
                             "invalid: expected both > 0 or both 0")
        if self.jump_mean != 0 and self.jump_rate == 0:
            raise ValueError(f"jump_mean = {jump_mean!r} is invalid without jumps "
                             "(jump_rate = 0): expected 0")

    def jump_step(self, u: Inputs = None) -> tuple[float, float, float]:
        """``(p, m1, v1)`` of the step ``u["dt"]``: probability of a jump, mean [z] and
        variance [z^2] of one (:func:`wearfilter.fleet.jumps.jump_step`); the level noise is
        compensated (``bJ - p m1``, mean 0)."""
        p, m1, v1 = jump_step(self.jump_rate, self.jump_std, input_dt(u), self.jump_mean)
        return float(p), float(m1), float(v1)

    def _jump_var(self, u: Inputs) -> float:
        p, m1, v1 = self.jump_step(u)
        return p * v1 + p * (1.0 - p) * m1 * m1  # variance of b J - p m1

    def process_cov(self, x_mean: np.ndarray, u: Inputs = None) -> np.ndarray:
        """The Gaussian part's covariance plus the compensated jumps' variance on the
        level."""
        Q = self.diffusion_cov(u)
        if self.jump_rate > 0:
            Q = Q.copy()
            Q[0, 0] += self._jump_var(u)
        return Q

    def diffusion_transition(self, x: np.ndarray, u: Inputs = None, *, rng=None
                             ) -> np.ndarray:
        """The transition without the jump (the Gaussian part, :meth:`diffusion_cov`)."""
        return self._diffuse(x, self.diffusion_cov(u), u, rng)

    def transition(self, x: np.ndarray, u: Inputs = None, *, rng=None, eps=None
                   ) -> np.ndarray:
        """One step of every particle: the parent's transition without jumps, else the
        Gaussian part plus one compensated jump draw per particle."""
        if self.jump_rate == 0:
            return super().transition(x, u, rng=rng, eps=eps)
        g = as_generator(rng)
        out = self.diffusion_transition(x, u, rng=g)
        p, m1, v1 = self.jump_step(u)
        out[:, 0] += step_jumps(out.shape[0], p, v1, g, m1)
        return out

    def _diffuse(self, x: np.ndarray, Q: np.ndarray, u: Inputs, rng) -> np.ndarray:
        x = self._states(x)
        eps = as_generator(rng).standard_normal(x.shape)
        return np.asarray(self.transition_mean(x, u), dtype=float) + eps @ _noise_factor(
            Q, 2).T

    def _add_jumps(self, out: np.ndarray, inputs, g: np.random.Generator) -> np.ndarray:
        if self.jump_rate > 0 and len(inputs):
            dt = np.array([input_dt(u) for u in inputs], dtype=float)[:, None]
            p, m1, v1 = jump_step(self.jump_rate, self.jump_std, dt, self.jump_mean)
            out[:, :, 0] += np.cumsum(step_jumps(out.shape[1], p, v1, g, m1), axis=0)
        return out


class FleetDriftModel(_LevelJumps, LinearDriftModel):
    """:class:`~wearfilter.estimation.LinearDriftModel` with a full (correlated) prior covariance.

    State :math:`x = [z, r]` (level [L], rate [L/T]); the dynamics, noise and measurement
    (:math:`y = z + v`) are those of ``LinearDriftModel``; only the initial belief differs:
    :math:`N((z_0, r_0), P_0)` with any PSD ``cov0`` (the fleet prior's intercept and slope
    are correlated).

    Parameters
    ----------
    level0, rate0 : float
        Prior means [L], [L/T].
    cov0 : (2, 2) array_like
        Prior covariance of (level, rate) at ``t = 0``.
    jump_rate, jump_std, jump_mean : float
        Compound-Poisson level jumps (default none): rate [1/T], sd and mean [L]
        (:mod:`wearfilter.fleet.jumps`).  ``Q`` stays the diffusion's (the jump filters of
        :mod:`wearfilter.estimation.jumps` add the jumps), ``process_cov`` adds the
        moment-matched jump variance (for the extended and unscented filters), and
        ``transition`` and ``propagate`` draw the jumps.
    **kwargs
        ``level_noise``, ``rate_noise``, ``measurement_std``, ``threshold``, names and
        units, as for ``LinearDriftModel``.
    """

    def __init__(self, level0: float, rate0: float, cov0: object, *,
                 jump_rate: float = 0.0, jump_std: float = 0.0, jump_mean: float = 0.0,
                 **kwargs) -> None:
        self._set_jumps(jump_rate, jump_std, jump_mean)
        P0 = check_cov("cov0", cov0, 2)
        sd = np.sqrt(np.maximum(np.diag(P0), 0.0))
        super().__init__(level0, rate0, level0_std=float(sd[0]), rate0_std=float(sd[1]),
                         **kwargs)
        self._fleet_belief0 = GaussianBelief([level0, rate0], P0, self.state_names)

    def initial_belief(self) -> GaussianBelief:
        return self._fleet_belief0

    def diffusion_cov(self, u: Inputs = None) -> np.ndarray:
        """Covariance of the Gaussian part of the process noise (``Q``)."""
        return self.Q(u)

    def propagate(self, x: np.ndarray, inputs, *, rng=None) -> np.ndarray:
        """(n, 2) -> (T, n, 2): the drift's closed-form paths
        (:meth:`LinearDriftModel.propagate`) plus the cumulated jumps."""
        g = as_generator(rng)
        return self._add_jumps(_drift_paths(self, self._states(x), inputs, g), inputs, g)

    def level_gain(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """:math:`\\partial y / \\partial z` = 1 per state row (n,)."""
        return np.ones(np.asarray(x).shape[0])


class TransformedDriftModel(_LevelJumps, StateSpaceModel):
    """Drifting transformed level measured in the original value unit (nonlinear).

    State :math:`x = [z, r]`, :math:`z = h(y)` the transformed level [z] and :math:`r` its
    rate [z/T]; with :math:`\\Delta t` = ``u["dt"]`` [T]:

    .. math::

        z_{k+1} &= z_k + r_k \\Delta t + w^z_k, \\qquad r_{k+1} = r_k + w^r_k, \\\\
        y_k &= h^{-1}(z_{k+1}) + v_k, \\qquad v_k \\sim N(0, s^2),

    with :math:`w` the ``LinearDriftModel`` process noise (level Brownian motion
    ``level_noise``, integrated rate random walk ``rate_noise``).  Failure is
    :math:`z \\ge h(\\text{threshold})`, i.e. :math:`y \\ge` threshold for the noiseless path.
    ``measure`` is clipped to :math:`\\pm 10^6 \\max(1, |\\text{threshold}|)` (a power-law
    path blows up in finite time; the clip keeps likelihoods finite).

    Parameters
    ----------
    transform : Transform
        :math:`h`.
    level0, rate0 : float
        Prior means of :math:`z` [z] and :math:`r` [z/T] at ``t = 0``.
    cov0 : (2, 2) array_like
        Prior covariance.
    level_noise, rate_noise : float
        Process noise scales (>= 0) [z/sqrt(T)], [z/T^1.5].
    measurement_std : float
        :math:`s` (> 0) [value unit].
    threshold : float, optional
        Failure level [value unit].
    jump_rate, jump_std, jump_mean : float
        Compound-Poisson jumps of :math:`z` (default none): rate [1/T], sd and mean [z]
        (:mod:`wearfilter.fleet.jumps`); ``process_cov`` adds their moment-matched
        variance, ``transition`` and ``propagate`` draw them, ``diffusion_transition``
        leaves them out (:class:`~wearfilter.estimation.jumps.JumpParticleFilter`).
    """

    def __init__(
        self,
        transform: Transform,
        level0: float,
        rate0: float,
        cov0: object,
        *,
        level_noise: float = 0.0,
        rate_noise: float = 0.0,
        measurement_std: float = 1.0,
        threshold: float | None = None,
        jump_rate: float = 0.0,
        jump_std: float = 0.0,
        jump_mean: float = 0.0,
    ) -> None:
        self._set_jumps(jump_rate, jump_std, jump_mean)
        if not isinstance(transform, Transform):
            raise TypeError(f"transform is a {type(transform).__name__}: expected a Transform")
        self.transform = transform
        self.measurement_std = check_positive("measurement_std", measurement_std)
        P0 = check_cov("cov0", cov0, 2)
        self._dyn = LinearDriftModel(
            check_finite("level0", level0), check_finite("rate0", rate0),
            level0_std=1.0, rate0_std=1.0, level_noise=level_noise, rate_noise=rate_noise,
            measurement_std=1.0,
        )
        self.level_noise = self._dyn.level_noise
        self.rate_noise = self._dyn.rate_noise
        if threshold is None:
            thr_state = None
            self.value_threshold = None
            self._cap = _VALUE_CAP
        else:
            v = check_finite("threshold", threshold)
            transform.check(np.array([v]), "threshold")
            thr_state = (0, float(transform.forward(v)))
            self.value_threshold = v
            self._cap = _VALUE_CAP * max(1.0, abs(v))
        super().__init__(
            state_names=("level", "rate"),
            measurement_names=("value",),
            static_states=(1,) if self.rate_noise == 0.0 else (),
            threshold=thr_state,
        )
        self._belief0 = GaussianBelief([level0, rate0], P0, self.state_names)

    def initial_belief(self) -> GaussianBelief:
        return self._belief0

    def transition_mean(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.asarray(x, dtype=float) @ self._dyn.F(u).T  # z += r dt

    def diffusion_cov(self, u: Inputs = None) -> np.ndarray:
        """Covariance of the Gaussian part of the process noise (the drift's ``Q``)."""
        return self._dyn.Q(u)

    def level_gain(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """:math:`\\partial y / \\partial z = (h^{-1})'(z)` per state row (n,)."""
        z = np.asarray(x, dtype=float)[:, 0]
        return np.asarray(self.transform.inverse_derivative(z), dtype=float)

    def measure(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        z = np.asarray(x, dtype=float)[:, :1]
        return np.clip(self.transform.inverse(z), -self._cap, self._cap)  # y = h^-1(z)

    def measurement_cov(self, u: Inputs = None) -> np.ndarray:
        return np.array([[self.measurement_std**2]])

    def transition_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.array(self._dyn.F(u))

    def measurement_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        z = float(np.asarray(x, dtype=float)[0])
        return np.array([[float(self.transform.inverse_derivative(z)), 0.0]])

    def time_step(self, u: Inputs = None) -> float:
        """The step ``u["dt"]`` [T] (default 1)."""
        return input_dt(u)

    def propagate(self, x: np.ndarray, inputs, *, rng=None) -> np.ndarray:
        """(n, 2) -> (T, n, 2): the drift dynamics' closed-form multi-step propagation
        (:meth:`~wearfilter.estimation.LinearDriftModel.propagate`, the same draws as the
        step loop of :meth:`transition`); a subclass overriding the transition gets the
        loop."""
        cls = type(self)
        if any(getattr(cls, k) is not getattr(TransformedDriftModel, k)
               for k in ("transition", "transition_mean", "process_cov")):
            return super().propagate(x, inputs, rng=rng)
        g = as_generator(rng)
        return self._add_jumps(self._dyn.propagate(self._states(x), inputs, rng=g), inputs, g)


def fleet_model(
    prior: FleetPrior,
    noise: FilterNoise | None = None,
    *,
    measurement: str | None = None,
    threshold: float | None = None,
) -> StateSpaceModel:
    """The wearfilter state-space model of a unit drawn from the fleet prior.

    Parameters
    ----------
    prior : FleetPrior
        Prior of (level, rate) at ``t = 0`` and the transform.
    noise : FilterNoise, optional
        Noise scales (default :func:`no_process_noise` for ``measurement``).
    measurement : {"transformed", "original"}, optional
        Default ``noise.measurement`` (or ``"transformed"``).  ``transformed`` (and every
        measurement of the linear model) gives a :class:`FleetDriftModel`, a
        ``LinearGaussianModel`` for the Kalman filter, which is then fed :math:`h(y)`;
        ``original`` gives a :class:`TransformedDriftModel` fed the values themselves.
    threshold : float, optional
        Failure level [value unit] (default ``prior.threshold``); the model's threshold is
        on the (transformed) level state.

    Returns
    -------
    FleetDriftModel or TransformedDriftModel
    """
    if not isinstance(prior, FleetPrior):
        raise TypeError(f"prior is a {type(prior).__name__}: expected a FleetPrior")
    if measurement is None:
        measurement = noise.measurement if noise is not None else "transformed"
    measurement = check_choice("measurement", measurement, ("transformed", "original"))
    if noise is None:
        noise = no_process_noise(prior, measurement)
    elif noise.measurement != measurement:
        raise ValueError(f"noise was fitted for measurement={noise.measurement!r}, not "
                         f"{measurement!r}")
    thr = prior.threshold if threshold is None else threshold
    if measurement == "transformed" or prior.transform.kind == "identity":
        return FleetDriftModel(
            float(prior.mean[0]), float(prior.mean[1]), prior.cov,
            level_noise=noise.level_noise, rate_noise=noise.rate_noise,
            measurement_std=noise.measurement_std,
            threshold=None if thr is None else prior.threshold_z(thr),
            jump_rate=noise.jump_rate, jump_std=noise.jump_std, jump_mean=noise.jump_mean,
        )
    return TransformedDriftModel(
        prior.transform, float(prior.mean[0]), float(prior.mean[1]), prior.cov,
        level_noise=noise.level_noise, rate_noise=noise.rate_noise,
        measurement_std=noise.measurement_std, threshold=thr,
        jump_rate=noise.jump_rate, jump_std=noise.jump_std, jump_mean=noise.jump_mean,
    )
