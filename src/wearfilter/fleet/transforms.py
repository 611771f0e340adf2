"""Value transforms that make degradation paths straight lines in time.

Overview
--------
:class:`Transform` maps a measured value y to z = h(y) (identity, log(y - phi), a shifted
Box-Cox power or the saturating -log(1 - y/D)) with its inverse and derivatives;
:data:`MODELS` names the path models built on them (see :mod:`wearfilter.fleet`).

The recommended import is::

    from wearfilter.fleet import Transform, MODELS
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wearfilter.util import (
    check_choice,
    check_finite,
)

__all__ = ['MODELS', 'FleetWarning', 'Transform']

#: Path model names (the value transform that makes paths linear in time).
MODELS = ("linear", "exponential", "power", "saturating")
_KIND = {"linear": "identity", "exponential": "log", "power": "boxcox",
         "saturating": "saturating"}
_KINDS = ("identity", "log", "boxcox", "saturating")
_LOG_2PI = math.log(2.0 * math.pi)
#: Measured values beyond this multiple of max(1, |threshold|) are clipped in
#: :class:`TransformedDriftModel` (a power-law path can blow up in finite time).
_VALUE_CAP = 1e6


class FleetWarning(UserWarning):
    """A remark on a fleet fit or a forecast that is not an error (e.g. a shape at a bound)."""


# --------------------------------------------------------------------------------------------
# transforms
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Transform:
    """Monotone increasing value transform :math:`z = h(y)` that makes paths linear in time.

    Attributes
    ----------
    kind : {"identity", "log", "boxcox", "saturating"}
        ``identity``: :math:`h(y) = y`.  ``log``: :math:`h(y) = \\log(y - \\varphi)` for
        :math:`y > \\varphi`.  ``boxcox``: :math:`h(y) = ((y - c)^\\lambda - 1)/\\lambda`
        (:math:`\\log(y - c)` at :math:`\\lambda = 0`) for :math:`y > c`; with
        :math:`c < 0` a path that starts at :math:`y = 0` (a power law through the origin)
        or below.  ``saturating``: :math:`h(y) = -\\log(1 - y/D)` for :math:`y < D`, so a
        straight line :math:`z = \\theta_0 + \\theta_1 t` is the path
        :math:`y = D(1 - e^{-\\theta_0} e^{-\\theta_1 t})` that levels off at the asymptote
        :math:`D` (:math:`D(1 - e^{-R t})` for :math:`\\theta_0 = 0`).
    shape : float
        :math:`\\varphi` [value unit] for ``log``, :math:`\\lambda` [-] for ``boxcox``,
        :math:`D > 0` [value unit] for ``saturating``, 0 for ``identity``.
    offset : float
        :math:`c` [value unit] of ``boxcox`` (0: the plain Box-Cox power); 0 otherwise.
    """

    kind: str = "identity"
    shape: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, _KINDS)
        s = check_finite("shape", self.shape)
        c = check_finite("offset", self.offset)
        if self.kind == "identity" and s != 0.0:
            raise ValueError(f"shape = {s!r} is invalid for kind='identity': expected 0")
        if self.kind == "saturating" and s <= 0.0:
            raise ValueError(f"shape = {s!r} is invalid for kind='saturating': expected the "
                             "asymptote D > 0 [value unit]")
        if self.kind != "boxcox" and c != 0.0:
            raise ValueError(f"offset = {c!r} is invalid for kind={self.kind!r}: expected 0 "
                             "(only 'boxcox' has an offset)")
        object.__setattr__(self, "shape", s)
        object.__setattr__(self, "offset", c)

    # -- domain ---------------------------------------------------------------------------
    def valid(self, y: object) -> np.ndarray:
        """Boolean mask of values inside the domain of :math:`h`."""
        ya = np.asarray(y, dtype=float)
        if self.kind == "identity":
            return np.isfinite(ya)
        if self.kind == "log":
            return ya > self.shape
        if self.kind == "saturating":
            return ya < self.shape
        return ya > self.offset

    def _domain(self) -> str:
        if self.kind == "identity":
            return "finite values"
        if self.kind == "log":
            return f"values > offset {self.shape:.6g}"
        if self.kind == "saturating":
            return f"values < asymptote {self.shape:.6g}"
        return f"values > {self.offset:.6g}"

    def check(self, y: object, what: str = "values") -> np.ndarray:
        """Return ``y`` as an array, or raise ValueError naming the first value outside."""
        ya = np.asarray(y, dtype=float)
        bad = ~self.valid(ya)
        if bad.any():
            v = ya[bad].ravel()[0]
            raise ValueError(
                f"{what} has the value {float(v)!r}, outside the domain of the transform "
                f"{self.describe()}: expected {self._domain()}"
            )
        return ya

    # -- maps -----------------------------------------------------------------------------
    def forward(self, y: object) -> np.ndarray:
        """:math:`z = h(y)` (elementwise; values outside the domain give NaN)."""
        ya = np.asarray(y, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.kind == "identity":
                return ya.copy()
            if self.kind == "log":
                return np.log(ya - self.shape)  # z = log(y - phi)
            if self.kind == "saturating":
                return -np.log1p(-ya / self.shape)  # z = -log(1 - y/D)
            lam = self.shape
            ly = np.log(ya - self.offset)
            if lam == 0.0:
                return ly
            return np.expm1(lam * ly) / lam  # z = (y^lam - 1) / lam

    def inverse(self, z: object) -> np.ndarray:
        """:math:`y = h^{-1}(z)`; beyond a Box-Cox blow-up (:math:`1 + \\lambda z \\le 0`,
        :math:`\\lambda < 0`) the value is ``+inf``, below its floor (:math:`\\lambda > 0`) 0."""
        za = np.asarray(z, dtype=float)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            if self.kind == "identity":
                return za.copy()
            if self.kind == "log":
                return self.shape + np.exp(za)  # y = phi + exp(z)
            if self.kind == "saturating":
                return -self.shape * np.expm1(-za)  # y = D (1 - exp(-z))
            lam, c = self.shape, self.offset
            if lam == 0.0:
                return c + np.exp(za)
            base = 1.0 + lam * za
            y = np.exp(np.log1p(lam * za) / lam)  # y - c = (1 + lam z)^(1/lam)
            return c + np.where(base > 0.0, y, np.inf if lam < 0.0 else 0.0)

    def derivative(self, y: object) -> np.ndarray:
        """:math:`h'(y)` [1/value unit in z units]."""
        ya = np.asarray(y, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.kind == "identity":
                return np.ones_like(ya)
            if self.kind == "log":
                return 1.0 / (ya - self.shape)
            if self.kind == "saturating":
                return 1.0 / (self.shape - ya)
            return np.exp((self.shape - 1.0) * np.log(ya - self.offset))  # (y - c)^(lam - 1)

    def inverse_derivative(self, z: object) -> np.ndarray:
        """:math:`dh^{-1}/dz` (0 outside the domain of the inverse)."""
        za = np.asarray(z, dtype=float)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            if self.kind == "identity":
                return np.ones_like(za)
            if self.kind == "log":
                return np.exp(za)
            if self.kind == "saturating":
                return self.shape * np.exp(-za)
            lam = self.shape
            if lam == 0.0:
                return np.exp(za)
            base = 1.0 + lam * za
            d = np.exp((1.0 / lam - 1.0) * np.log1p(lam * za))  # (1 + lam z)^(1/lam - 1)
            return np.where(base > 0.0, d, 0.0)

    def log_jacobian(self, y: object) -> float:
        """:math:`\\sum \\log h'(y)` of a set of values (the Box-Cox likelihood term)."""
        ya = np.asarray(y, dtype=float)
        if self.kind == "identity":
            return 0.0
        if self.kind == "log":
            return float(-np.sum(np.log(ya - self.shape)))
        if self.kind == "saturating":
            return float(-np.sum(np.log(self.shape - ya)))
        return float((self.shape - 1.0) * np.sum(np.log(ya - self.offset)))

    @property
    def exponent(self) -> float | None:
        """Power-law rate exponent :math:`m = 1 - \\lambda` (``boxcox`` only, else None)."""
        return 1.0 - self.shape if self.kind == "boxcox" else None

    def describe(self) -> str:
        """A one-line formula, e.g. ``h(y) = (y^lam - 1)/lam, lam = -1.6 (m = 2.6)``."""
        if self.kind == "identity":
            return "h(y) = y"
        if self.kind == "log":
            return f"h(y) = log(y - phi), phi = {self.shape:.6g}"
        if self.kind == "saturating":
            return f"h(y) = -log(1 - y/D), D = {self.shape:.6g}"
        if self.offset != 0.0:
            return (f"h(y) = ((y - c)^lam - 1)/lam, lam = {self.shape:.4g}, "
                    f"c = {self.offset:.6g} (dy/dt = C (y - c)^m, m = {1.0 - self.shape:.4g})")
        return (f"h(y) = (y^lam - 1)/lam, lam = {self.shape:.4g} "
                f"(dy/dt = C y^m, m = {1.0 - self.shape:.4g})")
