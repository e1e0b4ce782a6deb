"""Run scenarios and write their results: ``metrics.json``, figures (PNG), ``timeseries.npz``.

Every output folder is written under a temporary name and renamed into place when complete,
so ``--out`` never holds a half-written result. ``reproduce`` runs each scenario file in
isolation (any exception in one becomes its failed row; the others run), writes the
report when it starts and again as each result lands, so the report always describes the
folders present, and first removes the temporaries an interrupted or killed run left.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import json
import multiprocessing
import os
import shutil
import signal
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from diagrams import report
from diagrams.animation import record_animation, spatial
from diagrams.errors import ScenarioError, one_line
from diagrams.execution import execute
from diagrams.experiments import family, register_module
from diagrams.files import check_name, publish_dir, remove_stale, temporary_dir, write_json
from diagrams.report import PENDING
from diagrams.scenario import Scenario, load_scenario, shipped_scenarios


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

    def record(self) -> dict:
        out = {"scenario": self.scenario, "experiment": self.experiment,
               "variant": self.variant, "status": self.status,
               "duration_s": self.duration_s, "wall_time_s": self.wall_time_s}
        out.update(self.metrics)
        return out


def run_scenario(scenario: Scenario, out_dir: Optional[Path] = None,
                 figures: bool = True, animate: bool = False, progress=None,
                 progress_interval_s: float = 5.0) -> RunOutcome:
    """Run one scenario; with ``out_dir``, write ``out_dir/<name>/`` atomically.

    ``animate``: also record a Meshcat animation (``animation.html``, self-contained) for a
    spatial robot; the metrics always come from the run without a visualizer.
    ``progress``: called with the simulated time every ``progress_interval_s`` of a long
    run (:func:`diagrams.simulation.simulate`).
    """
    start = time.perf_counter()
    check_name(scenario.name, "name")
    built, result, metrics = execute(scenario, progress=progress,
                                     progress_interval_s=progress_interval_s)
    fig_names: List[str] = []
    if out_dir is not None:
        out_dir = Path(out_dir)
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
            outcome.animation = animation
            outcome.folder = scenario.name
            write_json(tmp / "metrics.json", outcome.record())
            publish_dir(tmp, out_dir / scenario.name)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return outcome
    return _outcome(scenario, result, metrics, fig_names, start)


def _outcome(scenario, result, metrics, fig_names, start) -> RunOutcome:
    return RunOutcome(scenario=scenario.name, source=scenario.source, status=result.status,
                      duration_s=result.end_time_s, wall_time_s=time.perf_counter() - start,
                      metrics=metrics, figures=fig_names, description=scenario.description,
                      experiment=scenario.experiment, variant=scenario.variant)


def failed_outcome(name: str, message: str, source: str = "", description: str = "") -> RunOutcome:
    return RunOutcome(scenario=name, source=source, status=f"failed: {message}",
                      duration_s=0.0, wall_time_s=0.0, metrics={}, figures=[],
                      description=description)


def _write_failed(out_dir: Path, outcome: RunOutcome) -> None:
    tmp = temporary_dir(out_dir, outcome.scenario)
    try:
        write_json(tmp / "metrics.json", outcome.record())
        publish_dir(tmp, out_dir / outcome.scenario)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    outcome.folder = outcome.scenario


def run_one(name: str, path: str, out_dir: str, animate: bool = True,
            family_modules: tuple = (), folder: str = "") -> RunOutcome:
    """Load and run one scenario file into ``out_dir``; any failure becomes a failed outcome.

    A plain function of strings, so a process pool can run it; ``family_modules`` are
    imported and registered first (a spawned worker starts with the built-in families).
    Any exception (not an interruption) is caught: its one-line message is the failed
    outcome's status, written to ``out_dir/<folder>/metrics.json`` (``folder``: the result
    folder's name, default ``name``) when that is a valid name (:func:`check_name`), else
    nowhere. With ``folder`` given, the scenario must have that name.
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
        return run_scenario(scenario, out, animate=animate)
    except Exception as exc:  # noqa: BLE001 (every failure of one scenario is its row)
        outcome = failed_outcome(folder or name, one_line(exc))
        outcome.wall_time_s = time.perf_counter() - start
        if _valid(outcome.scenario):
            _write_failed(out, outcome)
        return outcome


def _valid(name: str) -> bool:
    try:
        check_name(name)
    except ScenarioError:
        return False
    return True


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
              family_modules: tuple = ()) -> List[RunOutcome]:
    """Run every shipped scenario (or those whose name contains ``only``).

    Each scenario file is one row, isolated: a file that fails to load or run (any
    exception) is reported as failed, with its one-line message, and the others still
    run; a file name that is not a valid name (:func:`check_name`), or a scenario name
    another file already has, makes a failed row that writes no folder. ``jobs > 1`` runs
    scenarios in that many worker processes (each builds its own diagrams; results are
    identical to a serial run). ``family_modules``: names of family modules to register
    (in this process and in each worker).

    Writes ``summary.json`` and ``index.html`` into ``out_dir`` at the start (every row
    pending) and again as each result lands, so the report always describes the folders
    present (:func:`diagrams.report.write_report`); the temporaries of earlier interrupted
    runs are removed first. An interruption (Ctrl-C) stops the workers (each removes its
    temporary folder), leaves the rows not run pending in the report and re-raises
    ``KeyboardInterrupt``. Outcomes are returned in file-name order.
    """
    if int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs: expected a whole number >= 1, got {jobs!r}")
    for module in family_modules:  # the report's claims need them here too
        register_module(module)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    remove_stale(out_dir)
    names = shipped_scenarios(folder)
    if only:
        names = {k: v for k, v in names.items() if only in k}
    rows, failures, todo = _plan(names)
    report.write_report(out_dir, list(rows.values()))
    count = [0]

    def finished(stem, outcome):
        outcome.scenario_file = stem
        rows[stem] = outcome
        count[0] += 1
        report.write_report(out_dir, list(rows.values()))
        if progress is not None:
            progress(count[0], len(rows), outcome)

    try:
        for stem, message in failures:
            outcome = failed_outcome(rows[stem].folder or stem, message)
            outcome.description = rows[stem].description
            if rows[stem].folder:
                _write_failed(out_dir, outcome)
            finished(stem, outcome)
        if jobs == 1 or len(todo) <= 1:
            for stem, path, name in todo:
                finished(stem, run_one(stem, path, str(out_dir), animate, family_modules,
                                       name))
        else:
            _run_pool(longest_first(todo, out_dir), out_dir, animate, family_modules,
                      int(jobs), finished)
    except KeyboardInterrupt:
        report.write_report(out_dir, list(rows.values()), interrupted=True)
        raise
    return list(rows.values())


def _run_pool(todo, out_dir, animate, family_modules, jobs, finished) -> None:
    """Run ``todo`` in ``jobs`` worker processes, calling ``finished`` as results land.

    A worker process that dies (a native crash) breaks the pool: the scenarios it took
    down with it are run again one by one, each in a pool of its own, so only the one that
    crashes is a failed row."""
    context = multiprocessing.get_context("spawn")  # Drake objects are not fork-safe
    pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=context,
                                  initializer=_start_worker)
    futures = {pool.submit(_run_in_worker, stem, path, str(out_dir), animate,
                           family_modules, name): (stem, path, name)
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
                _write_failed(Path(out_dir), outcome)
            except Exception as exc:  # noqa: BLE001 (a worker that failed)
                outcome = failed_outcome(name, f"worker failed: {one_line(exc)}")
                _write_failed(Path(out_dir), outcome)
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
        _run_pool([item], out_dir, animate, family_modules, 1, finished)
