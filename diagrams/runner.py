"""Run scenarios and write their results: ``metrics.json``, figures (PNG), ``timeseries.npz``.

Every output folder is written under a temporary name and renamed into place when complete,
so ``--out`` never holds a half-written result.
"""

from __future__ import annotations

import dataclasses as dc
import shutil
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from diagrams import report
from diagrams.animation import record_animation, spatial
from diagrams.execution import execute
from diagrams.errors import ScenarioError
from diagrams.experiments import family, register_module
from diagrams.files import publish_dir, temporary_dir, write_json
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

    def record(self) -> dict:
        out = {"scenario": self.scenario, "experiment": self.experiment,
               "variant": self.variant, "status": self.status,
               "duration_s": self.duration_s, "wall_time_s": self.wall_time_s}
        out.update(self.metrics)
        return out


def run_scenario(scenario: Scenario, out_dir: Optional[Path] = None,
                 figures: bool = True, animate: bool = False) -> RunOutcome:
    """Run one scenario; with ``out_dir``, write ``out_dir/<name>/`` atomically.

    ``animate``: also record a Meshcat animation (``animation.html``, self-contained) for a
    spatial robot; the metrics always come from the run without a visualizer.
    """
    start = time.perf_counter()
    built, result, metrics = execute(scenario)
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
    write_json(tmp / "metrics.json", outcome.record())
    publish_dir(tmp, out_dir / outcome.scenario)


def run_one(name: str, path: str, out_dir: str, animate: bool = True,
            family_modules: tuple = ()) -> RunOutcome:
    """Load and run one scenario file into ``out_dir``; any failure becomes a failed outcome.

    A plain function of strings, so a process pool can run it; ``family_modules`` are
    imported and registered first (a spawned worker starts with the built-in families).
    """
    start = time.perf_counter()
    out = Path(out_dir)
    try:
        for module in family_modules:
            register_module(module)
        scenario = load_scenario(path)
        return run_scenario(scenario, out, animate=animate)
    except (ScenarioError, ValueError, RuntimeError) as exc:
        outcome = failed_outcome(name, str(exc).splitlines()[0] if str(exc) else repr(exc))
        outcome.wall_time_s = time.perf_counter() - start
        _write_failed(out, outcome)
        return outcome


def reproduce(out_dir: Path, only: Optional[str] = None, folder: Optional[Path] = None,
              progress=None, animate: bool = True, jobs: int = 1,
              family_modules: tuple = ()) -> List[RunOutcome]:
    """Run every shipped scenario (or those whose name contains ``only``).

    A scenario that fails to load or run is reported as failed; the others still run.
    ``jobs > 1`` runs scenarios in that many worker processes (each builds its own
    diagrams; results are identical to a serial run). ``family_modules``: names of family
    modules to register (in this process and in each worker). Writes ``summary.json`` and
    ``index.html`` into ``out_dir``; outcomes are returned in scenario-name order.
    """
    if int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs: expected a whole number >= 1, got {jobs!r}")
    for module in family_modules:  # the report's claims need them here too
        register_module(module)
    out_dir = Path(out_dir)
    names = shipped_scenarios(folder)
    if only:
        names = {k: v for k, v in names.items() if only in k}
    done: Dict[str, RunOutcome] = {}

    def finished(outcome):
        done[outcome.scenario_file] = outcome
        if progress is not None:
            progress(len(done), len(names), outcome)

    if jobs == 1 or len(names) <= 1:
        for name, path in names.items():
            outcome = run_one(name, str(path), str(out_dir), animate, family_modules)
            outcome.scenario_file = name
            finished(outcome)
    else:
        import concurrent.futures as cf
        import multiprocessing

        context = multiprocessing.get_context("spawn")  # Drake objects are not fork-safe
        with cf.ProcessPoolExecutor(max_workers=int(jobs), mp_context=context) as pool:
            futures = {pool.submit(run_one, name, str(path), str(out_dir), animate,
                                   family_modules): name
                       for name, path in names.items()}
            for future in cf.as_completed(futures):
                name = futures[future]
                try:
                    outcome = future.result()
                except Exception as exc:  # a worker that died
                    outcome = failed_outcome(name, f"worker failed: {exc}")
                outcome.scenario_file = name
                finished(outcome)
    outcomes = [done[name] for name in names]
    report.write_report(out_dir, outcomes)
    return outcomes
