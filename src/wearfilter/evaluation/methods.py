"""The built-in RUL methods and what a method sees (:class:`MethodContext`).

Overview
--------
``dxs_mc`` (clutch)
    the paper's approach: Monte Carlo Archard wear from the measured usage (the prior
    wear-coefficient laws), DXS on its mean with bounds fusing its spread and past forecast
    errors;
``dxs_stroke`` (clutch)
    DXS on the measured health indicator (the engagement-stroke growth);
``kf``, ``ekf``, ``ukf``, ``pf`` (every source)
    Kalman / extended / unscented Kalman / particle filter on the case's estimator model
    (setting ``model``, default the source's own: :data:`~wearfilter.evaluation.MODELS`),
    then :func:`~wearfilter.prognostics.forecast_rul` from each prediction point under the
    case's future usage;
``baseline`` (data)
    the Bayesian random-coefficient model of Gebraeel et al. (2005)
    (:func:`~wearfilter.fleet.baseline_rul`) with the fold's fleet prior.

Settings (``StudyConfig.settings[name]``) override, in this order, the method's defaults
and the source's defaults for it (:meth:`DataSource.method_defaults`).

The recommended import is::

    from wearfilter.evaluation import MethodContext, filter_method
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from wearfilter.evaluation.cases import Case, FilterProblem, Forecasts
from wearfilter.evaluation.registry import MODELS, ModelSet, register_method

__all__ = ["MethodContext", "filter_method", "run_filter", "method_dxs_mc",
           "method_dxs_stroke", "method_baseline", "model_weights"]


@dataclass(frozen=True, eq=False)
class MethodContext:
    """What a method sees.

    Attributes
    ----------
    case : Case
        The unit: prediction points (``case.steps``, ``case.t_pred``) and its data (use only
        measurements before each point; the truth is for scoring).
    settings : dict
        The method's settings.
    rng : numpy.random.Generator
        The method's own generator for this unit (seeded by study seed, unit and method
        name, so it does not depend on which other methods run).
    """

    case: Case
    settings: dict
    rng: np.random.Generator

    def problem(self, filter_kind: str) -> FilterProblem:
        """The filter problem of the case under the setting ``model`` (default: the
        source's own model)."""
        name = self.settings.get("model") or self.case.default_model
        if name not in MODELS:
            raise ValueError(f"model = {name!r} is unknown: expected one of {sorted(MODELS)} "
                             "(register your own with wearfilter.evaluation.register_model)")
        entry = MODELS[name]
        if self.case.source not in entry.sources:
            raise ValueError(f"model {name!r} does not work on {self.case.source!r} data "
                             f"(it supports {list(entry.sources)})")
        return entry.build(self.case, self.settings, filter_kind)


def run_filter(f, measurements: np.ndarray, inputs, keep):
    """Run filter ``f`` over the measurements up to the last step count in ``keep``; returns
    its immutable :class:`~wearfilter.estimation.FilterHistory` keeping those beliefs."""
    keep = sorted(set(int(k) for k in keep))
    kmax = keep[-1] if keep else 0
    return f.run(measurements[:kmax], list(inputs[:kmax]), keep=keep, quantiles=None)


def _make_filter(kind: str, prob: FilterProblem, settings: Mapping, rng):
    from wearfilter.estimation import (
        ExtendedKalmanFilter,
        KalmanFilter,
        ParticleFilter,
        UnscentedKalmanFilter,
    )
    from wearfilter.estimation.jumps import (
        JumpKalmanFilter,
        JumpParticleFilter,
        adapted_level_model,
        is_jump_model,
    )

    if kind == "pf":
        opts = {**prob.filter_options, **settings.get("filter_options", {})}
        if "shrinkage" in settings:
            opts["shrinkage"] = settings["shrinkage"]
        n = int(settings["n_particles"])
        if adapted_level_model(prob.model):  # the locally optimal level (and jump) proposal
            opts.pop("robust_df", None)
            return JumpParticleFilter(prob.model, n_particles=n, rng=rng, **opts)
        if settings.get("rao_blackwell", True) and hasattr(prob.model, "rb_linear"):
            # a conditionally linear model: its linear states in closed form per particle
            from wearfilter.estimation import RaoBlackwellParticleFilter

            opts.pop("roughening_k", None)
            return RaoBlackwellParticleFilter(prob.model, n_particles=n, rng=rng, **opts)
        return ParticleFilter(prob.model, n_particles=n, rng=rng, **opts)
    if kind == "kf" and is_jump_model(prob.model):
        return JumpKalmanFilter(prob.model)  # Gaussian sum over jump / no jump (GPB1)
    return {"kf": KalmanFilter, "ekf": ExtendedKalmanFilter,
            "ukf": UnscentedKalmanFilter}[kind](prob.model)


def _forecast_one(kind, prob, ctx, k, belief, hist, n):
    from wearfilter.prognostics import forecast_rul

    dist = forecast_rul(belief, prob.model, prob.future(k, belief, ctx.rng), n_samples=n,
                        rng=ctx.rng, **prob.forecast)
    d = dict(prob.diagnostics)
    if kind == "pf":
        d["min_ess"] = float(np.nanmin(hist.ess[:k]))
    return dist, d


def model_weights(logliks, prior) -> np.ndarray:
    """Posterior probabilities of model forms from their log marginal likelihoods (each
    form's filter's summed step log-likelihoods) and prior probabilities; steps a filter
    ignored (``-inf``, NaN) count as 0 for every form."""
    ll = np.array([float(np.sum(np.where(np.isfinite(v), v, 0.0))) for v in logliks])
    lw = ll + np.log(np.asarray(prior, dtype=float))
    w = np.exp(lw - lw.max())
    return w / w.sum()


class _FormMixture:
    """The forms of a model set as one model for :func:`forecast_rul`: the state is a form's
    state plus the form's index as a last column, and :meth:`propagate` advances each
    form's paths with that form's own process (the usage scenarios are shared)."""

    def __init__(self, models) -> None:
        self.models = tuple(models)
        self.threshold = self.models[0].threshold

    def propagate(self, x, inputs, *, rng=None):
        out = np.empty((len(inputs),) + x.shape)
        form = x[:, -1].astype(int)
        for i in np.unique(form):  # loop over the forms present
            rows = np.flatnonzero(form == i)
            out[:, rows, :-1] = self.models[i].propagate(x[rows, :-1], inputs, rng=rng)
            out[:, rows, -1] = i
        return out


class _MixtureSample:
    """Samples of the forms' beliefs in proportion to their weights, tagged by form."""

    def __init__(self, beliefs, weights) -> None:
        self.beliefs, self.weights = beliefs, np.asarray(weights, dtype=float)

    def sample(self, n, rng=None):
        counts = np.floor(n * self.weights).astype(int)
        counts[np.argmax(self.weights)] += n - counts.sum()
        parts = [np.column_stack([b.sample(c, rng=rng), np.full(c, i, dtype=float)])
                 for i, (b, c) in enumerate(zip(self.beliefs, counts)) if c > 0]
        return np.vstack(parts)


def _weight_run(kind, name, prob, ctx):
    """The history of the deterministic filter ``kind`` (a Kalman filter: no random draws)
    on form ``name``, kept in the case's cache when it has one, so the methods of one unit
    share it."""
    cache = getattr(ctx.case, "_cache", None)
    key = ("weight_run", kind, name, tuple(ctx.case.steps))
    if cache is not None and key in cache:
        return cache[key]
    hist = run_filter(_make_filter(kind, prob, ctx.settings, None), prob.measurements,
                      prob.inputs, ctx.case.steps)
    if cache is not None:
        cache[key] = hist
    return hist


def _averaged(kind, mset, ctx) -> Forecasts:
    """Bayesian model averaging over the forms of a :class:`ModelSet` (see there): the
    forecast draws each form's share of the paths from its belief and propagates it with
    its own process under the shared usage scenarios."""
    from wearfilter.prognostics import forecast_rul

    n = int(ctx.settings["n_samples"])
    runs = []
    for name, prob in zip(mset.names, mset.problems):
        if kind == mset.weight_filter:
            runs.append((prob, _weight_run(kind, name, prob, ctx)))
            continue
        f = _make_filter(kind, prob, ctx.settings, ctx.rng.spawn(1)[0])
        runs.append((prob, run_filter(f, prob.measurements, prob.inputs, ctx.case.steps)))
    weigh = runs
    if mset.weight_filter is not None and mset.weight_filter != kind:
        weigh = [(p, _weight_run(mset.weight_filter, name, p, ctx))
                 for name, p in zip(mset.names, mset.problems)]
    mixture = _FormMixture([p.model for p in mset.problems])
    dists, diags = [], []
    for k in ctx.case.steps:
        w = model_weights([h.logliks[:k] for _, h in weigh], mset.prior)
        beliefs = [h.belief_at(k) for _, h in runs]
        top = int(np.argmax(w))
        future = mset.problems[top].future(k, beliefs[top], ctx.rng)
        dists.append(forecast_rul(_MixtureSample(beliefs, w), mixture, future, n_samples=n,
                                  rng=ctx.rng, **mset.problems[top].forecast))
        d = {}
        for prob, _ in runs:
            d.update(prob.diagnostics)
        if kind == "pf":
            d["min_ess"] = float(min(np.nanmin(h.ess[:k]) for _, h in runs))
        d.update({f"weight_{name}": float(wi) for name, wi in zip(mset.names, w)})
        diags.append(d)
    return Forecasts(dists, diags)


def filter_method(kind: str):
    """The method "filter of ``kind`` (kf, ekf, ukf, pf) + ``forecast_rul``"; on a
    :class:`~wearfilter.evaluation.ModelSet` the model-averaged forecast."""

    def method(ctx: MethodContext) -> Forecasts:
        prob = ctx.problem(kind)
        if isinstance(prob, ModelSet):
            return _averaged(kind, prob, ctx)
        # the filter draws from its own child stream, the forecasts from ctx.rng
        f = _make_filter(kind, prob, ctx.settings, ctx.rng.spawn(1)[0])
        hist = run_filter(f, prob.measurements, prob.inputs, ctx.case.steps)
        dists, diags = [], []
        for k in ctx.case.steps:
            dist, d = _forecast_one(kind, prob, ctx, k, hist.belief_at(k), hist,
                                    int(ctx.settings["n_samples"]))
            dists.append(dist)
            diags.append(d)
        return Forecasts(dists, diags)

    method.__name__ = method.__qualname__ = f"method_{kind}"
    return method


def _dxs(ctx: MethodContext, series_for) -> list:
    from wearfilter.prognostics import dxs_rul_distribution

    limit = ctx.case.indicator().threshold
    out = []
    for k in ctx.case.steps:
        y, ys = series_for(k)
        out.append(dxs_rul_distribution(y, ctx.settings["a"], limit, y_std=ys,
                                        horizon=ctx.case.horizon,
                                        n_samples=ctx.settings["n_samples"]))
    return out


def method_dxs_mc(ctx: MethodContext) -> list:
    """DXS on the Monte Carlo mean wear of the measured usage (the paper), with the wear laws
    of the case's clutch preset."""
    import dataclasses

    from wearfilter.world import preset

    kmax = max(ctx.case.steps)
    mc = dataclasses.replace(preset(ctx.case.preset).wear_model,
                             n_samples=ctx.settings["mc_samples"])
    res = mc.simulate(ctx.case.run.conditions(measured=True)[:kmax], rng=ctx.rng)
    mean, std = res.mean(), res.std()
    return _dxs(ctx, lambda k: (mean[:k], std[k - 1]))


def method_dxs_stroke(ctx: MethodContext) -> list:
    """DXS on the measured health indicator (stroke growth) read after each engagement."""
    growth = ctx.case.indicator().y
    return _dxs(ctx, lambda k: (growth[:k], None))


def method_baseline(ctx: MethodContext) -> list:
    """Gebraeel-style Bayesian random-coefficient RUL with the fold's fleet prior."""
    from wearfilter.fleet import baseline_rul
    from wearfilter.fleet.mixed import rescale_rul

    c = ctx.case
    out = []
    for k in c.steps:  # on the model's time axis; RUL back in the data's time
        a = float(c.accel[k - 1])
        out.append(rescale_rul(baseline_rul(
            c.prior, c.tau[:k], c.y[:k], t_now=float(c.tau[k - 1]),
            n_samples=int(ctx.settings["n_samples"]), horizon=c.n_steps * c.step * a,
            rng=ctx.rng), 1.0 / a))
    return out


register_method("dxs_mc", method_dxs_mc, {"a": 0.05, "n_samples": 1000, "mc_samples": 500},
                "DXS on the Monte Carlo mean wear (paper)", sources=("clutch",))
register_method("dxs_stroke", method_dxs_stroke, {"a": 0.02, "n_samples": 1000},
                "DXS on the measured stroke growth", sources=("clutch",))
for _kind, _desc in (("kf", "Kalman filter"), ("ekf", "extended Kalman filter"),
                     ("ukf", "unscented Kalman filter"), ("pf", "particle filter")):
    register_method(_kind, filter_method(_kind),
                    {"n_samples": 1000, **({"n_particles": 2000, "shrinkage": 0.995,
                                            "rao_blackwell": True}
                                           if _kind == "pf" else {})},
                    f"{_desc} + forecast")
register_method("baseline", method_baseline, {"n_samples": 2000},
                "Gebraeel-style Bayesian random-coefficient model", sources=("data",))
