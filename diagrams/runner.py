"""Run scenarios and write their results: ``metrics.json``, figures (PNG), ``timeseries.npz``.

Every output folder is written under a temporary name and renamed into place when complete,
so ``--out`` never holds a half-written result. ``reproduce`` runs each scenario file in
isolation (any exception in one becomes its failed row; the others run), writes the
report when it starts and again as each result lands, so the report always describes the
folders present, and first removes the temporaries an interrupted or killed run left.

The output folder is checked before anything runs (:func:`diagrams.files.check_output_dir`:
not a file, writable) and only what the project wrote there is replaced: a folder (or
``index.html``, ``summary.json``) of someone else under one of its names is refused unless
``force`` (:mod:`diagrams.files`, the folder's manifest). The report never contradicts a
result folder: ``run`` into a folder holding a report rewrites that scenario's row and the
claims (:func:`update_report`), and ``reproduce --only`` keeps the rows of the result folders
it does not run again, read back from their ``metrics.json`` (:func:`kept_outcomes`), so
their claims are judged again.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import json
import multiprocessing
import os
import shutil
import signal
import tempfile
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from diagrams import experiments, report
from diagrams.claims import Runs, declared, plan_probes
from diagrams.animation import record_animation, spatial
from diagrams.errors import ScenarioError, one_line
from diagrams.execution import NOT_JUDGED, execute
from diagrams.experiments import family, register_module
from diagrams.falsify import run_probes
from diagrams.files import (check_name, check_output_dir, from_jsonable, owned, publish_owned,
                            refuse_foreign, remove_stale, temporary_dir, write_json)
from diagrams.report import PENDING, REPORT_FILES
from diagrams.scenario import Scenario, load_scenario, shipped_scenarios
from diagrams.workers import worker_pool


@dc.dataclass
class RunOutcome:
    """What one scenario run produced (also what ``metrics.json`` holds)."""

    scenario: str
    source: str
    status: str
    duration_s: float
    wall_time_s: float
    metrics: Dict[str, object]
    figures: List[str]
    description: str = ""
    animation: str = ""
    #: the YAML file's stem (equals ``scenario`` for shipped files)
    scenario_file: str = ""
    #: the experiment this run belongs to and its variant (from the scenario file)
    experiment: str = ""
    variant: str = ""
    #: the result folder's name in the output folder ("" when nothing was written)
    folder: str = ""
    #: the scenario file it ran ("" when run from a Scenario object): the claims' probes
    #: edit this file (:mod:`diagrams.claims`)
    scenario_path: str = ""
    #: when its result folder was written (UTC, ISO 8601; "" when none was)
    ran_at: str = ""
    #: read back from the folder of an earlier run (:func:`kept_outcomes`), not run now
    kept: bool = False
    #: whether the controller did its job (:func:`diagrams.execution.task`): ``achieved``,
    #: ``not achieved: …`` or ``not judged: …``; ``""`` for a row not run (yet)
    task: str = ""
    #: the one-off edits of ``run --set`` (``["duration=0.5"]``); empty for a scenario as
    #: its file says
    edits: List[str] = dc.field(default_factory=list)

    def record(self) -> dict:
        out = {"scenario": self.scenario, "experiment": self.experiment,
               "variant": self.variant, "source": self.source, "status": self.status,
               "task": self.task or NOT_JUDGED, "duration_s": self.duration_s,
               "wall_time_s": self.wall_time_s}
        if self.edits:
            out["edits"] = list(self.edits)
        out.update(self.metrics)
        return out


#: The keys of ``metrics.json`` that are not the scenario's metrics (:meth:`RunOutcome.record`).
RECORD_KEYS = ("scenario", "experiment", "variant", "source", "status", "task", "duration_s",
               "wall_time_s", "edits")


def run_scenario(scenario: Scenario, out_dir: Optional[Path] = None,
                 figures: bool = True, animate: bool = False, progress=None,
                 progress_interval_s: float = 5.0, *, force: bool = False,
                 report: bool = True, scenario_path: str = "", edits=()) -> RunOutcome:
    """Run one scenario; with ``out_dir``, write ``out_dir/<name>/`` atomically.

    ``animate``: also record a Meshcat animation (``animation.html``, self-contained) for a
    spatial robot; the metrics always come from the run without a visualizer.
    ``progress``: called with the simulated time every ``progress_interval_s`` of a long
    run (:func:`diagrams.simulation.simulate`).

    Before it runs, ``out_dir`` is checked (:func:`diagrams.files.check_output_dir`) and
    ``out_dir/<name>`` must be absent or the project's (``force``: replace whatever is
    there; a symbolic link is replaced itself, never followed), else a
    :class:`ScenarioError` naming it. ``report``: when ``out_dir`` holds a report of
    ``reproduce``, rewrite it with this run's row (:func:`update_report`; its
    ``index.html`` must then be the project's too). ``scenario_path``: the file it came
    from, recorded for the claims' probes. ``edits``: the one-off edits the scenario was
    made with (``run --set``), recorded in ``metrics.json``.
    """
    start = time.perf_counter()
    check_name(scenario.name, "name")
    rewrite = False
    if out_dir is not None:
        out_dir = check_output_dir(Path(out_dir))
        rewrite = report and holds_report(out_dir, force)
        refuse_foreign(out_dir, [scenario.name, *(REPORT_FILES if rewrite else ())], force)
    built, result, metrics = execute(scenario, progress=progress,
                                     progress_interval_s=progress_interval_s)
    fig_names: List[str] = []
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = temporary_dir(out_dir, scenario.name)
        try:
            np.savez_compressed(tmp / "timeseries.npz", **result.arrays())
            if figures and result.signals and all(len(s.t) > 1 for s in result.signals.values()):
                for name, fig in family(scenario).figures(scenario, built, result).items():
                    fig.savefig(tmp / f"{name}.png")
                    fig_names.append(f"{name}.png")
            animation = ""
            if animate and result.ok and spatial(scenario):
                # replays the logged trajectory: no second simulation
                record_animation(scenario, tmp / "animation.html", built=built, result=result)
                animation = "animation.html"
            outcome = _outcome(scenario, result, metrics, fig_names, start)
            outcome.edits = list(edits)
            outcome.animation = animation
            outcome.folder = scenario.name
            outcome.scenario_path = scenario_path
            outcome.scenario_file = Path(scenario_path).stem if scenario_path else ""
            write_json(tmp / "metrics.json", outcome.record())
            outcome.ran_at = _now()
            publish_owned(tmp, out_dir / scenario.name, force=force)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        if rewrite:
            update_report(out_dir, outcome, force=force)
        return outcome
    outcome = _outcome(scenario, result, metrics, fig_names, start)
    outcome.scenario_path = scenario_path
    outcome.edits = list(edits)
    return outcome


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _outcome(scenario, result, metrics, fig_names, start) -> RunOutcome:
    return RunOutcome(scenario=scenario.name, source=scenario.source, status=result.status,
                      duration_s=result.end_time_s, wall_time_s=time.perf_counter() - start,
                      metrics=metrics, figures=fig_names, description=scenario.description,
                      experiment=scenario.experiment, variant=scenario.variant,
                      task=result.task)


def failed_outcome(name: str, message: str, source: str = "", description: str = "") -> RunOutcome:
    return RunOutcome(scenario=name, source=source, status=f"failed: {message}",
                      duration_s=0.0, wall_time_s=0.0, metrics={}, figures=[],
                      description=description, task=f"{NOT_JUDGED}: the run failed")


def _write_failed(out_dir: Path, outcome: RunOutcome, force: bool = False) -> None:
    """Write the failed ``outcome``'s ``metrics.json`` into its folder; none when that
    name has come to hold something not the project's (refused, the row has no folder)."""
    tmp = temporary_dir(out_dir, outcome.scenario)
    try:
        write_json(tmp / "metrics.json", outcome.record())
        ran_at = _now()
        publish_owned(tmp, out_dir / outcome.scenario, force=force)
    except ScenarioError:
        shutil.rmtree(tmp, ignore_errors=True)
        outcome.folder = ""
        return
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    outcome.folder = outcome.scenario
    outcome.ran_at = ran_at


def run_one(name: str, path: str, out_dir: str, animate: bool = True,
            family_modules: tuple = (), folder: str = "", force: bool = False) -> RunOutcome:
    """Load and run one scenario file into ``out_dir``; any failure becomes a failed outcome.

    A plain function of strings, so a process pool can run it; ``family_modules`` are
    imported and registered first (a spawned worker starts with the built-in families).
    Any exception (not an interruption) is caught: its one-line message is the failed
    outcome's status, written to ``out_dir/<folder>/metrics.json`` (``folder``: the result
    folder's name, default ``name``) when that is a valid name (:func:`check_name`), else
    nowhere. With ``folder`` given, the scenario must have that name. ``force``: replace
    what is under that name even if the project did not write it (:func:`run_scenario`);
    the report is the caller's (``reproduce``).
    """
    start = time.perf_counter()
    out = Path(out_dir)
    try:
        for module in family_modules:
            register_module(module)
        scenario = load_scenario(path)
        if folder and scenario.name != folder:
            raise ScenarioError("name", f"expected {folder!r} for this file, got "
                                        f"{scenario.name!r}")
        return run_scenario(scenario, out, animate=animate, force=force, report=False,
                            scenario_path=str(Path(path).resolve()))
    except Exception as exc:  # noqa: BLE001 (every failure of one scenario is its row)
        outcome = failed_outcome(folder or name, one_line(exc))
        outcome.wall_time_s = time.perf_counter() - start
        if _valid(outcome.scenario):
            _write_failed(out, outcome, force)
        return outcome


def _valid(name: str) -> bool:
    try:
        check_name(name)
    except ScenarioError:
        return False
    return True


# ----------------------------------------------------------------------------- the report


def holds_report(out_dir, force: bool = False) -> bool:
    """``out_dir`` holds a report the project wrote (its ``summary.json``)."""
    out_dir = Path(out_dir)
    path = out_dir / "summary.json"
    return (out_dir.is_dir() and "summary.json" in owned(out_dir, force)
            and path.is_file() and not path.is_symlink())


def _number(value, default: float = 0.0) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return default


def _find_file(name: str, stems, record: dict, folder: Optional[Path]) -> str:
    """The scenario file (resolved path) a result folder ``name`` came from: the first of
    ``stems`` in ``folder`` (default: the shipped files) whose scenario has that name,
    experiment and variant; ``""`` when none does."""
    files = shipped_scenarios(folder)
    for stem in dict.fromkeys(s for s in stems if s):
        if stem not in files:
            continue
        try:
            s = load_scenario(str(files[stem]))
        except Exception:  # noqa: BLE001 (a file that no longer loads is not it)
            continue
        if (s.name, s.experiment, s.variant) == (name, str(record.get("experiment", "")),
                                                 str(record.get("variant", ""))):
            return str(Path(files[stem]).resolve())
    return ""


def _read_back(out_dir: Path, name: str, entry: dict, row: dict,
               folder: Optional[Path]) -> Optional[RunOutcome]:
    """The outcome that ``out_dir/name`` holds (its ``metrics.json``, completed from the
    previous report's ``row``), or ``None`` when it cannot be read."""
    path = out_dir / name
    try:
        record = json.loads((path / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("scenario") != name:
        return None
    metrics = from_jsonable({k: v for k, v in record.items() if k not in RECORD_KEYS})
    listed = row.get("figures")
    if isinstance(listed, list):
        figures = [f for f in listed if isinstance(f, str) and (path / f).is_file()]
    else:
        figures = sorted(p.name for p in path.glob("*.png") if p.is_file())
    scenario_path = row.get("scenario_path") or ""
    if not (isinstance(scenario_path, str) and scenario_path and Path(scenario_path).is_file()):
        scenario_path = _find_file(name, (row.get("scenario_file"), name), record, folder)
    source = record.get("source") or row.get("source") or ""
    description = row.get("description") or ""
    if scenario_path and not (source and description):
        try:
            loaded = load_scenario(scenario_path)
            source, description = source or loaded.source, description or loaded.description
        except Exception:  # noqa: BLE001 (the folder's record is what counts)
            pass
    ran_at = entry.get("written") or ""
    if not ran_at:
        try:
            ran_at = time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                   time.gmtime((path / "metrics.json").stat().st_mtime))
        except OSError:
            ran_at = ""
    return RunOutcome(
        scenario=name, source=str(source), status=str(record.get("status", "")),
        duration_s=_number(record.get("duration_s")),
        wall_time_s=_number(record.get("wall_time_s")), metrics=metrics, figures=figures,
        description=str(description),
        animation="animation.html" if (path / "animation.html").is_file() else "",
        scenario_file=str(row.get("scenario_file") or name),
        experiment=str(record.get("experiment", "")), variant=str(record.get("variant", "")),
        folder=name, scenario_path=scenario_path, ran_at=str(ran_at), kept=True,
        task=str(record.get("task") or ""),
        edits=[str(e) for e in record.get("edits") or [] if isinstance(e, str)]
        if isinstance(record.get("edits"), list) else [])


def kept_outcomes(out_dir, exclude=(), folder: Optional[Path] = None) -> List[RunOutcome]:
    """The result folders of earlier runs in ``out_dir`` (the project's, by its manifest)
    other than ``exclude``, read back as outcomes (``kept``, ``ran_at`` the time the folder
    was written) from their ``metrics.json`` and the report's previous ``summary.json``:
    status, metrics, experiment and variant from the folder, so their claims are judged
    again; ``scenario_path`` from the previous report, else the file of ``folder`` (the
    shipped ones by default) with the folder's name, experiment and variant, so the claims'
    probes can run. A folder whose ``metrics.json`` cannot be read is left out (the report
    lists it as an earlier run). In name order."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return []
    entries = owned(out_dir, force=True)  # the commands refused a foreign manifest already
    previous = report.read_summary(out_dir) or {}
    rows = {}
    for row in previous.get("scenarios") or ():
        if isinstance(row, dict) and isinstance(row.get("folder"), str):
            rows.setdefault(row["folder"], row)
    kept = []
    for name, entry in sorted(entries.items()):
        path = out_dir / name
        if entry.get("kind") != "result" or name in exclude or path.is_symlink() \
                or not path.is_dir():
            continue
        outcome = _read_back(out_dir, name, entry, rows.get(name, {}), folder)
        if outcome is not None:
            kept.append(outcome)
    return kept


def update_report(out_dir, outcome: RunOutcome, force: bool = False) -> None:
    """Rewrite the report in ``out_dir`` with ``outcome`` (just written to its folder) as
    that scenario's row, the other result folders kept (:func:`kept_outcomes`) and the
    claims judged again; the claims' probes are not run (their verdicts show *not run*
    until the next ``reproduce``)."""
    kept = kept_outcomes(out_dir, exclude={outcome.folder})
    report.write_report(Path(out_dir), [outcome, *kept], force=force)


# ----------------------------------------------------------------------------- reproduce

_busy = False         # this worker process is running a scenario
_interrupted = False  # this worker process was interrupted (SIGINT): it starts nothing more


def _worker_sigint(signum, frame):
    """SIGINT in a worker: the scenario it runs is interrupted once (so it removes its
    temporary folder), an idle worker ignores it, and no new scenario starts."""
    global _interrupted
    first = not _interrupted
    _interrupted = True
    if _busy and first:
        raise KeyboardInterrupt


def _start_worker() -> None:
    signal.signal(signal.SIGINT, _worker_sigint)


def _run_in_worker(*args) -> RunOutcome:
    global _busy
    if _interrupted:
        raise KeyboardInterrupt
    _busy = True
    try:
        return run_one(*args)
    finally:
        _busy = False


def _plan(names: Dict[str, Path]):
    """The rows of a reproduce, one per file (by file name), all pending; the files that
    fail already (``(file name, message)``: a file name that is not a valid name, a file
    that does not load, a scenario name an earlier file has); and the ``(file name, path,
    folder)`` to run. A row's ``folder`` is its scenario's name (the file name when the
    file does not load; none when that is taken or not a valid name)."""
    rows: Dict[str, RunOutcome] = {}
    failures, todo = [], []
    taken: Dict[str, str] = {}
    for stem, path in names.items():
        row = RunOutcome(scenario=stem, source="", status=PENDING, duration_s=0.0,
                         wall_time_s=0.0, metrics={}, figures=[], scenario_file=stem)
        rows[stem] = row
        scenario, error = None, ""
        try:
            check_name(stem, "name")
            scenario = load_scenario(str(path))
        except Exception as exc:  # noqa: BLE001 (a row of its own)
            error = one_line(exc)
        folder = scenario.name if scenario is not None else stem
        if folder in taken:
            error = error or f"name: {folder!r} is also the name of {taken[folder]}.yaml"
        elif _valid(folder):
            taken[folder] = stem
            row.scenario = row.folder = folder
        if scenario is not None:
            row.description, row.experiment, row.variant = (scenario.description,
                                                            scenario.experiment,
                                                            scenario.variant)
            row.source = scenario.source  # a pending row sits on its document's page
        if error:
            failures.append((stem, error))
        else:
            todo.append((stem, str(path), folder))
    return rows, failures, todo


def longest_first(todo, out_dir: Path):
    """``todo`` (``(file name, path, folder)``) ordered by the wall time each folder's
    ``metrics.json`` recorded in an earlier run into ``out_dir``, longest first (the
    workers of a pool then finish together instead of one long run starting last);
    scenarios never run before go first, in file-name order. Results do not depend on
    the order."""
    def recorded(item) -> float:
        try:
            record = json.loads((Path(out_dir) / item[2] / "metrics.json").read_text())
            wall = float(record.get("wall_time_s", 0.0))
        except (OSError, ValueError, TypeError, AttributeError):
            return float("inf")
        return wall if np.isfinite(wall) else float("inf")

    return sorted(todo, key=lambda item: -recorded(item))


def reproduce(out_dir: Path, only: Optional[str] = None, folder: Optional[Path] = None,
              progress=None, animate: bool = True, jobs: int = 1,
              family_modules: tuple = (), falsify: bool = True,
              probe_progress=None, force: bool = False,
              scheduler: Optional[str] = None) -> List[RunOutcome]:
    """Run every shipped scenario (or those whose name contains ``only``).

    Each scenario file is one row, isolated: a file that fails to load or run (any
    exception) is reported as failed, with its one-line message, and the others still
    run; a file name that is not a valid name (:func:`check_name`), or a scenario name
    another file already has, makes a failed row that writes no folder. ``jobs > 1`` runs
    scenarios in that many worker processes (each builds its own diagrams; results are
    identical to a serial run; the workers die with this process). ``family_modules``:
    names of family modules to register (in this process and in each worker).

    Before anything runs, ``out_dir`` must be a writable folder (or makeable) and every
    name this run writes (the rows' folders, ``index.html``, ``summary.json``) absent or
    the project's (:mod:`diagrams.files`), else a :class:`ScenarioError` naming the path;
    ``force``: replace them whatever they hold (a symbolic link is replaced, not followed).

    Writes ``summary.json`` and ``index.html`` into ``out_dir`` at the start (every row
    pending) and again as each result lands, so the report always describes the folders
    present (:func:`diagrams.report.write_report`); the result folders of earlier runs
    that this run does not repeat (``only``) keep their rows, read back from their
    ``metrics.json`` (:func:`kept_outcomes`, marked ``kept`` with the time they ran), and
    their claims are judged again. The temporaries of earlier interrupted runs are
    removed first. An interruption (Ctrl-C) stops the workers (each removes its temporary
    folder), leaves the rows not run pending in the report and re-raises
    ``KeyboardInterrupt``. This run's outcomes are returned, in file-name order.

    ``scheduler``: a Dask scheduler address: the scenarios and the probes run on its
    workers instead (``jobs`` is not used). Each scenario runs in a temporary folder of
    its worker (:func:`run_remote`) and comes back as its outcome and its folder's files,
    which this process publishes into ``out_dir`` as a local run does, so the workers
    need this project installed and the scenario files' paths (the shipped ones are in
    the package) but no access to ``out_dir``.

    ``falsify``: once the scenarios have run, run the claims' probes (every falsifier and
    every tuning point of the claims whose runs succeeded, kept ones included,
    :func:`diagrams.claims.plan_probes`; each an edited copy of the scenario file the run
    came from, nothing written) in ``jobs`` workers, and write the report again with their
    verdicts; ``probe_progress(done, total, probe, result)`` after each.
    """
    if int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs: expected a whole number >= 1, got {jobs!r}")
    for module in family_modules:  # the report's claims need them here too
        register_module(module)
    out_dir = check_output_dir(Path(out_dir))
    client = None
    if scheduler is not None:
        from diagrams.sweep import dask_client
        client = dask_client(scheduler)  # before anything is written
    names = shipped_scenarios(folder)
    if only:
        names = {k: v for k, v in names.items() if only in k}
    rows, failures, todo = _plan(names)
    mine = {row.folder for row in rows.values() if row.folder}
    refuse_foreign(out_dir, [*sorted(mine), *REPORT_FILES], force)
    out_dir.mkdir(parents=True, exist_ok=True)
    remove_stale(out_dir)
    kept = kept_outcomes(out_dir, exclude=mine, folder=folder)

    def everything() -> List[RunOutcome]:  # this run's rows first: their runs count first
        return [*rows.values(), *kept]

    report.write_report(out_dir, everything(), force=force)
    count = [0]

    def finished(stem, outcome):
        outcome.scenario_file = stem
        rows[stem] = outcome
        count[0] += 1
        report.write_report(out_dir, everything(), force=force)
        if progress is not None:
            progress(count[0], len(rows), outcome)

    try:
        for stem, message in failures:
            outcome = failed_outcome(rows[stem].folder or stem, message)
            outcome.description = rows[stem].description
            if rows[stem].folder:
                _write_failed(out_dir, outcome, force)
            finished(stem, outcome)
        if client is not None:
            _run_cluster(todo, out_dir, animate, family_modules, client, finished, force)
        elif jobs == 1 or len(todo) <= 1:
            for stem, path, name in todo:
                finished(stem, run_one(stem, path, str(out_dir), animate, family_modules,
                                       name, force))
        else:
            _run_pool(longest_first(todo, out_dir), out_dir, animate, family_modules,
                      int(jobs), finished, force)
        if falsify:
            outcomes = everything()
            probes = plan_probes(declared(experiments.families()), Runs(outcomes))
            results = run_probes(probes, int(jobs), family_modules, probe_progress,
                                 client=client)
            report.write_report(out_dir, outcomes, probes=results, force=force)
    except KeyboardInterrupt:
        report.write_report(out_dir, everything(), interrupted=True, force=force)
        raise
    finally:
        if client is not None:
            client.close()
    return list(rows.values())


def run_remote(stem: str, path: str, animate: bool = True, family_modules: tuple = (),
               folder: str = "") -> tuple:
    """:func:`run_one` in a temporary folder of this (worker) process: ``(outcome, files)``
    with ``files`` the result folder's files, ``{name: bytes}`` (none when nothing was
    written). A plain function of strings for a Dask worker; the caller publishes the
    files (:func:`_run_cluster`)."""
    with tempfile.TemporaryDirectory() as tmp:
        outcome = run_one(stem, path, tmp, animate, family_modules, folder, force=True)
        result = Path(tmp) / (outcome.folder or "")
        files = ({item.name: item.read_bytes() for item in sorted(result.iterdir())
                  if item.is_file()} if outcome.folder and result.is_dir() else {})
    return outcome, files


def _run_cluster(todo, out_dir, animate, family_modules, client, finished,
                 force: bool = False) -> None:
    """Run ``todo`` on the Dask cluster of ``client`` (:func:`run_remote`), publishing each
    result folder into ``out_dir`` (written to a temporary folder beside it, then renamed,
    as a local run's) and calling ``finished`` as results land."""
    from diagrams.files import write_bytes
    from diagrams.sweep import run_on_cluster

    tasks = [(i, (stem, path, animate, family_modules, name))
             for i, (stem, path, name) in enumerate(todo)]
    for i, result in run_on_cluster(run_remote, tasks, client, "reproduce"):
        stem, _, name = todo[i]
        if isinstance(result, str):  # the worker failed or died: its message
            outcome = failed_outcome(name, f"worker failed: {result}")
            _write_failed(Path(out_dir), outcome, force)
        else:
            outcome, files = result
            if files:
                tmp = temporary_dir(out_dir, outcome.folder)
                for file_name, data in files.items():
                    if Path(file_name).name != file_name or file_name.startswith("."):
                        raise ValueError(f"a worker returned the file name {file_name!r}")
                    write_bytes(tmp / file_name, data)
                publish_owned(tmp, Path(out_dir) / outcome.folder, force=force)
        finished(stem, outcome)


def _run_pool(todo, out_dir, animate, family_modules, jobs, finished,
              force: bool = False) -> None:
    """Run ``todo`` in ``jobs`` worker processes, calling ``finished`` as results land.

    A worker process that dies (a native crash) breaks the pool: the scenarios it took
    down with it are run again one by one, each in a pool of its own, so only the one that
    crashes is a failed row. The workers die with this process
    (:func:`diagrams.workers.worker_pool`)."""
    pool = worker_pool(jobs, initializer=_start_worker)  # spawned: Drake is not fork-safe
    futures = {pool.submit(_run_in_worker, stem, path, str(out_dir), animate,
                           family_modules, name, force): (stem, path, name)
               for stem, path, name in todo}
    reported, broken = set(), []
    try:
        for future in cf.as_completed(futures):
            stem, path, name = futures[future]
            reported.add(future)
            try:
                outcome = future.result()
            except BrokenProcessPool:
                if jobs > 1:
                    broken.append((stem, path, name))
                    continue
                outcome = failed_outcome(name, "worker failed: its process died")
                _write_failed(Path(out_dir), outcome, force)
            except Exception as exc:  # noqa: BLE001 (a worker that failed)
                outcome = failed_outcome(name, f"worker failed: {one_line(exc)}")
                _write_failed(Path(out_dir), outcome, force)
            finished(stem, outcome)
    except KeyboardInterrupt:
        for child in multiprocessing.active_children():  # if only this process got it
            try:
                os.kill(child.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        pool.shutdown(wait=True, cancel_futures=True)
        for future, (stem, _, _) in futures.items():  # results published meanwhile
            if future not in reported and future.done() and not future.cancelled() \
                    and future.exception() is None:
                finished(stem, future.result())
        raise
    pool.shutdown(wait=True)
    for item in broken:
        _run_pool([item], out_dir, animate, family_modules, 1, finished, force)
