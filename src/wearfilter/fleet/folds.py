r"""Leave-one-unit-out fits of a whole fleet at a cost that grows linearly with the data.

Overview
--------
A study forecasts every unit of a fleet from the *other* units.  Refitting everything for
each held-out unit costs O(units x readings); :class:`FoldPlan` does it in
O(groups x readings):

* the units are dealt into ``n_groups`` groups (unit ``i`` to group ``i mod n_groups``;
  every unit its own group when there are no more units than groups);
* for each group, the **hyper-parameters** -- the path model (with ``model="auto"``), the
  transform's shape, the covariate coefficients and the filter noise scales -- are fitted on
  the units *outside* the group only, so they never see the unit being forecast;
* the **fleet prior** of unit ``i`` is then the exact leave-one-out prior of all other
  units under its group's transform (and effective time), obtained by downdating the fleet
  sums of :class:`~wearfilter.fleet.FleetFits` (O(1) per unit), not by a refit.

``model="auto"`` chooses, per group, the path model with the best leave-one-unit-out
predictive score over the group's training units: for each training unit :math:`j`, the log
density of its whole path (values, so the Jacobian of each transform is included) under the
prior of the other training units,

.. math::

    \mathrm{score} = \sum_j \log p(y_j \mid \text{training units} \setminus j)
                   = \sum_j \sum_k \log p(y_{jk} \mid y_{j,<k}, \ldots),

the sum of one-step-ahead predictive log densities (the random-coefficient model, O(readings)
by :func:`~wearfilter.fleet.stack.path_logliks`).  The shape of the transform is fitted on
the same training units, so each shape parameter is charged one unit of log-likelihood
(Akaike's penalty): 0 for ``linear``, 1 for ``exponential``, ``saturating`` and ``power``,
2 for the shifted ``power``.  Scores are summed over at most
:data:`~wearfilter.fleet.shapes.SHAPE_UNITS` training units (evenly spread).  The filter
noise is fitted on at most :data:`NOISE_UNITS` training units.

A unit of a group whose readings fall outside the group's transform (a reading above a
saturating asymptote after failure) does not enter that group's priors.

The recommended import is::

    from wearfilter.fleet.folds import FoldPlan
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from wearfilter.fleet.covariates import CovariateModel, effective_times, fit_covariates
from wearfilter.fleet.data import DegradationData
from wearfilter.fleet.mixed import SimilarityLibrary, fit_mixed_effects
from wearfilter.fleet.noise import FilterNoise, fit_filter_noise, no_process_noise
from wearfilter.fleet.priors import FleetFits, FleetPrior, fleet_fits
from wearfilter.fleet.shapes import profile_shape, subsample
from wearfilter.fleet.stack import Stack, path_logliks, stack_arrays
from wearfilter.fleet.transforms import _KIND, MODELS, FleetWarning, Transform
from wearfilter.util import check_choice, check_int

__all__ = ["FoldPlan", "GroupFit", "NOISE_UNITS", "family_fit", "loo_score"]

#: Largest number of training units the filter noise scales are fitted on.
NOISE_UNITS = 250


@dataclass(frozen=True, eq=False)
class GroupFit:
    """The hyper-parameters of one group, fitted on the units outside it."""

    members: np.ndarray  # unit indices of the group
    model: str
    transform: Transform
    covariates: CovariateModel | None
    fits: FleetFits  # per-unit fits of every unit inside the transform's domain
    fit_index: np.ndarray  # (U,) position of each unit in ``fits`` (-1: not in it)
    noise: dict = field(default_factory=dict)
    scores: dict = field(default_factory=dict)  # model -> LOO score (auto only)


def family_fit(s: Stack, x: np.ndarray | None, model: str, threshold: float | None,
               shape: float | None, names: tuple, forms: tuple
               ) -> tuple[Transform, CovariateModel | None]:
    """Transform (shape by profile likelihood) and covariate model of one path model on the
    training readings ``s`` (covariates ``x`` (N, k) or None); shape and coefficients are
    fitted alternately (shape, coefficients, shape)."""
    kind = _KIND[model]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FleetWarning)

        def shape_of(st: Stack) -> Transform:
            if model == "linear":
                return Transform()
            if shape is not None:
                return Transform(kind, shape)
            return profile_shape(kind, st, threshold)[0]

        tr = shape_of(s)
        if x is None:
            return tr, None
        cm = fit_covariates(s, x, tr, names, forms)
        tr = shape_of(s.with_times(effective_times(s, cm.acceleration(x))))
        return tr, cm


def loo_score(s: Stack, tr: Transform, covariance: str) -> float:
    """Leave-one-unit-out predictive log density of the values of ``s`` (see Overview)."""
    s = subsample(s)
    if not tr.valid(s.y).all():
        return -math.inf
    fits = fleet_fits(s, model=_model_of(tr), transform=tr, covariance=covariance)
    m, S, s2 = fits.loo_moments()
    z = tr.forward(s.y)
    ll = path_logliks(s.t, z, s2[s.uid], s.starts, m, S).sum()
    n_shape = {"identity": 0, "log": 1, "saturating": 1}.get(tr.kind, 1 + (tr.offset != 0.0))
    total = float(ll + tr.log_jacobian(s.y)) - n_shape  # AIC charge of the fitted shape
    return total if math.isfinite(total) else -math.inf


def _model_of(tr: Transform) -> str:
    return {v: k for k, v in _KIND.items()}[tr.kind]


class FoldPlan:
    """Leave-one-unit-out priors and cross-fitted hyper-parameters of a fleet.

    Parameters
    ----------
    data : DegradationData
        The fleet (each unit >= 2 readings, times >= 0; covariates if ``covariates``).
    model : {"linear", "exponential", "power", "saturating", "auto"}
        Path model, or the best by leave-one-unit-out score per group.
    threshold : float, optional
        Failure level [value unit].
    covariance : {"sample", "moments"}
        Prior covariance estimator.
    shape : float, optional
        Fixed transform shape (not with ``"auto"``).
    covariates : sequence of str
        Covariates of the data entering the rate (empty: none).
    forms : sequence of str
        Feature form of each covariate (default all ``"linear"``; see
        :mod:`wearfilter.fleet.covariates`).
    process_noise : {"mle", "jump", "none"}
        Filter noise by type-II maximum likelihood on the training units: ``mle`` the
        Gaussian forms (random walks of level and rate); ``jump`` also the jump form
        (compound-Poisson level jumps beside a Brownian level,
        :mod:`wearfilter.fleet.jumps`), the form with the better Akaike criterion is kept;
        ``none``: no process noise.
    n_groups : int
        Groups of the cross-fit (default 10).
    candidates : sequence of str
        Models ``"auto"`` chooses from (default all of :data:`MODELS`).
    """

    def __init__(self, data: DegradationData, *, model: str = "linear",
                 threshold: float | None = None, covariance: str = "sample",
                 shape: float | None = None, covariates=(), forms=None,
                 process_noise: str = "mle", n_groups: int = 10, candidates=MODELS) -> None:
        self.model = check_choice("model", model, (*MODELS, "auto"))
        self.covariance = check_choice("covariance", covariance, ("sample", "moments"))
        self.process_noise = check_choice("process_noise", process_noise,
                                          ("mle", "jump", "none"))
        if shape is not None and model == "auto":
            raise ValueError(f"shape = {shape!r} is invalid with model='auto': expected None")
        self.names = tuple(covariates)
        self.forms = tuple(forms) if forms is not None else ("linear",) * len(self.names)
        if len(self.forms) != len(self.names):
            raise ValueError(f"forms has {len(self.forms)} entries for {len(self.names)} "
                             "covariates: expected one per covariate")
        self.candidates = tuple(check_choice("candidate", c, MODELS) for c in candidates)
        self.labels = tuple(data.units)
        self.threshold = threshold
        self.stack = stack_arrays(self.labels, [t for _, t, _ in data],
                                  [y for _, _, y in data])
        self.x = (np.concatenate([data.covariates(u) for u in self.labels])
                  if self.names else None)
        U = len(self.labels)
        k = min(U, check_int("n_groups", n_groups, lo=2))
        self.group_of = np.arange(U) % k
        self.groups: list[GroupFit] = []
        for g in range(k):
            self.groups.append(self._fit_group(np.flatnonzero(self.group_of == g), shape))
        self._cache: dict = {}
        for g in range(k):  # the baselines' fits, once here rather than in every worker
            self.mixed_prior(int(np.flatnonzero(self.group_of == g)[0]))
            self.similarity_library(int(np.flatnonzero(self.group_of == g)[0]))

    # ------------------------------------------------------------------ fitting
    def _fit_group(self, members: np.ndarray, shape: float | None) -> GroupFit:
        s = self.stack
        train = np.ones(s.n_units, dtype=bool)
        train[members] = False
        s_tr = s.select(train)
        x_tr = None if self.x is None else self.x[train[s.uid]]
        fams = self.candidates if self.model == "auto" else (self.model,)
        fitted, scores = {}, {}
        for fam in fams:
            try:
                fitted[fam] = family_fit(s_tr, x_tr, fam, self.threshold, shape, self.names,
                                         self.forms)
            except ValueError:
                continue
            if self.model == "auto":
                tr, cm = fitted[fam]
                tau = s_tr.t if cm is None else effective_times(s_tr, cm.acceleration(x_tr))
                scores[fam] = loo_score(s_tr.with_times(tau), tr, self.covariance)
        if not fitted:
            raise ValueError(f"no path model among {list(fams)} fits the training units")
        best = max(scores, key=scores.get) if scores else fams[0]
        tr, cm = fitted[best]
        tau = s.t if cm is None else effective_times(s, cm.acceleration(self.x))
        ok_unit = np.bincount(s.uid, ~tr.valid(s.y), s.n_units) == 0
        fits = fleet_fits(s.with_times(tau).select(ok_unit), model=best, transform=tr,
                          threshold=self.threshold, covariance=self.covariance)
        if not fits.rss[train[ok_unit]].sum() > 0 or int((fits.n - 2).sum()) == 0:
            # exactly straight paths (or 2 readings each): no residual scale to estimate; a
            # floor far below any measurement scale keeps every fit defined
            z = tr.forward(s.y[ok_unit[s.uid]])
            fits = dataclasses.replace(fits, noise_std=1e-9 * max(1.0, float(np.ptp(z))))
        index = np.full(s.n_units, -1)
        index[ok_unit] = np.arange(int(ok_unit.sum()))
        g = GroupFit(members, best, tr, cm, fits, index, {}, scores)
        out = np.flatnonzero(~train | ~ok_unit)
        prior = fits.prior(exclude=index[out][index[out] >= 0])
        noise_s = subsample(s.with_times(tau).select(train & ok_unit), NOISE_UNITS)
        for meas in ("transformed", "original"):
            if meas == "original" and tr.kind == "identity":
                g.noise[meas] = g.noise["transformed"]
            elif self.process_noise != "none":
                prev = self.groups[-1].noise.get(meas) if self.groups else None
                if prev is not None and (self.groups[-1].model != best or prev.form == "jump"):
                    prev = None  # warm start only from the same path model's Gaussian fit
                g.noise[meas] = fit_filter_noise(prior, noise_s, measurement=meas, start=prev,
                                                 jumps=self.process_noise == "jump")
            else:
                g.noise[meas] = no_process_noise(prior, meas)
        return g

    # ------------------------------------------------------------------ per unit
    def group(self, i: int) -> GroupFit:
        """The group of unit ``i`` (its hyper-parameters were fitted without it)."""
        return self.groups[int(self.group_of[i])]

    def prior(self, i: int) -> FleetPrior:
        """Exact leave-one-out fleet prior of unit ``i`` (downdated, on its group's axes)."""
        g = self.group(i)
        j = g.fit_index[i]
        drop = [j] if j >= 0 else []
        return g.fits.prior(exclude=drop)

    def noise(self, i: int, measurement: str) -> FilterNoise:
        """Filter noise of unit ``i``'s group for ``measurement``."""
        return self.group(i).noise[measurement]

    def time_axis(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Effective times of unit ``i``'s readings and the acceleration at each reading
        (1 without covariates)."""
        s = self.stack
        lo, hi = s.starts[i], s.starts[i + 1]
        t = s.t[lo:hi]
        cm = self.group(i).covariates
        if cm is None:
            return t.copy(), np.ones(t.size)
        accel = cm.acceleration(self.x[lo:hi])
        one = Stack((self.labels[i],), t, s.y[lo:hi], np.array([t.size]),
                    np.zeros(t.size, dtype=int))
        return effective_times(one, accel), accel

    def _tau(self, g: GroupFit) -> np.ndarray:
        s = self.stack
        return s.t if g.covariates is None else effective_times(s, g.covariates.acceleration(
            self.x))

    def _train_mask(self, g: GroupFit) -> np.ndarray:
        m = g.fit_index >= 0
        m[g.members] = False
        return m

    def mixed_prior(self, i: int) -> FleetPrior:
        """Maximum-likelihood mixed-effects prior of unit ``i``'s group (fitted on the units
        outside it; :func:`~wearfilter.fleet.mixed.fit_mixed_effects`), cached."""
        gi = int(self.group_of[i])
        key = ("mixed", gi)
        if key not in self._cache:
            g = self.groups[gi]
            train = self._train_mask(g)
            start = g.fits.prior(exclude=np.flatnonzero(~train[g.fit_index >= 0]))
            s = self.stack.with_times(self._tau(g)).select(train)
            self._cache[key] = fit_mixed_effects(s, start)
        return self._cache[key]

    def similarity_library(self, i: int) -> tuple[SimilarityLibrary, int]:
        """Library of unit ``i``'s group (every unit inside the group's transform) and the
        index of unit ``i`` in it (-1 if absent), cached per group."""
        gi = int(self.group_of[i])
        key = ("similarity", gi)
        if key not in self._cache:
            g = self.groups[gi]
            self._cache[key] = self._library(g)
        return self._cache[key], int(self.groups[gi].fit_index[i])

    def _library(self, g: GroupFit) -> SimilarityLibrary:
        s = self.stack
        tau = self._tau(g)
        valid = g.fit_index >= 0
        thr = self.threshold
        life = np.full(s.n_units, np.inf)
        hit = s.y >= thr if thr is not None else np.zeros(s.y.size, bool)
        pos = np.where(hit, np.arange(s.y.size), s.y.size)
        first = np.minimum.reduceat(pos, s.starts[:-1]) if s.y.size else pos
        failed = first < s.starts[1:]
        uf = np.flatnonzero(failed)
        k = first[uf]  # first reading at or above the threshold
        kp = np.maximum(k - 1, 0)
        y0, y1 = s.y[kp], s.y[k]
        with np.errstate(divide="ignore", invalid="ignore"):  # interpolated failure time
            cut = tau[kp] + (thr - y0) / (y1 - y0) * (tau[k] - tau[kp])
        life[uf] = np.where(k == s.starts[uf], tau[k], cut)  # on the model's time axis
        coef = g.fits.coef
        mem = g.fit_index[g.members]
        prior = g.fits.prior(exclude=mem[mem >= 0])  # kernel width without the group
        zt = prior.threshold_z(thr) if thr is not None else np.inf
        last = tau[s.starts[1:] - 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = np.where(coef[:, 1] > 0, (zt - coef[:, 0]) / coef[:, 1], np.inf)
        cens = ~failed[valid]
        life_v = life[valid]
        life_v[cens] = np.maximum(cross[cens], last[valid][cens])
        return SimilarityLibrary(coef, life_v, prior.noise_std)

    def summary(self) -> dict:
        """Chosen models per group, mean LOO scores, covariate coefficients (for reports)."""
        chosen = [g.model for g in self.groups]
        out = {"n_groups": len(self.groups),
               "chosen": {m: chosen.count(m) for m in dict.fromkeys(chosen)},
               "model": max(set(chosen), key=chosen.count)}
        if self.model == "auto":
            fams = sorted({f for g in self.groups for f in g.scores})
            out["loo_scores"] = {f: float(np.mean([g.scores.get(f, -np.inf)
                                                   for g in self.groups])) for f in fams}
        if self.names:
            out["covariates"] = [g.covariates.describe() for g in self.groups][:3]
        out["shapes"] = [g.transform.describe() for g in self.groups][:3]
        return out
