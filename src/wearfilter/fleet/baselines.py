"""Baselines: the Bayesian random-coefficient update of Gebraeel et al. (2005).

Overview
--------
Written with numpy only, independent of the filters: the conjugate Gaussian posterior of a unit's
path coefficients (:func:`baseline_posterior`) and the RUL as the first passage of the noiseless
path through the threshold, sampled from the posterior (:func:`baseline_rul`; see
:mod:`wearfilter.fleet`).

The recommended import is::

    from wearfilter.fleet import baseline_rul
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from wearfilter.estimation import (
    psd_sqrt,
)
from wearfilter.fleet.priors import FleetPrior
from wearfilter.fleet.transforms import FleetWarning
from wearfilter.prognostics import RULDistribution
from wearfilter.util import (
    RNGLike,
    as_generator,
    check_array,
    check_finite,
    check_int,
    check_positive,
)

__all__ = ['CoefficientPosterior', 'baseline_posterior', 'baseline_rul']

# --------------------------------------------------------------------------------------------
# baseline: conjugate random-coefficient update (numpy only, independent of the filters)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CoefficientPosterior:
    """Gaussian posterior :math:`N(\\mu_n, \\Sigma_n)` of a unit's path coefficients.

    Attributes
    ----------
    mean : (2,) ndarray
        :math:`\\mu_n` (intercept at t = 0 [z], slope [z/T]).
    cov : (2, 2) ndarray
        :math:`\\Sigma_n`.
    n_readings : int
        Readings used.
    t_last : float
        Time of the last reading used [T] (0 with none).
    """

    mean: np.ndarray
    cov: np.ndarray
    n_readings: int
    t_last: float


def baseline_posterior(
    prior: FleetPrior, times: object, values: object
) -> CoefficientPosterior:
    """Conjugate Gaussian update of the random path coefficients with a unit's readings.

    Parameters
    ----------
    prior : FleetPrior
        :math:`N(\\mu, \\Sigma)`, residual :math:`\\sigma` and the transform.
    times : (n,) array_like [T]
        Reading times (any order; n may be 0).
    values : (n,) array_like [value unit]
        Readings, inside the transform's domain.

    Returns
    -------
    CoefficientPosterior

    Notes
    -----
    With :math:`z = h(y)`, :math:`X = [1, t]` and :math:`S = X\\Sigma X^T + \\sigma^2 I`:

    .. math::

        \\mu_n = \\mu + \\Sigma X^T S^{-1} (z - X\\mu), \\qquad
        \\Sigma_n = \\Sigma - \\Sigma X^T S^{-1} X \\Sigma,

    equivalently :math:`\\Sigma_n = (\\Sigma^{-1} + X^T X/\\sigma^2)^{-1}`,
    :math:`\\mu_n = \\Sigma_n (\\Sigma^{-1}\\mu + X^T z/\\sigma^2)`.  For a positive
    definite :math:`\\Sigma` it is computed in the square-root information form (QR of the
    whitened stacked system, accurate even for a tiny :math:`\\sigma`), otherwise in the
    covariance form above.  Written with numpy/scipy only.
    """
    t = check_array("times", times, ndim=1)
    y = check_array("values", values, shape=(t.size,))
    mu, Sig = prior.mean, prior.cov
    if t.size == 0:
        return CoefficientPosterior(mu.copy(), Sig.copy(), 0, 0.0)
    z = prior.transform.forward(prior.transform.check(y, "values"))
    X = np.column_stack([np.ones_like(t), t])
    sig = prior.noise_std
    try:
        L = scipy.linalg.cholesky(Sig, lower=True)
    except np.linalg.LinAlgError:
        L = None
    if L is not None:
        # square-root information form: least squares of the whitened stacked system
        #   [X / sigma; L^-1] theta = [z / sigma; L^-1 mu]   (QR, stable for tiny sigma)
        # (2 x 2 triangular solves with numpy: scipy's solve_triangular costs ~10 ms here)
        Li = np.linalg.inv(L)
        A = np.vstack([X / sig, Li])
        b = np.concatenate([z / sig, Li @ mu])
        Q, R = np.linalg.qr(A)
        Ri = np.linalg.inv(R)
        mean = Ri @ (Q.T @ b)
        cov = Ri @ Ri.T  # (A'A)^-1 = (Sigma^-1 + X'X / sigma^2)^-1
    else:  # singular prior: covariance (Kalman) form
        S = X @ Sig @ X.T + sig**2 * np.eye(t.size)  # S = X Sigma X' + sigma^2 I
        c = scipy.linalg.cho_factor(S, lower=True)
        G = scipy.linalg.cho_solve(c, X @ Sig).T  # Sigma X' S^-1   (2, n)
        mean = mu + G @ (z - X @ mu)  # mu_n = mu + G (z - X mu)
        cov = Sig - G @ X @ Sig  # Sigma_n = Sigma - G X Sigma
    cov = 0.5 * (cov + cov.T)
    return CoefficientPosterior(mean, cov, int(t.size), float(t.max()))


def baseline_rul(
    prior: FleetPrior,
    times: object,
    values: object,
    *,
    t_now: float | None = None,
    threshold: float | None = None,
    n_samples: int = 2000,
    horizon: float | None = None,
    rng: RNGLike = None,
    max_rounds: int = 50,
) -> RULDistribution:
    """RUL distribution of the random-coefficient baseline (posterior first-passage time).

    Parameters
    ----------
    prior : FleetPrior
        Fleet prior (fitted without the unit).
    times, values : (n,) array_like
        The unit's readings up to now [T], [value unit].
    t_now : float, optional
        Prediction time [T] (default: the last reading time, 0 with none).
    threshold : float, optional
        Failure level [value unit] (default ``prior.threshold``).
    n_samples : int
        Number of RUL samples.
    horizon : float, optional
        Forecast horizon [T] beyond ``t_now`` (default :math:`5 \\max(t_{max}, t_{now})`);
        later crossings (and slopes <= 0, which never cross) are censored there.
    rng : numpy.random.Generator, int or None
        Random source.
    max_rounds : int
        Rejection rounds for the truncation (see Notes).

    Returns
    -------
    RULDistribution
        RUL in the time unit, equal weights.

    Notes
    -----
    Samples :math:`\\theta \\sim N(\\mu_n, \\Sigma_n)` (:func:`baseline_posterior`), the
    crossing time of the noiseless transformed path :math:`t^* = (h(\\text{thr}) -
    \\theta_0)/\\theta_1` (:math:`\\infty` for :math:`\\theta_1 \\le 0`) and keeps samples
    with :math:`t^* > t_{now}` (the unit has not failed: Gebraeel's truncated RUL
    distribution), drawing ``n_samples`` per round.  If fewer than ``n_samples`` survive
    ``max_rounds`` rounds (the posterior says the path has almost surely crossed already),
    the rest are set to RUL 0 with a :class:`FleetWarning`.
    """
    n = check_int("n_samples", n_samples, lo=1)
    rounds = check_int("max_rounds", max_rounds, lo=1)
    g = as_generator(rng)
    post = baseline_posterior(prior, times, values)
    now = post.t_last if t_now is None else check_finite("t_now", t_now)
    H = (5.0 * max(prior.t_max, now) if horizon is None
         else check_positive("horizon", horizon))
    zt = prior.threshold_z(threshold)
    L = psd_sqrt(post.cov)
    keep: list[np.ndarray] = []
    got = 0
    for _ in range(rounds):
        th = post.mean[None, :] + g.standard_normal((n, 2)) @ L.T  # theta = mu_n + L eps
        with np.errstate(divide="ignore", invalid="ignore"):
            tc = np.where(th[:, 1] > 0, (zt - th[:, 0]) / th[:, 1], np.inf)  # t* crossing
        ok = tc > now
        keep.append(tc[ok] - now)
        got += int(ok.sum())
        if got >= n:
            break
    rul = np.concatenate(keep)[:n]
    if rul.size < n:
        warnings.warn(
            f"baseline_rul: only {rul.size} of {n} posterior paths are below the threshold at "
            f"t_now = {now:g} after {rounds} rounds; the rest are given RUL 0",
            FleetWarning, stacklevel=2,
        )
        rul = np.concatenate([rul, np.zeros(n - rul.size)])
    return RULDistribution.from_samples(rul, horizon=H)
