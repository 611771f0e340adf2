"""Per-unit path fits and the fleet prior of the path coefficients.

Overview
--------
Every training unit is fitted by least squares in the transformed value (vectorised over units);
:func:`fit_fleet_prior` turns the fits into the Gaussian prior N(mu, Sigma) of (level, rate) at
t = 0 and the pooled residual variance (see :mod:`wearfilter.fleet`).

The recommended import is::

    from wearfilter.fleet import fit_fleet_prior, FleetPrior
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pandas as pd

from wearfilter.estimation import (
    check_cov,
)
from wearfilter.fleet.data import DegradationData
from wearfilter.fleet.shapes import profile_shape
from wearfilter.fleet.stack import Stack, stack_arrays
from wearfilter.fleet.transforms import _KIND, MODELS, FleetWarning, Transform
from wearfilter.util import (
    check_array,
    check_choice,
    check_finite,
    check_positive,
)

__all__ = ['FleetPrior', 'FleetFits', 'fit_fleet_prior', 'fleet_fits', 'check_fleet']

# --------------------------------------------------------------------------------------------
# per-unit fits
# --------------------------------------------------------------------------------------------
def _stack(data: DegradationData) -> Stack:
    return stack_arrays(data.units, [t for _, t, _ in data], [y for _, _, y in data])


def check_fleet(data: object, what: str = "data", *, min_units: int = 2) -> DegradationData:
    if not isinstance(data, DegradationData):
        raise TypeError(f"{what} is a {type(data).__name__}: expected a DegradationData "
                        "(see wearfilter.fleet.load_degradation_csv)")
    if data.n_units < min_units:
        raise ValueError(f"{what} has {data.n_units} unit(s): a fleet prior needs at least "
                         f"{min_units} units")
    for lab, t, _ in data:
        if t.size < 2:
            raise ValueError(
                f"{what}: unit {lab!r} has 1 reading: a path (level and rate) needs at least 2 "
                "readings per unit; drop it with data.subset([...])"
            )
        if t[0] < 0:
            raise ValueError(
                f"{what}: unit {lab!r} has time {float(t[0])!r} < 0: expected times >= 0, "
                "measured from the start of life"
            )
    return data


@dataclass(frozen=True, eq=False)
class _OLS:
    intercept: np.ndarray  # (U,)
    slope: np.ndarray  # (U,)
    rss: np.ndarray  # (U,)
    resid: np.ndarray  # (N,)
    stt: np.ndarray  # (U,) sum of squared centred times
    tmean: np.ndarray  # (U,) mean time


def _ols_by_unit(s: Stack, z: np.ndarray) -> _OLS:
    """Per-unit least squares of z on [1, t], vectorised over units (centred times)."""
    n = s.counts.astype(float)
    U = n.size
    tm = np.bincount(s.uid, s.t, U) / n
    zm = np.bincount(s.uid, z, U) / n
    tc = s.t - tm[s.uid]
    stt = np.bincount(s.uid, tc * tc, U)
    slope = np.bincount(s.uid, tc * (z - zm[s.uid]), U) / stt  # b = S_tz / S_tt
    intercept = zm - slope * tm  # a = zbar - b tbar
    resid = z - intercept[s.uid] - slope[s.uid] * s.t
    rss = np.bincount(s.uid, resid * resid, U)
    return _OLS(intercept, slope, rss, resid, stt, tm)


# --------------------------------------------------------------------------------------------
# fleet prior
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FleetPrior:
    """Population prior of the (transformed) path coefficients, fitted from a fleet.

    Attributes
    ----------
    model : {"linear", "exponential", "power", "saturating"}
        Model name (see the module Overview).
    transform : Transform
        :math:`h`, with the fitted or given shape.
    mean : (2,) ndarray
        :math:`\\mu = (\\mu_0, \\mu_1)`: mean intercept at :math:`t = 0` [z] and slope
        [z / time unit].
    cov : (2, 2) ndarray
        :math:`\\Sigma`, covariance of the coefficients (PSD).
    noise_std : float
        :math:`\\sigma` [z], pooled residual standard deviation in the transformed space.
    measurement_std : float
        Pooled residual standard deviation of the values about the fitted paths
        :math:`h^{-1}(\\hat\\theta_0 + \\hat\\theta_1 t)` [value unit].
    units : tuple of str
        Labels of the units the prior was fitted from.
    unit_params : pandas.DataFrame
        One row per unit: ``unit, n, intercept, slope, rss, t_last, y_last``.
    threshold : float or None
        Failure threshold [value unit] carried along.
    covariance : {"sample", "moments"}
        How :attr:`cov` was estimated.
    shape_at_bound : bool
        True if the profile-likelihood search for the shape ended at its grid bound (for
        ``exponential``: the offset ran away, the data look linear).
    t_max : float
        Latest reading time of the fleet [time unit] (sets default forecast horizons).
    dt_median : float
        Median interval between readings [time unit] (sets default forecast steps).
    n_fit : int, optional
        Number of units fitted, when :attr:`units` is not kept (leave-one-out priors of
        :meth:`FleetFits.prior` on large fleets).
    """

    model: str
    transform: Transform
    mean: np.ndarray
    cov: np.ndarray
    noise_std: float
    measurement_std: float
    units: tuple[str, ...]
    unit_params: pd.DataFrame = field(repr=False)
    threshold: float | None = None
    covariance: str = "sample"
    shape_at_bound: bool = False
    t_max: float = 1.0
    dt_median: float = 1.0
    n_fit: int | None = None

    def __post_init__(self) -> None:
        check_choice("model", self.model, MODELS)
        m = np.array(check_array("mean", self.mean, shape=(2,)), dtype=float)
        P = np.array(check_cov("cov", self.cov, 2), dtype=float)
        m.setflags(write=False)
        P.setflags(write=False)
        object.__setattr__(self, "mean", m)
        object.__setattr__(self, "cov", P)
        object.__setattr__(self, "noise_std", check_positive("noise_std", self.noise_std))
        object.__setattr__(self, "measurement_std",
                           check_positive("measurement_std", self.measurement_std))
        object.__setattr__(self, "units", tuple(str(u) for u in self.units))
        if self.threshold is not None:
            object.__setattr__(self, "threshold", check_finite("threshold", self.threshold))

    @classmethod
    def from_parameters(
        cls,
        mean: Sequence[float],
        cov: Sequence[Sequence[float]],
        noise_std: float,
        *,
        model: str = "linear",
        shape: float = 0.0,
        offset: float = 0.0,
        measurement_std: float | None = None,
        threshold: float | None = None,
        t_max: float = 1.0,
        dt_median: float = 1.0,
    ) -> FleetPrior:
        """A prior given directly (no fleet): for tests, or expert knowledge.

        ``measurement_std`` defaults to ``noise_std`` (exact for the linear model);
        ``offset`` is the shifted power's :math:`c` (``model="power"`` only).
        """
        kind = _KIND[check_choice("model", model, MODELS)]
        return cls(
            model=model,
            transform=Transform(kind, shape, offset),
            mean=np.asarray(mean, dtype=float),
            cov=np.asarray(cov, dtype=float),
            noise_std=noise_std,
            measurement_std=noise_std if measurement_std is None else measurement_std,
            units=(),
            unit_params=pd.DataFrame(),
            threshold=threshold,
            t_max=check_positive("t_max", t_max),
            dt_median=check_positive("dt_median", dt_median),
        )

    @property
    def n_units(self) -> int:
        """Number of units the prior was fitted from."""
        return len(self.units) if self.n_fit is None else int(self.n_fit)

    def threshold_z(self, threshold: float | None = None) -> float:
        """:math:`h(\\text{threshold})` [z]; ``threshold`` defaults to :attr:`threshold`."""
        thr = self.threshold if threshold is None else check_finite("threshold", threshold)
        if thr is None:
            raise ValueError("threshold is missing: pass threshold= (the failure level, "
                             "value unit) or fit the prior with one")
        self.transform.check(np.array([thr]), "threshold")
        return float(self.transform.forward(thr))

    def mean_path(self, times: object) -> np.ndarray:
        """The path of the mean coefficients, :math:`h^{-1}(\\mu_0 + \\mu_1 t)` [value unit]."""
        t = np.asarray(times, dtype=float)
        return self.transform.inverse(self.mean[0] + self.mean[1] * t)

    def describe(self) -> str:
        """A short human-readable summary."""
        sd = np.sqrt(np.diag(self.cov))
        rho = self.cov[0, 1] / (sd[0] * sd[1]) if sd.prod() > 0 else float("nan")
        return (f"{self.model} model, {self.transform.describe()}; intercept "
                f"{self.mean[0]:.4g} +- {sd[0]:.3g}, slope {self.mean[1]:.4g} +- {sd[1]:.3g} "
                f"(corr {rho:.2f}); residual sd {self.noise_std:.3g} [z], "
                f"{self.measurement_std:.3g} [value]; {self.n_units} units")


# --------------------------------------------------------------------------------------------
# per-unit fits with the sums of every leave-one-out prior
# --------------------------------------------------------------------------------------------
def _moments(k, c1, c2, rss, dof, inv, covariance: str, s2_fixed: float | None):
    """Prior moments from the sums over ``k`` units, vectorised over leading axes.

    ``c1`` (..., 2) and ``c2`` (..., 2, 2) are sums of centred coefficients and their outer
    products, ``inv`` (..., 3) the summed (X'X)^-1 entries (00, 01, 11); returns the centred
    mean, the covariance and the residual variance."""
    k = np.asarray(k, dtype=float)
    m = c1 / k[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        S = (c2 - k[..., None, None] * m[..., :, None] * m[..., None, :]) / (k - 1.0)[..., None,
                                                                                       None]
        s2 = np.asarray(rss / dof if s2_fixed is None else np.full(np.shape(k), s2_fixed))
    if covariance == "moments":
        avg = inv / k[..., None]
        E = np.stack([np.stack([avg[..., 0], avg[..., 1]], -1),
                      np.stack([avg[..., 1], avg[..., 2]], -1)], -2)
        S = S - s2[..., None, None] * E  # E[S] = Sigma + sigma^2 mean (X'X)^-1
        w, V = np.linalg.eigh(0.5 * (S + np.swapaxes(S, -1, -2)))
        S = (V * np.clip(w, 0.0, None)[..., None, :]) @ np.swapaxes(V, -1, -2)
    return m, 0.5 * (S + np.swapaxes(S, -1, -2)), s2


#: In fleets of at least ``_DOWNDATE_UNITS`` units, a prior that leaves out at most
#: ``_DOWNDATE_MAX`` of them subtracts their terms from the cached fleet sums (O(1) per
#: leave-one-out prior instead of O(units)); smaller fleets, and priors that leave out more,
#: sum the kept units directly (no cancellation, and the small real data sets' numbers are
#: those of the direct sums).
_DOWNDATE_UNITS = 512
_DOWNDATE_MAX = 64


@dataclass(frozen=True, eq=False)
class FleetFits:
    """Per-unit least-squares fits of a fleet under one transform (O(readings) to build).

    :meth:`prior` gives the fleet prior of any subset that leaves units out by *downdating*
    the fleet sums (subtracting the left-out units' terms), exact and O(1) per unit, and
    :meth:`loo_moments` every leave-one-out prior at once; no refit from scratch.
    """

    model: str
    transform: Transform
    covariance: str
    threshold: float | None
    shape_at_bound: bool
    labels: tuple
    coef: np.ndarray  # (U, 2) intercept, slope
    rss: np.ndarray  # (U,) residual sum of squares [z^2]
    n: np.ndarray  # (U,) readings
    inv: np.ndarray  # (U, 3) (X'X)^-1 entries 00, 01, 11
    ry2: np.ndarray  # (U,) squared value residuals about the fitted path [value^2]
    center: np.ndarray  # (2,) mean coefficients (sums are of centred coefficients)
    meas_fallback: float  # delta-method value sd per unit sd in z
    t_max: float
    dt_median: float
    noise_std: float | None = None

    def _sums(self, keep: np.ndarray):
        c = self.coef[keep] - self.center
        return (int(keep.sum()), c.sum(0), c.T @ c, float(self.rss[keep].sum()),
                int((self.n[keep] - 2).sum()), self.inv[keep].sum(0),
                float(self.ry2[keep].sum()))

    @cached_property
    def _totals(self):
        """The fleet sums of every unit (computed once)."""
        return self._sums(np.ones(len(self.labels), dtype=bool))

    def _downdated(self, drop: np.ndarray):
        """The fleet sums without the units ``drop`` (unique indices): the totals minus
        their terms, O(len(drop))."""
        k, c1, c2, rss, dof, inv, ry2 = self._totals
        c = self.coef[drop] - self.center
        ry2_kept = (ry2 - float(self.ry2[drop].sum()) if np.isfinite(ry2)
                    else float(np.delete(self.ry2, drop).sum()))  # (no inf - inf)
        return (k - drop.size, c1 - c.sum(0), c2 - c.T @ c, rss - float(self.rss[drop].sum()),
                dof - int((self.n[drop] - 2).sum()), inv - self.inv[drop].sum(0), ry2_kept)

    def _s2_fixed(self) -> float | None:
        return None if self.noise_std is None else self.noise_std**2

    def prior(self, exclude=(), *, unit_params: bool = False) -> FleetPrior:
        """The prior fitted from every unit except the indices in ``exclude``."""
        keep = np.ones(len(self.labels), dtype=bool)
        keep[np.asarray(exclude, dtype=int)] = False
        drop = np.flatnonzero(~keep)
        down = (len(self.labels) >= _DOWNDATE_UNITS and drop.size <= _DOWNDATE_MAX
                and not unit_params)  # leave one out of a large fleet: downdate the totals
        k, c1, c2, rss, dof, inv, ry2 = self._downdated(drop) if down else self._sums(keep)
        if k < 2:
            raise ValueError(f"a fleet prior needs at least 2 units: {k} left")
        if self.noise_std is None and dof == 0:
            raise ValueError(
                "every training unit has exactly 2 readings: the residual noise cannot be "
                "estimated; pass noise_std= (the measurement noise in the transformed unit)")
        m, S, s2 = _moments(k, c1, c2, rss, max(dof, 1), inv, self.covariance,
                            self._s2_fixed())
        s2 = float(s2)
        if not s2 > 0:
            raise ValueError("the residual variance is 0 (every path is exactly linear in the "
                             "transformed space): pass noise_std= explicitly")
        if dof > 0 and np.isfinite(ry2) and ry2 > 0:
            meas = math.sqrt(ry2 / dof)
        else:  # delta method: sd(y) ~ sigma * dh^-1/dz
            meas = math.sqrt(s2) * self.meas_fallback
        labels = (tuple(lab for lab, kp in zip(self.labels, keep, strict=True) if kp)
                  if unit_params else ())
        params = pd.DataFrame({
            "unit": list(labels), "n": self.n[keep], "intercept": self.coef[keep, 0],
            "slope": self.coef[keep, 1], "rss": self.rss[keep]}) if unit_params else \
            pd.DataFrame()
        return FleetPrior(
            model=self.model, transform=self.transform, mean=m + self.center, cov=S,
            noise_std=math.sqrt(s2), measurement_std=meas,
            units=labels if unit_params else (), unit_params=params,
            threshold=self.threshold, covariance=self.covariance,
            shape_at_bound=self.shape_at_bound, t_max=self.t_max, dt_median=self.dt_median,
            n_fit=None if unit_params else k)

    def loo_moments(self, keep: np.ndarray | None = None):
        """For every unit ``j`` in ``keep``: the prior of the *other* ``keep`` units.

        Returns ``mean (U, 2)``, ``cov (U, 2, 2)``, ``s2 (U,)`` (NaN rows outside ``keep``).
        """
        keep = np.ones(len(self.labels), bool) if keep is None else np.asarray(keep, bool)
        k, c1, c2, rss, dof, inv, _ = self._sums(keep)
        c = self.coef - self.center
        m, S, s2 = _moments(np.full(c.shape[0], k - 1), c1 - c,
                            c2 - c[:, :, None] * c[:, None, :], rss - self.rss,
                            np.maximum(dof - (self.n - 2), 1), inv - self.inv,
                            self.covariance, self._s2_fixed())
        m = m + self.center
        m[~keep], S[~keep], s2 = np.nan, np.nan, np.where(keep, s2, np.nan)
        return m, S, s2


def fleet_fits(
    s: Stack,
    *,
    model: str = "linear",
    threshold: float | None = None,
    shape: float | None = None,
    transform: Transform | None = None,
    covariance: str = "sample",
    noise_std: float | None = None,
) -> FleetFits:
    """Per-unit fits of the readings ``s`` (each unit >= 2 readings, times >= 0).

    The transform is ``transform`` if given, else ``shape`` (see :func:`fit_fleet_prior`),
    else the profile-likelihood shape of ``s`` (:func:`~wearfilter.fleet.shapes.
    profile_shape`).  O(readings) time and memory.
    """
    model = check_choice("model", model, MODELS)
    covariance = check_choice("covariance", covariance, ("sample", "moments"))
    kind = _KIND[model]
    at_bound = False
    if transform is not None:
        tr = transform
    elif model == "linear":
        if shape is not None:
            raise ValueError(f"shape = {shape!r} is invalid for model='linear': expected None")
        tr = Transform()
    elif shape is None:
        tr, at_bound = profile_shape(kind, s, threshold)
        if at_bound:
            warnings.warn(
                f"fit_fleet_prior: the {model} shape ended at its search bound "
                f"({tr.describe()}); the data may be better described by another model",
                FleetWarning, stacklevel=3)
    else:
        tr = Transform(kind, check_finite("shape", shape))
    bad = ~tr.valid(s.y)
    if bad.any():
        tr.check(s.y[bad][:1], f"unit {s.labels[int(s.uid[np.flatnonzero(bad)[0]])]!r}")
    z = tr.forward(s.y)
    fit = _ols_by_unit(s, z)
    n = s.counts.astype(float)
    inv = np.column_stack([1.0 / n + fit.tmean**2 / fit.stt, -fit.tmean / fit.stt,
                           1.0 / fit.stt])
    fitted = tr.inverse(fit.intercept[s.uid] + fit.slope[s.uid] * s.t)
    ry2 = np.bincount(s.uid, (s.y - fitted) ** 2, s.n_units)
    coef = np.column_stack([fit.intercept, fit.slope])
    same = s.uid[1:] == s.uid[:-1]
    diffs = np.diff(s.t)[same]
    return FleetFits(
        model=model, transform=tr, covariance=covariance, threshold=threshold,
        shape_at_bound=at_bound, labels=s.labels, coef=coef, rss=fit.rss, n=s.counts,
        inv=inv, ry2=ry2, center=coef.mean(0),
        meas_fallback=float(np.median(np.abs(tr.inverse_derivative(z)))),
        t_max=float(max(s.t.max(), np.finfo(float).tiny)),
        dt_median=float(np.median(diffs)) if diffs.size else 1.0,
        noise_std=None if noise_std is None else check_positive("noise_std", noise_std))


def fit_fleet_prior(
    data: DegradationData,
    *,
    model: str = "linear",
    threshold: float | None = None,
    shape: float | None = None,
    covariance: str = "sample",
    noise_std: float | None = None,
) -> FleetPrior:
    """Fit the fleet prior of the path coefficients from every unit of ``data``.

    Parameters
    ----------
    data : DegradationData
        The training units (at least 2, each with at least 2 readings, times >= 0 measured
        from the start of life; irregular times are fine).  Pass the *other* units for a
        leave-one-unit-out forecast (or use :meth:`FleetFits.prior` with ``exclude``, which
        downdates instead of refitting).
    model : {"linear", "exponential", "power", "saturating"}
        The path model (transform), see the module Overview.
    threshold : float, optional
        Failure threshold [value unit] stored on the prior (default ``data.threshold``);
        the asymptote of ``saturating`` is kept above it.
    shape : float, optional
        Fix the transform's shape (offset :math:`\\varphi` [value unit] for
        ``exponential``, :math:`\\lambda` [-] for ``power``, the asymptote :math:`D` [value
        unit] for ``saturating``) instead of the profile-likelihood estimate.  Not allowed
        for ``linear``.
    covariance : {"sample", "moments"}
        ``sample``: sample covariance of the per-unit estimates (MATLAB PdM toolbox).
        ``moments``: minus the average estimation covariance :math:`\\sigma^2 (X_i^T
        X_i)^{-1}` (two-stage mixed-effects estimator, unbiased for :math:`\\Sigma`;
        negative eigenvalues are clipped to 0).
    noise_std : float, optional
        Fix :math:`\\sigma` [z] (needed when no unit has more than 2 readings, or when the
        paths are exactly linear).

    Returns
    -------
    FleetPrior

    Raises
    ------
    ValueError
        Unknown ``model``/``covariance``, fewer than 2 units, a unit with 1 reading, a
        negative time, values outside the transform's domain, or no residual degrees of
        freedom without ``noise_std``.

    Warns
    -----
    FleetWarning
        If the profile-likelihood shape ends at its search bound.
    """
    data = check_fleet(data)
    thr = data.threshold if threshold is None else check_finite("threshold", threshold)
    fits = fleet_fits(_stack(data), model=model, threshold=thr, shape=shape,
                      covariance=covariance, noise_std=noise_std)
    return fits.prior(unit_params=True)
