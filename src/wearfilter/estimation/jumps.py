r"""Filters for models with rare level jumps (spike-and-slab process noise on one state).

Overview
--------
A *jump model* is a state-space model whose process noise is its Gaussian (diffusion) part
plus, on one state (``model.jump_state``, the level), a jump that occurs in a step with
probability :math:`p` and then has the law :math:`N(m_1, v_1)`, compensated so that the
level noise :math:`bJ - p\,m_1` has mean 0; ``model.jump_step(u)`` returns
``(p, m1, v1)`` for the step inputs ``u`` (the fleet models derive them from a
compound-Poisson rate, :func:`wearfilter.fleet.jumps.jump_step`).  The model also provides
``diffusion_transition(x, u, rng=...)`` (its transition without the jump) and
``level_gain(x, u)`` (:math:`\partial h / \partial x_j` at each particle, (n,)) and
``diffusion_cov(u)`` (the Gaussian part's covariance); its own
``transition`` and ``propagate`` draw the jumps, so forecasts carry future jumps.

:class:`JumpKalmanFilter`
    a Gaussian-sum filter with one collapse per step (GPB1): the jump and no-jump updates
    are weighted by their predictive likelihoods and merged by moment matching; the step
    log-likelihood is the mixture's.  With :math:`p = 0` it is the Kalman filter exactly.
:class:`JumpParticleFilter`
    samples the mixture natively, with the jump drawn from its *locally optimal* proposal:
    the cloud is predicted with the diffusion only; at a reading, each particle's jump
    indicator and size are drawn from their posterior under the measurement linearised in
    the level, and the weight is the exact importance ratio
    :math:`p(y \mid x + J)\,p(b, J) / q(b, J \mid y)`.  A reading several sd above the
    cloud is then explained by the particles that jump (all of them can), so the effective
    sample size does not collapse at a jump, as it does for the bootstrap filter where
    only the few particles that happened to jump in the prediction survive.

The recommended import is::

    from wearfilter.estimation.jumps import JumpKalmanFilter, JumpParticleFilter
"""

from __future__ import annotations

import math

import numpy as np

from wearfilter.estimation.filter_base import StepInfo
from wearfilter.estimation.kalman import KalmanFilter
from wearfilter.estimation.kalman_core import (
    DEFAULT_GATE,
    gate_rejects,
    kf_update_raw,
    observed_part,
)
from wearfilter.estimation.particle import ParticleFilter, _cached, pf_resample
from wearfilter.estimation.particle_belief import ParticleBelief

__all__ = ["JumpKalmanFilter", "JumpParticleFilter", "adapted_level_model", "is_jump_model",
           "step_jumps"]

_LOG_2PI = math.log(2.0 * math.pi)


def is_jump_model(model: object) -> bool:
    """True if ``model`` has level jumps (``jump_step``, ``jump_state`` and a positive
    ``jump_rate``)."""
    return (hasattr(model, "jump_step") and hasattr(model, "jump_state")
            and float(getattr(model, "jump_rate", 0.0)) > 0.0)


def step_jumps(n: int, p, v1, rng: np.random.Generator, m1=0.0) -> np.ndarray:
    """Compensated jumps of ``n`` paths over steps with probabilities ``p``, means ``m1``
    and variances ``v1`` (scalars or (T, 1) arrays): ``b (m1 + sqrt(v1) eps) - p m1``,
    ``b ~ Bernoulli(p)``; shape (n,) or (T, n)."""
    p = np.asarray(p, dtype=float)
    shape = (n,) if p.ndim == 0 else (p.shape[0], n)
    hit = rng.random(shape) < p
    return np.where(hit, m1 + np.sqrt(v1) * rng.standard_normal(shape), 0.0) - p * m1


def _check_jump_model(model: object, who: str, *, jumps: bool = True) -> None:
    ok = (is_jump_model(model) if jumps else
          all(hasattr(model, k) for k in ("jump_step", "jump_state", "level_gain",
                                          "diffusion_cov")))
    if not ok:
        need = "jump_step, jump_state, jump_rate > 0" if jumps else (
            "jump_step, jump_state, level_gain, diffusion_cov")
        raise TypeError(f"{who} needs a jump model ({need}; see wearfilter.estimation."
                        f"jumps): got a {type(model).__name__}")
    if model.n_measurements != 1:
        raise ValueError(f"{who}: the model has {model.n_measurements} measurements: "
                         "expected 1")


def adapted_level_model(model: object) -> bool:
    """True if :class:`JumpParticleFilter` draws the whole level noise of ``model`` from its
    posterior: a jump-model interface whose diffusion moves the level only (static rate),
    with or without jumps."""
    if not all(hasattr(model, k) for k in ("jump_step", "jump_state", "level_gain",
                                           "diffusion_cov")):
        return False
    Q = np.asarray(model.diffusion_cov({}), dtype=float).copy()
    j = int(model.jump_state)
    Q[j, j] = 0.0
    return bool(getattr(model, "n_measurements", 0) == 1 and not Q.any())


class JumpKalmanFilter(KalmanFilter):
    """Gaussian-sum (GPB1) Kalman filter of a linear-Gaussian jump model (module Overview).

    Parameters
    ----------
    model : LinearGaussianModel
        With ``jump_step(u) -> (p, m1, v1)`` and ``jump_state`` (module Overview).
    gate : float or None, keyword-only
        Innovation gate [standard deviations], default 8, on the jump component's predictive
        sd :math:`\\sqrt{S + v_1}`: a reading farther than that is treated as missing.
    """

    def __init__(self, model, *, gate: float | None = DEFAULT_GATE) -> None:
        _check_jump_model(model, "JumpKalmanFilter")
        super().__init__(model, gate=gate)
        self._fixed = None  # the jump mixture runs on the raw steps

    def _compiled(self):
        return None

    def _raw_update(self, x, P, y, u):
        p, m1, v1 = (float(v) for v in self.model.jump_step(u))
        if not p > 0.0:
            return super()._raw_update(x, P, y, u)
        j = int(self.model.jump_state)
        H, R = self.model.H(u), self.model.R(u)
        x0, x1 = x.copy(), x.copy()
        x0[j] -= p * m1  # compensated: no jump drifts by -p m1, a jump by (1 - p) m1
        x1[j] += (1.0 - p) * m1
        P1 = P.copy()
        P1[j, j] += v1
        part = observed_part(y, np.asarray(H), np.asarray(R))
        Pm = P.copy()
        Pm[j, j] += p * v1 + p * (1.0 - p) * m1 * m1  # the jump prior, moment-matched
        if part is None:
            return x, Pm, 0.0, False
        yo, Ho, Ro = part
        innov = yo - Ho @ x1
        S1 = Ho @ P1 @ Ho.T + Ro
        if gate_rejects(innov, np.diag(S1), self.gate) is not None:
            return x, Pm, 0.0, True
        xa, Pa, l0, _ = kf_update_raw(x0, P, y, H, R)
        xb, Pb, l1, _ = kf_update_raw(x1, P1, y, H, R)
        a0, a1 = math.log1p(-p) + l0, math.log(p) + l1
        m = max(a0, a1)
        lse = m + math.log(math.exp(a0 - m) + math.exp(a1 - m))
        w0, w1 = math.exp(a0 - lse), math.exp(a1 - lse)
        xm = w0 * xa + w1 * xb  # collapse by moment matching
        d0, d1 = xa - xm, xb - xm
        Pn = w0 * (Pa + np.outer(d0, d0)) + w1 * (Pb + np.outer(d1, d1))
        return xm, 0.5 * (Pn + Pn.T), lse, False


class JumpParticleFilter(ParticleFilter):
    """Particle filter of a jump model with the locally optimal level proposal (module
    Overview); the other options are those of :class:`ParticleFilter`.

    When the diffusion moves the jump state only (``model.diffusion_cov(u)`` zero but for
    that state's variance :math:`q`, e.g. a Brownian level and a static rate), the whole
    level noise :math:`(1-p) N(0, q) + p N(0, q + v_1)` is drawn from its linearised
    posterior at each reading (the prediction moves the particles by the transition mean
    only); otherwise the diffusion is drawn in the prediction and the jump alone at the
    reading.  The weights are exact importance ratios in either case.  A model with the
    interface but no jumps (``jump_rate = 0``, e.g. a Brownian level) gets the same locally
    optimal proposal for its level noise.
    """

    def __init__(self, model, n_particles: int = 1000, **kwargs) -> None:
        _check_jump_model(model, "JumpParticleFilter", jumps=False)
        if kwargs.get("robust_df") is not None:
            raise ValueError(f"robust_df = {kwargs['robust_df']!r} is invalid for "
                             "JumpParticleFilter: expected None (the jumps are the "
                             "heavy tail)")
        super().__init__(model, n_particles, **kwargs)

    def _level_var(self, u) -> float | None:
        """The diffusion variance of the jump state if the diffusion moves nothing else."""
        Q = np.asarray(self.model.diffusion_cov(u), dtype=float)
        j = int(self.model.jump_state)
        rest = Q.copy()
        rest[j, j] = 0.0
        return float(Q[j, j]) if not rest.any() else None

    def _run_predict(self, belief, u, t):
        x = belief.x
        if self._level_var(u) is not None:  # the level noise is drawn at the reading
            xn = np.asarray(self.model.transition_mean(x, u), dtype=float)
        else:
            xn = np.asarray(self.model.diffusion_transition(x, u, rng=self.rng), dtype=float)
        if xn.shape != x.shape:
            raise ValueError(f"the transition returned shape {xn.shape}: expected {x.shape}")
        return ParticleBelief._trusted(xn, belief.logw, belief.state_names, **_cached(belief))

    def _prior_noise(self, belief, u, q0):
        p, m1, v1 = self.model.jump_step(u)
        x = belief.x.copy()
        n = x.shape[0]
        w = step_jumps(n, float(p), float(v1), self.rng, float(m1))
        if q0 > 0.0:
            w = w + math.sqrt(q0) * self.rng.standard_normal(n)
        x[:, self.model.jump_state] += w
        return ParticleBelief._trusted(x, belief.logw, belief.state_names, **_cached(belief))

    def _run_update(self, belief, y, u, t):
        model, j = self.model, int(self.model.jump_state)
        p, m1, v1 = (float(v) for v in model.jump_step(u))
        lv = self._level_var(u)
        q0 = lv if lv is not None else 0.0  # level noise still to draw (no-jump component)
        q1 = q0 + v1
        R = float(np.asarray(model.measurement_cov(u), dtype=float)[0, 0])
        rejected = False
        if not np.isnan(y).all() and self.gate is not None:
            # gate on the widest component: the cloud's spread, the noise and the level noise
            g = np.asarray(model.level_gain(belief.x, u), dtype=float)
            w = belief.weights
            h = np.asarray(model.measure(belief.x, u), dtype=float)[:, 0]
            mean = w @ h
            var = w @ (h - mean) ** 2 + R + (w @ g**2) * q1
            rejected = abs(float(y[0]) - mean) > self.gate * math.sqrt(var)
            if rejected:
                y = np.full_like(y, np.nan)
        if np.isnan(y).all():
            b = self._prior_noise(belief, u, q0)
            return b, StepInfo(0.0, b.ess, False, rejected)
        x = belief.x.copy()
        n = x.shape[0]
        yv = float(y[0])
        h0 = np.asarray(model.measure(x, u), dtype=float)[:, 0]
        g = np.asarray(model.level_gain(x, u), dtype=float)
        r0 = yv - h0
        comps = []  # per component: log prior weight, mean, variance, predictive variance
        if p < 1.0:
            comps.append((math.log1p(-p), -p * m1, q0, R + g * g * q0))
        if p > 0.0:
            comps.append((math.log(p), (1.0 - p) * m1, q1, R + g * g * q1))
        la = np.stack([lw - 0.5 * ((r0 - g * mc) ** 2 / sv + np.log(sv) + _LOG_2PI)
                       for lw, mc, _, sv in comps])  # (C, n) log joint of component and y
        post = np.exp(la - np.logaddexp.reduce(la, axis=0))  # linearised P(component | y)
        pick = (self.rng.random(n)[None, :] > np.cumsum(post, axis=0)).sum(axis=0)
        pick = np.minimum(pick, len(comps) - 1)
        lprior = np.array([c[0] for c in comps])[pick]
        mean = np.array([c[1] for c in comps])[pick]
        var = np.array([c[2] for c in comps])[pick]
        svar = np.stack([c[3] for c in comps])[pick, np.arange(n)]
        kg = g * var / svar
        mw, vw = mean + kg * (r0 - g * mean), np.maximum(var * (1.0 - kg * g), 0.0)
        noise = mw + np.sqrt(vw) * self.rng.standard_normal(n)  # from the linearised posterior
        x[:, j] += noise
        hn = np.asarray(model.measure(x, u), dtype=float)[:, 0]
        rn = yv - hn
        ll_y = -0.5 * (rn * rn / R + math.log(R) + _LOG_2PI)  # log p(y | x + w)
        lq = np.log(post[pick, np.arange(n)])
        with np.errstate(divide="ignore", invalid="ignore"):
            dens = var > 0.0  # a point mass (no level noise) cancels in the ratio
            lp = lprior + np.where(dens, -0.5 * ((noise - mean) ** 2 / np.where(dens, var, 1.0)
                                                 + np.log(np.where(dens, var, 1.0))
                                                 + _LOG_2PI), 0.0)
            lq = lq + np.where(dens & (vw > 0), -0.5 * ((noise - mw) ** 2 / np.where(
                vw > 0, vw, 1.0) + np.log(np.where(vw > 0, vw, 1.0)) + _LOG_2PI), 0.0)
        inc = ll_y + lp - lq
        inc = np.where(np.isfinite(inc), inc, -np.inf)
        lw = belief.logw + inc
        mx = float(lw.max())
        if mx == -math.inf:
            b = self._prior_noise(belief, u, q0)
            return b, StepInfo(-math.inf, b.ess, False, rejected)
        e = np.exp(lw - mx)
        s = float(e.sum())
        log_sum = mx + math.log(s)
        ll = float(log_sum - belief.log_norm)
        b = ParticleBelief._trusted(x, lw - log_sum, belief.state_names, weights=e / s,
                                    log_norm=0.0)
        ess = b.ess
        b, done = pf_resample(b, rng=self.rng, method=self.resampler,
                              ess_threshold=self.ess_threshold,
                              static_states=model.static_states, static=self.static,
                              shrinkage=self.shrinkage, roughening_k=self.roughening_k)
        return b, StepInfo(ll, ess, done, rejected)
