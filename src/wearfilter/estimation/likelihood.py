"""Measurement likelihoods: Gaussian and multivariate Student-t, vectorised over states.

Overview
--------
:func:`gaussian_loglik` and :func:`student_t_loglik` evaluate :math:`\\log p(y \\mid x_i)`
for a measurement ``y`` (m,) and predicted measurements ``h(x_i)`` (n, m) at once; NaN
components of ``y`` are missing and dropped with their rows and columns of ``R``.

The recommended import is::

    from wearfilter.estimation import gaussian_loglik, student_t_loglik
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dpotrf, dtrtrs
from scipy.special import gammaln

from wearfilter.util import check_array, check_positive

__all__ = ["gaussian_loglik", "student_t_loglik"]

_LOG_2PI = math.log(2.0 * math.pi)


# --------------------------------------------------------------------------------------------
# likelihoods
# --------------------------------------------------------------------------------------------
def _observed(y: np.ndarray, yhat: np.ndarray, R: np.ndarray):
    obs = ~np.isnan(y)
    k = int(obs.sum())
    if k == 0:
        return None
    if k == y.size:  # fully observed: no copies through boolean indexing
        r = y[None, :] - yhat  # residuals (n, m)
        Ro = R
    else:
        r = y[obs][None, :] - yhat[:, obs]  # residuals (n, k) of the observed components
        Ro = R[np.ix_(obs, obs)]
    # the LAPACK calls of scipy.linalg.cholesky and solve_triangular, without their wrappers
    L, info = dpotrf(Ro, lower=1, clean=1)
    if info != 0:
        raise ValueError(
            "measurement covariance (observed block) is not positive definite: "
            f"eigenvalues {np.linalg.eigvalsh(Ro)!r}"
        )
    if k == 1:  # one component: the same arithmetic without the (n, 1) matrix products
        z = r[:, 0] * (1.0 / float(L[0, 0]))
        return 1, z * z, float(np.log(L[0, 0]))
    if L.flags.f_contiguous:
        Linv = dtrtrs(L, np.eye(k), lower=1)[0]
    else:
        Linv = dtrtrs(L.T, np.eye(k), lower=0, trans=1)[0]
    z = r @ Linv.T  # z = L^-1 r  (whitened residuals, row form)
    maha = (z * z) @ np.ones(k)  # (y - yhat)' R^-1 (y - yhat)
    half_logdet = float(np.sum(np.log(L.diagonal())))  # 1/2 log det R
    return k, maha, half_logdet


def _check_lik_args(y: object, yhat: object, R: object):
    ya = check_array("y", y, ndim=1, allow_nan=True)
    m = ya.size
    yh = np.asarray(yhat, dtype=float)
    if yh.ndim != 2 or yh.shape[1] != m:
        raise ValueError(f"yhat has shape {yh.shape}: expected (n, {m})")
    Ra = np.asarray(R, dtype=float)
    if Ra.shape != (m, m):
        raise ValueError(f"R has shape {Ra.shape}: expected ({m}, {m})")
    return ya, yh, Ra


def gaussian_loglik(y: np.ndarray, yhat: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Gaussian measurement log-likelihood of each predicted measurement.

    .. math:: \\log N(y; \\hat y_i, R)
              = -\\tfrac12 (y - \\hat y_i)^T R^{-1} (y - \\hat y_i)
                - \\tfrac12 \\log\\det(2\\pi R)

    Parameters
    ----------
    y : (m,) ndarray
        Measurement; NaN components are missing and dropped (with their rows and columns of
        ``R``).  All NaN gives zeros.
    yhat : (n, m) ndarray
        Predicted measurements ``h(x_i)``.
    R : (m, m) ndarray
        Measurement covariance; its observed block must be positive definite.

    Returns
    -------
    (n,) ndarray
    """
    ya, yh, Ra = _check_lik_args(y, yhat, R)
    out = _observed(ya, yh, Ra)
    if out is None:
        return np.zeros(yh.shape[0])
    k, maha, half_logdet = out
    return -0.5 * maha - half_logdet - 0.5 * k * _LOG_2PI


def student_t_loglik(y: np.ndarray, yhat: np.ndarray, R: np.ndarray, df: float) -> np.ndarray:
    """Multivariate Student-t measurement log-likelihood (robust to outliers).

    .. math:: \\log t_\\nu(y; \\hat y_i, R) = \\log\\Gamma(\\tfrac{\\nu+k}{2})
              - \\log\\Gamma(\\tfrac{\\nu}{2}) - \\tfrac{k}{2}\\log(\\nu\\pi)
              - \\tfrac12\\log\\det R - \\tfrac{\\nu+k}{2}\\log(1 + \\delta_i^2/\\nu)

    with :math:`\\delta_i^2 = (y-\\hat y_i)^T R^{-1}(y-\\hat y_i)` and ``k`` observed
    components.  ``R`` is the *scale* matrix (the covariance is :math:`R\\,\\nu/(\\nu-2)`),
    so the law tends to :func:`gaussian_loglik` as :math:`\\nu \\to \\infty`.

    Parameters
    ----------
    y, yhat, R
        As in :func:`gaussian_loglik` (NaN components of ``y`` are dropped).
    df : float
        Degrees of freedom :math:`\\nu > 0`.

    Returns
    -------
    (n,) ndarray
    """
    nu = check_positive("df", df)
    ya, yh, Ra = _check_lik_args(y, yhat, R)
    out = _observed(ya, yh, Ra)
    if out is None:
        return np.zeros(yh.shape[0])
    k, maha, half_logdet = out
    const = gammaln(0.5 * (nu + k)) - gammaln(0.5 * nu) - 0.5 * k * math.log(nu * math.pi)
    return const - half_logdet - 0.5 * (nu + k) * np.log1p(maha / nu)
