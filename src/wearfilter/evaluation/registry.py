"""One registry of RUL methods and of the estimators' model builders, used by every study.

Overview
--------
A **method** turns one study unit into RUL forecasts: ``func(ctx) -> list[RULDistribution]``
(one distribution per prediction point, in order) with ``ctx`` a
:class:`~wearfilter.evaluation.methods.MethodContext` (the unit's :class:`Case`, the
method's settings and its own random generator).  It is registered once by name and every
study (simulated clutch runs or a user's degradation data) looks it up here::

    from wearfilter.evaluation import register_method
    register_method("naive", naive_forecaster, {"n_samples": 500},
                    "straight-line extrapolation", sources=("data",))

A **model** is what a filter method filters with: ``build(case, settings) ->
FilterProblem`` (state-space model, measurements, inputs, how to forecast), or a
:class:`ModelSet` of several forms that the filter methods average by marginal likelihood.
Filter methods take the setting ``model`` (default: the source's own model) naming an entry of
:data:`MODELS`, so a user's state-space model runs through the built-in filters with
``register_model("quadratic", build, sources=("data",))`` and
``settings={"kf": {"model": "quadratic"}}``.

Worker processes must be able to find a user's registration: on POSIX the study's process
pool forks, so registrations made before :func:`~wearfilter.evaluation.run_study` exist in the
workers; on Dask (or another executor) define and register them in an importable module.

The recommended import is::

    from wearfilter.evaluation import register_method, register_model, METHODS, MODELS
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

__all__ = ["Method", "ModelBuilder", "ModelSet", "METHODS", "MODELS", "register_method",
           "register_model", "SOURCE_KINDS"]

#: the kinds of data source a study can run on
SOURCE_KINDS = ("clutch", "data")


@dataclass(frozen=True)
class Method:
    """A registered RUL method.

    Attributes
    ----------
    name : str
        Registry key (the ``method`` column of the forecast table).
    func : callable
        ``func(ctx: MethodContext) -> list[RULDistribution]``.
    defaults : mapping
        Default settings, overridden per study by ``StudyConfig.settings[name]``.
    description : str
        One line for reports.
    sources : tuple of str
        Source kinds the method works on (subset of :data:`SOURCE_KINDS`).
    """

    name: str
    func: Callable
    defaults: Mapping = field(default_factory=dict)
    description: str = ""
    sources: tuple = SOURCE_KINDS


@dataclass(frozen=True)
class ModelBuilder:
    """A registered estimator model: ``build(case, settings) -> FilterProblem``."""

    name: str
    build: Callable
    description: str = ""
    sources: tuple = SOURCE_KINDS


@dataclass(frozen=True)
class ModelSet:
    """Several model forms of one case, for Bayesian model averaging: a model builder may
    return one instead of a single ``FilterProblem``.  The filter methods run a filter on
    each form, weight the forms by ``prior`` times their marginal likelihood of the readings
    seen so far, and mix the forms' forecasts by those weights.

    Attributes
    ----------
    problems : tuple of FilterProblem
        One per form.
    names : tuple of str
        Their names (diagnostic columns ``weight_<name>``).
    prior : tuple of float, optional
        Prior probabilities of the forms (default: equal).
    weight_filter : str or None
        Filter kind whose marginal likelihoods weight the forms for every filter method
        (``"kf"``: the exact Kalman likelihood of a linear-Gaussian summary, not a particle
        filter's noisy estimate); None: each method's own.
    """

    problems: tuple
    names: tuple
    prior: tuple | None = None
    weight_filter: str | None = None

    def __post_init__(self) -> None:
        n = len(self.problems)
        if n == 0 or len(self.names) != n:
            raise ValueError(f"ModelSet has {n} problems and {len(self.names)} names: "
                             "expected at least one problem and one name per problem")
        p = (1.0 / n,) * n if self.prior is None else tuple(float(v) for v in self.prior)
        if len(p) != n or any(not v > 0 for v in p):
            raise ValueError(f"prior = {self.prior!r} is invalid: expected {n} positive "
                             "probabilities")
        object.__setattr__(self, "prior", tuple(v / sum(p) for v in p))

    @property
    def model(self):
        """The first form's model (for callers that need one, e.g. its future usage)."""
        return self.problems[0].model

    @property
    def future(self):
        """The first form's future usage (the usage of a case does not depend on the form)."""
        return self.problems[0].future


METHODS: dict[str, Method] = {}
MODELS: dict[str, ModelBuilder] = {}


def _check_entry(kind: str, name: object, func: object, sources: object) -> tuple:
    if not isinstance(name, str) or not name or not name.replace("_", "").isalnum():
        raise ValueError(f"{kind} name = {name!r} is invalid: expected a non-empty "
                         "identifier (letters, digits, underscores)")
    if not callable(func):
        raise TypeError(f"{kind} {name!r}: expected a callable, got {type(func).__name__}")
    src = tuple(sources)
    bad = [s for s in src if s not in SOURCE_KINDS]
    if not src or bad:
        raise ValueError(f"{kind} {name!r}: sources = {list(src)} is invalid: expected a "
                         f"non-empty subset of {list(SOURCE_KINDS)}")
    return src


def register_method(name: str, func: Callable, defaults: Mapping | None = None,
                    description: str = "", *, sources=SOURCE_KINDS) -> Method:
    """Register (or replace) the method ``name``; returns the entry."""
    src = _check_entry("method", name, func, sources)
    m = Method(name, func, dict(defaults or {}), description, src)
    METHODS[name] = m
    return m


def register_model(name: str, build: Callable, description: str = "", *,
                   sources=SOURCE_KINDS) -> ModelBuilder:
    """Register (or replace) the estimator model ``name``; returns the entry."""
    src = _check_entry("model", name, build, sources)
    b = ModelBuilder(name, build, description, src)
    MODELS[name] = b
    return b
