"""A user's degradation data as a study's data source (leave one unit out).

Overview
--------
:class:`DataSource` holds a :class:`~wearfilter.fleet.DegradationData` (``unit, time,
value`` readings, times from the start of life, irregular allowed, optional covariates) and
a failure threshold.  Units with fewer than ``min_readings`` readings are left out with one
warning naming them (:attr:`DataSource.excluded`; the report says so).  Unit ``i`` of the
study is the ``i``-th held-out unit; everything it is forecast from comes from the *other*
units (:class:`~wearfilter.fleet.folds.FoldPlan`): its fleet prior is the exact
leave-one-out prior (downdated fleet sums), the path model (``model="auto"``), the
transform's shape, the covariate coefficients and the filter noise are cross-fitted on the
units outside its group.  A prediction point at fraction :math:`f` is the last reading at or
before :math:`f\\,t_{end}`, with :math:`t_{end}` the unit's (interpolated) failure time or,
for a unit that never reached the threshold, its last reading (then the unit is
right-censored there); fractions that map to the same reading are kept once.  Censored
units are treated alike in training (their readings enter every fit, no failure time is
needed) and scoring (their forecasts are scored against a lower bound, see
:mod:`wearfilter.evaluation.scoring`).

Model ``"fleet"`` gives the filters the drift model of the fleet prior
(:func:`~wearfilter.fleet.fleet_model`): the Kalman filter on transformed measurements, the
other filters on the values (the same linear model for ``model="linear"``), on the model's
time axis (the effective time of :mod:`wearfilter.fleet.covariates` with covariates, the
covariates held at their last reading in forecasts).  Forecasts step by ``forecast_step``
(default the median reading interval, at least a 25th of the latest reading time; the
crossing is interpolated within a step) up to ``horizon`` (default 5 times the latest
reading time) beyond the prediction time, with the crossing located within the step, so
the RUL is in the data's time unit.  The particle filter's measurement noise is floored at
``pf_noise_floor`` times the fleet's residual scale (see :func:`fleet_problem`).

The recommended import is::

    from wearfilter.evaluation import DataSource
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wearfilter.evaluation.cases import Case, FilterProblem, Indicator
from wearfilter.evaluation.registry import register_model
from wearfilter.fleet import (
    MODELS,
    DegradationData,
    DegradationDataWarning,
    check_fleet,
    fleet_model,
)
from wearfilter.fleet.covariates import FORMS
from wearfilter.fleet.folds import FoldPlan
from wearfilter.util import check_array, check_choice, check_finite, check_int, check_positive

__all__ = ["DataSource", "UnitCase", "fleet_problem", "prediction_points"]


def prediction_points(t: np.ndarray, end: float, fractions, times) -> list[tuple[float, int]]:
    """(nominal fraction or NaN, reading index) of each distinct prediction point, in order:
    the last reading at or before ``fraction * end`` (or at or before each of ``times``),
    strictly before ``end``."""
    t = np.asarray(t, dtype=float)
    tol = 1e-9 * max(1.0, abs(end))
    if times is None:
        targets, nominal = np.asarray(fractions) * end, list(fractions)
    else:
        targets, nominal = np.asarray(times, dtype=float), [math.nan] * len(times)
    out, used = [], set()
    for nom, target in zip(nominal, targets):
        j = int(np.searchsorted(t, target + tol, side="right")) - 1
        if j < 0 or t[j] >= end - tol or j in used:
            continue  # no reading yet / at or after the end / same reading as before
        used.add(j)
        out.append((float(nom), j))
    out.sort(key=lambda p: p[1])
    return out


@dataclass(frozen=True, eq=False)
class DataSource:
    """Degradation data, studied leave-one-unit-out.

    Attributes
    ----------
    data : DegradationData
        The fleet (at least 3 units with ``min_readings`` readings or more).
    threshold : float, optional
        Failure threshold [value unit] (default ``data.threshold``; one is required).
    model : {"linear", "exponential", "power", "saturating", "auto"}
        Path model of the fleet prior (:mod:`wearfilter.fleet`); ``auto`` picks one per
        cross-fit group by leave-one-unit-out predictive score on the training units.
    units : tuple of labels, optional
        Units to hold out (default all kept units); training always uses all the others.
    horizon : float, optional
        Forecast horizon beyond the prediction time [T] (default 5 x the latest reading).
    forecast_step : float, optional
        Time step of the filter forecasts [T] (default the median reading interval, at least
        a 25th of the latest reading time).
    process_noise : {"mle", "jump", "none"}
        Filter noise by type-II maximum likelihood on the training units (``mle``: the
        Gaussian random walks; ``jump``: those or the level-jump form of
        :mod:`wearfilter.fleet.jumps`, whichever has the better Akaike criterion), or none.
    covariance : {"sample", "moments"}
        Prior covariance estimator.
    shape : float, optional
        Fixed transform shape (default: profile likelihood per group).
    prediction_times : tuple of float, optional
        Absolute prediction times [T] instead of the study's fractions.
    name : str, optional
        Data-set name for reports (default: the file stem).
    covariates : tuple of str
        Covariates of ``data`` entering the rate (log-linear acceleration).
    covariate_forms : tuple of str, optional
        Feature of each covariate: ``linear`` (default), ``log`` or ``arrhenius`` (°C).
    min_readings : int
        Units with fewer readings are left out (default 2, the fewest a path needs).
    n_groups : int
        Groups of the cross-fit of the hyper-parameters (default 10).
    pf_noise_floor : float
        Floor of the particle filter's measurement sd as a fraction of the fleet's pooled
        residual sd in the value unit (default 0.5; 0 disables).
    """

    data: DegradationData
    threshold: float | None = None
    model: str = "linear"
    units: tuple | None = None
    horizon: float | None = None
    forecast_step: float | None = None
    process_noise: str = "mle"
    covariance: str = "sample"
    shape: float | None = None
    prediction_times: tuple | None = None
    name: str | None = None
    covariates: tuple = ()
    covariate_forms: tuple | None = None
    min_readings: int = 2
    n_groups: int = 10
    pf_noise_floor: float = 0.5
    _labels: tuple = field(init=False, repr=False)
    _step: float = field(init=False, repr=False)
    _horizon: float = field(init=False, repr=False)
    _plan: object = field(init=False, repr=False)
    excluded: tuple = field(init=False)

    kind = "data"
    default_methods = ("kf", "pf", "baseline", "similarity", "mixed_effects")

    def __post_init__(self) -> None:
        self._set_data()
        check_choice("process_noise", self.process_noise, ("mle", "jump", "none"))
        check_choice("covariance", self.covariance, ("sample", "moments"))
        if not 0.0 <= check_finite("pf_noise_floor", self.pf_noise_floor) < 10.0:
            raise ValueError(f"pf_noise_floor = {self.pf_noise_floor!r} is invalid: expected "
                             "a fraction in [0, 10)")
        labels = tuple(self.data.units if self.units is None
                       else self.data.subset(list(self.units)).units)
        object.__setattr__(self, "_labels", labels)
        if self.prediction_times is not None:
            tm = check_array("prediction_times", self.prediction_times, ndim=1)
            if tm.size == 0:
                raise ValueError("prediction_times is empty")
            object.__setattr__(self, "prediction_times", tuple(float(x) for x in tm))
        t_last = max(float(t[-1]) for _, t, _ in self.data)
        H = 5.0 * t_last if self.horizon is None else check_positive("horizon", self.horizon)
        if self.forecast_step is None:
            dt = float(np.median(np.concatenate([np.diff(t) for _, t, _ in self.data])))
            step = max(dt, t_last / 25.0)  # a 25th of the longest record at the finest
        else:
            step = check_positive("forecast_step", self.forecast_step)
        object.__setattr__(self, "_horizon", float(H))
        object.__setattr__(self, "_step", float(step))
        plan = FoldPlan(self.data, model=self.model, threshold=self.threshold,
                        covariance=self.covariance, shape=self.shape,
                        covariates=self.covariates, forms=self.covariate_forms,
                        process_noise=self.process_noise, n_groups=self.n_groups)
        object.__setattr__(self, "_plan", plan)

    def _set_data(self) -> None:
        """Threshold, covariates and min_readings: the kept data and the left-out units."""
        if not isinstance(self.data, DegradationData):
            check_fleet(self.data)  # raises the TypeError
        thr = (self.data.threshold if self.threshold is None
               else check_finite("threshold", self.threshold))
        if thr is None:
            raise ValueError("threshold is missing: pass threshold= (the failure level, "
                             "value unit) or load the data with one")
        check_choice("model", self.model, (*MODELS, "auto"))
        covs = tuple(str(c) for c in self.covariates)
        missing = [c for c in covs if c not in self.data.covariate_names]
        if missing:
            raise ValueError(f"covariate {missing[0]!r} is not in the data: its covariates "
                             f"are {list(self.data.covariate_names)} (load the CSV with "
                             "covariates=[...])")
        forms = (("linear",) * len(covs) if self.covariate_forms is None
                 else tuple(self.covariate_forms))
        for f in forms:
            check_choice("covariate form", f, FORMS)
        if len(forms) != len(covs):
            raise ValueError(f"covariate_forms has {len(forms)} entries for {len(covs)} "
                             "covariates: expected one per covariate")
        n_min = check_int("min_readings", self.min_readings, lo=2)
        data, short = self.data.with_threshold(thr).drop_short(n_min)
        if covs and data.covariate_names != covs:
            idx = [data.covariate_names.index(c) for c in covs]
            data = DegradationData({u: (t, y, data.covariates(u)[:, idx]) for u, t, y in data},
                                   threshold=thr, source=data.source, covariate_names=covs)
        if short:
            shown = ", ".join(repr(u) for u in short[:20]) + (" ..." if len(short) > 20 else "")
            warnings.warn(f"{len(short)} unit(s) with fewer than {n_min} readings left out "
                          f"of the study: {shown}", DegradationDataWarning, stacklevel=4)
        check_fleet(data, min_units=3)
        for name, v in (("data", data), ("threshold", float(thr)), ("covariates", covs),
                        ("covariate_forms", forms), ("excluded", tuple(short)),
                        ("min_readings", n_min)):
            object.__setattr__(self, name, v)

    @property
    def plan(self) -> FoldPlan:
        """The cross-fit of the fleet (priors, hyper-parameters, model choice)."""
        return self._plan

    @property
    def n_units(self) -> int:
        return len(self._labels)

    def unit_index(self, i: int) -> int:
        """The stable index of study unit ``i``: its position in the data set."""
        return self.data.units.index(self._labels[i])

    @property
    def time_unit(self) -> str:
        return "time"

    @property
    def dataset(self) -> str:
        if self.name is not None:
            return str(self.name)
        return Path(self.data.source).stem if self.data.source else "data"

    def _fingerprint(self) -> str:
        h = hashlib.sha256()
        for lab, t, y in self.data:
            h.update(lab.encode())
            h.update(np.ascontiguousarray(t, dtype=float).tobytes())
            h.update(np.ascontiguousarray(y, dtype=float).tobytes())
        for c in self.covariates:
            h.update(c.encode())
            for lab in self.data.units:
                h.update(np.ascontiguousarray(self.data.covariates(lab)).tobytes())
        return h.hexdigest()[:16]

    def as_dict(self) -> dict:
        return {**self.key_dict(), "source_file": self.data.source,
                "units": list(self._labels), "excluded_units": list(self.excluded),
                "model_choice": self._plan.summary()}

    def key_dict(self) -> dict:
        return {"kind": self.kind, "dataset": self.dataset,
                "data_sha256": self._fingerprint(), "n_data_units": self.data.n_units,
                "threshold": self.threshold, "model": self.model, "horizon": self._horizon,
                "forecast_step": self._step, "process_noise": self.process_noise,
                "covariance": self.covariance, "shape": self.shape,
                "covariates": list(self.covariates),
                "covariate_forms": list(self.covariate_forms),
                "min_readings": self.min_readings, "n_groups": self.n_groups,
                "pf_noise_floor": self.pf_noise_floor,
                "prediction_times": (None if self.prediction_times is None
                                     else list(self.prediction_times))}

    def describe(self) -> str:
        summ = self._plan.summary()
        model = self.model
        if self.model == "auto":
            sc = ", ".join(f"{k} {v:.1f}" for k, v in
                           sorted(summ["loo_scores"].items(), key=lambda kv: -kv[1]))
            model = (f"auto -> {summ['model']} (chosen per group {summ['chosen']}; mean LOO "
                     f"predictive log score {sc})")
        cov = f", covariates {', '.join(self.covariates)}" if self.covariates else ""
        left = (f"; left out (fewer than {self.min_readings} readings): "
                f"{', '.join(self.excluded)}" if self.excluded else "")
        return (f"data set {self.dataset}: {self.data.n_units} units "
                f"({len(self.data.failed_units)} reach {self.threshold:g}), "
                f"model {model}{cov}, leave one unit out{left}")

    def method_defaults(self, name: str) -> dict:
        return {"pf": {"n_particles": 1000, "n_samples": 2000, "shrinkage": 0.98}}.get(
            name, {"n_samples": 2000})

    def case(self, i: int, *, seed: int, fractions) -> UnitCase:
        """The ``i``-th held-out unit with its leave-one-out prior."""
        label = self._labels[i]
        idx = self.data.units.index(label)
        plan = self._plan
        prior = plan.prior(idx)
        t, y = self.data.unit(label)
        t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
        tau, accel = plan.time_axis(idx)
        y_obs, n_clip = _into_domain(prior.transform, y)
        tf = self.data.failure_time(label, interpolate=True)
        censored = tf is None
        end = float(t[-1]) if censored else float(tf)
        pts = prediction_points(t, end, None if self.prediction_times else fractions,
                                self.prediction_times)
        g = plan.group(idx)
        return UnitCase(
            source=self.kind, unit=label, index=idx,
            steps=tuple(j + 1 for _, j in pts), t_pred=tuple(float(t[j]) for _, j in pts),
            fractions=tuple(f for f, _ in pts), life=end, censored=censored,
            time_unit=self.time_unit,
            info={"n_readings": int(t.size), "n_train_units": prior.n_units,
                  "shape": prior.transform.shape, "model": prior.model,
                  "clipped_readings": n_clip},
            t=t, y=y_obs, tau=tau, accel=accel, prior=prior, threshold=self.threshold,
            noises=dict(g.noise), step=self._step, pf_noise_floor=self.pf_noise_floor,
            n_steps=max(1, int(math.ceil(self._horizon / self._step - 1e-9))),
            plan=plan, data=self.data)


def _into_domain(tr, y: np.ndarray) -> tuple[np.ndarray, int]:
    """Readings moved just inside the transform's domain (a held-out unit may read below a
    fitted offset or above an asymptote after failure); returns them and how many moved."""
    ok = tr.valid(y)
    if ok.all():
        return y, 0
    span = float(np.ptp(y)) or 1.0
    if tr.kind == "saturating":
        lim = tr.shape - 1e-6 * span
    else:
        lim = (tr.shape if tr.kind == "log" else tr.offset) + 1e-6 * span
    return np.where(ok, y, lim), int((~ok).sum())


@dataclass(frozen=True, eq=False, kw_only=True)
class UnitCase(Case):
    """A held-out unit of a degradation data set (see the module Overview).

    ``t`` are the reading times [T], ``tau`` the model's time axis at the readings (equal
    to ``t`` without covariates) and ``accel`` the acceleration d tau / dt at each reading.
    """

    t: np.ndarray
    y: np.ndarray
    tau: np.ndarray
    accel: np.ndarray
    prior: object
    threshold: float
    noises: dict
    step: float
    n_steps: int
    pf_noise_floor: float = 0.5
    plan: object = None
    data: object = None
    default_model: str = "fleet"
    _train: dict = field(default_factory=dict, repr=False)

    @property
    def train(self) -> DegradationData:
        """Every other unit of the data set (the training units of this unit), built on
        first use: for user models that fit their own prior (O(readings))."""
        if "train" not in self._train:
            self._train["train"] = self.data.leave_one_out(self.unit)[0]
        return self._train["train"]

    def noise(self, measurement: str):
        """Filter noise of the unit's group for ``measurement``."""
        return self.noises[measurement]

    def indicator(self) -> Indicator:
        """The measured values at their (possibly irregular) times."""
        return Indicator(self.t, self.y, None, self.threshold)


def fleet_problem(case: UnitCase, settings: Mapping, filter_kind: str) -> FilterProblem:
    """Model ``"fleet"``: the fleet drift model of the fold (see the module Overview).

    For the particle filter the measurement sd is at least ``pf_noise_floor`` times the
    fleet's residual sd (a likelihood narrower than the scatter of the paths about their
    fitted lines degenerates the particle cloud; the Kalman filters are exact and unfloored).
    """
    identity = case.prior.transform.kind == "identity"
    meas = "transformed" if filter_kind == "kf" or identity else "original"
    noise = case.noise(meas)
    if filter_kind == "pf" and case.pf_noise_floor > 0:
        ref = case.prior.noise_std if meas == "transformed" else case.prior.measurement_std
        floor = case.pf_noise_floor * ref
        if noise.measurement_std < floor:
            noise = dataclasses.replace(noise, measurement_std=floor)
    model = fleet_model(case.prior, noise, threshold=case.threshold)
    obs = case.prior.transform.forward(case.y) if meas == "transformed" else case.y
    dt = np.diff(np.r_[0.0, case.tau])
    step, accel = case.step, case.accel
    return FilterProblem(
        model=model, measurements=np.asarray(obs, dtype=float)[:, None],
        inputs=[{"dt": float(d)} for d in dt],
        future=lambda k, belief, rng: {"dt": step * float(accel[k - 1])},
        forecast={"horizon": case.n_steps, "interpolate": True, "time_step": step},
        filter_options={"static": "liu-west"},
        diagnostics={"level_noise": noise.level_noise, "rate_noise": noise.rate_noise,
                     "measurement_std": noise.measurement_std, "jump_rate": noise.jump_rate,
                     "jump_std": noise.jump_std})


register_model("fleet", fleet_problem, "drift model of the leave-one-out fleet prior",
               sources=("data",))

# the data baselines (similarity, mixed_effects) register with the data source
from wearfilter.evaluation import data_methods as _data_methods  # noqa: E402, F401
