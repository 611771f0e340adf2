"""The one study runner: every unit of a source, every method, one scoring, resumable.

Overview
--------
:func:`run_study` takes a :class:`~wearfilter.evaluation.StudyConfig` and

1. evaluates every unit (:func:`evaluate_unit`): builds its :class:`Case` (simulates clutch
   run ``i``, or fits the leave-one-out fold of data unit ``i``), runs every method with its
   own generator (seeded by the study seed, the unit and the method name), and scores the
   forecasts (:func:`~wearfilter.evaluation.score_case`);
2. writes each unit's record to ``units/unit_NNNN.json`` atomically as it finishes, so a
   study that is interrupted and started again on the same folder keeps every finished unit
   and computes only the rest;
3. assembles the tidy tables (``forecasts.csv``, ``trajectories.csv``, ``units.csv``), the
   metrics (``metrics.json``) and the report (:func:`~wearfilter.evaluation.write_report`).

Units go to a pool of worker processes (``workers``, default all cores) or to any executor
with ``submit`` (e.g. a Dask ``Client``; :func:`dask_executor`).  Results do not depend on
the number of workers, the executor or the order in which units finish.

The recommended import is::

    from wearfilter.evaluation import StudyConfig, run_study
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import signal
import threading
import time
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from wearfilter.evaluation.cases import Forecasts
from wearfilter.evaluation.config import SCHEMA, StudyConfig, StudyConfigMismatch
from wearfilter.evaluation.methods import MethodContext
from wearfilter.evaluation.registry import METHODS
from wearfilter.evaluation.scoring import (
    FORECAST_COLUMNS,
    LEVELS,
    TRAJECTORY_COLUMNS,
    level_tag,
    score_case,
    summarize,
)
from wearfilter.util import atomic_write_json, atomic_write_text, check_int, child_seed

__all__ = ["run_study", "evaluate_unit", "StudyResult", "StudyInterrupted", "method_rng",
           "dask_executor", "clean_json"]


class StudyInterrupted(Exception):
    """A study stopped by Ctrl-C or SIGTERM; the finished units are kept on disk.

    Attributes
    ----------
    kept : int
        Units finished and kept (in the output folder, if any).
    total : int
        Units of the study.
    """

    def __init__(self, kept: int, total: int) -> None:
        super().__init__(f"interrupted: {kept} of {total} units kept, run the same command "
                         "to resume")
        self.kept, self.total = kept, total


def method_rng(seed: int, index: int, name: str) -> np.random.Generator:
    """The generator of method ``name`` on unit ``index`` of a study seeded ``seed``:
    independent of which other methods or units run."""
    return np.random.default_rng(child_seed(child_seed(seed, index),
                                            zlib.crc32(name.encode())))


def evaluate_unit(config: StudyConfig, i: int) -> dict:
    """Evaluate unit ``i`` of the study: a JSON-serialisable record with its ``forecasts``,
    ``trajectories`` (one per method), ``timing`` and facts about the unit."""
    t0 = time.perf_counter()
    case = config.source.case(i, seed=config.seed, fractions=config.fractions)
    timing = {"case": time.perf_counter() - t0}
    forecasts, trajectories = [], []
    for name in config.methods:
        ctx = MethodContext(case, config.method_settings(name),
                            method_rng(config.seed, case.index, name))
        ts = time.perf_counter()
        res = METHODS[name].func(ctx) if case.steps else []
        dt = time.perf_counter() - ts
        timing[name] = dt
        dists, diags = ((res.distributions, res.diagnostics) if isinstance(res, Forecasts)
                        else (tuple(res), ()))
        rows, traj = score_case(case, name, dists, alpha=config.alpha, beta=config.beta,
                                lambdas=config.lambdas, seconds=dt, diagnostics=diags)
        forecasts += rows
        trajectories.append(traj)
    return {"unit": case.unit, "index": case.index, "source": case.source,
            "life": case.life, "censored": case.censored, "n_points": len(case.steps),
            "info": case.info, "forecasts": forecasts, "trajectories": trajectories,
            "timing": timing}


@dataclass(frozen=True)
class StudyResult:
    """Results of a study: tidy tables and the aggregated metrics."""

    forecasts: pd.DataFrame
    trajectories: pd.DataFrame
    units: pd.DataFrame
    metrics: dict
    out_dir: Path | None = None
    retried: int = 0  # batches resubmitted after a worker failed (this call only)


def _unit_file(out: Path, index: int) -> Path:
    return out / "units" / f"unit_{index:04d}.json"


def _check_folder(out: Path, config: StudyConfig, overwrite: bool) -> None:
    cfg_path = out / "config.json"
    key = config.run_key()
    if not cfg_path.exists() and not overwrite and any(out.iterdir()):
        raise StudyConfigMismatch(f"{out} is not empty and holds no wearfilter study: choose "
                                  "another --out (or pass overwrite to write into it)")
    if cfg_path.exists() and not overwrite:
        try:
            old = json.loads(cfg_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise StudyConfigMismatch(f"{cfg_path} is corrupt ({exc}): choose another --out "
                                      "or pass overwrite") from None
        if not isinstance(old, dict) or old.get("schema") != SCHEMA:
            raise StudyConfigMismatch(f"{out} holds something other than a {SCHEMA} study: "
                                      "choose another --out or pass overwrite")
        if old.get("run_key") != key:
            raise StudyConfigMismatch(
                f"{out} holds results of a different study configuration (run key "
                f"{old.get('run_key')} != {key}): choose another --out or pass overwrite")
    if overwrite and (out / "units").exists():
        for p in (out / "units").glob("unit_*.json"):
            p.unlink()
    atomic_write_json(cfg_path, {"schema": SCHEMA, "run_key": key,
                                 "config": clean_json(config.as_dict())})


def _load_done(out: Path, config: StudyConfig, indices: Sequence[int]) -> dict[int, dict]:
    done = {}
    key = config.run_key()
    for i, idx in enumerate(indices):
        p = _unit_file(out, idx)
        if p.exists():
            try:
                rec = json.loads(p.read_text(), object_hook=_decode_floats)
            except (json.JSONDecodeError, UnicodeDecodeError):
                continue  # cannot happen with atomic writes; recompute defensively
            if rec.get("run_key") == key:
                done[i] = rec
    return done


#: the study a forked pool's workers inherit, so it is not pickled into every task
_SHARED: dict = {}


def _task(config: StudyConfig | None, batch: Sequence[int]) -> list[dict]:
    """Evaluate a batch of units (``config`` None: the one inherited from the parent)."""
    cfg = _SHARED["config"] if config is None else config
    return [evaluate_unit(cfg, i) for i in batch]


def run_study(
    config: StudyConfig | None = None,
    out_dir: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    executor=None,
    progress: bool = True,
    overwrite: bool = False,
    report: bool = True,
    retries: int = 1,
    max_in_flight: int | None = None,
) -> StudyResult:
    """Run (or resume) a study and write its results and report.

    Parameters
    ----------
    config : StudyConfig, optional
        The study (default: the built-in clutch study).
    out_dir : path, optional
        Output folder; finished units are kept there, so running again resumes.  ``None``
        keeps everything in memory (no resume).
    workers : int, optional
        Worker processes (default: all cores; 1 runs in this process).
    executor : concurrent.futures.Executor-like, optional
        Use this instead of a process pool (anything with ``submit(fn, *args)`` returning
        futures, e.g. a Dask ``Client`` executor).
    progress : bool
        Show a progress bar on stderr.
    overwrite : bool
        Discard earlier results in ``out_dir``.
    report : bool
        Write the report (summary.md and figures).
    retries : int
        Resubmissions of a unit whose worker failed (e.g. died) before reporting.
    max_in_flight : int, optional
        Tasks (batches of up to 32 units) submitted but not finished at most (default twice
        the workers, or 64 with an ``executor``), so memory does not grow with the number of
        units requested.

    Raises
    ------
    StudyInterrupted
        On Ctrl-C (``KeyboardInterrupt``): the pool's workers are stopped at once and every
        finished unit is kept; running the same study again resumes.
    """
    from tqdm import tqdm

    config = StudyConfig() if config is None else config
    if not isinstance(config, StudyConfig):
        raise TypeError(f"config is a {type(config).__name__}: expected a StudyConfig")
    n_workers = (os.cpu_count() or 1) if workers is None else check_int("workers", workers, 1)
    check_int("retries", retries, 0)
    window = (check_int("max_in_flight", max_in_flight, 1) if max_in_flight is not None
              else (64 if executor is not None else 2 * n_workers))  # tasks in flight
    src = config.source
    indices = [src.unit_index(i) for i in range(src.n_units)]
    out = None if out_dir is None else Path(out_dir)
    done: dict[int, dict] = {}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _check_folder(out, config, overwrite)
        done = _load_done(out, config, indices)
    todo = [i for i in range(src.n_units) if i not in done]
    key = config.run_key()
    bar = tqdm(total=src.n_units, initial=len(done), desc="study units", unit="unit",
               disable=not progress)

    def record(i: int, rec: dict) -> None:
        rec["run_key"] = key
        done[i] = rec
        if out is not None:
            atomic_write_json(_unit_file(out, indices[i]), clean_json(rec, keep_inf=True))
        bar.update(1)

    retried = 0
    try:
        if executor is None and (n_workers == 1 or len(todo) <= 1):
            for i in todo:
                record(i, evaluate_unit(config, i))
        else:
            retried = _run_parallel(config, todo, record, executor, n_workers, retries,
                                    window)
    except (KeyboardInterrupt, SystemError) as exc:
        # Ctrl-C inside compiled (numba) code surfaces as a SystemError caused by it
        if not _interrupt(exc):
            raise
        raise StudyInterrupted(len(done), src.n_units) from exc
    finally:
        bar.close()
    recs = [done[i] for i in range(src.n_units)]
    result = _assemble(recs, config, out, retried)
    if out is not None:
        atomic_write_text(out / "forecasts.csv", result.forecasts.to_csv(index=False))
        atomic_write_text(out / "trajectories.csv", result.trajectories.to_csv(index=False))
        atomic_write_text(out / "units.csv", result.units.to_csv(index=False))
        atomic_write_json(out / "metrics.json", clean_json(result.metrics))
        if report:
            from wearfilter.evaluation.report import write_report

            write_report(result, config, out)
    return result


def _interrupt(exc: BaseException | None) -> bool:
    """Is ``exc`` a KeyboardInterrupt, or an error caused by one?"""
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return False


def _batches(todo: Sequence[int], n_workers: int) -> list[list[int]]:
    """Units in batches: few enough tasks to keep the per-task overhead small (about four
    per worker), small enough (at most 32 units) that an interrupt loses little."""
    size = max(1, min(32, math.ceil(len(todo) / (4 * max(1, n_workers)))))
    return [list(todo[j:j + size]) for j in range(0, len(todo), size)]


def _run_parallel(config, todo, record, executor, n_workers, retries, window) -> int:
    """Run the units on the pool or executor; returns the number of resubmitted batches."""
    own = executor is None
    if own:
        _SHARED["config"] = config  # inherited by the forked workers
    arg = None if own and _forks() else config
    ex = _pool(n_workers, len(todo)) if own else executor
    queue = list(reversed(_batches(todo, n_workers)))  # next batch at the end
    attempts: dict = {}
    pending: dict = {}

    def refill() -> None:
        while queue and len(pending) < window:
            b = queue.pop()
            pending[ex.submit(_task, arg, b)] = b

    try:
        refill()
        while pending:
            finished, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                b = pending.pop(fut)
                try:
                    recs = fut.result()
                except Exception as exc:
                    n = attempts.get(b[0], 0)
                    if n < retries and _retryable(exc):
                        attempts[b[0]] = n + 1
                        queue.append(b)
                        if own and isinstance(exc, cf.process.BrokenProcessPool):
                            # every pending future of a broken pool fails: resubmit them all
                            queue.extend(pending.values())
                            pending.clear()
                            _stop(ex)
                            ex = _pool(n_workers, len(todo))
                            break
                        continue
                    raise RuntimeError(f"study unit(s) {b} failed: {exc!r}") from exc
                for i, rec in zip(b, recs):
                    record(i, rec)
            refill()
    except BaseException:
        if own:
            _stop(ex)
        else:
            for fut in pending:
                fut.cancel()
        raise
    finally:
        _SHARED.pop("config", None)
    if own:
        ex.shutdown(wait=True)
    return sum(attempts.values())


def _forks() -> bool:
    import multiprocessing as mp

    return "fork" in mp.get_all_start_methods()


def dask_executor(scheduler: str | None = None, *, local_workers: int | None = None,
                  timeout: float = 10.0):
    """A ``(executor, client)`` pair running study units on Dask distributed.

    ``scheduler`` is the address of a running scheduler (``tcp://host:port``);
    ``local_workers`` starts a ``LocalCluster`` with that many single-threaded worker
    processes on this machine instead.  The executor follows ``concurrent.futures`` (Dask's
    ``Client.get_executor``, with ``pure=False`` so a resubmitted unit is computed again);
    close the client when done.  A scheduler that cannot be reached within ``timeout``
    seconds raises ``OSError``.  Needs the optional extra ``wearfilter[distributed]``.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "Dask distributed is not installed: pip install \"wearfilter[distributed]\""
        ) from exc
    if (scheduler is None) == (local_workers is None):
        raise ValueError("give exactly one of scheduler (tcp://host:port) or local_workers")
    if scheduler is not None:
        client = Client(scheduler, timeout=f"{float(timeout)}s")
    else:
        n = check_int("local_workers", local_workers, 1)
        client = Client(LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                     dashboard_address=None))
    return client.get_executor(pure=False), client


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.25)
        if os.getppid() != parent:
            os._exit(1)


def _worker_init(parent: int) -> None:
    """In every pool worker: die with the parent (whatever kills it, SIGKILL included) and
    leave Ctrl-C to the parent, which stops the workers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:  # Linux: the kernel kills the worker when the parent dies
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != parent:  # the parent died before this line
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _pool(n_workers: int, n_tasks: int) -> cf.ProcessPoolExecutor:
    """A process pool whose workers die with this process; on POSIX it forks, so methods
    registered in this process (even in a script or a test module) exist in the workers."""
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    return cf.ProcessPoolExecutor(max_workers=max(1, min(n_workers, n_tasks)), mp_context=ctx,
                                  initializer=_worker_init, initargs=(os.getpid(),))


def _stop(ex: cf.ProcessPoolExecutor) -> None:
    """Stop a pool now: kill its workers (running units are lost, finished ones are kept)."""
    for p in list(getattr(ex, "_processes", {}).values()):
        try:
            p.kill()
        except (OSError, AttributeError):  # pragma: no cover - already gone
            pass
    ex.shutdown(wait=False, cancel_futures=True)


def _retryable(exc: BaseException) -> bool:
    name = type(exc).__name__
    return isinstance(exc, cf.process.BrokenProcessPool) or name in (
        "KilledWorker", "CommClosedError", "FutureCancelledError")


def clean_json(obj, *, keep_inf: bool = False):
    """JSON-safe copy: NaN -> None, numpy scalars -> Python; +-inf -> None, or with
    ``keep_inf`` (the unit files, which a resumed study reads back) ``{"__float__": "inf"}``
    and ``{"__float__": "-inf"}``, which :func:`_decode_floats` turns back into floats."""
    if isinstance(obj, dict):
        return {str(k): clean_json(v, keep_inf=keep_inf) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean_json(v, keep_inf=keep_inf) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isfinite(v):
            return v
        if keep_inf and math.isinf(v):
            return {"__float__": "inf" if v > 0 else "-inf"}
        return None
    return obj


def _decode_floats(d: dict):
    """``json.loads`` object hook: the infinities of :func:`clean_json` (``keep_inf``)."""
    if len(d) == 1 and d.get("__float__") in ("inf", "-inf"):
        return float(d["__float__"])
    return d


def _frame(rows: list[dict], columns: Sequence[str]) -> pd.DataFrame:
    extra = sorted({k for r in rows for k in r} - set(columns))
    df = pd.DataFrame(rows, columns=[*columns, *extra])
    return df.astype({c: float for c in df.columns
                      if c.startswith(("diag_", "covered_")) or c in ("pit", "rul_true")})


def _assemble(recs: Sequence[dict], config: StudyConfig, out: Path | None,
              retried: int = 0) -> StudyResult:
    fc = _frame([f for r in recs for f in r["forecasts"]], FORECAST_COLUMNS)
    lam_cols = [f"{k}_{level_tag(x)}" for x in config.lambdas for k in ("alpha_lambda", "ra")]
    tr = _frame([t for r in recs for t in r["trajectories"]], [*TRAJECTORY_COLUMNS, *lam_cols])
    units = pd.DataFrame([{"source": r["source"], "unit": r["unit"], "index": r["index"],
                           "life": r["life"], "censored": r["censored"],
                           "n_points": r["n_points"], **r["info"]}
                          | {f"seconds_{m}": r["timing"].get(m) for m in ("case",
                                                                           *config.methods)}
                          for r in recs])
    metrics = {"schema": SCHEMA, "source": config.source.as_dict(),
               "n_units": int(len(units)),
               "n_failed_units": int((~units["censored"].astype(bool)).sum()) if len(units)
               else 0,
               "alpha": config.alpha, "beta": config.beta, "levels": list(LEVELS),
               "fractions": list(config.fractions), "lambdas": list(config.lambdas),
               **summarize(fc, tr, config.methods, lambdas=config.lambdas)}
    return StudyResult(fc, tr, units, metrics, out, retried)
