"""Simulated clutch lives as a study's data source.

Overview
--------
:class:`ClutchSource` describes a set of seeded-wear runs: unit ``i`` is the run simulated
with seed ``run_seed(seed, i)`` under ``profiles[i % len(profiles)]`` until the wear limit
(or ``n_engagements``, then right-censored).  Its :class:`ClutchCase` offers the methods

* the clutch wear model (model ``"clutch_archard"``:
  :class:`~wearfilter.estimation.ClutchWearModel` with stroke measurements) with the run's
  *measured* inputs, and the future usage of the run's profile from the prediction point on:
  a deterministic profile gives one future, a random one (random mix, idle-time jitter)
  ``settings["usage_scenarios"]`` (default 16) independently drawn schedules
  (:class:`~wearfilter.prognostics.UsageScenarios`), so the forecast carries the usage
  uncertainty;
* the measured stroke growth as health indicator (missing readings interpolated).

In every world but the exact one the filters' default model is ``"clutch_robust"``
(:func:`robust_problem`): :class:`~wearfilter.estimation.ClutchRobustModel` with its noise
learned by maximum marginal likelihood on a seeded training fleet of other units
(:func:`training_fleet_noise`), in several forms averaged by marginal likelihood
(:class:`~wearfilter.evaluation.ModelSet`), its projected future conditions calibrated on
the unit's history (:meth:`ClutchCase.projection_calibration`).

Time is counted in engagements; the RUL is in engagements.

The recommended import is::

    from wearfilter.evaluation import ClutchSource
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from wearfilter.evaluation.cases import Case, FilterProblem, Indicator
from wearfilter.evaluation.clutch_backtest import (
    PROJECTION_FRACTIONS,
    backtest_points,
    projection_error,
    ratio_slope,
    slope_factor,
)
from wearfilter.evaluation.projection import ProjectionError, fit_projection_error
from wearfilter.evaluation.registry import ModelSet, register_model
from wearfilter.prognostics.climate import SeasonalAmbient, daily_ambient, fit_climate
from wearfilter.util import check_int, check_positive, run_seed
from wearfilter.world import (
    EmpiricalUsage,
    Preset,
    Run,
    UsageProfile,
    World,
    preset,
    simulate_run,
)

__all__ = ["ClutchSource", "ClutchCase", "clutch_problem", "robust_problem",
           "training_fleet_noise", "ROBUST_FORMS", "TRAINING_UNITS", "ProjectionError",
           "projection_error", "fit_projection_error"]


@dataclass(frozen=True)
class ClutchSource:
    """Seeded-wear runs of a simulated clutch.

    Attributes
    ----------
    n_runs : int
        Number of runs (units).
    preset : {"bench", "full"}
        The clutch and its use (:data:`~wearfilter.world.PRESETS`): today's bench-scale
        clutch, or a full-scale lift-fan-class clutch.
    profiles : tuple of UsageProfile, optional
        Usage profiles; run ``i`` uses ``profiles[i % len(profiles)]`` (default: the
        preset's).  A world with missions replaces them.
    world : World, optional
        The effects that generate the truth beyond the estimators' model (default
        ``World.realistic`` with the preset's missions; :meth:`World.exact` makes the truth
        the estimators' own model).
    wear_limit : float [m], optional
        Failure threshold of the stack-thickness loss (default: the preset's).
    n_engagements : int, optional
        Engagements simulated at most; a run that does not reach the limit is censored.
    horizon : int, optional
        Forecast horizon [engagements]; beyond it an RUL is censored.
    """

    n_runs: int = 12
    preset: str = "bench"
    profiles: tuple | None = None
    world: World | None = None
    wear_limit: float | None = None
    n_engagements: int | None = None
    horizon: int | None = None

    kind = "clutch"
    time_unit = "engagements"
    default_methods = ("dxs_mc", "dxs_stroke", "kf", "ukf", "pf")

    def __post_init__(self) -> None:
        check_int("n_runs", self.n_runs, 1)
        P = preset(self.preset)
        profs = (P.profile,) if self.profiles is None else tuple(self.profiles)
        if not profs or not all(isinstance(p, UsageProfile) for p in profs):
            raise TypeError("profiles must be a non-empty tuple of UsageProfile")
        object.__setattr__(self, "profiles", profs)
        world = World.realistic(P.missions) if self.world is None else self.world
        if not isinstance(world, World):
            raise TypeError(f"world is a {type(world).__name__}: expected a World "
                            "(World.named('realistic'), World.exact(), ...)")
        object.__setattr__(self, "world", world)
        for name, check in (("wear_limit", lambda v: check_positive("wear_limit", v, "m")),
                            ("n_engagements", lambda v: check_int("n_engagements", v, 10)),
                            ("horizon", lambda v: check_int("horizon", v, 1))):
            v = getattr(self, name)
            object.__setattr__(self, name, check(getattr(P, name) if v is None else v))

    @property
    def clutch(self) -> Preset:
        """The preset (clutch, command, wear laws) the runs use."""
        return preset(self.preset)

    @property
    def n_units(self) -> int:
        return self.n_runs

    def unit_index(self, i: int) -> int:
        """The stable index of study unit ``i`` (file names and seeds use it)."""
        return i

    def as_dict(self) -> dict:
        return {"kind": self.kind, "n_runs": self.n_runs, "preset": self.preset,
                "profiles": [p.as_dict() for p in self.profiles],
                "wear_limit": self.wear_limit, "n_engagements": self.n_engagements,
                "horizon": self.horizon, "world": self.world.as_dict()}

    def key_dict(self) -> dict:
        """What determines one unit's result (not ``n_runs``: more runs resume)."""
        d = self.as_dict()
        d.pop("n_runs")
        return d

    def describe(self) -> str:
        usage = ("missions drawn from a distribution" if self.world.usage is not None
                 else "profiles " + ", ".join(p.name for p in self.profiles))
        effects = ", ".join(self.world.effects) or "none (the estimators' own model)"
        return (f"{self.n_runs} simulated {self.preset}-scale clutch runs in the "
                f"{self.world.name!r} world "
                f"(effects: {effects}), {usage}")

    def run(self, i: int, seed: int) -> Run:
        """The ``i``-th seeded-wear run (deterministic)."""
        P = self.clutch
        return simulate_run(P.params, self.profiles[i % len(self.profiles)],
                            command=P.command, wear_model=P.wear_model,
                            n_engagements=self.n_engagements, seed=run_seed(seed, i),
                            wear_limit=self.wear_limit, world=self.world)

    def case(self, i: int, *, seed: int, fractions) -> ClutchCase:
        """Unit ``i``: its run and its prediction points at ``fractions`` of its life."""
        run = self.run(i, seed)
        failed = run.failed
        life = run.end_of_life if failed else run.n
        pts: dict[int, float] = {}
        for f in fractions:
            pts.setdefault(max(2, min(run.n - 1, int(round(f * life)))), float(f))
        steps = sorted(pts)
        return ClutchCase(
            source=self.kind, unit=str(i), index=i, steps=tuple(steps),
            t_pred=tuple(float(k) for k in steps), fractions=tuple(pts[k] for k in steps),
            life=float(life), censored=not failed, time_unit=self.time_unit,
            info={"seed": run_seed(seed, i), "n_steps": run.n,
                  "true_wear_coefficient": run.truth["wear_coefficient"]},
            run=run, wear_limit=self.wear_limit, horizon=self.horizon, preset=self.preset,
            default_model="clutch_archard" if self.world.is_exact else "clutch_robust",
            origin=self, study_seed=int(seed))

    def method_defaults(self, name: str) -> dict:
        """The particle filter on the robust model (every world but the exact one) uses a
        Liu-West shrinkage of 0.9: with the study default 0.995 its cloud of the slowly
        varying parameters impoverishes and it loses the split of the reading between wear
        and sensor bias in some units (its log-likelihood is lower)."""
        if name == "pf" and not self.world.is_exact:
            return {"shrinkage": 0.9}
        return {}


@dataclass(frozen=True, eq=False, kw_only=True)
class ClutchCase(Case):
    """A simulated clutch run as a study unit (see the module Overview)."""

    run: Run
    wear_limit: float
    horizon: int
    preset: str = "bench"
    default_model: str = "clutch_archard"
    origin: ClutchSource | None = None
    study_seed: int = 0
    _cache: dict = field(default_factory=dict, repr=False)

    def indicator(self) -> Indicator:
        """Measured stroke growth after each engagement [m] (read at the next contact,
        missing readings interpolated) against the engagement count, and the wear limit."""
        e = self.run.engagements
        growth = e["stroke_measured"].to_numpy()[1:] - self.run.truth["gap_new"]
        growth = pd.Series(np.r_[growth, np.nan]).interpolate(limit_direction="both")
        return Indicator(np.arange(1.0, growth.size + 1.0), growth.to_numpy(), None,
                         self.wear_limit)

    def future_usage(self, model, k: int, x_mean, rng, settings: Mapping):
        """The run's planned future engagements after ``k`` observed ones (see Overview);
        with ``settings["calibrate_projection"]`` the projected conditions are corrected by
        :meth:`projection_calibration`, the load-distance further by the factor
        ``exp(settings["projection_mean"])`` (the learned bias of the projection, default 0)
        and, per usage scenario, a log-normal factor of sd ``settings["projection_sd"]``."""
        from wearfilter.clutch import cool_down
        from wearfilter.prognostics import UsageScenarios

        e = self.run.engagements
        idle = float(e["idle_time"].iloc[k - 1])
        amb = float(e["ambient_temp"].iloc[k - 1])
        t0 = float(cool_down(model.params, e["peak_temp_virtual"].iloc[k - 1], amb, idle))
        prof = self.run.profile
        slope = float(settings.get("projection_slope", 0.0))
        fix = (self.projection_calibration(model, k, slope)
               if settings.get("calibrate_projection") else None)
        spread = float(settings.get("projection_sd", 0.0))
        shift = float(settings.get("projection_mean", 0.0))
        if fix is not None and shift:
            fix = (fix[0] * math.exp(shift), *fix[1:])
        if "world" in self.run.truth and self.run.truth["world"].get("usage"):
            # the forecaster never sees the usage distribution: it learns it from the past
            # (and, given the fleet's climate, the season of its history and what follows)
            climate = settings.get("climate")
            prof = EmpiricalUsage(e.iloc[:k], ambient=None if climate is None else
                                  SeasonalAmbient(climate, tuple(daily_ambient(
                                      e["idle_time"].iloc[:k], e["ambient_temp"].iloc[:k]))))
        elif prof.kind != "random" and prof.idle_jitter == 0:
            return _corrected(model.future_inputs(prof, self.horizon, x_mean, start=k,
                                                  start_temp=t0), fix)
        n = int(settings.get("usage_scenarios", 16))
        seeds = rng.integers(0, 2**32, size=n)
        # the projection's own error: one log-normal factor of the load-distance per future
        z = spread * rng.standard_normal(n) if fix is not None and spread > 0 else np.zeros(n)
        return UsageScenarios(tuple(
            _corrected(model.future_inputs(prof, self.horizon, x_mean, start=k, start_temp=t0,
                                           seed=int(s)),
                       None if fix is None else (fix[0] * math.exp(zi), *fix[1:]))
            for s, zi in zip(seeds, z)))

    def projection_ratios(self, model, k: int) -> tuple[np.ndarray, np.ndarray,
                                                         np.ndarray, float]:
        """``(log_ratio, start_temp, wl_p, offset)`` of the first ``k`` engagements: per
        engagement the log of the measured Archard load-distance ``W L`` over the one the
        model's conditions table projects for the same schedule [-], the table's start
        temperature of the engagement [K] (what the projection of a future schedule gives
        too) and the projected ``W L`` [N m] (engagements with a positive measured and
        projected one), and the mean measured minus projected peak temperature [K]
        (cached per ``k``)."""
        key = ("ratios", id(model.table), int(k))
        if key not in self._cache:
            e = self.run.engagements.iloc[:k]
            sched = pd.DataFrame({"rpm": e["rpm_cmd"].to_numpy(float),
                                  "idle_time": e["idle_time"].to_numpy(float),
                                  "ambient_temp": e["ambient_temp"].to_numpy(float)})
            proj = model.table.project(sched, start_temp=float(e["start_temp"].iloc[0]),
                                       wear=0.0, wear_coefficient=float(model.K_prior[0]),
                                       hardness=model.hardness)
            u = model.inputs.iloc[:k]
            wl = u["load"].to_numpy(float) * u["sliding_distance"].to_numpy(float)
            wl_p = (proj["normal_load"].to_numpy(float)
                    * proj["sliding_distance"].to_numpy(float))
            ok = (wl > 0) & (wl_p > 0)
            off = float(np.mean(u["temperature"].to_numpy() - proj["temperature"].to_numpy()))
            self._cache[key] = (np.log(wl[ok] / wl_p[ok]),
                                proj["start_temp"].to_numpy(float)[ok], wl_p[ok], off)
        return self._cache[key]

    def projection_calibration(self, model, k: int, slope: float = 0.0
                               ) -> tuple[float, float, float]:
        """``(ratio, offset, slope)`` of the measured conditions of the first ``k``
        engagements to those the model's conditions table projects for the same schedule.
        The table knows the clutch's nominal friction only; in a world whose friction
        differs (and differs with the plate temperature), the future conditions are
        corrected by what the history shows: the load-distance of an engagement starting
        at the table's plate temperature ``T_s`` by ``ratio exp(slope (T_s - T_SLOPE_REF))``,
        with ``slope`` [1/K] given (the training fleet's, :func:`ratio_slope`) and ``ratio``
        [-] the one that makes the history's summed ``W L`` right; ``offset`` [K] is the
        mean measured minus projected peak temperature.  With ``slope = 0`` the ratio is
        that of the summed measured to the summed projected ``W L``."""
        lr, st, wl_p, off = self.projection_ratios(model, k)
        if lr.size == 0:
            return 1.0, off, 0.0
        # the summed W L of the history right: sum(wl) = ratio * sum(wl_p * factor)
        ratio = float(np.sum(np.exp(lr) * wl_p) / np.sum(wl_p * slope_factor(slope, st)))
        return ratio, off, float(slope)


def _corrected(inputs: pd.DataFrame, fix) -> pd.DataFrame:
    """Future inputs with the load-distance scaled and the temperature shifted by ``fix``
    (``(ratio, offset, slope)`` of :meth:`ClutchCase.projection_calibration`, or None): the
    sliding distance of an engagement times ``ratio exp(slope (start_temp - T_SLOPE_REF))``
    (the inputs' ``start_temp``, the table's plate temperature before the engagement)."""
    if fix is None:
        return inputs
    ratio, offset, slope = fix
    factor = ratio * (slope_factor(slope, inputs["start_temp"]) if slope else 1.0)
    return inputs.assign(sliding_distance=inputs["sliding_distance"] * factor,
                         temperature=inputs["temperature"] + offset)


def clutch_problem(case: ClutchCase, settings: Mapping, filter_kind: str) -> FilterProblem:
    """Model ``"clutch_archard"``: the clutch wear model of the run with stroke measurements
    and a static wear coefficient (the estimators' own model: the exact world's truth)."""
    from wearfilter.estimation import ClutchWearModel

    key = ("clutch_archard",)
    if key not in case._cache:
        P = preset(case.preset)
        case._cache[key] = ClutchWearModel.from_run(case.run, wear_limit=case.wear_limit,
                                                    params=P.params, wear_model=P.wear_model,
                                                    command=P.command)
    model = case._cache[key]

    def future(k, belief, rng):
        return case.future_usage(model, k, belief.mean, rng, settings)

    return FilterProblem(model=model, measurements=np.asarray(model.measurements),
                         inputs=model.inputs.to_dict("records"), future=future,
                         forecast={"horizon": case.horizon})


#: the model forms of ``"clutch_robust"`` averaged by marginal likelihood:
#: name -> (temperature-dependent K, running-in transient)
ROBUST_FORMS = {"running_in_K": (False, True), "thermal_K": (True, True)}
#: one unit's running-in is faster or slower than the fleet's: each form is averaged over a
#: log-normal time constant around the fleet's centre, with the unit-to-unit spread ``s``
#: learned on the training fleet (each unit's time constant a random effect), by 3-point
#: Gauss-Hermite quadrature: name suffix -> (node in units of ``s``, quadrature weight)
RUN_IN_NODES = {"_fast": (-math.sqrt(3.0), 1.0 / 6.0), "": (0.0, 2.0 / 3.0),
                "_slow": (math.sqrt(3.0), 1.0 / 6.0)}
#: what the temperature-dependent form's ``K_T`` multiplies: the engagement's rise of the
#: plate temperature above the ambient, not the peak itself, so that the season does not
#: enter the coefficient through it (the training fleets' marginal likelihood prefers it:
#: +17, +10 and +16 over the peak on the fleets of seeds 11, 12 and 2024)
THERMAL_INPUT = "rise"
#: the units of the training fleet of ``"clutch_robust"`` (``settings["training_units"]``)
TRAINING_UNITS = 8
#: index of the training fleet's root seed under the study seed (never a study unit)
_TRAIN_INDEX = 2**31 - 1


#: learned noise per (source key, study seed, training units), per process
_LEARNED: dict = {}


def training_fleet_noise(source: ClutchSource, seed: int, n_units: int = TRAINING_UNITS
                         ) -> dict:
    """Name of each form of :data:`ROBUST_FORMS` -> its
    :class:`~wearfilter.estimation.LearnedNoise`: the noise intensities learned by maximum
    marginal likelihood (:func:`~wearfilter.estimation.learn_noise`) from a training fleet
    of ``n_units`` *other* units of the same source, the runs simulated with the root seed
    ``run_seed(seed, 2**31 - 1)`` (never one of the study's units) and run to their end;
    each unit's running-in time constant a random effect (``random_run_in``), with
    ``"run_in_spread"``: form -> the predictive sd of a new unit's ``log run_in``
    (``LearnedNoise.run_in_spread``), ``"projection"`` (:class:`ProjectionError`) and
    ``"climate"`` (:class:`~wearfilter.prognostics.climate.SeasonalClimate` of the units'
    daily ambient, None if no unit has 4 operating days).
    Cached per process (a worker learns once per study and source)."""
    from wearfilter.estimation import ClutchRobustModel, learn_noise

    n_units = check_int("training_units", n_units, 1)
    key = (json.dumps(clean_key(source.key_dict()), sort_keys=True), int(seed), n_units)
    if key not in _LEARNED:
        P = source.clutch
        root = run_seed(int(seed), _TRAIN_INDEX)
        cases = [source.case(j, seed=root, fractions=PROJECTION_FRACTIONS)
                 for j in range(n_units)]
        models = [ClutchRobustModel.from_run(c.run, params=P.params, wear_model=P.wear_model,
                                             command=P.command, wear_limit=source.wear_limit,
                                             thermal_input=THERMAL_INPUT)
                  for c in cases]
        if len(_LEARNED) >= 8:
            _LEARNED.clear()
        many = len(models) > 1
        learned = {name: learn_noise(models, temperature_dependent=td, running_in=ri,
                                     random_run_in=ri and many)
                   for name, (td, ri) in ROBUST_FORMS.items()}
        learned["run_in_spread"] = {name: learned[name].run_in_spread for name in ROBUST_FORMS}
        points = backtest_points(cases, models)
        learned["projection"] = projection_error(points)
        learned["projection_slope"] = slope = ratio_slope(points)
        learned["projection_seasonal"] = projection_error(points, slope)
        days = [daily_ambient(c.run.engagements["idle_time"], c.run.engagements["ambient_temp"])
                for c in cases]
        days = [d for d in days if d.size >= 4]  # a season needs a few days at least
        learned["climate"] = fit_climate(days) if days else None
        _LEARNED[key] = learned
    return _LEARNED[key]


def clean_key(d):
    """``d`` with every value JSON-serialisable (repr of the rest), for cache keys."""
    if isinstance(d, dict):
        return {str(k): clean_key(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [clean_key(v) for v in d]
    if isinstance(d, (str, int, float, bool)) or d is None:
        return d
    return repr(d)


def robust_problem(case: ClutchCase, settings: Mapping, filter_kind: str) -> ModelSet:
    """Model ``"clutch_robust"``: :class:`~wearfilter.estimation.ClutchRobustModel` (wear,
    K random walk, K(T), running-in, sensor bias random walk, thermal growth) in the forms of
    :data:`ROBUST_FORMS`, each with the noise learned from a training fleet
    (:func:`training_fleet_noise`), averaged by marginal likelihood; the particle filter
    uses a Student-t likelihood (``settings["robust_df"]``, default 4) for the outliers.
    With ``settings["seasonal_usage"]`` (default True; used where the training fleet has a
    climate) the future days' ambient follows the training fleet's seasonal climate at the
    unit's inferred season (:mod:`wearfilter.prognostics.climate`) instead of repeating the
    observed days', and the projected load-distance follows the plate temperature with the
    fleet's slope (:func:`ratio_slope`).  With ``settings["coupled_run_in"]`` (default
    True) each time constant's running-in excess is a share of the unit's coefficient with
    the prior the training fleet gives at that time constant
    (:class:`~wearfilter.estimation.RunInRatio`); false: independent of ``K``, mean 0."""
    from wearfilter.estimation import ClutchRobustModel

    if case.origin is None:
        raise ValueError("model 'clutch_robust' needs the case's source (ClutchSource.case)")
    n_train = int(settings.get("training_units", TRAINING_UNITS))
    flags = {}
    for name in ("seasonal_usage", "coupled_run_in"):
        flags[name] = settings.get(name, True)
        if not isinstance(flags[name], (bool, np.bool_)):
            raise ValueError(f"{name} = {flags[name]!r}: expected true or false")
    want_seasonal, coupled = flags["seasonal_usage"], bool(flags["coupled_run_in"])
    key = ("clutch_robust", n_train, coupled)
    learned = training_fleet_noise(case.origin, case.study_seed, n_train)
    # the season and the temperature slope of the projection go together: the slope
    # without the season's ambient would shrink the projection's error (its backtest
    # sees the actual future days) while the scenarios repeat the history's days
    seasonal = want_seasonal and learned["climate"] is not None
    proj = learned["projection_seasonal" if seasonal else "projection"]
    slope = learned["projection_slope"] if seasonal else 0.0
    climate = learned["climate"] if seasonal else None
    if key not in case._cache:
        P = preset(case.preset)
        base = ClutchRobustModel.from_run(case.run, params=P.params, wear_model=P.wear_model,
                                          command=P.command, wear_limit=case.wear_limit,
                                          thermal_input=THERMAL_INPUT)
        spreads = case._cache[("run_in_spread", n_train)] = dict(learned["run_in_spread"])
        forms = {}
        for name, (td, ri) in ROBUST_FORMS.items():
            noise, spread = learned[name].noise, spreads[name]
            ratio = learned[name].run_in_ratio if coupled and ri else None
            if ratio is not None:  # the intensities learned with that prior
                noise = learned[name].coupled_noise
            variants = RUN_IN_NODES if ri and spread > 0 else {"": (0.0, 1.0)}
            for suffix, (z, w) in variants.items():
                vname = name + suffix
                nz = dataclasses.replace(noise, run_in=noise.run_in * math.exp(z * spread))
                # the excess's share of K at this time constant
                pr = base.prior if ratio is None else ratio.prior(base.prior, nz.run_in)
                forms[vname] = (base.with_noise(nz, temperature_dependent=td, running_in=ri,
                                                prior=pr), w / len(ROBUST_FORMS))
        case._cache[key] = forms
    probs = []
    for name, (model, _) in case._cache[key].items():

        def future(k, belief, rng, model=model, proj=proj, climate=climate, slope=slope):
            shift, spread = proj.moments(k)
            return case.future_usage(
                model, k, belief.mean, rng,
                {"calibrate_projection": True, "projection_sd": spread,
                 "projection_mean": shift, "projection_slope": slope, "climate": climate,
                 **settings})

        diag = {f"{name}_{k}": v for k, v in model.noise.as_dict().items()
                if k in ("K_walk", "bias_walk", "stroke_sd")}
        if model.prior.K_run_ratio is not None:
            diag[f"{name}_run_in_ratio"] = model.prior.K_run_ratio
        diag["projection_sd"] = proj.pooled
        diag["projection_slope"] = slope
        diag["projection_bandwidth"] = proj.bandwidth
        diag["projection_biased"] = float(proj.biased)
        probs.append(FilterProblem(
            model=model, measurements=np.asarray(model.measurements),
            inputs=model.inputs.to_dict("records"), future=future,
            forecast={"horizon": case.horizon},
            filter_options={"robust_df": float(settings.get("robust_df", 4.0))}
            if filter_kind == "pf" else {}, diagnostics=diag))
        for form, sd in case._cache[("run_in_spread", n_train)].items():
            diag[f"{form}_run_in_spread"] = sd
    prior = tuple(w for _, w in case._cache[key].values())
    return ModelSet(tuple(probs), tuple(case._cache[key]), prior=prior, weight_filter="kf")


register_model("clutch_archard", clutch_problem,
               "Monte Carlo Archard clutch wear model, stroke measurements", sources=("clutch",))
register_model("clutch_robust", robust_problem,
               "robust clutch wear model (bias, thermal growth, K(T), learned noise), "
               "averaged over its forms", sources=("clutch",))
