"""Command line: ``python -m diagrams [--family MODULE] list | run SCENARIO_OR_YAML [--set NAME=VALUE ...] | reproduce | sweep | falsify``.

``--family MODULE`` (repeatable) imports a family module of your own and registers it
(:func:`diagrams.experiments.register`), so its YAML tag, ``list``, ``run`` and the report
know it.

stderr carries one line per message. A model warning (Drake ignoring elements of a robot
file, joints outside their limits under ``robot.joint_limits: warn``) reads ``warning:
<scenario>: <file or field>: <detail>`` and is printed once per command, however many
scenarios and worker processes repeat it (:func:`diagrams.workers.configure_console`);
Drake's and Meshcat's INFO lines are off unless ``--verbose`` (before or after the
command). Python's warning filters (``-W``, ``PYTHONWARNINGS``) apply as usual. A
scenario file that is not valid YAML, or a field the schema refuses, is reported with the
file, line and column: ``error: my.yaml:3:7: <field>: <detail>``.

Exit status: 0 on success (every run ``ok`` and its task achieved), 1 if a run failed
(diverged, stopped by a budget, outside its envelope, or a scenario in ``reproduce``
failed; or writing a result failed late, e.g. a full disk: one line; a run that diverges
as its scenario intends, ``stable_expected: false``, does not count), 3 when every run
ended ``ok`` but a controller did not achieve its task (``task: not achieved: …``), 2 for
bad input
(unknown scenario, invalid YAML field, unknown robot or frame, a run over its budget; an
``--out`` that is a file, not writable or on a read-only file system; a name in ``--out``
holding something the project did not write, unless ``--force``), with a one-line message
naming the field or the path, before anything runs; 130 when interrupted (Ctrl-C: a
one-line message, nothing half written). A long ``run`` prints its progress on stderr every
:data:`PROGRESS_INTERVAL_S` seconds. ``run`` into a folder holding a report of
``reproduce`` rewrites that scenario's row of the report and its claims.

``run SCENARIO --set NAME=VALUE [--set ...]`` runs the scenario with one-off edits, in the
sweep's syntax and under its rules (:mod:`diagrams.sweep`: a dotted path, ``[i]`` for a
list item, one YAML value; the edited text read by the same loader and checks as a file):
a bad NAME or VALUE exits 2 naming it (``--set duration=-1: duration: expected a time >
0 s``). An edited run is not the scenario as written, so it never takes its place: it is
the scenario ``<name>-edited`` (:data:`EDITED_SUFFIX`), written to ``<out>/<name>-edited/``,
whose ``metrics.json`` lists the edits (``"edits": ["duration=0.5"]``, in the order given)
and whose description starts ``edited (duration=0.5):``. Into a folder holding a report it
adds that row and leaves the shipped scenario's row as it is; the edited run declares no
``experiment`` or ``variant``, so no claim reads it and no side-by-side group shows it.

``sweep SCENARIO --param NAME=VALUES ... [--jobs N] [--scheduler ADDRESS] [--out FILE]
[--map PNG]`` runs the cartesian product of parameter values (:mod:`diagrams.sweep`), one
row per variant in a CSV (or Parquet) file, with a progress bar on stderr; exit status 0
when every row is ``ok``, 1 when a row is not, 2 for bad input (a bad NAME or value,
named), 130 when interrupted (the rows finished so far stay in the file; the same command
resumes).

``falsify [--only TEXT] [--jobs N] [--out DIR] [--scenarios DIR]`` runs every claim's
falsifiers (:mod:`diagrams.falsify`) and writes ``falsify.json`` and ``falsify.csv`` (claim,
perturbation, verdict as shipped and perturbed); exit status 0 when every falsifier of a
claim that holds as shipped flipped it, 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import os
import shutil
import sys
import time
from pathlib import Path

from diagrams import falsify, sweep
from diagrams.errors import ScenarioError, one_line
from diagrams.execution import NOT_ACHIEVED, intended
from diagrams.experiments import register_module
from diagrams.files import (check_name, check_output_dir, check_output_file, refuse_foreign,
                            remove_stale)
from diagrams.runner import reproduce, run_scenario
from diagrams.scenario import (Scenario, load_scenario, parse_scenario, shipped_scenarios,
                               written_at)
from diagrams.workers import Console, configure_console, warning_records

#: Wall-clock seconds between two progress lines of a long ``run`` (the first comes after
#: as long: a short run prints none).
PROGRESS_INTERVAL_S = 5.0
#: Exit status of ``run`` and ``reproduce`` when every run ended ``ok`` but the task of one
#: was not achieved (1 when a run is not ``ok``, which wins).
EXIT_NOT_ACHIEVED = 3
class Progress:
    """Progress of ``n`` items on ``stream``: on a terminal a ``tqdm`` bar, redrawn in place,
    with each noted line (a failure) printed above it; elsewhere (a log, a pipe, CI) one
    plain line per item. ``update(i, n, line, note=False, short=None)`` reports item ``i`` of
    ``n``: ``line`` is the plain line (and a noted one's text), ``short`` the bar's label
    (default ``line``)."""

    def __init__(self, stream, unit: str = "run"):
        self.stream, self.unit, self._bar = stream, unit, None
        self.terminal = bool(getattr(stream, "isatty", lambda: False)())

    @property
    def bar_open(self) -> bool:
        """Whether a terminal bar is drawn now: from the first update on a terminal until
        the last item (``i >= n``) or :meth:`close`; never off a terminal."""
        return self._bar is not None

    def update(self, i: int, n: int, line: str, note: bool = False,
               short: str | None = None) -> None:
        if not self.terminal:
            print(line, file=self.stream, flush=True)
            return
        from tqdm import tqdm

        if self._bar is None or self._bar.total != n:
            self.close()
            # the terminal's size (one that reports none, such as a fresh pseudo terminal,
            # gets 100 × 24: tqdm draws nothing in 0 columns or 0 rows)
            size = shutil.get_terminal_size((100, 24))
            self._bar = tqdm(total=n, file=self.stream, unit=self.unit, ncols=size.columns,
                             nrows=size.lines, leave=True)
        if note:
            self._bar.write(line, file=self.stream)
        self._bar.set_description_str((line if short is None else short)[:60],
                                      refresh=False)
        self._bar.update(i - self._bar.n)
        if i >= n:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


#: Appended to the name (and result folder) of a scenario run with ``--set`` edits.
EDITED_SUFFIX = "-edited"
#: What ``falsify`` writes in its output folder.
_FALSIFY_FILES = ("falsify.json", "falsify.csv")
_VERBOSE = ("show Drake's and Meshcat's INFO lines (e.g. where Meshcat listens), off by "
            "default")
_FORCE = ("replace what is in --out under the names this command writes even if this "
          "project did not write it (a symbolic link is replaced, never followed)")


def build_parser() -> argparse.ArgumentParser:
    """The command line's parser (``python -m diagrams``), every command and option;
    :func:`main` parses ``argv`` with it."""
    p = argparse.ArgumentParser(prog="python -m diagrams", description=__doc__.splitlines()[0])
    p.add_argument("--family", action="append", default=[], metavar="MODULE",
                   help="import and register an experiment family module (repeatable)")
    p.add_argument("--verbose", action="store_true", help=_VERBOSE)
    # also accepted after the command (SUPPRESS: absent there, the global value stands)
    verbose = argparse.ArgumentParser(add_help=False)
    verbose.add_argument("--verbose", action="store_true", default=argparse.SUPPRESS,
                         help=_VERBOSE)
    sub = p.add_subparsers(dest="command", required=True)
    lst = sub.add_parser("list", parents=[verbose],
                         help="shipped scenarios with one-line descriptions")
    lst.add_argument("--scenarios", default=None,
                     help="folder of scenario YAML files (default: the shipped ones)")
    run = sub.add_parser("run", parents=[verbose],
                         help="run one scenario (a shipped name or a YAML file)")
    run.add_argument("scenario")
    run.add_argument("--out", default="results", help="output folder (default: results)")
    run.add_argument("--force", action="store_true", help=_FORCE)
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     dest="edits",
                     help="a one-off edit in the sweep's syntax, e.g. duration=0.5 or "
                          "'initial.q[1]=-80' (repeatable; the run is written as "
                          f"<name>{EDITED_SUFFIX}, its edits in metrics.json)")
    rep = sub.add_parser("reproduce", parents=[verbose],
                         help="run every shipped scenario and write the report")
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--force", action="store_true", help=_FORCE)
    rep.add_argument("--only", default=None, help="only scenarios whose name contains this")
    rep.add_argument("--jobs", type=int, default=1,
                     help="worker processes (default 1; e.g. the number of cores)")
    rep.add_argument("--scenarios", default=None,
                     help="folder of scenario YAML files (default: the shipped ones)")
    rep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="run the scenarios and the probes on this Dask scheduler (e.g. "
                          "tcp://host:8786) instead of --jobs processes")
    rep.add_argument("--no-falsify", action="store_true",
                     help="skip the claims' falsifiers and tuning ranges (the report then "
                          "shows them as not run)")
    fal = sub.add_parser("falsify", parents=[verbose],
                         help="run every claim's falsifiers and write the table")
    fal.add_argument("--only", default=None,
                     help="only claims whose key, section or statement contains this")
    fal.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    fal.add_argument("--out", default="results", help="output folder (default: results)")
    fal.add_argument("--scenarios", default=None,
                     help="folder of scenario YAML files (default: the shipped ones)")
    fal.add_argument("--force", action="store_true", help=_FORCE)
    swp = sub.add_parser("sweep", parents=[verbose],
                         help="run a scenario over the cartesian product of "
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


def edited_scenario(source: str, edits) -> Scenario:
    """The scenario ``source`` (a shipped name or a YAML file) with ``edits``
    (``NAME=VALUE`` strings, the sweep's syntax, one value each) applied through the
    sweep's editor and read by the loader's checks; named ``<name>-edited``, its
    description prefixed with the edits, its ``experiment`` and ``variant`` cleared (no
    claim reads it). A bad edit is a :class:`ScenarioError` naming ``--set NAME``."""
    for edit in edits:
        if "=" not in edit:
            raise ScenarioError(f"--set {edit}", "expected NAME=VALUE, e.g. duration=0.5 or "
                                                 "initial.q[1]=-80")
    try:
        params = [sweep.parse_param(e) for e in edits]
        for param, text in zip(params, edits):
            if len(param.values) != 1:
                raise ScenarioError(f"--set {param.name}", f"expected one value, got "
                                    f"{len(param.values)} ({text.partition('=')[2].strip()});"
                                    " a list is written in brackets, [a,b]; to run several "
                                    "values use sweep")
        plan = sweep.plan_sweep(source, params)
    except ScenarioError as exc:
        if exc.field.startswith("--param"):
            raise ScenarioError("--set" + exc.field[len("--param"):], exc.detail) from None
        raise
    variant = plan.variants[0]
    if variant.error:  # (plan_sweep refuses a lone variant's error already)
        raise ScenarioError("--set", variant.error)
    scenario = parse_scenario(variant.text, name=plan.name, base_dir=plan.base_dir)
    shown = ", ".join(edits)
    return dc.replace(scenario, name=check_name(scenario.name + EDITED_SUFFIX, "--set"),
                      experiment="", variant="",
                      description=f"edited ({shown}): {scenario.description}")


def _cmd_run(args) -> int:
    edits = list(args.edits)
    scenario = edited_scenario(args.scenario, edits) if edits else load_scenario(args.scenario)
    out = check_output_dir(Path(args.out))
    shipped = shipped_scenarios()
    path = shipped[args.scenario] if args.scenario in shipped else Path(args.scenario)
    start = time.perf_counter()

    def progress(t):
        print(f"{scenario.name}: t = {t:.3g} of {scenario.duration:g} s simulated "
              f"({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)

    remove_stale(out)
    try:
        # the animation too, as reproduce records it: a result folder holds the same files
        # whichever command wrote it, so a report's row rewritten by run keeps its link
        outcome = run_scenario(scenario, out, animate=True, progress=progress,
                               progress_interval_s=PROGRESS_INTERVAL_S, force=args.force,
                               scenario_path=str(path.resolve()), edits=edits)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 (a run that failed, not bad input)
        print(f"{scenario.name}: failed: {one_line(exc)}", file=sys.stderr)
        return 1
    print(f"{outcome.scenario}: {outcome.status}; task: {outcome.task} "
          f"({outcome.wall_time_s:.2f} s) -> {Path(args.out) / outcome.scenario}")
    return _exit_status([outcome])


def _exit_status(outcomes) -> int:
    """1 when a run is not ``ok`` (or there is none), unless it diverged as its scenario
    intends (``stable_expected: false``), else :data:`EXIT_NOT_ACHIEVED` when
    a task was not achieved, else 0."""
    if not outcomes or any(o.status != "ok" and not intended(o) for o in outcomes):
        return 1
    if any(o.task.startswith(NOT_ACHIEVED) for o in outcomes):
        return EXIT_NOT_ACHIEVED
    return 0


def reproduce_phases(start: float, landed: dict, end: float) -> str:
    """Where a ``reproduce`` spent its wall time: the scenarios (until the last one
    landed), the claims' probes (until the last one landed) and the rest (the last
    reports)."""
    scenarios = landed.get("scenarios", start)
    probes = landed.get("probes", scenarios)
    return (f"time: {end - start:.1f} s (scenarios {scenarios - start:.1f} s, claims' probes "
            f"{probes - scenarios:.1f} s, last report {end - probes:.1f} s)")


def _cmd_reproduce(args) -> int:
    runs, probes = Progress(sys.stdout, "run"), Progress(sys.stdout, "probe")
    start = time.perf_counter()
    landed = {}  # when the last scenario and the last probe landed

    def progress(i, n, outcome):
        landed["scenarios"] = time.perf_counter()
        task = (f"; task {outcome.task}" if outcome.status == "ok" and outcome.task
                else "")
        line = (f"[{i}/{n}] {outcome.scenario}: {outcome.status}{task} "
                f"({outcome.wall_time_s:.1f} s)")
        runs.update(i, n, line, note=outcome.status != "ok")

    folder = Path(args.scenarios) if args.scenarios else None
    if folder is not None and not folder.is_dir():
        raise ScenarioError(f"--scenarios: no such folder {str(folder)!r}")
    if args.jobs < 1:
        raise ScenarioError(f"--jobs: expected a whole number >= 1, got {args.jobs}")
    def probe_progress(i, n, probe, result):
        landed["probes"] = time.perf_counter()
        line = (f"[probe {i}/{n}] {Path(probe.path).stem} {' '.join(probe.edits)}: "
                f"{result.status[:60]}")
        probes.update(i, n, line, note=result.status != "ok")

    outcomes = reproduce(Path(args.out), only=args.only, folder=folder, progress=progress,
                         jobs=args.jobs, family_modules=tuple(args.family),
                         falsify=not args.no_falsify, probe_progress=probe_progress,
                         force=args.force, scheduler=args.scheduler)
    failed = [o.scenario for o in outcomes if o.status != "ok" and not intended(o)]
    unstable = [o.scenario for o in outcomes if o.status != "ok" and intended(o)]
    missed = [o.scenario for o in outcomes
              if o.status == "ok" and o.task.startswith(NOT_ACHIEVED)]
    print(f"report: {Path(args.out) / 'index.html'}; "
          f"{len(outcomes) - len(failed) - len(unstable)} ok, "
          f"{len(failed)} failed" + (f": {', '.join(failed)}" if failed else "")
          + (f"; unstable as intended: {', '.join(unstable)}" if unstable else "")
          + (f"; task not achieved by {len(missed)}: {', '.join(missed)}" if missed else ""))
    print(reproduce_phases(start, landed, time.perf_counter()))
    return _exit_status(outcomes)


def _cmd_sweep(args) -> int:
    if args.scheduler and args.jobs is not None:
        raise ScenarioError("--jobs", "not used with --scheduler (the cluster has its workers)")
    if args.jobs is not None and args.jobs < 0:
        raise ScenarioError("--jobs", f"expected a whole number >= 0, got {args.jobs}")
    out = Path(args.out) if args.out else Path("results") / f"{Path(args.scenario).stem}_sweep.csv"
    check_output_file(out, "--out")
    if args.map:
        check_output_file(Path(args.map), "--map")
    bar = Progress(sys.stderr, "variant")

    def progress(done, total, index, row):
        filled = round(30 * done / total)
        line = (f"[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} "
                f"#{index}: {row['status'][:70]}")
        bar.update(done, total, line, note=row["status"] != "ok",
                   short=f"#{index}: {row['status'][:40]}")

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


def _cmd_falsify(args) -> int:
    folder = Path(args.scenarios) if args.scenarios else None
    if folder is not None and not folder.is_dir():
        raise ScenarioError(f"--scenarios: no such folder {str(folder)!r}")
    if args.jobs < 1:
        raise ScenarioError(f"--jobs: expected a whole number >= 1, got {args.jobs}")

    out = check_output_dir(Path(args.out))
    refuse_foreign(out, _FALSIFY_FILES, args.force)

    def progress(probe, result):
        print(f"{Path(probe.path).stem} {' '.join(probe.edits) or '(as shipped)'}: "
              f"{result.status[:70]}", file=sys.stderr, flush=True)

    rows, table = falsify.falsify(out, only=args.only, jobs=args.jobs,
                                  folder=folder, family_modules=tuple(args.family),
                                  progress=progress, force=args.force)
    for line in table:
        print(f"{line['key']}: {line['verdict_shipped']} -> {line['verdict_perturbed']} "
              f"({line['perturbation']})")
    judged = [t for t in table if t["verdict_shipped"] in ("holds", "fragile")]
    missed = [t for t in judged if not t["flipped"]]
    print(f"{Path(args.out) / 'falsify.csv'}: {len(table)} falsifiers of {len(rows)} claims; "
          f"{len(judged) - len(missed)} of {len(judged)} flipped a claim that holds as shipped"
          + (f"; not flipped: {', '.join(t['key'] for t in missed)}" if missed else ""))
    return 1 if missed else 0


def _os_error(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or one_line(exc)}"


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    with warning_records() as seen:
        configure_console(Console(verbose=args.verbose, seen=seen))
        return _main(args)


def _main(args) -> int:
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
        if args.command == "falsify":
            return _cmd_falsify(args)
        return _cmd_reproduce(args)
    except ScenarioError as exc:
        where = written_at(exc)
        print(f"error: {where + ': ' if where else ''}{str(exc).splitlines()[0]}",
              file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader of stdout left (``list | head``): nothing more to say, and nothing to
        # say it to; stdout goes to /dev/null so that the interpreter's flush at exit is
        # quiet too
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0 if args.command == "list" else 1
    except OSError as exc:  # writing failed after the checks (a full disk, a folder removed)
        print(f"error: cannot write the results: {_os_error(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: " + ("the report lists the scenarios not run as pending"
                                 if args.command == "reproduce" else "no result was written"),
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
