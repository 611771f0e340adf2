r"""Baselines beside Gebraeel's: a maximum-likelihood mixed-effects fit and trajectory
similarity.

Overview
--------
**Mixed-effects degradation model with Bayesian updating** (Lu & Meeker 1993): the
random-coefficient model :math:`z_{ij} = \theta_{0i} + \theta_{1i} t_{ij} + e_{ij}`,
:math:`\theta_i \sim N(\mu, \Sigma)`, :math:`e \sim N(0, \sigma^2)` is fitted to the
training units by *maximum likelihood* of the marginal model
(:func:`fit_mixed_effects`; the two-stage sample moments of the Gebraeel baseline are the
starting point), then a unit's coefficients are updated by Bayes' rule with its readings and
the RUL is the first passage of the noiseless path (:func:`~wearfilter.fleet.baseline_rul`
with this prior).  Lu & Meeker estimate :math:`(\mu, \Sigma, \sigma)` the same way (their
two-stage method approximates the ML fit); the update is that of the random-effects model.

**Similarity-based (trajectory-matching) RUL** (Wang, Yu, Siegel & Lee 2008): every
training unit :math:`j` is a library path, its fitted line :math:`\theta_{0j} +
\theta_{1j} t` in the transformed value with its life :math:`L_j` (observed failure time, or
for a censored unit the fitted crossing of the threshold, at least its last reading).  The
unit's readings so far are matched to each path by the time shift :math:`\delta_j` that
best aligns them, the mismatch :math:`D_j` is the residual sum of squares after the shift,

.. math::

    D_j = S_{zz} - 2\theta_{1j} S_{tz} + \theta_{1j}^2 S_{tt}, \qquad
    \delta_j = (\bar z - \theta_{0j})/\theta_{1j} - \bar t,

(centred sums of the unit's readings, O(1) per path), and the RUL forecast is the mixture of
the library's :math:`L_j - (t_{now} + \delta_j)` with weights
:math:`\exp(-D_j / (2 \nu \sigma^2))`, :math:`\nu = \max(n - 2, 1)` (the likelihood per
residual degree of freedom, :math:`\sigma` the pooled residual sd): O(units) per forecast
(:func:`similarity_rul`).

The recommended import is::

    from wearfilter.fleet.mixed import fit_mixed_effects, similarity_rul
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.optimize

from wearfilter.fleet.priors import FleetPrior
from wearfilter.fleet.shapes import subsample
from wearfilter.fleet.stack import Stack, path_logliks
from wearfilter.prognostics import RULDistribution
from wearfilter.util import as_generator, check_positive

__all__ = ["fit_mixed_effects", "SimilarityLibrary", "similarity_rul", "rescale_rul"]


def fit_mixed_effects(s: Stack, start: FleetPrior) -> FleetPrior:
    """Maximum-likelihood (mu, Sigma, sigma) of the random-coefficient model on ``s``.

    Parameters
    ----------
    s : Stack
        Training readings on the model's time axis (at most
        :data:`~wearfilter.fleet.shapes.SHAPE_UNITS` units are used, evenly spread).
    start : FleetPrior
        Two-stage prior of the same units (transform, starting values).

    Returns
    -------
    FleetPrior
        The ML prior (same transform), ``covariance="sample"`` label kept.
    """
    s = subsample(s)
    z = start.transform.forward(s.y)
    sd = np.sqrt(np.maximum(np.diag(start.cov), 1e-300))
    sd = np.where(sd > 0, sd, np.maximum(np.abs(start.mean), 1.0) * 1e-3)
    mu0, s0 = start.mean.copy(), start.noise_std
    starts = s.starts

    def unpack(p: np.ndarray):
        mu = mu0 + sd * p[:2]
        L = np.array([[math.exp(p[2]), 0.0], [p[3], math.exp(p[4])]])
        cov = (sd[:, None] * (L @ L.T)) * sd[None, :]
        return mu, cov, s0 * math.exp(p[5])

    def negll(p: np.ndarray) -> float:
        mu, cov, sig = unpack(p)
        v = path_logliks(s.t, z, np.full(z.size, sig * sig), starts, mu, cov).sum()
        return -float(v) if np.isfinite(v) else 1e300

    rho = start.cov[0, 1] / (sd[0] * sd[1]) if start.cov[0, 0] > 0 and start.cov[1, 1] > 0 \
        else 0.0
    rho = float(np.clip(rho, -0.95, 0.95))
    p0 = np.array([0.0, 0.0, 0.0, rho, 0.5 * math.log(1 - rho * rho), 0.0])
    res = scipy.optimize.minimize(negll, p0, method="L-BFGS-B",
                                  bounds=[(-50, 50), (-50, 50), (-15, 15), (-50, 50), (-15, 15),
                                          (-15, 15)], options={"maxiter": 500})
    p = res.x if res.fun <= negll(p0) else p0
    mu, cov, sig = unpack(p)
    return FleetPrior(model=start.model, transform=start.transform, mean=mu, cov=cov,
                      noise_std=sig, measurement_std=start.measurement_std * sig / s0,
                      units=(), unit_params=start.unit_params.iloc[:0],
                      threshold=start.threshold, covariance="ml",
                      shape_at_bound=start.shape_at_bound, t_max=start.t_max,
                      dt_median=start.dt_median, n_fit=s.n_units)


@dataclass(frozen=True, eq=False)
class SimilarityLibrary:
    """Library paths: fitted lines ``coef`` (M, 2) [z, z/T] and lives ``life`` (M,) [T]
    (``inf``: never reaches the threshold), pooled residual sd ``sigma`` [z]."""

    coef: np.ndarray
    life: np.ndarray
    sigma: float

    @cached_property
    def _terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per path, computed once: slope ``b``, ``A = life + a / b`` and ``B = 1 / b``
        (``A = inf``, ``B = 0`` for a path that does not rise), so that the RUL matched at
        ``now`` is ``A - B zm + (tm - now)``."""
        a, b = self.coef[:, 0], self.coef[:, 1]
        ok = b > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            B = np.where(ok, 1.0 / b, 0.0)
            A = np.where(ok, self.life + a * B, np.inf)
        return np.ascontiguousarray(b), A, B


def similarity_rul(lib: SimilarityLibrary, t: np.ndarray, z: np.ndarray, *,
                   exclude: int | None = None, horizon: float, n_samples: int | None = None,
                   rng=None) -> RULDistribution:
    """Similarity-based RUL of a unit with transformed readings ``z`` at times ``t``.

    Parameters
    ----------
    lib : SimilarityLibrary
        The training paths.
    t, z : (n,) ndarray
        The unit's readings so far [T], [z] (n >= 1; the last is "now").
    exclude : int, optional
        Library index of the unit itself (left out).
    horizon : float
        Forecast horizon [T]; later RULs are censored there.
    n_samples : int, optional
        With more library paths of non-negligible weight than this, that many are drawn by
        weight (``rng``), giving an equal-weight sample (a large fleet's mixture).
    rng : numpy.random.Generator, int or None
        Random source of that draw.

    Notes
    -----
    O(library) vectorised work per forecast on per-path terms computed once per library
    (a few array operations over the paths, no copies of the library).
    """
    H = check_positive("horizon", horizon)
    t, z = np.asarray(t, float), np.asarray(z, float)
    b, A, B = lib._terms
    tm, zm = t.mean(), z.mean()
    stt, stz = np.sum((t - tm) ** 2), np.sum((t - tm) * (z - zm))
    szz = np.sum((z - zm) ** 2)
    nu = max(t.size - 2, 1)
    logw = b * stt  # D = szz - 2 b stz + b^2 stt, the RSS after the best shift
    logw -= 2.0 * stz
    logw *= b
    logw += szz
    np.maximum(logw, 0.0, out=logw)
    logw *= -0.5 / (nu * lib.sigma**2)
    if exclude is not None and exclude >= 0:
        logw[exclude] = -np.inf  # the unit itself
    w = np.exp(logw - logw.max(), out=logw)
    live = np.flatnonzero(w > 1e-12)
    w = w[live]
    rul = A[live] - zm * B[live] + (tm - t[-1])  # life - matched "now" on path j
    rul[np.isnan(rul)] = np.inf
    np.maximum(rul, 0.0, out=rul)
    if n_samples is not None and rul.size > n_samples:
        idx = _draw(w, int(n_samples), as_generator(rng))
        return RULDistribution.from_samples(rul[idx], horizon=H)
    return RULDistribution.from_samples(rul, horizon=H, weights=w)


def _draw(w: np.ndarray, n: int, g: np.random.Generator) -> np.ndarray:
    """``n`` indices drawn with replacement with probabilities ``w / w.sum()``: the draw of
    ``Generator.choice(w.size, n, p=...)`` (inverse CDF of ``n`` uniforms) without its
    O(M) checks of ``p``."""
    cdf = np.cumsum(w / w.sum())
    cdf /= cdf[-1]
    return cdf.searchsorted(g.random(n), side="right")


def rescale_rul(d: RULDistribution, factor: float) -> RULDistribution:
    """The same distribution with RUL and horizon multiplied by ``factor`` (> 0): from the
    model's effective time to the data's time."""
    f = check_positive("factor", factor)
    if f == 1.0:
        return d
    return RULDistribution(d.samples * f, d.censored, d.horizon * f, d.weights)
