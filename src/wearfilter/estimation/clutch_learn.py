"""Noise intensities of the robust clutch model learned from a training fleet.

Overview
--------
The random walk of the wear coefficient ``K_walk``, the stroke noise ``stroke_sd``, the
random walk of the sensor bias ``bias_walk``, the fleet-level scale of the coefficient
``K_scale`` and, for the form with running-in, its time constant ``run_in`` of
:class:`~wearfilter.estimation.ClutchRobustModel` are chosen by **maximum marginal
likelihood** over a training fleet of *other* units (run to failure in the past):

.. math:: \\hat\\theta = \\arg\\max_\\theta \\sum_{u} \\log p_\\theta(y^{(u)}_{1:T_u}),

with each unit's log-likelihood the Kalman filter's prediction-error decomposition
:math:`\\sum_t \\log N(\\nu_t; 0, S_t)` on the model's linear-Gaussian summary (exact for it),
the innovation gate of the filters (readings more than ``gate`` standard deviations away are
outliers and skipped, as the filters skip them) and NaN readings skipped.  The search is
Nelder-Mead on the logarithms of the intensities; the recursion is compiled, so a training
fleet of a few thousand readings is learned in well under a second.

Why a training fleet, not per unit online: early in a life a unit has seen too few readings
to tell a drifting coefficient from noise, which is when forecasts need the intensities
most; a fleet of sister units gives them from the first engagement, and the per-unit
information still enters through the filter's states.

The recommended import is::

    from wearfilter.estimation import learn_noise, LearnedNoise
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numba
import numpy as np

from wearfilter.estimation.clutch_robust import ClutchRobustModel, RobustNoise, RobustPrior
from wearfilter.estimation.kalman_core import DEFAULT_GATE
from wearfilter.util.validate import check_int, check_positive

__all__ = ["learn_noise", "LearnedNoise", "unit_loglik", "unit_arrays", "learn_run_in_spread",
           "learn_run_in_ratio", "RunInRatio"]

_LOG_2PI = math.log(2.0 * math.pi)
#: bounds of the log-intensities (K_walk and bias_walk relative to their scales)
_LOG_BOUNDS = (-12.0, 3.0)


@dataclass(frozen=True)
class RunInRatio:
    """The running-in excess of a training fleet's units as a share of their coefficient,
    ``rho_u = K_run,u / K_u``, against their time constant: ``rho = a + b (log run_in -
    c)`` fitted by least squares (:func:`learn_run_in_ratio`).  In the protective-layer
    picture a unit whose layer forms fast (short ``run_in``) also protects more, so it
    runs in with a larger excess.

    Attributes
    ----------
    intercept, slope : float [-]
        ``a`` and ``b`` (per unit of ``log run_in``).
    centre : float [-]
        ``c``, the mean of the units' ``log run_in``.
    resid_var : float [-]
        Residual variance of ``rho`` on ``dof`` degrees of freedom.
    n_units : int
        Units of the fit.
    sxx : float [-]
        Sum of squares of the units' ``log run_in`` about ``c``.
    dof : int
        ``n_units - 2`` (with 2 units, or all at one time constant: the slope is 0 and
        ``n_units - 1``).
    """

    intercept: float
    slope: float
    centre: float
    resid_var: float
    n_units: int
    sxx: float
    dof: int

    def at(self, run_in: float) -> tuple[float, float]:
        """Predictive mean and sd of a new unit's ``rho`` at time constant ``run_in``
        [engagements]: the fit's value, and ``sqrt(resid_var (1 + 1/n + (x - c)^2 / sxx))``
        times ``sqrt(nu / (nu - 2))`` (``nu = max(dof, 3)``, the variance of a Student-t
        law: a few units estimate the residual variance roughly)."""
        x = math.log(check_positive("run_in", run_in, "engagements")) - self.centre
        lever = x * x / self.sxx if self.dof == self.n_units - 2 else 0.0
        nu = max(self.dof, 3)
        var = self.resid_var * (1.0 + 1.0 / self.n_units + lever) * nu / (nu - 2.0)
        return self.intercept + self.slope * x, math.sqrt(var)

    def prior(self, prior: RobustPrior, run_in: float) -> RobustPrior:
        """``prior`` with the running-in excess coupled to the coefficient at time constant
        ``run_in`` [engagements]: ``K_run_ratio`` and ``K_run_rel_sd`` from :meth:`at`."""
        r, sd = self.at(run_in)
        return replace(prior, K_run_ratio=r, K_run_rel_sd=sd)


@dataclass(frozen=True)
class LearnedNoise:
    """The result of :func:`learn_noise`.

    Attributes
    ----------
    noise : RobustNoise
        The maximum-likelihood intensities.
    loglik : float
        The training fleet's log-likelihood at them.
    n_units, n_readings : int
        Size of the training fleet.
    temperature_dependent, running_in : bool
        The model form they were learned for.
    unit_run_in : tuple of float [engagements]
        With ``random_run_in``: each training unit's own running-in time constant (the
        fleet's ``noise.run_in`` is then their precision-weighted centre); empty otherwise.
    run_in_spread : float [-]
        With ``random_run_in``: the predictive sd of a new unit's ``log run_in`` at the
        learned intensities (the value :func:`learn_run_in_spread` gives); 0 otherwise.
    run_in_ratio : RunInRatio or None
        With ``random_run_in``: the running-in excess as a share of the coefficient against
        the time constant (:func:`learn_run_in_ratio`); None otherwise.
    coupled_noise : RobustNoise or None
        With ``random_run_in``: the intensities refitted (the time constants held) with
        each unit's excess coupled to its coefficient, ``RobustPrior.K_run_ratio`` and
        ``K_run_rel_sd`` from ``run_in_ratio`` at the unit's own time constant (the prior
        of the forms that use the ratio); ``run_in`` the fleet's centre.  None otherwise.
    coupled_loglik : float
        The training fleet's log-likelihood at ``coupled_noise`` (NaN without it).
    """

    noise: RobustNoise
    loglik: float
    n_units: int
    n_readings: int
    temperature_dependent: bool
    running_in: bool = True
    unit_run_in: tuple = ()
    run_in_spread: float = 0.0
    run_in_ratio: RunInRatio | None = None
    coupled_noise: RobustNoise | None = None
    coupled_loglik: float = math.nan

    def as_dict(self) -> dict:
        return {**self.noise.as_dict(), "loglik": self.loglik, "n_units": self.n_units,
                "n_readings": self.n_readings,
                "temperature_dependent": self.temperature_dependent,
                "running_in": self.running_in}


def unit_arrays(model: ClutchRobustModel) -> tuple[np.ndarray, ...]:
    """(gain [m], the thermal regressor ``dT`` [K] (``T - T_ref``, or the rise above the
    ambient, see ``ClutchRobustModel``), T_r - T_cal [K], readings [m], engagement count [-])
    of a model's attached run."""
    if model.inputs is None or model.measurements is None:
        raise ValueError("model has no run attached: build it with ClutchRobustModel.from_run")
    u = model.inputs
    g = model._scale * u["load"].to_numpy(float) * u["sliding_distance"].to_numpy(float)
    dT = model.thermal_regressor(u["temperature"].to_numpy(float),
                                 u["ambient_temp"].to_numpy(float)
                                 if model.thermal_input == "rise" else None)
    hr = u["reading_temp"].to_numpy(float) - model.prior.T_cal
    hr = np.where(np.isfinite(hr), hr, 0.0)
    y = np.asarray(model.measurements, dtype=float)[:, 0]
    return g, dT, hr, y, u["engagement"].to_numpy(float)


@numba.njit(cache=True, nogil=True)
def _kf_loglik(g, dT, hr, y, n, x0, P0, km, vm, qK2, qb2, R, td, tau, gate
               ):  # pragma: no cover
    """Kalman log-likelihood of one unit on the robust model's summary (see Overview);
    ``td``: temperature-dependent form, ``tau`` > 0: running-in with that time constant."""
    x = x0.copy()
    P = P0.copy()
    d = 6
    total = 0.0
    row = np.empty(d)
    ph = np.empty(d)
    for t in range(g.size):
        # predict: x = F x, P = F P F' + Q (F = I + e_0 (g e_1 + g dT e_2 + g ph e_5)')
        f1 = g[t]
        f2 = g[t] * dT[t] if td else 0.0
        e5 = math.exp(-n[t] / tau) if tau > 0.0 else 0.0
        f5 = g[t] * e5
        x[0] += f1 * x[1] + f2 * x[2] + f5 * x[5]
        for j in range(d):
            row[j] = P[0, j] + f1 * P[1, j] + f2 * P[2, j] + f5 * P[5, j]
        p00 = row[0] + f1 * row[1] + f2 * row[2] + f5 * row[5]
        for j in range(d):
            P[0, j] = row[j]
            P[j, 0] = row[j]
        P[0, 0] = p00
        k = km + (x0[2] * dT[t] if td else 0.0) + x0[5] * e5
        k = max(k, 0.0)
        P[0, 0] += g[t] * g[t] * k * k * vm
        P[1, 1] += qK2
        P[3, 3] += qb2
        if not math.isfinite(y[t]):
            continue
        # update with h = [1, 0, 0, 1, -hr, 0]: ph = P h, S = h' P h + R
        hr_t = hr[t]
        for i in range(d):
            ph[i] = P[i, 0] + P[i, 3] - hr_t * P[i, 4]
        S = ph[0] + ph[3] - hr_t * ph[4] + R
        nu = y[t] - (x[0] + x[3] - hr_t * x[4])
        if S <= 0.0 or not math.isfinite(S):
            return -np.inf
        if abs(nu) > gate * math.sqrt(S):
            continue
        total += -0.5 * (nu * nu / S + math.log(S) + _LOG_2PI)
        # gain K = ph / S; Joseph form (I - K h') P (I - K h')' + K R K' expanded:
        # P - K ph' - ph K' + K K' (h' P h + R), symmetrised
        for i in range(d):
            x[i] += ph[i] / S * nu
        for i in range(d):
            ki = ph[i] / S
            for j in range(i, d):
                kj = ph[j] / S
                v = P[i, j] - ki * ph[j] - ph[i] * kj + ki * kj * S
                w = P[j, i] - kj * ph[i] - ph[j] * ki + kj * ki * S
                P[i, j] = 0.5 * (v + w)
                P[j, i] = P[i, j]
    return total


def unit_loglik(model: ClutchRobustModel, arrays=None, *,
                gate: float = DEFAULT_GATE) -> float:
    """The Kalman log-likelihood of the run attached to ``model`` (compiled; the same
    recursion as :class:`~wearfilter.estimation.KalmanFilter` on the model, to rounding)."""
    g, dT, hr, y, eng = unit_arrays(model) if arrays is None else arrays
    b = model.initial_belief()
    n = model.noise
    tau = n.run_in if model.running_in else 0.0
    return float(_kf_loglik(g, dT, hr, y, eng, np.array(b.mean), np.array(b.cov),
                            model.K_prior[0], model._vm, n.K_walk ** 2, n.bias_walk ** 2,
                            n.stroke_sd ** 2, model.temperature_dependent, tau, float(gate)))


def _noise(theta: np.ndarray, k_ref: float) -> RobustNoise:
    t = np.clip(theta, *_LOG_BOUNDS)
    run_in = 200.0 * math.exp(t[4]) if t.size > 4 else 200.0
    return RobustNoise(K_walk=k_ref * 1e-3 * math.exp(t[0]), stroke_sd=20e-6 * math.exp(t[1]),
                       bias_walk=1e-6 * math.exp(t[2]), K_scale=math.exp(t[3]), run_in=run_in)


def learn_noise(models: Sequence[ClutchRobustModel], *, temperature_dependent: bool = True,
                running_in: bool = True, random_run_in: bool = False,
                gate: float = DEFAULT_GATE, max_evals: int = 500,
                sweeps: int = 2) -> LearnedNoise:
    """Maximum-marginal-likelihood noise intensities over a training fleet.

    Parameters
    ----------
    models : sequence of ClutchRobustModel
        One model per training unit, each with its run attached (:meth:`from_run`).
    temperature_dependent, running_in : bool
        The model form to learn them for (with running-in, its time constant is learned
        too).
    random_run_in : bool
        With running-in: each unit has its own time constant (a random effect, as the
        forecasts of a new unit assume, :func:`learn_run_in_spread`) rather than one shared
        by the fleet.  The shared fit starts a block-coordinate ascent of the profile
        likelihood: each unit's maximum-likelihood time constant with the intensities held,
        then the intensities with the time constants held, ``sweeps`` times; the returned
        ``run_in`` is the units' precision-weighted centre.  A unit whose running-in is
        slow then no longer reads as a drifting coefficient (a large ``K_walk``) for every
        unit.
    gate : float
        Innovation gate of the likelihood [standard deviations] (the filters' default).
    max_evals : int
        Budget of likelihood evaluations of each Nelder-Mead search.
    sweeps : int
        Block-coordinate sweeps with ``random_run_in``.

    Returns
    -------
    LearnedNoise
    """
    from scipy.optimize import minimize

    ms = [m.with_noise(m.noise, temperature_dependent=temperature_dependent,
                       running_in=running_in) for m in models]
    if not ms:
        raise ValueError("models is empty: expected at least one training unit")
    if random_run_in:
        if not running_in:
            raise ValueError("random_run_in = True needs running_in = True (a form without "
                             "running-in has no time constant)")
        if len(ms) < 2:
            raise ValueError(f"models has {len(ms)} unit(s): random_run_in needs at least 2")
        sweeps = check_int("sweeps", sweeps, 1)
    arrays = [unit_arrays(m) for m in ms]
    k_ref = ms[0].K_prior[0] / ms[0].noise.K_scale

    def nll(theta):
        noise = _noise(theta, k_ref)
        tot = 0.0
        for m, a in zip(ms, arrays):
            tot += unit_loglik(m.with_noise(noise), a, gate=gate)
        return -tot if math.isfinite(tot) else 1e300

    x0 = np.array([0.0, 0.0, -1.0, 0.0] + ([0.0] if running_in else []))
    res = minimize(nll, x0, method="Nelder-Mead",
                   options={"maxfev": int(max_evals), "xatol": 1e-3, "fatol": 1e-3,
                            "initial_simplex": x0 + np.vstack([np.zeros(x0.size),
                                                               np.eye(x0.size)])})
    noise, loglik, taus, spread, ratio = _noise(res.x, k_ref), -float(res.fun), (), 0.0, None
    coupled = (None, math.nan)
    if random_run_in:
        theta = np.asarray(res.x[:4], dtype=float)

        def fit_units(theta, taus, priors):
            """The intensities with each unit's time constant and prior held."""
            def nll_units(th):
                nz = _noise(np.r_[th, 0.0], k_ref)
                tot = 0.0
                for m, a, tu, pr in zip(ms, arrays, taus, priors):
                    tot += unit_loglik(m.with_noise(replace(nz, run_in=tu), prior=pr), a,
                                       gate=gate)
                return -tot if math.isfinite(tot) else 1e300

            r = minimize(nll_units, theta, method="Nelder-Mead",
                         options={"maxfev": int(max_evals), "xatol": 1e-3, "fatol": 1e-3,
                                  "initial_simplex": theta + np.vstack([np.zeros(4),
                                                                        np.eye(4)])})
            return np.asarray(r.x, dtype=float), -float(r.fun)

        for _ in range(sweeps):
            xs, ses = _unit_log_run_in(ms, arrays, noise, gate)
            taus = tuple(float(v) for v in np.exp(xs))
            theta, loglik = fit_units(theta, taus, [m.prior for m in ms])
            noise = _noise(np.r_[theta, 0.0], k_ref)
        xs, ses = _unit_log_run_in(ms, arrays, noise, gate)
        centre, spread = _random_effects(xs, ses)
        noise, taus = replace(noise, run_in=math.exp(centre)), tuple(float(v) for v in
                                                                    np.exp(xs))
        ratio = learn_run_in_ratio(ms, noise, taus, gate=gate)
        # the intensities again with each unit's excess coupled to its coefficient at its
        # own time constant: the prior the forecasts of the coupled forms use
        priors = [ratio.prior(m.prior, t) for m, t in zip(ms, taus)]
        th_c, ll_c = fit_units(theta, taus, priors)
        coupled = (replace(_noise(np.r_[th_c, 0.0], k_ref), run_in=noise.run_in), ll_c)
    n_read = int(sum(np.isfinite(a[3]).sum() for a in arrays))
    return LearnedNoise(noise, loglik, len(ms), n_read, temperature_dependent, running_in,
                        taus, spread, ratio, *coupled)


def learn_run_in_ratio(models: Sequence[ClutchRobustModel], noise: RobustNoise,
                       run_in: Sequence[float], *, gate: float = DEFAULT_GATE) -> RunInRatio:
    """The :class:`RunInRatio` of a training fleet: each unit filtered to its end (the
    Kalman filter on its whole record, the unit's own time constant ``run_in[u]``
    [engagements], the other intensities of ``noise``, the models' form and an
    uncoupled prior) gives ``rho_u`` = the posterior mean of ``K_run`` over that of ``K``;
    the line is their least-squares fit on ``log run_in``."""
    from wearfilter.estimation.kalman import KalmanFilter

    if len(models) != len(run_in) or len(models) < 2:
        raise ValueError(f"models has {len(models)} unit(s) and run_in {len(run_in)}: "
                         "expected the same number, at least 2")
    rho = []
    for m, tau in zip(models, run_in):
        mm = m.with_noise(replace(noise, run_in=float(tau)), running_in=True,
                          prior=replace(m.prior, K_run_ratio=None))
        mean = KalmanFilter(mm, gate=gate).run(
            np.asarray(mm.measurements), mm.inputs.to_dict("records"), quantiles=None
        ).belief.mean
        rho.append(float(mean[5] / mean[1]) if mean[1] > 0 else math.nan)
    rho, x = np.asarray(rho), np.log(np.asarray(run_in, dtype=float))
    if not np.all(np.isfinite(rho)):
        raise ValueError("a training unit's posterior coefficient is not positive: no "
                         "running-in ratio")
    n, c = rho.size, float(x.mean())
    sxx = float(np.sum((x - c) ** 2))
    fit_slope = n > 2 and sxx > 0
    slope = float(np.sum((x - c) * (rho - rho.mean())) / sxx) if fit_slope else 0.0
    resid = rho - rho.mean() - slope * (x - c)
    dof = n - 2 if fit_slope else n - 1
    return RunInRatio(float(rho.mean()), slope, c, float(resid @ resid) / dof, n, sxx, dof)


#: bounds of a unit's running-in time constant in :func:`learn_run_in_spread` [engagements]
_RUN_IN_BOUNDS = (5.0, 5000.0)


def learn_run_in_spread(models: Sequence[ClutchRobustModel], noise: RobustNoise, *,
                        temperature_dependent: bool = False,
                        gate: float = DEFAULT_GATE) -> tuple[float, np.ndarray]:
    """Unit-to-unit spread of the running-in time constant over a training fleet.

    Each unit's own ``x_u = log run_in`` is its maximum-likelihood value with the other
    (fleet) intensities of ``noise`` held (a bounded search), and its standard error
    ``se_u`` comes from the curvature of the unit's log-likelihood there (a unit whose
    likelihood is flat in ``run_in`` has a large one).  The between-unit variance is the
    random-effects (DerSimonian-Laird) estimate

    .. math:: s^2 = \\max\\Bigl(0, \\frac{Q - (n - 1)}{\\sum w - \\sum w^2 / \\sum w}\\Bigr),
              \\quad Q = \\sum_u w_u (x_u - \\bar x_w)^2, \\quad w_u = se_u^{-2},

    so a poorly identified unit counts for little.  The spread returned is the standard
    deviation of the predictive law of a new unit's ``log run_in``: ``sqrt(s^2 + 1 / sum_u
    (se_u^2 + s^2)^-1)`` (the between-unit variance plus that of the estimated centre),
    times ``sqrt(nu / (nu - 2))`` with ``nu = max(n - 1, 3)``, the variance of a Student-t
    law, because a few units estimate the variance roughly.

    Parameters
    ----------
    models : sequence of ClutchRobustModel
        At least two training units, each with its run attached.
    noise : RobustNoise
        The fleet's learned intensities (:func:`learn_noise` with ``running_in=True``).
    temperature_dependent : bool
        The model form.
    gate : float
        Innovation gate of the likelihood [standard deviations].

    Returns
    -------
    (float, ndarray)
        The predictive standard deviation of a new unit's ``log run_in`` [-] and the
        training units' time constants [engagements].
    """
    if len(models) < 2:
        raise ValueError(f"models has {len(models)} unit(s): the spread needs at least 2")
    ms = [m.with_noise(noise, temperature_dependent=temperature_dependent, running_in=True)
          for m in models]
    xs, ses = _unit_log_run_in(ms, [unit_arrays(m) for m in ms], noise, gate)
    return _random_effects(xs, ses)[1], np.exp(xs)


def _unit_log_run_in(ms, arrays, noise: RobustNoise, gate: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Each unit's maximum-likelihood ``log run_in`` with the other intensities of ``noise``
    held (a bounded search) and its standard error from the curvature of the unit's
    log-likelihood there (infinite where the likelihood is flat)."""
    from scipy.optimize import minimize_scalar

    lo, hi = (math.log(b) for b in _RUN_IN_BOUNDS)
    xs, ses = [], []
    for m, a in zip(ms, arrays):
        def nll(log_tau, m=m, a=a):
            ll = unit_loglik(m.with_noise(replace(noise, run_in=math.exp(log_tau))), a,
                             gate=gate)
            return -ll if math.isfinite(ll) else 1e300

        res = minimize_scalar(nll, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-3})
        x = float(res.x)
        h = 0.05
        curv = (nll(min(x + h, hi)) - 2.0 * nll(x) + nll(max(x - h, lo))) / (h * h)
        xs.append(x)
        ses.append(1.0 / math.sqrt(curv) if curv > 0 else math.inf)
    return np.array(xs), np.array(ses)


def _random_effects(x: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    """DerSimonian-Laird random-effects centre of the estimates ``x`` with standard errors
    ``se`` and the predictive standard deviation of a new unit's value (see
    :func:`learn_run_in_spread`)."""
    w = np.where(np.isfinite(se), 1.0 / np.square(se), 0.0)
    if np.count_nonzero(w) < 2:
        raise ValueError("fewer than 2 training units identify their running-in time "
                         "constant (a flat likelihood in run_in)")
    xbar = float(w @ x / w.sum())
    q = float(w @ np.square(x - xbar))
    n = int(np.count_nonzero(w))
    s2 = max(0.0, (q - (n - 1)) / (w.sum() - float(w @ w) / w.sum()))
    w_re = np.where(w > 0, 1.0 / (np.square(se) + s2), 0.0)
    centre = float(w_re @ x / w_re.sum())
    var_centre = 1.0 / float(w_re.sum())
    nu = max(n - 1, 3)
    return centre, math.sqrt((s2 + var_centre) * nu / (nu - 2.0))
