r"""Covariates of the degradation rate: a log-linear acceleration of the time scale.

Overview
--------
A unit run hotter or under a higher load degrades faster.  With covariates
:math:`x(t)` (constant for a unit or varying with time) the path model of
:mod:`wearfilter.fleet` runs on an *effective time*

.. math::

    \tau(t) = \int_0^t a(x(s))\,ds, \qquad
    \log a(x) = \sum_j \beta_j \big(f_j(x_j) - \bar f_j\big),

so the rate of the transformed path in real time is :math:`\theta_1 a(x)`: the fleet prior
of the rate is log-linear in the covariates (the accelerated-failure-time / cumulative
exposure model of accelerated degradation tests; Meeker & Escobar 1998, ch. 21).  Each
covariate enters through a feature :math:`f_j`:

* ``"linear"``: :math:`f = x` (e.g. a load);
* ``"log"``: :math:`f = \log x` (a power law in :math:`x`; needs :math:`x > 0`);
* ``"arrhenius"``: :math:`f = 11604.518 / (x + 273.15)` for a temperature :math:`x` in °C,
  i.e. :math:`1/(k_B T)` in 1/eV, so :math:`-\beta` is the activation energy in eV.

Between readings the covariate is held at its value at the earlier reading (the first
interval, from 0, uses the first reading's), so a time-varying covariate is piecewise
constant; forecasts hold the covariate at its last reading.  The coefficients :math:`\beta`
are fitted by maximising the fleet's random-coefficient marginal likelihood of the
transformed readings (:func:`fit_covariates`), on at most
:data:`~wearfilter.fleet.shapes.SHAPE_UNITS` units.

The recommended import is::

    from wearfilter.fleet.covariates import CovariateModel, fit_covariates
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from wearfilter.fleet.shapes import subsample
from wearfilter.fleet.stack import Stack, path_logliks
from wearfilter.fleet.transforms import Transform
from wearfilter.util import check_choice

__all__ = ["CovariateModel", "FORMS", "fit_covariates", "effective_times"]

#: Feature forms of a covariate.
FORMS = ("linear", "log", "arrhenius")
_EV = 11604.518  # 1 / k_B [K / eV]


@dataclass(frozen=True)
class CovariateModel:
    """Log-linear acceleration :math:`a(x) = \\exp(\\sum_j \\beta_j (f_j(x_j) - \\bar f_j))`.

    Attributes
    ----------
    names : tuple of str
        Covariate names (columns).
    forms : tuple of str
        Feature of each (see :data:`FORMS`).
    coef : tuple of float
        :math:`\\beta_j` [1 / feature unit].
    center : tuple of float
        :math:`\\bar f_j`, the fleet mean feature (a(x) = 1 there).
    """

    names: tuple
    forms: tuple
    coef: tuple
    center: tuple

    def __post_init__(self) -> None:
        for f in self.forms:
            check_choice("covariate form", f, FORMS)
        if not len(self.names) == len(self.forms) == len(self.coef) == len(self.center):
            raise ValueError("names, forms, coef and center must have the same length")

    def features(self, x: np.ndarray) -> np.ndarray:
        """Features :math:`f_j(x_j)` of covariates ``x`` (n, k)."""
        return features(np.asarray(x, dtype=float), self.forms, self.names)

    def acceleration(self, x: np.ndarray) -> np.ndarray:
        """:math:`a(x)` (n,) of covariates ``x`` (n, k) [-]."""
        f = self.features(x)
        return np.exp((f - np.asarray(self.center)) @ np.asarray(self.coef, dtype=float))

    def describe(self) -> str:
        parts = []
        for n, f, b in zip(self.names, self.forms, self.coef, strict=True):
            if f == "arrhenius":
                parts.append(f"{n}: Arrhenius, activation energy {-b:.3g} eV")
            else:
                parts.append(f"{n}: log a = {b:.4g} x {'log ' if f == 'log' else ''}{n}")
        return "; ".join(parts)


def features(x: np.ndarray, forms: Sequence[str], names: Sequence[str]) -> np.ndarray:
    x = np.atleast_2d(np.asarray(x, dtype=float))
    out = np.empty_like(x)
    for j, f in enumerate(forms):
        c = x[:, j]
        if f == "linear":
            out[:, j] = c
        elif f == "log":
            if np.any(c <= 0):
                raise ValueError(f"covariate {names[j]!r} has the value {float(c[c <= 0][0])!r}"
                                 ": expected values > 0 for the 'log' form")
            out[:, j] = np.log(c)
        else:
            if np.any(c <= -273.15):
                raise ValueError(f"covariate {names[j]!r} has the value {float(c.min())!r} "
                                 "deg C: expected a temperature above -273.15 deg C")
            out[:, j] = _EV / (c + 273.15)
    return out


def effective_times(s: Stack, accel: np.ndarray) -> np.ndarray:
    """:math:`\\tau` at each reading of ``s`` with acceleration ``accel`` (N,) at each
    reading (held from each reading to the next; the first interval from 0 uses the first)."""
    starts = s.starts[:-1]
    a_left = np.empty_like(accel)
    a_left[1:] = accel[:-1]
    a_left[starts] = accel[starts]
    dt = np.empty_like(s.t)
    dt[1:] = np.diff(s.t)
    dt[starts] = s.t[starts]
    c = np.cumsum(a_left * dt)
    base = np.repeat(c[starts] - (a_left * dt)[starts], s.counts)
    return c - base


def _static_loglik(s: Stack, tau: np.ndarray, z: np.ndarray) -> float:
    """Random-coefficient marginal log-likelihood of z with regressor tau (pooled moments)."""
    n = s.counts.astype(float)
    U = n.size
    tm = np.bincount(s.uid, tau, U) / n
    zm = np.bincount(s.uid, z, U) / n
    tc = tau - tm[s.uid]
    stt = np.bincount(s.uid, tc * tc, U)
    b = np.bincount(s.uid, tc * (z - zm[s.uid]), U) / stt
    a = zm - b * tm
    r = z - a[s.uid] - b[s.uid] * tau
    dof = max(int(np.sum(s.counts - 2)), 1)
    s2 = float(np.sum(r * r)) / dof
    coef = np.column_stack([a, b])
    S = np.atleast_2d(np.cov(coef.T))
    if not (s2 > 0 and np.all(np.isfinite(S))):
        return -np.inf
    return float(path_logliks(tau, z, np.full(z.size, s2), s.starts, coef.mean(0), S).sum())


def fit_covariates(s: Stack, x: np.ndarray, tr: Transform, names: Sequence[str],
                   forms: Sequence[str]) -> CovariateModel:
    """Coefficients :math:`\\beta` maximising the fleet's marginal likelihood.

    Parameters
    ----------
    s : Stack
        Training readings (times from the start of life).
    x : (N, k) ndarray
        Covariates at each reading of ``s``.
    tr : Transform
        The path model's transform.
    names, forms : sequence of str
        Covariate names and feature forms.
    """
    names, forms = tuple(names), tuple(forms)
    f_all = features(x, forms, names)
    center = f_all.mean(0)
    sd = f_all.std(0)
    sd = np.where(sd > 0, sd, 1.0)
    sub = subsample(s)
    if sub is not s:
        keep = np.isin(np.asarray(s.labels), np.asarray(sub.labels))[s.uid]
        f_all = f_all[keep]
    z = tr.forward(sub.y)

    def negll(b_std: np.ndarray) -> float:
        accel = np.exp(np.clip((f_all - center) @ (b_std / sd), -50, 50))
        v = _static_loglik(sub, effective_times(sub, accel), z)
        return -v if np.isfinite(v) else 1e300

    k = len(names)
    if k == 1:
        grid = np.linspace(-6.0, 6.0, 25)
        vals = [negll(np.array([g])) for g in grid]
        i = int(np.argmin(vals))
        res = scipy.optimize.minimize_scalar(
            lambda g: negll(np.array([g])), bounds=(grid[max(i - 1, 0)],
                                                    grid[min(i + 1, grid.size - 1)]),
            method="bounded", options={"xatol": 1e-6})
        b_std = np.array([res.x])
    else:
        res = scipy.optimize.minimize(negll, np.zeros(k), method="Nelder-Mead",
                                      bounds=[(-6.0, 6.0)] * k,
                                      options={"xatol": 1e-6, "fatol": 1e-8})
        b_std = res.x
    return CovariateModel(names, forms, tuple(float(v) for v in b_std / sd),
                          tuple(float(v) for v in center))
