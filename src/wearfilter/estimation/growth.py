"""Generic degradation-growth models for user data.

Overview
--------
* :class:`LinearDriftModel` -- level with a (static or random-walk) rate (linear-Gaussian);
* :class:`ExponentialGrowthModel` -- ``h' = h exp(beta dt)`` with unknown ``log beta``;
* :class:`PowerLawGrowthModel` -- ``da/dt = C (a/a_ref)^m`` (Paris-type crack growth) with
  unknown ``log C`` and ``m``.

All read their time step from ``u["dt"]`` (default 1).

The recommended import is::

    from wearfilter.estimation import LinearDriftModel, ExponentialGrowthModel
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from wearfilter.estimation.beliefs import GaussianBelief
from wearfilter.estimation.linear import LinearGaussianModel
from wearfilter.estimation.ssm import Inputs, StateSpaceModel, _noise_factor, input_dt
from wearfilter.util import RNGLike, as_generator, check_finite, check_nonnegative, check_positive

__all__ = ["LinearDriftModel", "ExponentialGrowthModel", "PowerLawGrowthModel"]

class LinearDriftModel(LinearGaussianModel):
    """Degradation level drifting at an unknown rate, measured with Gaussian noise.

    State :math:`x = [\\ell, r]` (level [L], rate [L/T]); with :math:`\\Delta t` =
    ``u["dt"]`` [T] (default 1):

    .. math::

        \\ell_{k+1} &= \\ell_k + r_k \\Delta t + w^\\ell_k, \\\\
        r_{k+1} &= r_k + w^r_k, \\\\
        y_k &= \\ell_{k+1} + v_k, \\quad v_k \\sim N(0, \\sigma_y^2),

    i.e. ``F(u) = [[1, dt], [0, 1]]`` and (level Brownian motion plus an integrated random
    walk of the rate)

    .. math::

        Q(\\Delta t) = \\sigma_\\ell^2 \\Delta t \\begin{bmatrix}1&0\\\\0&0\\end{bmatrix}
        + \\sigma_r^2 \\begin{bmatrix}\\Delta t^3/3 & \\Delta t^2/2\\\\
          \\Delta t^2/2 & \\Delta t\\end{bmatrix}.

    With ``rate_noise = 0`` (default) the rate is a static parameter
    (``static_states = (1,)``).

    Parameters
    ----------
    level0 : float
        Prior mean of the initial level [L].
    rate0 : float
        Prior mean of the rate [L/T].
    level0_std, rate0_std : float
        Prior standard deviations (>= 0) [L], [L/T].
    level_noise : float
        :math:`\\sigma_\\ell` (>= 0), level diffusion [L/sqrt(T)].
    rate_noise : float
        :math:`\\sigma_r` (>= 0), rate diffusion [L/T/sqrt(T)]; 0 makes the rate static.
    measurement_std : float
        :math:`\\sigma_y` (> 0) [L].
    threshold : float or (state, float), optional
        Failure level [L] (a float refers to the level state).
    level_name, rate_name, measurement_name : str
        Names (default ``"level"``, ``"rate"``, ``"<level_name>_meas"``).
    level_unit, time_unit : str
        Units L and T used to label states.
    """

    def __init__(
        self,
        level0: float = 0.0,
        rate0: float = 1.0,
        *,
        level0_std: float = 1.0,
        rate0_std: float = 1.0,
        level_noise: float = 0.1,
        rate_noise: float = 0.0,
        measurement_std: float = 1.0,
        threshold: float | tuple[int | str, float] | None = None,
        level_name: str = "level",
        rate_name: str = "rate",
        measurement_name: str | None = None,
        level_unit: str = "",
        time_unit: str = "",
    ) -> None:
        lvl_u, t_u = level_unit, time_unit
        self.level_noise = check_nonnegative("level_noise", level_noise, f"{lvl_u}/sqrt({t_u})")
        self.rate_noise = check_nonnegative("rate_noise", rate_noise, f"{lvl_u}/{t_u}^1.5")
        self.measurement_std = check_positive("measurement_std", measurement_std, lvl_u)
        s0 = check_nonnegative("level0_std", level0_std, lvl_u)
        r0 = check_nonnegative("rate0_std", rate0_std, f"{lvl_u}/{t_u}")
        x0 = [check_finite("level0", level0, lvl_u), check_finite("rate0", rate0)]
        if threshold is not None and not isinstance(threshold, tuple):
            threshold = (0, check_finite("threshold", threshold, lvl_u))
        super().__init__(
            self._F_of,
            np.array([[1.0, 0.0]]),
            self._Q_of,
            np.array([[self.measurement_std**2]]),
            x0,
            np.diag([s0**2, r0**2]),
            state_names=(level_name, rate_name),
            measurement_names=(measurement_name or f"{level_name}_meas",),
            state_units=(lvl_u, f"{lvl_u}/{t_u}" if (lvl_u or t_u) else ""),
            measurement_units=(lvl_u,),
            static_states=(1,) if self.rate_noise == 0.0 else (),
            threshold=threshold,
        )

    # F(u) and Q(u) are built here, valid by construction: no per-step validation
    def F(self, u: Inputs = None) -> np.ndarray:
        """Transition matrix ``[[1, dt], [0, 1]]``."""
        return self._F_of(u)

    def Q(self, u: Inputs = None) -> np.ndarray:
        """Process covariance (see the class docstring)."""
        return self._Q_of(u)

    @staticmethod
    def _F_of(u: Inputs) -> np.ndarray:
        dt = input_dt(u)
        return np.array([[1.0, dt], [0.0, 1.0]])  # level += rate * dt

    def _Q_of(self, u: Inputs) -> np.ndarray:
        dt = input_dt(u)
        ql, qr = self.level_noise**2, self.rate_noise**2
        return np.array(
            [
                [ql * dt + qr * dt**3 / 3.0, qr * dt**2 / 2.0],  # Q = ql dt e1 e1' + qr [..]
                [qr * dt**2 / 2.0, qr * dt],
            ]
        )

    def propagate(
        self, x: np.ndarray, inputs: Sequence[Inputs], *, rng: RNGLike = None
    ) -> np.ndarray:
        """Propagate a cloud through ``T`` steps at once: (n, 2) -> (T, n, 2).

        Closed form of the loop of :meth:`transition` (the same law): the noise of every
        step is drawn in one call; the rate is ``r_0`` plus the running sum of its noise and
        the level ``z_0`` plus the running sum of :math:`r_t \\Delta t_t + w^z_t`.  With a
        random-walk rate, :math:`w_t = L(\\Delta t_t)\\,\\varepsilon_t` (:math:`L L^T = Q`,
        the factor ``transition`` uses, and the same standard normal variates in the same
        order as ``T`` calls of ``transition``: equal to the step loop up to rounding).  With
        a static rate only the level noise :math:`\\sigma_\\ell \\sqrt{\\Delta t}\\,
        \\varepsilon_t` is drawn (one variate per path and step), and none without level
        noise (the paths are then straight lines).  A subclass that overrides the transition
        (or ``F``/``Q``) gets the step loop.
        """
        cls = type(self)
        if any(getattr(cls, k) is not getattr(LinearDriftModel, k)
               for k in ("transition", "transition_mean", "process_cov", "F", "Q")):
            return super().propagate(x, inputs, rng=rng)
        return _drift_paths(self, self._states(x), inputs, as_generator(rng))


def _drift_paths(model: LinearDriftModel, x: np.ndarray, inputs: Sequence[Inputs],
                 g: np.random.Generator) -> np.ndarray:
    """States (T, n, 2) after each of the steps ``inputs`` of the drift model (see
    :meth:`LinearDriftModel.propagate`)."""
    T, n = len(inputs), x.shape[0]
    out = np.empty((T, n, 2))
    if T == 0:
        return out
    dts = [input_dt(u) for u in inputs]
    first = dts[0]
    same = all(d == first for d in dts)  # one step length (a forecast's)
    dt = np.full((T, 1), first) if same else np.asarray(dts, dtype=float)[:, None]
    out[:, :, 1] = x[:, 1]
    inc = out[:, :, 0]
    if model.rate_noise > 0.0:  # correlated (level, rate) noise: the factor of Q
        eps = g.standard_normal((T, n, 2))
        if same:
            w = eps @ _noise_factor(model.Q(inputs[0]), 2).T
        else:
            uniq, inv = np.unique(dt[:, 0], return_inverse=True)
            Ls = np.stack([_noise_factor(model.Q({"dt": float(d)}), 2) for d in uniq])
            w = np.matmul(eps, np.swapaxes(Ls, 1, 2)[inv])  # (T, n, 2): L_t eps_t
        rate = out[:, :, 1]
        np.cumsum(w[:, :, 1], axis=0, out=rate)
        rate += x[:, 1]  # rate after step t
        inc[0] = x[:, 1]  # rate during step t: before its noise
        inc[1:] = rate[:-1]
        inc *= dt
        inc += w[:, :, 0]
    else:  # static rate: level noise only (none at all without level noise)
        inc[:] = dt * x[:, 1]
        if model.level_noise > 0.0:
            inc += model.level_noise * np.sqrt(dt) * g.standard_normal((T, n))
    inc[0] += x[:, 0]
    np.cumsum(inc, axis=0, out=inc)  # level after step t
    return out


# --------------------------------------------------------------------------------------------
# nonlinear growth models
# --------------------------------------------------------------------------------------------
class ExponentialGrowthModel(StateSpaceModel):
    """Exponentially growing degradation with an unknown growth rate.

    State :math:`x = [h, \\theta]`, level :math:`h` [L] and :math:`\\theta = \\log\\beta`
    with growth rate :math:`\\beta > 0` [1/T] (static, log-parametrised so it stays
    positive).  With :math:`\\Delta t` = ``u["dt"]`` [T] (default 1):

    .. math::

        h_{k+1} &= h_k \\exp(e^{\\theta}\\,\\Delta t) + w_k, \\quad
                   w_k \\sim N(0, \\sigma_w^2 \\Delta t), \\\\
        \\theta_{k+1} &= \\theta_k, \\\\
        y_k &= h_{k+1} + v_k, \\quad v_k \\sim N(0, \\sigma_y^2).

    The transition is nonlinear in :math:`\\theta`, so the extended/unscented Kalman or the
    particle filter is needed.  The exact solution of :math:`dh/dt = \\beta h` is used (no
    discretisation error); the prior is :math:`h_0 \\sim N(\\bar h_0, \\sigma_{h0}^2)`,
    :math:`\\theta \\sim N(\\log\\beta_0, s^2)` (log-normal :math:`\\beta`).

    Parameters
    ----------
    level0 : float
        Prior mean :math:`\\bar h_0` [L].
    rate : float
        Prior median :math:`\\beta_0` (> 0) of the growth rate [1/T].
    level0_std : float
        :math:`\\sigma_{h0}` (>= 0) [L].
    rate_log_std : float
        :math:`s` (>= 0), standard deviation of :math:`\\log\\beta` [-].
    process_std : float
        :math:`\\sigma_w` (>= 0) [L/sqrt(T)].
    measurement_std : float
        :math:`\\sigma_y` (> 0) [L].
    threshold : float, optional
        Failure level of :math:`h` [L].
    level_unit, time_unit : str
        Units L and T.
    """

    def __init__(
        self,
        level0: float = 1.0,
        rate: float = 0.05,
        *,
        level0_std: float = 0.05,
        rate_log_std: float = 0.3,
        process_std: float = 0.01,
        measurement_std: float = 0.05,
        threshold: float | None = None,
        level_unit: str = "",
        time_unit: str = "",
    ) -> None:
        self.level0 = check_finite("level0", level0, level_unit)
        self.rate = check_positive("rate", rate, f"1/{time_unit}")
        self.level0_std = check_nonnegative("level0_std", level0_std, level_unit)
        self.rate_log_std = check_nonnegative("rate_log_std", rate_log_std, "-")
        self.process_std = check_nonnegative("process_std", process_std, level_unit)
        self.measurement_std = check_positive("measurement_std", measurement_std, level_unit)
        super().__init__(
            state_names=("level", "log_rate"),
            measurement_names=("level_meas",),
            state_units=(level_unit, f"log(1/{time_unit})" if time_unit else "log"),
            measurement_units=(level_unit,),
            static_states=(1,),
            threshold=None if threshold is None else (0, threshold),
        )

    def initial_belief(self) -> GaussianBelief:
        return GaussianBelief(
            [self.level0, math.log(self.rate)],
            np.diag([self.level0_std**2, self.rate_log_std**2]),
            self.state_names,
        )

    def transition_mean(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        dt = input_dt(u)
        out = x.copy()
        out[:, 0] = x[:, 0] * np.exp(np.exp(x[:, 1]) * dt)  # h' = h exp(beta dt)
        return out

    def process_cov(self, x_mean: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.diag([self.process_std**2 * input_dt(u), 0.0])  # Q = diag(sw^2 dt, 0)

    def measure(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.asarray(x, dtype=float)[:, :1].copy()  # y = h

    def measurement_cov(self, u: Inputs = None) -> np.ndarray:
        return np.array([[self.measurement_std**2]])

    def transition_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        h, th = np.asarray(x, dtype=float)
        dt = input_dt(u)
        beta = math.exp(th)
        g = math.exp(beta * dt)
        return np.array([[g, h * g * beta * dt], [0.0, 1.0]])  # d(h e^{beta dt})/d(h, theta)

    def measurement_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.array([[1.0, 0.0]])


class PowerLawGrowthModel(StateSpaceModel):
    """Power-law (Paris-type) growth with unknown coefficient and exponent.

    State :math:`x = [a, \\gamma, m]`: level :math:`a` [L] (e.g. a crack length),
    :math:`\\gamma = \\log C` with growth coefficient :math:`C > 0` [L/T] and exponent
    :math:`m` [-], both static.  With :math:`\\Delta t` = ``u["dt"]`` [T] (default 1) and a
    reference level :math:`a_{ref}` [L] that makes :math:`C` a rate in [L/T]:

    .. math::

        a_{k+1} &= a_k + e^{\\gamma} \\left(\\frac{\\max(a_k, 0)}{a_{ref}}\\right)^{m}
                   \\Delta t + w_k, \\quad w_k \\sim N(0, \\sigma_w^2 \\Delta t), \\\\
        \\gamma_{k+1} &= \\gamma_k, \\quad m_{k+1} = m_k, \\\\
        y_k &= a_{k+1} + v_k, \\quad v_k \\sim N(0, \\sigma_y^2).

    This is the explicit-Euler discretisation of :math:`da/dt = C (a/a_{ref})^m` (as in the
    usual particle-filter treatment of Paris' law), accurate when the growth per step is
    small.  Paris' law :math:`da/dN = C_P (\\Delta\\sigma \\sqrt{\\pi a})^{m_P}` maps to
    :math:`m = m_P / 2` and :math:`C = C_P (\\Delta\\sigma \\sqrt{\\pi a_{ref}})^{m_P}`
    with :math:`t` = cycles.  Fix the exponent by giving ``exponent_std = 0``.

    Parameters
    ----------
    level0 : float
        Prior mean of :math:`a_0` [L].
    coef : float
        Prior median of :math:`C` (> 0) [L/T].
    exponent : float
        Prior mean of :math:`m` [-].
    level0_std, coef_log_std, exponent_std : float
        Prior standard deviations (>= 0) of :math:`a_0` [L], :math:`\\log C` [-] and
        :math:`m` [-] (independent).
    a_ref : float
        Reference level :math:`a_{ref}` (> 0) [L].
    process_std : float
        :math:`\\sigma_w` (>= 0) [L/sqrt(T)].
    measurement_std : float
        :math:`\\sigma_y` (> 0) [L].
    threshold : float, optional
        Failure level of :math:`a` [L].
    level_unit, time_unit : str
        Units L and T.
    """

    def __init__(
        self,
        level0: float = 1.0,
        coef: float = 0.02,
        exponent: float = 2.0,
        *,
        level0_std: float = 0.02,
        coef_log_std: float = 0.3,
        exponent_std: float = 0.2,
        a_ref: float = 1.0,
        process_std: float = 0.005,
        measurement_std: float = 0.02,
        threshold: float | None = None,
        level_unit: str = "",
        time_unit: str = "",
    ) -> None:
        self.level0 = check_finite("level0", level0, level_unit)
        self.coef = check_positive("coef", coef, f"{level_unit}/{time_unit}")
        self.exponent = check_finite("exponent", exponent, "-")
        self.level0_std = check_nonnegative("level0_std", level0_std, level_unit)
        self.coef_log_std = check_nonnegative("coef_log_std", coef_log_std, "-")
        self.exponent_std = check_nonnegative("exponent_std", exponent_std, "-")
        self.a_ref = check_positive("a_ref", a_ref, level_unit)
        self.process_std = check_nonnegative("process_std", process_std, level_unit)
        self.measurement_std = check_positive("measurement_std", measurement_std, level_unit)
        super().__init__(
            state_names=("level", "log_coef", "exponent"),
            measurement_names=("level_meas",),
            state_units=(level_unit, "log", "-"),
            measurement_units=(level_unit,),
            static_states=(1, 2),
            threshold=None if threshold is None else (0, threshold),
        )

    def initial_belief(self) -> GaussianBelief:
        return GaussianBelief(
            [self.level0, math.log(self.coef), self.exponent],
            np.diag([self.level0_std**2, self.coef_log_std**2, self.exponent_std**2]),
            self.state_names,
        )

    def _rate(self, x: np.ndarray) -> np.ndarray:
        a = np.maximum(x[:, 0], 0.0) / self.a_ref
        return np.exp(x[:, 1]) * a ** x[:, 2]  # da/dt = C (a / a_ref)^m

    def transition_mean(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        out = x.copy()
        out[:, 0] = x[:, 0] + self._rate(x) * input_dt(u)  # a' = a + C (a/a_ref)^m dt
        return out

    def process_cov(self, x_mean: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.diag([self.process_std**2 * input_dt(u), 0.0, 0.0])

    def measure(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.asarray(x, dtype=float)[:, :1].copy()  # y = a

    def measurement_cov(self, u: Inputs = None) -> np.ndarray:
        return np.array([[self.measurement_std**2]])

    def transition_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        xa = np.asarray(x, dtype=float)
        a, _, m = xa
        dt = input_dt(u)
        g = float(self._rate(xa[None, :])[0]) * dt  # C (a/a_ref)^m dt
        if a > 0.0:
            da = 1.0 + g * m / a  # d a'/d a
            dm = g * math.log(a / self.a_ref)  # d a'/d m
        else:
            da, dm = 1.0, 0.0
        return np.array([[da, g, dm], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])

    def measurement_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        return np.array([[1.0, 0.0, 0.0]])
