"""Command-line interface: ``wearfilter <command> [options]``.

Commands
--------
engagement
    Simulate one engagement, print its summary, optionally draw it.
generate
    Simulate seeded-wear runs and save them (one file per run).
study
    The main job: a comparative study of RUL methods over seeded runs (or over your own
    degradation data with ``--data``), with a report and ``metrics.json``.
gate
    Check a study's ``metrics.json`` against declared metric gates (CI).
demo
    Write the interactive demonstration page (the paper's Figure 7) as one HTML file.

Every command checks all its arguments before it writes anything.  Errors are one line on
stderr: exit code 2 for a usage error (a bad argument, a path that cannot be used, a
malformed gate file, an output folder holding something else), 1 for a failure at run time
(a failed gate, a full disk, an unreachable scheduler) and 130 (Ctrl-C) or 143 (SIGTERM)
for an interrupted study, which keeps its finished units.  Set ``WEARFILTER_DEBUG=1`` to
see tracebacks of unexpected errors.

Run ``wearfilter <command> --help`` for the options of each command.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["main", "build_parser", "UsageError"]

RANDOM_SPEEDS = (2000.0, 2500.0, 3000.0, 3500.0, 4000.0)


class UsageError(ValueError):
    """A bad command line (exit code 2)."""


class _Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception so studies stop like on Ctrl-C."""


# ------------------------------------------------------------------------ argument types ---
def _int(lo: int):
    def conv(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{v} is invalid: expected an integer >= {lo}")
        return v
    return conv


def _float(lo: float | None = None, *, open_lo: bool = False):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if v != v or v in (float("inf"), float("-inf")):
            raise argparse.ArgumentTypeError(f"{text!r} is invalid: expected a finite number")
        if lo is not None and (v < lo or (open_lo and v == lo)):
            raise argparse.ArgumentTypeError(
                f"{v:g} is invalid: expected a number {'>' if open_lo else '>='} {lo:g}")
        return v
    return conv


def _input_file(option: str, path: str | None) -> Path | None:
    """An existing, readable file (or None)."""
    if path is None:
        return None
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{option} {path}: no such file")
    if p.is_dir():
        raise UsageError(f"{option} {path} is a folder: expected a file")
    if not os.access(p, os.R_OK):
        raise UsageError(f"{option} {path}: permission denied (cannot read it)")
    return p


def _output_file(option: str, path: str, inputs: Sequence[Path | None] = ()) -> Path:
    """A file we may write: not a folder, not one of the inputs, in a writable folder."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{option} {path} is a folder: expected a file name")
    for inp in inputs:
        if inp is not None and p.exists() and p.resolve() == inp.resolve():
            raise UsageError(f"{option} {path} is also the input {inp}: choose another "
                             "output file (the input would be overwritten)")
    parent = p.parent if str(p.parent) else Path(".")
    _writable_folder(option, parent, path)
    return p


def _writable_folder(option: str, folder: Path, shown: str) -> None:
    f = folder
    while not f.exists():  # the nearest existing ancestor must be a writable folder
        f = f.parent
    if not f.is_dir():
        raise UsageError(f"{option} {shown}: {f} is a file, not a folder")
    if not os.access(f, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {shown}: permission denied (cannot write in {f})")


def _output_folder(option: str, path: str, inputs: Sequence[Path | None] = ()) -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {path} is a file: expected a folder")
    for inp in inputs:
        if inp is not None and p.resolve() == inp.resolve():
            raise UsageError(f"{option} {path} is also the input {inp}")
    _writable_folder(option, p, path)
    return p


# ------------------------------------------------------------------------------ commands ---
def _cmd_engagement(args: argparse.Namespace) -> int:
    from wearfilter.clutch import ClutchParams, EngagementCommand, simulate_engagement

    plot = _output_file("--plot", args.plot) if args.plot else None
    params = ClutchParams()
    command = EngagementCommand(rpm=args.rpm, hold_time=args.hold, idle_time=args.idle,
                                ambient_temp=args.ambient, heat_model=args.heat_model)
    gap = params.gap_new if args.gap is None else args.gap * 1e-3
    result = simulate_engagement(params, command, gap=gap, plate_temp=args.plate_temp,
                                 dt=args.dt)
    s = result.summary
    units = {
        "contact_time": "s", "lock_time": "s", "slip_time": "s", "slip_energy": "J",
        "sliding_distance": "m", "mean_normal_force": "N", "peak_plate_temp": "K",
        "end_plate_temp": "K", "final_plate_temp": "K", "stroke": "m", "locked": "",
        "release_time": "s", "duration": "s", "input_work": "J", "damping_work": "J",
        "load_work": "J", "kinetic_energy_change": "J", "heat_generated": "J",
        "disengage_slip_energy": "J", "slip_time_loaded": "s", "peak_slip_power": "W",
        "mean_slip_speed": "m/s",
    }
    print(f"engagement at {command.rpm:g} rpm, gap {gap * 1e3:.3f} mm")
    for k, v in s.as_dict().items():
        val = f"{v:.6g}" if isinstance(v, float) else str(v)
        print(f"  {k:24s} {val:>14s} {units.get(k, '')}")
    print(f"  {'energy_balance_error':24s} {s.energy_balance_error:>14.2e}")
    if plot is not None:
        from wearfilter.evaluation import engagement_figure, save_figure

        path = save_figure(engagement_figure(result), plot)
        print(f"figure written to {path}")
    return 0


def _profile(name: str, idle: float, rpm: float):
    from wearfilter.world import UsageProfile

    if name == "stepped":
        return UsageProfile(idle_time=idle)
    if name == "constant":
        return UsageProfile.constant(rpm, idle_time=idle)
    if name == "random":
        return UsageProfile.random_mix(RANDOM_SPEEDS, idle_time=idle, idle_jitter=0.3)
    raise UsageError(f"profile {name!r} is unknown: expected stepped, constant or random")


def _run_matches(path: Path, seed: int, profile, max_engagements: int) -> bool:
    """Does the run file at ``path`` hold exactly the requested run?"""
    from wearfilter.world import load_run

    try:
        run = load_run(path)
    except (ValueError, OSError):
        return False
    return (run.truth.get("seed") == seed and run.profile == profile
            and (run.failed or run.n == max_engagements) and run.n <= max_engagements)


def _cmd_generate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from wearfilter.util import run_seed
    from wearfilter.world import simulate_run

    out = _output_folder("--out", args.out)
    profile = _profile(args.profile, args.idle, args.rpm)
    ext = ".csv.gz" if args.gzip else ".csv"
    paths = [out / f"run_{i:03d}{ext}" for i in range(args.runs)]
    seeds = [run_seed(int(args.seed), i) for i in range(args.runs)]
    # check every existing file against the requested run before writing anything
    stale = [p for p, s in zip(paths, seeds) if p.exists()
             and not _run_matches(p, s, profile, args.max_engagements)]
    if stale and not args.overwrite:
        raise UsageError(f"--out {out} holds {len(stale)} run file(s) of another "
                         f"configuration (first {stale[0].name}): choose another --out or "
                         "pass --overwrite to replace them")
    foreign = sorted(f.name for f in out.iterdir() if not f.name.startswith(".")
                     and not f.name.startswith("run_")) if out.exists() else []
    if foreign and not args.overwrite:
        raise UsageError(f"--out {out} holds files that are not run files (first "
                         f"{foreign[0]}): choose another --out or pass --overwrite to write "
                         "the runs beside them")
    others = sorted(set(out.glob("run_*.csv*")) - set(paths)) if out.exists() else []
    out.mkdir(parents=True, exist_ok=True)
    wrote, kept, lives = 0, 0, []
    for p, seed in tqdm(list(zip(paths, seeds)), desc="runs", unit="run", disable=args.quiet):
        if p.exists() and p not in stale and not args.overwrite:
            kept += 1
            continue
        run = simulate_run(profile=profile, n_engagements=args.max_engagements, seed=seed)
        run.save(p)
        wrote += 1
        lives.append(run.end_of_life)
    done = [x for x in lives if x is not None]
    print(f"wrote {wrote} run(s) to {out}, kept {kept} existing run(s) of the same "
          "configuration"
          + (f"; {len(done)} new run(s) reached the wear limit, life {min(done)}-{max(done)} "
             "engagements" if done else "")
          + (f"; {len(others)} other run file(s) in the folder were left alone"
             if others else ""))
    return 0


def _clutch_source(args: argparse.Namespace):
    from wearfilter.evaluation import ClutchSource
    from wearfilter.world import World, preset

    P = preset(args.preset)
    names = args.profiles or (["stepped", "random"] if args.preset == "bench" else None)
    profiles = None if names is None else tuple(_profile(n, 120.0, 3000.0) for n in names)
    return ClutchSource(n_runs=args.runs, preset=args.preset, profiles=profiles,
                        world=World.named(args.worlds[0], usage=P.missions))


def _data_source(args: argparse.Namespace, data_path: Path):
    from wearfilter.evaluation import DataSource
    from wearfilter.fleet import load_degradation_csv

    if args.threshold is None:
        raise UsageError("--threshold is required with --data (failure level of the value)")
    covs = list(args.covariates or [])
    for opt, names in (("--arrhenius", args.arrhenius), ("--log-covariates", args.log_covariates)):
        for n in names or []:
            if n not in covs:
                raise UsageError(f"{opt} {n}: name it with --covariates too (covariates are "
                                 f"{covs or 'none'})")
    forms = tuple("arrhenius" if c in (args.arrhenius or []) else
                  "log" if c in (args.log_covariates or []) else "linear" for c in covs)
    data = load_degradation_csv(data_path, threshold=args.threshold, covariates=covs,
                                warn=False)
    return DataSource(data, threshold=args.threshold, model=args.model, covariates=tuple(covs),
                      covariate_forms=forms, min_readings=args.min_readings,
                      process_noise=args.process_noise)


def _cmd_study(args: argparse.Namespace) -> int:
    from wearfilter.evaluation import StudyConfig, comparison_table, parse_worlds, run_study

    args.worlds = parse_worlds(args.world)
    data_path = _input_file("--data", args.data)
    if data_path is not None and args.world != "realistic":
        raise UsageError("--world applies to simulated runs, not to --data")
    default_out = (f"wearfilter-study-seed{args.seed}" if data_path is None
                   else f"wearfilter-data-study-{data_path.stem}")
    out = _output_folder("--out", args.out or default_out, [data_path])
    source = _data_source(args, data_path) if data_path else _clutch_source(args)
    methods = tuple(args.methods) if args.methods else None
    settings = {}
    if args.particles is not None and "pf" in (methods or source.default_methods):
        settings["pf"] = {"n_particles": args.particles}
    config = StudyConfig(source=source, methods=methods, seed=args.seed, settings=settings)
    print(f"wearfilter study: {source.describe()}; seed {config.seed}, methods "
          f"{', '.join(config.methods)}; output {out.resolve()}")
    executor = client = None
    if args.scheduler or args.dask_local:
        executor, client = _dask(args)
    try:
        if len(args.worlds) > 1:
            from wearfilter.evaluation import robustness_table, run_worlds

            metrics = run_worlds(config, args.worlds, out, workers=args.workers,
                                 executor=executor, progress=not args.quiet,
                                 overwrite=args.overwrite)
            table = robustness_table(metrics)
        else:
            table = comparison_table(run_study(config, out, workers=args.workers,
                                               executor=executor, progress=not args.quiet,
                                               overwrite=args.overwrite).metrics)
    finally:
        if client is not None:
            client.close()
    print()
    print(table)
    print()
    print(f"report: {(out / 'summary.md').resolve()}")
    print(f"metrics: {(out / 'metrics.json').resolve()}")
    print(f"figures: {(out / 'figures').resolve()}")
    return 0


def _dask(args: argparse.Namespace):
    from wearfilter.evaluation import dask_executor

    if args.scheduler and args.dask_local:
        raise UsageError("--scheduler and --dask-local exclude each other: give one")
    try:
        executor, client = dask_executor(args.scheduler, local_workers=args.dask_local)
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    except (OSError, TimeoutError) as exc:
        raise RuntimeError(f"cannot reach the Dask scheduler {args.scheduler}: {exc}") from None
    print(f"running on Dask: {client}")
    return executor, client


def _cmd_gate(args: argparse.Namespace) -> int:
    from wearfilter.evaluation import check_gates

    failures, lines = check_gates(args.metrics, args.gates)
    for line in lines:
        print(line)
    if failures:
        print(f"{len(failures)} metric gate(s) failed", file=sys.stderr)
        return 1
    print("all metric gates passed")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from wearfilter.app.demo import demo_main

    run_path = _input_file("--run", args.run)
    out = _output_file("--out", args.out, [run_path])
    try:
        path = demo_main(seed=args.seed, out=out, run_path=run_path,
                         n_engagements=args.max_engagements, n_particles=args.particles,
                         forecast_every=args.forecast_every)
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    print(f"demo page written to {path} ({path.stat().st_size / 1e6:.1f} MB): "
          "open it in a browser, no server needed")
    return 0


# ------------------------------------------------------------------------------- parser ---
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``wearfilter`` command."""
    ap = _Parser(prog="wearfilter", description="Model-based prognostics of clutch wear: "
                 "simulate, track, forecast RUL.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in (_add_engagement, _add_generate, _add_study, _add_demo, _add_gate):
        add(sub)
    return ap


def _add_engagement(sub) -> None:
    e = sub.add_parser("engagement", help="simulate one clutch engagement")
    e.add_argument("--rpm", type=_float(0, open_lo=True), default=3000.0,
                   help="commanded input speed [rpm]")
    e.add_argument("--gap", type=_float(0, open_lo=True), default=None,
                   help="piston travel to contact [mm]")
    e.add_argument("--plate-temp", type=_float(0, open_lo=True), default=None,
                   help="start plate temp. [K]")
    e.add_argument("--ambient", type=_float(0, open_lo=True), default=300.0,
                   help="cooling-air temp. [K]")
    e.add_argument("--hold", type=_float(0), default=0.5, help="engaged hold time [s]")
    e.add_argument("--idle", type=_float(0), default=120.0, help="idle time after [s]")
    e.add_argument("--dt", type=_float(0, open_lo=True), default=1e-3,
                   help="integration step [s]")
    e.add_argument("--heat-model", choices=("slip_power", "kinetic"), default="slip_power",
                   help="heat generation: slip power (default) or the paper's eq. 10 form")
    e.add_argument("--plot", default=None, help="write a figure to this path (PNG/PDF/SVG)")
    e.set_defaults(func=_cmd_engagement)


def _add_generate(sub) -> None:
    g = sub.add_parser("generate", help="simulate seeded-wear runs and save them")
    g.add_argument("--runs", type=_int(1), default=20, help="number of runs")
    g.add_argument("--seed", type=_int(0), default=0, help="root seed (run i uses child i)")
    g.add_argument("--out", default="data/runs", help="output folder")
    g.add_argument("--profile", choices=("stepped", "constant", "random"), default="stepped")
    g.add_argument("--rpm", type=_float(0, open_lo=True), default=3000.0,
                   help="speed of --profile constant [rpm]")
    g.add_argument("--idle", type=_float(0), default=120.0,
                   help="idle time between engagements [s]")
    g.add_argument("--max-engagements", type=_int(10), default=4000)
    g.add_argument("--overwrite", action="store_true",
                   help="rewrite the requested run files (also those of another configuration)")
    g.add_argument("--gzip", action="store_true", help="write gzip-compressed run files")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g.set_defaults(func=_cmd_generate)


def _add_study(sub) -> None:
    s = sub.add_parser("study", help="comparative RUL study (the main job)")
    s.add_argument("--runs", type=_int(1), default=12, help="number of seeded-wear runs")
    s.add_argument("--seed", type=_int(0), default=0, help="root seed")
    s.add_argument("--methods", nargs="+", default=None,
                   help="methods (default: dxs_mc dxs_stroke kf ukf pf for simulated runs, "
                   "kf pf baseline similarity mixed_effects with --data; also ekf, ukf)")
    s.add_argument("--workers", type=_int(1), default=None,
                   help="worker processes (default: all cores)")
    s.add_argument("--out", default=None, help="output folder (default: "
                   "./wearfilter-study-seed<S>)")
    s.add_argument("--profiles", nargs="+", default=None,
                   choices=("stepped", "random", "constant"),
                   help="usage profiles of the exact world the runs cycle through (default: "
                   "stepped random for the bench preset, the preset's own otherwise); a "
                   "world with usage draws missions instead")
    s.add_argument("--preset", default="bench", choices=("bench", "full"),
                   help="the clutch: bench scale (default) or a full-scale lift-fan-class "
                   "clutch (docs/physics.md)")
    s.add_argument("--particles", type=_int(1), default=None,
                   help="particle-filter particles")
    s.add_argument("--world", default="realistic",
                   help="the world that generates the truth: exact (the estimators' own "
                   "model), realistic (every effect) or one effect (friction, layer, plates, "
                   "stroke, hydraulics, usage); a comma-separated list runs the study in "
                   "each and writes the robustness table")
    s.add_argument("--scheduler", default=None,
                   help="run on a Dask distributed scheduler at this address (tcp://host:port)")
    s.add_argument("--dask-local", type=_int(1), default=None, metavar="N",
                   help="start a Dask LocalCluster with N worker processes")
    s.add_argument("--overwrite", action="store_true",
                   help="discard the earlier results of another study in --out")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--data", default=None, help="your own degradation data (unit,time,value "
                   "CSV) instead of simulated runs")
    s.add_argument("--threshold", type=_float(), default=None,
                   help="failure level with --data")
    s.add_argument("--model", default="linear",
                   choices=("linear", "exponential", "power", "saturating", "auto"),
                   help="degradation path model with --data (power = Paris-type growth, "
                   "shifted through the origin for paths from 0; saturating = levels off at an "
                   "asymptote; auto = the best by leave-one-unit-out predictive score on the "
                   "training units)")
    s.add_argument("--covariates", nargs="+", default=None, metavar="NAME",
                   help="extra numeric CSV columns entering the degradation rate with --data "
                   "(log-linear acceleration; constant per unit or varying with time)")
    s.add_argument("--arrhenius", nargs="+", default=None, metavar="NAME",
                   help="covariates that are temperatures in deg C (Arrhenius: log rate "
                   "linear in 1/kT)")
    s.add_argument("--log-covariates", nargs="+", default=None, metavar="NAME",
                   help="covariates entering as log(x) (a power law in x, e.g. a load)")
    s.add_argument("--min-readings", type=_int(2), default=2, metavar="N",
                   help="with --data, units with fewer readings are left out (with a warning "
                   "naming them; default 2)")
    s.add_argument("--process-noise", default="mle", choices=("mle", "jump", "none"),
                   help="with --data, the filters' process noise by maximum likelihood on the "
                   "training units: mle = random walks of level and rate (default); jump = "
                   "those or rare level jumps beside a Brownian level, by Akaike's criterion; "
                   "none = static paths")
    s.set_defaults(func=_cmd_study)


def _add_demo(sub) -> None:
    d = sub.add_parser("demo", help="write the interactive demonstration page (one HTML file)")
    d.add_argument("--seed", type=_int(0), default=0, help="seed of the run and of the filter")
    d.add_argument("--out", default="demo.html", help="output HTML file")
    d.add_argument("--run", default=None, help="load this run file instead of simulating one")
    d.add_argument("--max-engagements", type=_int(10), default=4000,
                   help="engagements of a simulated run at most (it stops at the wear limit)")
    d.add_argument("--particles", type=_int(10), default=1000, help="particles of the filter")
    d.add_argument("--forecast-every", type=_int(1), default=25,
                   help="engagements between RUL forecasts")
    d.set_defaults(func=_cmd_demo)


def _add_gate(sub) -> None:
    gt = sub.add_parser("gate", help="check metrics.json against metric gates")
    gt.add_argument("metrics", help="path of a study's metrics.json")
    gt.add_argument("gates", help="path of the gates file (JSON)")
    gt.set_defaults(func=_cmd_gate)


def _on_sigterm(signum, frame):  # pragma: no cover - exercised in a subprocess test
    raise _Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wearfilter`` console script (returns the exit code)."""
    from wearfilter.evaluation import StudyConfigMismatch, StudyInterrupted

    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed in one line
        return int(exc.code or 0)
    name = f"wearfilter {args.command}"
    old = None
    if hasattr(signal, "SIGTERM") and _main_thread():
        old = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return int(args.func(args) or 0)
    except StudyInterrupted as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 143 if _caused_by_sigterm(exc) else 130
    except KeyboardInterrupt as exc:
        print(f"{name}: interrupted", file=sys.stderr)
        return 143 if isinstance(exc, _Terminated) else 130
    except (UsageError, StudyConfigMismatch, ValueError, TypeError, KeyError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"{name}: error: {msg}", file=sys.stderr)
        return 2
    except OSError as exc:  # disk full, permissions, a vanished path...
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"{name}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    except RuntimeError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - a bug: one line unless debugging
        if os.environ.get("WEARFILTER_DEBUG"):
            raise
        print(f"{name}: internal error: {type(exc).__name__}: {exc} (set WEARFILTER_DEBUG=1 "
              "for the traceback, and please report it)", file=sys.stderr)
        return 1
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _caused_by_sigterm(exc: BaseException) -> bool:
    while exc is not None:
        if isinstance(exc, _Terminated):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
