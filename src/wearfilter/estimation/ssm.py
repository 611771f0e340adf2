"""The state-space model interface shared by every filter, and step inputs.

Overview
--------
A discrete-time state-space model of a degradation process,

.. math::

    x_{k+1} = f(x_k, u_k) + w_k, \\qquad y_k = h(x_{k+1}, u_k) + v_k,
    \\qquad w_k \\sim N(0, Q(x_k, u_k)), \\quad v_k \\sim N(0, R(u_k)),

is a subclass of :class:`StateSpaceModel`.  A subclass defines only the model: the
deterministic transition :meth:`~StateSpaceModel.transition_mean` ``f`` (applied to a whole
``(n, d)`` cloud at once), the measurement function :meth:`~StateSpaceModel.measure` ``h``,
the noise covariances, the initial belief and (optionally) a failure threshold.  Every filter
(Kalman, extended and unscented Kalman, particle) consumes the same model object:

* the Gaussian filters use ``transition_mean``, ``measure``, ``process_cov``,
  ``measurement_cov`` and the Jacobians (vectorised central finite differences by default);
* the particle filter uses :meth:`~StateSpaceModel.transition` (stochastic; by default
  ``transition_mean`` plus Gaussian noise, but a model may override it with any non-Gaussian
  or multiplicative process) and :meth:`~StateSpaceModel.loglik`.

``static_states`` lists the states that are unknown constant parameters (e.g. a wear rate);
the transition must return them unchanged, and the particle filter regularises them (Liu-West
shrinkage or roughening) so that the cloud does not collapse.

Step inputs ``u`` are a mapping of input names to values (one row of the inputs table of a
run, see :func:`step_inputs`), or ``None``.  The generic models read their time step from
``u["dt"]`` (default 1.0, see :func:`input_dt`), so irregular inspection times work.

The recommended import is::

    from wearfilter.estimation import StateSpaceModel, step_inputs
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from wearfilter.estimation.beliefs import GaussianBelief
from wearfilter.estimation.covariance import check_cov, checked_cov, psd_sqrt
from wearfilter.estimation.likelihood import gaussian_loglik
from wearfilter.util import (
    RNGLike,
    as_generator,
    check_array,
    check_finite,
    check_int,
    check_nonnegative,
)

__all__ = ["Inputs", "StateSpaceModel", "input_dt", "step_inputs"]

#: One step's inputs: a mapping of input names to values, or ``None``.
Inputs = Mapping[str, Any] | None

#: Central-difference step factor eps^(1/3): balances truncation O(h^2) against rounding
#: O(eps/h); the Jacobian error is then ~eps^(2/3) ~ 4e-11 relative.
_FD_FACTOR = float(np.finfo(float).eps) ** (1.0 / 3.0)


# --------------------------------------------------------------------------------------------
# inputs
# --------------------------------------------------------------------------------------------
def input_dt(u: Inputs, default: float = 1.0) -> float:
    """The time step ``u["dt"]`` (>= 0) of a step's inputs, ``default`` when absent."""
    if u is None or "dt" not in u:
        return default
    return check_nonnegative('u["dt"]', u["dt"])


def step_inputs(inputs: object, n_steps: int) -> list[dict[str, Any]]:
    """Per-step input mappings for a run of ``n_steps`` steps.

    Parameters
    ----------
    inputs : None, pandas.DataFrame, mapping of column arrays, or sequence of mappings
        One row per step, columns = input names (e.g. ``dt``).  ``None`` gives ``{}`` for
        every step.
    n_steps : int
        Number of steps ``T``.

    Returns
    -------
    list of dict
        ``T`` dictionaries, ``dict(row)`` of each row (``{}`` when ``inputs`` is None).

    Raises
    ------
    ValueError
        If the number of rows differs from ``n_steps``.
    """
    n_steps = check_int("n_steps", n_steps, lo=0)
    if inputs is None:
        return [{} for _ in range(n_steps)]
    if isinstance(inputs, pd.DataFrame):
        rows = inputs.to_dict("records")
    elif isinstance(inputs, Mapping):
        rows = pd.DataFrame(dict(inputs)).to_dict("records")
    elif isinstance(inputs, Sequence) and not isinstance(inputs, str):
        rows = []
        for i, r in enumerate(inputs):
            if not isinstance(r, Mapping):
                raise TypeError(f"inputs[{i}] = {r!r:.60} is invalid: expected a mapping")
            rows.append(dict(r))
    else:
        raise TypeError(
            f"inputs = {inputs!r:.60} is invalid: expected None, a pandas DataFrame, a mapping "
            "of columns or a sequence of mappings"
        )
    if len(rows) != n_steps:
        raise ValueError(f"inputs has {len(rows)} rows: expected one row per step ({n_steps})")
    return [{str(k): v for k, v in r.items()} for r in rows]



# --------------------------------------------------------------------------------------------
# base class
# --------------------------------------------------------------------------------------------
def _names(name: str, names: Sequence[str] | str | None, n: int, default) -> tuple[str, ...]:
    if names is None:
        return default(n)
    if isinstance(names, str):
        names = (names,)
    out = tuple(names)
    if len(out) != n or not all(isinstance(s, str) and s for s in out) or len(set(out)) != n:
        raise ValueError(f"{name} = {out!r} is invalid: expected {n} unique non-empty strings")
    return out


def _units(name: str, units: Sequence[str] | str | None, n: int) -> tuple[str, ...]:
    if units is None:
        return ("",) * n
    if isinstance(units, str):
        units = (units,)
    out = tuple(units)
    if len(out) != n or not all(isinstance(s, str) for s in out):
        raise ValueError(f"{name} = {out!r} is invalid: expected {n} strings")
    return out


class StateSpaceModel(ABC):
    """Discrete-time state-space degradation model (abstract base class).

    Parameters
    ----------
    state_names : sequence of str
        One unique name per state (``d`` of them); they name the run-table columns.
    measurement_names : sequence of str
        One unique name per measured quantity (``m`` of them).
    state_units, measurement_units : sequence of str, optional
        Units, e.g. ``("mm", "mm/engagement")`` (default: empty strings).
    static_states : sequence of int or str
        States that are constant unknown parameters (the transition must return them
        unchanged); the particle filter regularises them.
    threshold : (int or str, float), optional
        Failure threshold ``(state, value)``: a state vector has failed when
        ``x[state] >= value`` (see :meth:`failed`).

    Notes
    -----
    Subclasses implement :meth:`initial_belief`, :meth:`transition_mean`, :meth:`measure`,
    :meth:`measurement_cov` and usually :meth:`process_cov`, and may override
    :meth:`transition` (non-Gaussian process), :meth:`sample_initial`, :meth:`loglik` and the
    Jacobians.  All of them take the whole cloud ``x`` (n, d) and must not loop over rows in
    Python.  Call ``super().__init__(...)`` with the names.  The attributes set here are
    treated as read-only after construction.
    """

    def __init__(
        self,
        *,
        state_names: Sequence[str],
        measurement_names: Sequence[str],
        state_units: Sequence[str] | None = None,
        measurement_units: Sequence[str] | None = None,
        static_states: Sequence[int | str] = (),
        threshold: tuple[int | str, float] | None = None,
    ) -> None:
        sn = (state_names,) if isinstance(state_names, str) else tuple(state_names or ())
        mn = (
            (measurement_names,)
            if isinstance(measurement_names, str)
            else tuple(measurement_names or ())
        )
        if not sn:
            raise ValueError("state_names is empty: expected at least one state")
        if not mn:
            raise ValueError("measurement_names is empty: expected at least one measurement")
        self.state_names: tuple[str, ...] = _names("state_names", sn, len(sn), None)
        self.measurement_names: tuple[str, ...] = _names("measurement_names", mn, len(mn), None)
        d, m = len(sn), len(mn)
        self.state_units: tuple[str, ...] = _units("state_units", state_units, d)
        self.measurement_units: tuple[str, ...] = _units("measurement_units", measurement_units, m)
        self.static_states: tuple[int, ...] = tuple(
            sorted({self.state_index(s) for s in static_states})
        )
        if threshold is None:
            self.threshold: tuple[int, float] | None = None
        else:
            try:
                s, v = threshold
            except (TypeError, ValueError):
                raise TypeError(
                    f"threshold = {threshold!r} is invalid: expected (state index or name, value)"
                ) from None
            i = self.state_index(s)
            self.threshold = (i, check_finite("threshold value", v, self.state_units[i]))

    # -- sizes and names ------------------------------------------------------------------
    #: True when the model exposes exact matrices ``F(u), H(u), Q(u), R(u)`` for the
    #: Kalman filter.
    is_linear_gaussian: bool = False

    @property
    def n_states(self) -> int:
        """Number of states ``d``."""
        return len(self.state_names)

    @property
    def n_measurements(self) -> int:
        """Number of measured quantities ``m``."""
        return len(self.measurement_names)

    def state_index(self, state: int | str) -> int:
        """Index of a state given by name or index."""
        if isinstance(state, str):
            if state not in self.state_names:
                raise ValueError(
                    f"state = {state!r} is invalid: expected one of {list(self.state_names)}"
                )
            return self.state_names.index(state)
        i = check_int("state", state, lo=-len(self.state_names), hi=len(self.state_names) - 1)
        return i % len(self.state_names)

    def _states(self, x: object, name: str = "x") -> np.ndarray:
        a = np.asarray(x, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.n_states:
            raise ValueError(f"{name} has shape {a.shape}: expected (n, {self.n_states})")
        return a

    def failed(self, x: np.ndarray) -> np.ndarray:
        """Failure indicator ``x[:, i] >= value`` for states ``x`` (n, d) -> (n,) bool."""
        if self.threshold is None:
            raise ValueError(f"{type(self).__name__} has no failure threshold")
        i, v = self.threshold
        return self._states(x)[:, i] >= v

    # -- initial state --------------------------------------------------------------------
    @abstractmethod
    def initial_belief(self) -> GaussianBelief:
        """Gaussian prior :math:`N(x_0, P_0)` of the state before the first step."""

    def sample_initial(self, n: int, *, rng: RNGLike = None) -> np.ndarray:
        """Draw ``n`` initial states (n, d); default: from :meth:`initial_belief`."""
        return self.initial_belief().sample(n, rng=rng)

    # -- process --------------------------------------------------------------------------
    @abstractmethod
    def transition_mean(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """Deterministic part :math:`f(x, u)` of the transition, (n, d) -> (n, d)."""

    def process_cov(self, x_mean: np.ndarray, u: Inputs = None) -> np.ndarray:
        """Additive process-noise covariance :math:`Q` (d, d) at the mean state (d,).

        Used by the extended and unscented Kalman filters and by the default
        :meth:`transition`.  Rows and columns of static states should be zero.
        """
        raise NotImplementedError(
            f"{type(self).__name__} defines no additive process covariance (process_cov): "
            "Gaussian filters need it; a particle-only model must override transition()"
        )

    def transition(
        self,
        x: np.ndarray,
        u: Inputs = None,
        *,
        rng: RNGLike = None,
        eps: np.ndarray | None = None,
    ) -> np.ndarray:
        """Stochastic transition of a whole cloud, (n, d) -> (n, d).

        Default: :math:`x' = f(x, u) + L \\varepsilon`, :math:`L L^T = Q(\\bar x, u)`, with
        ``Q`` evaluated once at the cloud mean :math:`\\bar x`.  Models whose noise depends
        strongly on the state, or is non-Gaussian/multiplicative, override this method.

        Parameters
        ----------
        x : (n, d) ndarray
            States at step k.
        u : mapping, optional
            Step inputs.
        rng : numpy.random.Generator, int or None, keyword-only
            Random source (ignored when ``eps`` is given).
        eps : (n, d) ndarray, optional
            Pre-drawn standard normal variates, for exact tests.

        Returns
        -------
        (n, d) ndarray
        """
        x = self._states(x)
        fx = np.asarray(self.transition_mean(x, u), dtype=float)
        xbar = np.full(x.shape[0], 1.0 / x.shape[0]) @ x  # cloud mean (fast row reduction)
        L = _noise_factor(self.process_cov(xbar, u), self.n_states)
        if eps is None:
            eps = as_generator(rng).standard_normal(x.shape)
        else:
            eps = check_array("eps", eps, shape=x.shape)
        return fx + eps @ L.T  # x' = f(x) + L eps

    def propagate(
        self, x: np.ndarray, inputs: Sequence[Inputs], *, rng: RNGLike = None
    ) -> np.ndarray:
        """Propagate a cloud through several steps: (n, d) -> (T, n, d) states after each.

        Default: a loop over the ``T`` steps of :meth:`transition` (vectorised over the
        cloud).  Models whose process can be advanced for many steps at once (the clutch
        wear model) override it; forecasts use it.
        """
        g = as_generator(rng)
        cur = self._states(x)
        out = np.empty((len(inputs),) + cur.shape)
        for t, u in enumerate(inputs):  # loop over time steps
            cur = self._states(self.transition(cur, u, rng=g))
            out[t] = cur
        return out

    # -- measurement ----------------------------------------------------------------------
    @abstractmethod
    def measure(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """Noise-free measurement :math:`h(x, u)`, (n, d) -> (n, m)."""

    @abstractmethod
    def measurement_cov(self, u: Inputs = None) -> np.ndarray:
        """Measurement-noise covariance :math:`R` (m, m)."""

    def loglik(self, y: np.ndarray, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """Log-likelihood :math:`\\log p(y \\mid x_i)` of measurement ``y`` (m,) for each
        state ``x`` (n, d) -> (n,).

        Default: :func:`gaussian_loglik` of ``measure(x, u)`` and ``measurement_cov(u)``;
        NaN components of ``y`` are dropped; an all-NaN ``y`` gives zeros.
        """
        return gaussian_loglik(y, self.measure(x, u), self.measurement_cov(u))

    def sample_measurement(
        self, x: np.ndarray, u: Inputs = None, *, rng: RNGLike = None
    ) -> np.ndarray:
        """Noisy measurements (n, m) of states ``x`` (n, d): ``h(x) + v``, ``v ~ N(0, R)``."""
        hx = np.asarray(self.measure(self._states(x), u), dtype=float)
        R = check_cov("measurement_cov", self.measurement_cov(u), self.n_measurements)
        eps = as_generator(rng).standard_normal(hx.shape)
        return hx + eps @ psd_sqrt(R).T

    # -- Jacobians ------------------------------------------------------------------------
    def _fd_floor(self) -> np.ndarray:
        """Per-state scale floor for finite-difference steps: max(|x0|, std0), or 1."""
        cached = getattr(self, "_fd_floor_cache", None)
        if cached is None:
            b = self.initial_belief()
            cached = np.maximum(np.abs(b.mean), b.std)
            cached = np.where(cached > 0.0, cached, 1.0)
            self._fd_floor_cache = cached
        return cached

    def _fd_jacobian(self, fun: Callable[[np.ndarray], np.ndarray], x: object) -> np.ndarray:
        xa = np.asarray(x, dtype=float)
        if xa.shape != (self.n_states,):
            raise ValueError(f"x has shape {xa.shape}: expected ({self.n_states},)")
        d = xa.size
        h = _FD_FACTOR * np.maximum(np.abs(xa), self._fd_floor())  # h_j ~ eps^(1/3) scale_j
        xp = xa + h
        xm = xa - h
        stack = np.repeat(xa[None, :], 2 * d, axis=0)  # (2d, d): x + h_j e_j, then x - h_j e_j
        idx = np.arange(d)
        stack[idx, idx] = xp
        stack[d + idx, idx] = xm
        f = np.asarray(fun(stack), dtype=float)  # one vectorised call
        # J[:, j] = (f(x + h_j e_j) - f(x - h_j e_j)) / (2 h_j), with the representable step
        return ((f[:d] - f[d:]) / (xp - xm)[:, None]).T

    def transition_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """Jacobian :math:`\\partial f / \\partial x` (d, d) at a state ``x`` (d,).

        Default: central finite differences, all ``2d`` perturbed states in one call to
        :meth:`transition_mean`; step :math:`h_j = \\epsilon^{1/3}\\max(|x_j|, s_j)` with
        :math:`s_j = \\max(|x_{0,j}|, \\sigma_{0,j})` from the initial belief.
        """
        return self._fd_jacobian(lambda s: self.transition_mean(s, u), x)

    def measurement_jacobian(self, x: np.ndarray, u: Inputs = None) -> np.ndarray:
        """Jacobian :math:`\\partial h / \\partial x` (m, d) at a state ``x`` (d,).

        Default: central finite differences as in :meth:`transition_jacobian`.
        """
        return self._fd_jacobian(lambda s: self.measure(s, u), x)

    # -- simulation -----------------------------------------------------------------------
    def simulate(
        self,
        n_steps: int,
        inputs: object = None,
        *,
        rng: RNGLike = None,
        x0: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Simulate a true path and its noisy measurements.

        Step ``t`` (0-based) applies the transition with ``inputs[t]`` and then measures,
        the same convention as the filters' ``run``: ``states[t + 1] = transition(states[t],
        inputs[t])`` and ``measurements[t] = h(states[t + 1], inputs[t]) + v_t``.

        Parameters
        ----------
        n_steps : int
            Number of steps ``T``.
        inputs : see :func:`step_inputs`
            Step inputs.
        rng : numpy.random.Generator, int or None, keyword-only
            Random source.
        x0 : (d,) ndarray, optional
            Initial state (default: one draw of :meth:`sample_initial`).

        Returns
        -------
        states : (T + 1, d) ndarray
        measurements : (T, m) ndarray
        """
        g = as_generator(rng)
        us = step_inputs(inputs, n_steps)
        if x0 is None:
            x = self._states(self.sample_initial(1, rng=g))
        else:
            x = check_array("x0", x0, shape=(self.n_states,))[None, :]
        states = np.empty((n_steps + 1, self.n_states))
        ys = np.empty((n_steps, self.n_measurements))
        states[0] = x[0]
        for t, u in enumerate(us):  # loop over time steps
            x = self._states(self.transition(x, u, rng=g))
            states[t + 1] = x[0]
            ys[t] = self.sample_measurement(x, u, rng=g)[0]
        return states, ys


#: Factors of recently seen process covariances, by value (a forecast steps with the same
#: ``Q`` many times; a singular ``Q`` would otherwise need an eigen-decomposition per step).
_FACTORS: dict[bytes, np.ndarray] = {}


def _noise_factor(Q: object, d: int) -> np.ndarray:
    """``L`` with ``L L' = Q`` for a checked process covariance ``Q`` (d, d); the same
    values give the same (cached, read-only) factor."""
    if type(Q) is np.ndarray and Q.dtype == np.float64 and Q.shape == (d, d):
        key = Q.tobytes()
        L = _FACTORS.get(key)
        if L is not None:
            return L
    else:
        key = None
    L = psd_sqrt(checked_cov("process_cov", Q, d))
    if key is not None:
        if len(_FACTORS) >= 32:
            _FACTORS.pop(next(iter(_FACTORS)))
        L.setflags(write=False)
        _FACTORS[key] = L
    return L

