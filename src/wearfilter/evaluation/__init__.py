"""Evaluation: the one study runner, scoring, reports, figures and metric gates.

Overview
--------
A study is a grid *data source x methods x prediction points*, scored by one function into
one tidy schema:

* sources: :class:`ClutchSource` (seeded simulated clutch lives) and :class:`DataSource`
  (a user's degradation data, leave one unit out), each yielding one :class:`Case` per unit;
* methods: one registry (:data:`METHODS`, :func:`register_method`) of RUL methods
  ``func(ctx) -> list[RULDistribution]``, and one of estimator models (:data:`MODELS`,
  :func:`register_model`) the filter methods run on;
* scoring: :func:`score_case` and :func:`summarize` (:mod:`~wearfilter.evaluation.scoring`
  documents every column and the error definition);
* running: :func:`run_study` (process pool or Dask, resumable, atomic per-unit files),
  :func:`write_report`, :func:`check_gates`.

The recommended import is::

    from wearfilter.evaluation import StudyConfig, ClutchSource, DataSource, run_study
"""

from __future__ import annotations

from wearfilter.evaluation.cases import Case, FilterProblem, Forecasts, Indicator
from wearfilter.evaluation.clutch_source import ClutchCase, ClutchSource, clutch_problem
from wearfilter.evaluation.config import SCHEMA, StudyConfig, StudyConfigMismatch
from wearfilter.evaluation.data_source import (
    DataSource,
    UnitCase,
    fleet_problem,
    prediction_points,
)
from wearfilter.evaluation.figures import (
    alpha_lambda_figure,
    coverage_figure,
    data_paths_figure,
    engagement_figure,
    new_figure,
    parameter_distributions_figure,
    rul_vs_time_figure,
    save_figure,
    study_forecast_figure,
    wear_bounds_figure,
)
from wearfilter.evaluation.gates import check_gates, load_gates
from wearfilter.evaluation.methods import (
    MethodContext,
    filter_method,
    method_baseline,
    method_dxs_mc,
    method_dxs_stroke,
    run_filter,
)
from wearfilter.evaluation.registry import (
    METHODS,
    MODELS,
    SOURCE_KINDS,
    Method,
    ModelBuilder,
    ModelSet,
    register_method,
    register_model,
)
from wearfilter.evaluation.report import TABLE_COLUMNS, comparison_table, write_report
from wearfilter.evaluation.runner import (
    StudyInterrupted,
    StudyResult,
    clean_json,
    dask_executor,
    evaluate_unit,
    method_rng,
    run_study,
)
from wearfilter.evaluation.scoring import (
    FORECAST_COLUMNS,
    LEVELS,
    N_QUANT,
    TRAJECTORY_COLUMNS,
    level_tag,
    score_case,
    summarize,
)
from wearfilter.evaluation.worlds import (
    ROBUSTNESS_COLUMNS,
    parse_worlds,
    robustness_table,
    run_worlds,
)

__all__ = [
    "ROBUSTNESS_COLUMNS", "parse_worlds", "robustness_table", "run_worlds",
    "Case", "FilterProblem", "Forecasts", "Indicator", "ClutchCase", "ClutchSource",
    "clutch_problem", "SCHEMA", "StudyConfig", "StudyConfigMismatch", "DataSource", "UnitCase",
    "fleet_problem", "prediction_points", "alpha_lambda_figure", "coverage_figure",
    "data_paths_figure", "engagement_figure", "new_figure", "parameter_distributions_figure",
    "rul_vs_time_figure", "save_figure", "study_forecast_figure", "wear_bounds_figure",
    "check_gates", "load_gates", "MethodContext", "filter_method", "method_baseline",
    "method_dxs_mc", "method_dxs_stroke", "run_filter", "METHODS", "MODELS", "SOURCE_KINDS",
    "Method", "ModelBuilder",
    "ModelSet", "register_method", "register_model", "TABLE_COLUMNS",
    "comparison_table", "write_report", "StudyInterrupted", "StudyResult", "clean_json",
    "dask_executor", "evaluate_unit", "method_rng", "run_study", "FORECAST_COLUMNS", "LEVELS",
    "N_QUANT", "TRAJECTORY_COLUMNS", "level_tag", "score_case", "summarize",
]
