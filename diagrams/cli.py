"""Command line: ``python -m diagrams [--family MODULE] list | run SCENARIO_OR_YAML | reproduce | sweep``.

``--family MODULE`` (repeatable) imports a family module of your own and registers it
(:func:`diagrams.experiments.register`), so its YAML tag, ``list``, ``run`` and the report
know it.

Exit status: 0 on success, 1 if a run failed (diverged, or a scenario in ``reproduce``
failed), 2 for bad input (unknown scenario, invalid YAML field, unknown robot or frame, a
run over its budget), with a one-line message naming the field, 130 when interrupted
(Ctrl-C: a one-line message, nothing half written). A long ``run`` prints its progress on
stderr every :data:`PROGRESS_INTERVAL_S` seconds.

``sweep SCENARIO --param NAME=VALUES ... [--jobs N] [--scheduler ADDRESS] [--out FILE]
[--map PNG]`` runs the cartesian product of parameter values (:mod:`diagrams.sweep`), one
row per variant in a CSV (or Parquet) file, with a progress bar on stderr; exit status 0
when every row is ``ok``, 1 when a row is not, 2 for bad input (a bad NAME or value,
named), 130 when interrupted (the rows finished so far stay in the file; the same command
resumes).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

from diagrams import sweep
from diagrams.errors import ScenarioError, one_line
from diagrams.experiments import register_module
from diagrams.files import remove_stale
from diagrams.runner import reproduce, run_scenario
from diagrams.scenario import load_scenario, shipped_scenarios

#: Wall-clock seconds between two progress lines of a long ``run`` (the first comes after
#: as long: a short run prints none).
PROGRESS_INTERVAL_S = 5.0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m diagrams", description=__doc__.splitlines()[0])
    p.add_argument("--family", action="append", default=[], metavar="MODULE",
                   help="import and register an experiment family module (repeatable)")
    sub = p.add_subparsers(dest="command", required=True)
    lst = sub.add_parser("list", help="shipped scenarios with one-line descriptions")
    lst.add_argument("--scenarios", default=None,
                     help="folder of scenario YAML files (default: the shipped ones)")
    run = sub.add_parser("run", help="run one scenario (a shipped name or a YAML file)")
    run.add_argument("scenario")
    run.add_argument("--out", default="results", help="output folder (default: results)")
    rep = sub.add_parser("reproduce", help="run every shipped scenario and write the report")
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--only", default=None, help="only scenarios whose name contains this")
    rep.add_argument("--jobs", type=int, default=1,
                     help="worker processes (default 1; e.g. the number of cores)")
    rep.add_argument("--scenarios", default=None,
                     help="folder of scenario YAML files (default: the shipped ones)")
    swp = sub.add_parser("sweep", help="run a scenario over the cartesian product of "
                                       "parameter values, one row per variant")
    swp.add_argument("scenario")
    swp.add_argument("--param", action="append", required=True, metavar="NAME=VALUES",
                     help="a dotted scenario path and its values, e.g. controller.sigma_0="
                          "0.01,0.02 or 'initial.q[1]=linspace(-120,-60,5)' (repeatable: "
                          "the product)")
    swp.add_argument("--jobs", type=int, default=None,
                     help="worker processes (default: the cores available; 0 = in this "
                          "process)")
    swp.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="run on this Dask scheduler (e.g. tcp://host:8786) instead")
    swp.add_argument("--out", default=None, metavar="FILE",
                     help="rows file, .csv or .parquet (default: results/<scenario>_sweep.csv;"
                          " resumed when it exists)")
    swp.add_argument("--map", default=None, metavar="PNG",
                     help="stability map: two swept initial-state values, drawn over the "
                          "linearised region-of-attraction estimate")
    return p


def _cmd_list(args) -> int:
    folder = Path(args.scenarios) if args.scenarios else None
    for name, path in shipped_scenarios(folder).items():
        try:
            description = load_scenario(str(path)).description
        except Exception as exc:  # noqa: BLE001 (the list goes on)
            description = f"(invalid: {one_line(exc)})"
        print(f"{name:36s} {description}")
    return 0


def _cmd_run(args) -> int:
    scenario = load_scenario(args.scenario)
    start = time.perf_counter()

    def progress(t):
        print(f"{scenario.name}: t = {t:.3g} of {scenario.duration:g} s simulated "
              f"({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)

    remove_stale(args.out)
    try:
        outcome = run_scenario(scenario, Path(args.out), progress=progress,
                               progress_interval_s=PROGRESS_INTERVAL_S)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 (a run that failed, not bad input)
        print(f"{scenario.name}: failed: {one_line(exc)}", file=sys.stderr)
        return 1
    print(f"{outcome.scenario}: {outcome.status} ({outcome.wall_time_s:.2f} s) -> "
          f"{Path(args.out) / outcome.scenario}")
    return 0 if outcome.status == "ok" else 1


def _cmd_reproduce(args) -> int:
    terminal = sys.stdout.isatty()

    def progress(i, n, outcome):
        line = f"[{i}/{n}] {outcome.scenario}: {outcome.status} ({outcome.wall_time_s:.1f} s)"
        if terminal:  # a bar redrawn in place; failures stay on their own line
            bar = "#" * round(30 * i / n) + "." * (30 - round(30 * i / n))
            end = "\n" if i == n or outcome.status != "ok" else ""
            print(f"\r\033[K{bar} {line}", end=end, flush=True)
        else:
            print(line, flush=True)

    folder = Path(args.scenarios) if args.scenarios else None
    if folder is not None and not folder.is_dir():
        raise ScenarioError(f"--scenarios: no such folder {str(folder)!r}")
    if args.jobs < 1:
        raise ScenarioError(f"--jobs: expected a whole number >= 1, got {args.jobs}")
    outcomes = reproduce(Path(args.out), only=args.only, folder=folder, progress=progress,
                         jobs=args.jobs, family_modules=tuple(args.family))
    failed = [o.scenario for o in outcomes if o.status != "ok"]
    print(f"report: {Path(args.out) / 'index.html'}; {len(outcomes) - len(failed)} ok, "
          f"{len(failed)} failed" + (f": {', '.join(failed)}" if failed else ""))
    return 1 if failed or not outcomes else 0


def _cmd_sweep(args) -> int:
    if args.scheduler and args.jobs is not None:
        raise ScenarioError("--jobs", "not used with --scheduler (the cluster has its workers)")
    if args.jobs is not None and args.jobs < 0:
        raise ScenarioError("--jobs", f"expected a whole number >= 0, got {args.jobs}")
    out = Path(args.out) if args.out else Path("results") / f"{Path(args.scenario).stem}_sweep.csv"
    terminal = sys.stderr.isatty()

    def progress(done, total, index, row):
        filled = round(30 * done / total)
        line = (f"[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} "
                f"#{index}: {row['status'][:70]}")
        if terminal:
            end = "\n" if done == total or row["status"] != "ok" else ""
            print(f"\r\033[K{line}", end=end, file=sys.stderr, flush=True)
        else:
            print(line, file=sys.stderr, flush=True)

    options = dict(jobs=args.jobs, scheduler=args.scheduler, progress=progress,
                   family_modules=tuple(args.family))
    try:
        if args.map:
            made = sweep.stability_map(args.scenario, args.param, out, args.map, **options)
            result, region = made.result, made.region
        else:
            result = sweep.sweep(args.scenario, args.param, out, **options)
    except KeyboardInterrupt:
        print(f"interrupted: the rows finished are in {out}; the same command resumes",
              file=sys.stderr)
        return 130
    failed = result.failed
    print(f"{out}: {len(result.rows)} rows ({len(result.ran)} run now, "
          f"{len(result.skipped)} already there), {len(result.rows) - len(failed)} ok, "
          f"{len(failed)} not ok ({result.wall_time_s:.1f} s)")
    if args.map:
        counts = made.counts()
        print(f"{args.map}: V <= c = {region.c:.4g}"
              + (" (no V' >= 0 found up to it)" if region.bounded else "")
              + f"; {counts['converged']} of {counts['runs']} runs converged, V decreased on "
              f"{counts['decreasing']}; {counts['inside']} start inside the estimate, "
              f"{counts['inside_converged']} of them converged with V decreasing")
    return 1 if failed else 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    warnings.simplefilter("default")
    try:
        for module in args.family:
            try:
                register_module(module)
            except ValueError as exc:
                raise ScenarioError("--family", str(exc)) from None
        if args.command == "list":
            return _cmd_list(args)
        if args.command == "run":
            return _cmd_run(args)
        if args.command == "sweep":
            return _cmd_sweep(args)
        return _cmd_reproduce(args)
    except ScenarioError as exc:
        print(f"error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: " + ("the report lists the scenarios not run as pending"
                                 if args.command == "reproduce" else "no result was written"),
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
