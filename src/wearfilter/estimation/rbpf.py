"""Rao-Blackwellised particle filter for conditionally linear-Gaussian models.

Overview
--------
Some states of a model enter linearly, with Gaussian noise, once the others are known: in
:class:`~wearfilter.estimation.ClutchRobustModel` the wear, the sensor bias and the thermal
growth coefficient are linear-Gaussian given the wear coefficient ``K``, its temperature
slope ``K_T`` and the running-in excess ``K_run``.  The Rao-Blackwellised particle filter
(Doucet, de Freitas, Murphy & Russell 2000; Schoen, Gustafsson & Nordlund 2005) samples only
the others and carries, for every particle, the exact Kalman mean and covariance of the
linear states.  It needs far fewer particles for the same accuracy, and its cloud cannot
impoverish along the directions the Kalman part integrates out (a bootstrap filter's wear
and bias are only as diverse as its resampled particles).

The model protocol (what :class:`RaoBlackwellParticleFilter` calls):

* ``rb_linear`` -- tuple of the indices of the linear states (``m`` of them);
* ``rb_predict(x, u, rng) -> (x_new (n, d), Q (n, m, m))`` -- the nonlinear states drawn
  forward, the linear states' *conditional means* advanced (identity transition plus a
  particle-dependent offset) and the process covariance of the linear states added this
  step, per particle;
* ``H(u)`` -- the (1, d) measurement row (a scalar measurement linear in the linear states,
  with no contribution of the others), ``R(u)`` its (1, 1) noise covariance;
* ``sample_initial(n, rng)`` and ``initial_belief()`` (the Gaussian prior of the linear
  states), ``static_states`` (Liu-West regularised after resampling, as in
  :class:`~wearfilter.estimation.ParticleFilter`).

Each update weights the particles by the predictive law of the reading, ``N(nu; 0, S_i)``
or, with ``robust_df``, a Student-t law of scale ``S_i``; with the Student-t law the Kalman
update uses the scale-mixture weight ``(df + 1) / (df + nu^2 / S_i)`` of the reading (the
conditional expectation of the mixing variable), so an outlier moves the states less.

The recommended import is::

    from wearfilter.estimation import RaoBlackwellParticleFilter
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln, logsumexp

from wearfilter.estimation import resampling
from wearfilter.estimation.filter_base import Filter, StepInfo, _as_u, _as_y
from wearfilter.estimation.kalman_core import DEFAULT_GATE, check_gate
from wearfilter.estimation.particle import STATIC_METHODS, _regularise
from wearfilter.estimation.particle_belief import weighted_quantiles
from wearfilter.estimation.ssm import Inputs, StateSpaceModel
from wearfilter.util import (
    RNGLike,
    as_generator,
    check_choice,
    check_int,
    check_positive,
    check_range,
)

__all__ = ["RaoBlackwellParticleFilter", "ConditionalGaussianBelief"]


@dataclass(frozen=True, eq=False)
class ConditionalGaussianBelief:
    """A weighted cloud whose linear states are Gaussian given each particle.

    Attributes
    ----------
    x : (n, d) ndarray
        Particles; the columns ``linear`` hold the conditional means.
    P : (n, m, m) ndarray
        Conditional covariances of the linear states.
    logw : (n,) ndarray
        Log weights (unnormalised).
    linear : tuple of int
        Indices of the linear states.
    state_names : tuple of str
    """

    x: np.ndarray
    P: np.ndarray
    logw: np.ndarray
    linear: tuple
    state_names: tuple = ()

    @property
    def weights(self) -> np.ndarray:
        w = np.exp(self.logw - np.max(self.logw))
        return w / w.sum()

    @property
    def ess(self) -> float:
        w = self.weights
        return float(1.0 / np.dot(w, w))

    @property
    def mean(self) -> np.ndarray:
        return self.weights @ self.x

    @property
    def cov(self) -> np.ndarray:
        """Law of total covariance: the spread of the particles plus the mean conditional
        covariance of the linear states."""
        w = self.weights
        d = self.x - w @ self.x
        c = (d * w[:, None]).T @ d
        lin = np.asarray(self.linear)
        c[np.ix_(lin, lin)] += np.einsum("i,ijk->jk", w, self.P)
        return c

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.cov), 0.0))

    def sample(self, n: int, rng: RNGLike = None) -> np.ndarray:
        """``n`` draws: a particle by weight, then its linear states from their Gaussian."""
        g = as_generator(rng)
        n = check_int("n", n, 1)
        idx = g.choice(self.x.shape[0], size=n, p=self.weights)
        out = self.x[idx].copy()
        z = g.standard_normal((n, len(self.linear)))
        out[:, list(self.linear)] += np.einsum("ijk,ik->ij", _psd_factor(self.P)[idx], z)
        return out

    def quantile(self, q) -> np.ndarray:
        """Marginal quantiles ``(len(q), d)``: weighted quantiles of the particles for the
        other states; for a linear state, of the Gaussian mixture (bisection on its CDF)."""
        from scipy.special import ndtr

        qa = np.atleast_1d(np.asarray(q, dtype=float))
        w = self.weights
        out = weighted_quantiles(self.x, w, qa)
        for j, c in enumerate(self.linear):
            mu, sd = self.x[:, c], np.sqrt(np.maximum(self.P[:, j, j], 0.0))
            lo = np.full(qa.shape, float(np.min(mu - 9 * sd)))
            hi = np.full(qa.shape, float(np.max(mu + 9 * sd)))
            for _ in range(60):  # bisection, vectorised over the requested quantiles
                mid = 0.5 * (lo + hi)
                z = (mid[:, None] - mu[None]) / np.where(sd > 0, sd, np.inf)[None]
                cdf = ndtr(z) if np.all(sd > 0) else np.where(
                    sd[None] > 0, ndtr(z), (mid[:, None] >= mu[None]).astype(float))
                below = cdf @ w < qa
                lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
            out[:, c] = 0.5 * (lo + hi)
        return out


class RaoBlackwellParticleFilter(Filter):
    """Rao-Blackwellised particle filter (see the module Overview for the model protocol).

    Parameters
    ----------
    model : StateSpaceModel
        A conditionally linear-Gaussian model (``rb_linear``, ``rb_predict``).
    n_particles : int
        Number of particles ``N`` >= 1.
    rng : numpy.random.Generator, int or None, keyword-only
        Random source (initial draw, transitions, resampling, regularisation, in order).
    resampler : {"systematic", "stratified", "residual", "multinomial"}, keyword-only
    ess_threshold : float, keyword-only
        Resample when the ESS is below ``ess_threshold N``; in (0, 1].
    static : {"liu-west", None}, keyword-only
        Regularisation of the model's static states that are not linear.
    shrinkage : float, keyword-only
        Liu-West ``a`` in (0, 1].
    robust_df : float, optional, keyword-only
        Student-t degrees of freedom (> 0) of the reading.
    gate : float or None, keyword-only
        Innovation gate [standard deviations] of the cloud's predicted reading (default 8);
        a rejected reading is a predict-only step (``StepInfo.rejected``).
    """

    info_columns = ("ess", "resampled", "rejected")

    def __init__(self, model: StateSpaceModel, n_particles: int = 500, *,
                 rng: RNGLike = None, resampler: str = "systematic",
                 ess_threshold: float = 0.5, static: str | None = "liu-west",
                 shrinkage: float = 0.98, robust_df: float | None = None,
                 gate: float | None = DEFAULT_GATE) -> None:
        super().__init__(model)
        if not (hasattr(model, "rb_linear") and hasattr(model, "rb_predict")):
            raise ValueError(f"model {type(model).__name__} is not conditionally linear: it "
                             "needs rb_linear and rb_predict (see wearfilter.estimation.rbpf)")
        if model.n_measurements != 1:
            raise ValueError(f"model has {model.n_measurements} measurements: the "
                             "Rao-Blackwellised filter takes a scalar reading")
        self.n_particles = check_int("n_particles", n_particles, lo=1)
        self.rng = as_generator(rng)
        self.resampler = check_choice("resampler", resampler, tuple(resampling.RESAMPLERS))
        self.ess_threshold = check_range("ess_threshold", ess_threshold, 0.0, 1.0,
                                         lo_open=True)
        if static is not None:
            check_choice("static", static, STATIC_METHODS[:1])
        self.static = static
        self.shrinkage = check_range("shrinkage", shrinkage, 0.0, 1.0, lo_open=True)
        self.robust_df = None if robust_df is None else check_positive("robust_df", robust_df)
        self.gate = check_gate(gate)
        self._lin = tuple(int(i) for i in model.rb_linear)
        self._static = [int(i) for i in model.static_states if int(i) not in self._lin]

    def initial_belief(self) -> ConditionalGaussianBelief:
        """``model.sample_initial(N)`` for the other states; the linear states at the prior
        mean with the prior covariance."""
        n, lin = self.n_particles, list(self._lin)
        x = np.array(self.model.sample_initial(n, rng=self.rng), dtype=float)
        b0 = self.model.initial_belief()
        x[:, lin] = np.asarray(b0.mean)[lin]
        P0 = np.asarray(b0.cov)[np.ix_(lin, lin)]
        return ConditionalGaussianBelief(x, np.broadcast_to(P0, (n,) + P0.shape).copy(),
                                         np.zeros(n), self._lin, self.model.state_names)

    def predict(self, belief, u: Inputs = None) -> ConditionalGaussianBelief:
        return self._run_predict(belief, _as_u(u), None)

    def update(self, belief, y=None, u: Inputs = None):
        return self._run_update(belief, _as_y(y, 1), _as_u(u), None)

    def _run_predict(self, b, u, t):
        x, Q = self.model.rb_predict(b.x, u, self.rng)
        return ConditionalGaussianBelief(x, b.P + Q, b.logw, b.linear, b.state_names)

    def _run_update(self, b, y, u, t):
        yv = float(y[0])
        if not math.isfinite(yv):
            return b, StepInfo(0.0, b.ess, False, False)
        lin = list(self._lin)
        h = np.asarray(self.model.H(u), dtype=float)[0, lin]  # (m,)
        r = float(np.asarray(self.model.R(u))[0, 0])
        yhat = b.x[:, lin] @ h
        Ph = b.P @ h  # (n, m)
        S = Ph @ h + r
        w = b.weights
        nu = yv - yhat
        if self.gate is not None:
            m_y = float(w @ yhat)
            v_y = float(w @ ((yhat - m_y) ** 2 + S))
            if abs(yv - m_y) > self.gate * math.sqrt(v_y):
                return b, StepInfo(0.0, b.ess, False, True)
        d2 = nu * nu / S
        if self.robust_df is None:
            ll = -0.5 * (math.log(2.0 * math.pi) + np.log(S) + d2)
            s_eff = S
        else:
            df = self.robust_df
            ll = (gammaln(0.5 * (df + 1.0)) - gammaln(0.5 * df) - 0.5 * math.log(df * math.pi)
                  - 0.5 * np.log(S) - 0.5 * (df + 1.0) * np.log1p(d2 / df))
            s_eff = S - r + r * (df + d2) / (df + 1.0)  # the reading's noise / its weight
        gain = Ph / s_eff[:, None]
        x = b.x.copy()
        x[:, lin] += gain * nu[:, None]
        P = b.P - gain[:, :, None] * Ph[:, None, :]
        P = 0.5 * (P + np.swapaxes(P, 1, 2))
        logw = np.log(w) + ll
        step_ll = float(logsumexp(logw))
        nb = ConditionalGaussianBelief(x, P, logw - logw.max(), b.linear, b.state_names)
        ess = nb.ess
        if ess >= self.ess_threshold * self.n_particles:
            return nb, StepInfo(step_ll, ess, False, False)
        return self._resample(nb), StepInfo(step_ll, ess, True, False)

    def _resample(self, b: ConditionalGaussianBelief) -> ConditionalGaussianBelief:
        w = b.weights
        idx = resampling._resample_unchecked(w, self.resampler, self.rng)
        x, P = b.x[idx], b.P[idx]
        if self.static is not None and self._static:  # the particle filter's Liu-West move
            _regularise(x, b.x, w, np.asarray(self._static), self.rng, self.static,
                        self.shrinkage, 0.0)
        n = x.shape[0]
        return ConditionalGaussianBelief(x, P, np.zeros(n), b.linear, b.state_names)


def _psd_factor(P: np.ndarray) -> np.ndarray:
    """``L`` with ``L L^T = P`` for a stack (n, m, m) of covariances: Cholesky with a jitter
    of 1e-12 of each diagonal, or (a singular one, e.g. a state known exactly, or one that
    rounding left indefinite) the eigen-decomposition with negative eigenvalues clipped
    to 0."""
    m = P.shape[-1]
    d = np.diagonal(P, axis1=1, axis2=2)
    jit = np.einsum("ij,jk->ijk", 1e-12 * np.abs(d), np.eye(m))
    try:
        return np.linalg.cholesky(P + jit)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(0.5 * (P + np.swapaxes(P, 1, 2)))
        return V * np.sqrt(np.maximum(w, 0.0))[:, None, :]
