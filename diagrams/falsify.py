"""Run the probes of the claims (:mod:`diagrams.claims`) and the ``falsify`` command.

A probe is a scenario file run with edits in the sweep's syntax (:mod:`diagrams.sweep`):
``NAME=VALUE`` sets a value, ``NAME*=FACTOR`` multiplies the file's own value (elementwise
for a list; the value must be written in the file). Each probe is read by the same loader
and checks as a file, built and simulated; nothing is written, no figure drawn.

``python -m diagrams falsify [--only TEXT] [--jobs N] [--out DIR] [--scenarios DIR]`` runs,
for every claim whose key, section or statement contains ``TEXT``, the scenarios it needs
and every falsifier's probes, and writes ``DIR/falsify.json`` and ``DIR/falsify.csv``: one
line per falsifier with the claim, the perturbation, the verdict as shipped and perturbed,
and whether it flipped (``does not hold`` perturbed).
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import dataclasses as dc
import io
import time
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

from diagrams import experiments, sweep
from diagrams.claims import (Claim, Probe, ProbeResult, Runs, declared, evaluate,
                             falsify_table, judge, plan_probes)
from diagrams.errors import ScenarioError, one_line
from diagrams.execution import execute
from diagrams.experiments import register_module
from diagrams.files import write_json, write_owned, write_text
from diagrams.scenario import load_scenario, parse_scenario, shipped_scenarios
from diagrams.workers import worker_pool


def resolve_edits(path: str, edits: Sequence[str]) -> List[str]:
    """``edits`` with every ``NAME*=FACTOR`` turned into ``NAME=VALUE`` from the value the
    file at ``path`` gives ``NAME`` (raises :class:`ScenarioError` naming the edit when the
    file has none, or it is not a number or a list of numbers)."""
    out = []
    for edit in edits:
        name, sep, factor = edit.partition("*=")
        if not sep:
            out.append(edit)
            continue
        value = sweep.value_in(path, name.strip())
        try:
            scaled = _scaled(value, float(factor))
        except (TypeError, ValueError):
            raise ScenarioError(edit, f"{name.strip()} is {value!r} in {path}; a factor "
                                      "needs a number or a list of numbers written in the "
                                      "file") from None
        out.append(f"{name.strip()}={sweep.value_text(scaled)}")
    return out


def _scaled(value, factor: float):
    if isinstance(value, (list, tuple)):
        return [_scaled(v, factor) for v in value]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(value)
    return float(f"{float(value) * factor:.12g}")


def run_probe(path: str, edits: Tuple[str, ...] = (), family_modules: tuple = ()) -> ProbeResult:
    """Run the scenario file ``path`` with ``edits``; any failure is the result's status
    (``invalid: ...`` for edits the schema refuses)."""
    start = time.perf_counter()
    result = _run(path, edits, family_modules)
    result.wall_time_s = time.perf_counter() - start
    return result


def _run(path: str, edits: Tuple[str, ...], family_modules: tuple) -> ProbeResult:
    try:
        for module in family_modules:
            register_module(module)
        if edits:
            plan = sweep.plan_sweep(path, resolve_edits(path, edits))
            variant = plan.variants[0]
            if variant.error:
                return ProbeResult(f"invalid: {variant.error}", {})
            scenario = parse_scenario(variant.text, name=plan.name, base_dir=plan.base_dir)
        else:
            scenario = load_scenario(path)
        _, result, metrics = execute(scenario)
        return ProbeResult(result.status, dict(metrics))
    except ScenarioError as exc:
        return ProbeResult(f"invalid: {one_line(exc)}", {})
    except Exception as exc:  # noqa: BLE001 (a probe's failure is its status)
        return ProbeResult(f"failed: {one_line(exc)}", {})


def _task(path, edits, family_modules):
    return run_probe(path, edits, family_modules)


def run_probes(probes: Iterable[Probe], jobs: int = 1, family_modules: tuple = (),
               progress=None, client=None) -> Dict[Probe, ProbeResult]:
    """Run ``probes``, in ``jobs`` spawned worker processes when ``jobs > 1`` (Drake
    objects are not fork-safe), or on the Dask cluster of ``client`` (a
    ``dask.distributed.Client``; then ``jobs`` is not used); ``progress(done, total,
    probe, result)`` after each."""
    probes = list(dict.fromkeys(probes))
    out: Dict[Probe, ProbeResult] = {}
    if client is not None:
        tasks = [(i, (p.path, p.edits, family_modules)) for i, p in enumerate(probes)]
        for i, result in sweep.run_on_cluster(run_probe, tasks, client, "probe"):
            if not isinstance(result, ProbeResult):  # the worker failed: its message
                result = ProbeResult(f"failed: worker: {result}", {})
            out[probes[i]] = result
            if progress is not None:
                progress(len(out), len(probes), probes[i], result)
        return out
    if int(jobs) <= 1 or len(probes) <= 1:
        for p in probes:
            out[p] = run_probe(p.path, p.edits, family_modules)
            if progress is not None:
                progress(len(out), len(probes), p, out[p])
        return out
    pool = worker_pool(int(jobs))  # spawned workers that die with this process
    try:
        futures = {pool.submit(_task, p.path, p.edits, family_modules): p for p in probes}
        for future in cf.as_completed(futures):
            p = futures[future]
            try:
                out[p] = future.result()
            except Exception as exc:  # noqa: BLE001 (a worker that died)
                out[p] = ProbeResult(f"failed: worker: {one_line(exc)}", {})
            if progress is not None:
                progress(len(out), len(probes), p, out[p])
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return out


class _Run:
    """A baseline probe's result in the shape :class:`~diagrams.claims.Runs` reads."""

    def __init__(self, scenario, path: str, result: ProbeResult):
        self.status, self.metrics = result.status, result.metrics
        self.experiment, self.variant = scenario.experiment, scenario.variant
        self.scenario_path = path


def selected(claims: Sequence[Claim], only: Optional[str]) -> List[Claim]:
    if not only:
        return list(claims)
    return [c for c in claims if only in c.key or only in c.section or only in c.statement]


def collect(only: Optional[str] = None, jobs: int = 1, folder: Optional[Path] = None,
            family_modules: tuple = (), progress=None, tuning: bool = False,
            holding_only: bool = False, known: Optional[Dict[str, ProbeResult]] = None,
            sections: Optional[Sequence[str]] = None):
    """``(claims, runs, results)``: the claims :func:`selected` by ``only``, their runs (the
    scenarios of ``folder``, default the shipped ones, that declare the experiment/variant
    a claim needs, run as shipped) and the results of every falsifier's probes (and, with
    ``tuning``, of every tuning point); ``progress(probe, result)`` after each run.
    ``holding_only``: probe only the claims that hold (or are fragile) as shipped, the
    ones a falsifier can flip (the test suite's choice: it saves the runs whose verdict
    could not change). ``known``: results of scenario files already run as shipped, by
    resolved path (not run again). ``sections``: only the claims of these families
    (``SOURCE.key``)."""
    for module in family_modules:
        register_module(module)
    claims = selected(declared(experiments.families()), only)
    if sections is not None:
        claims = [c for c in claims if c.section in sections]
    if only and not claims:
        raise ScenarioError("--only", f"no claim's key, section or statement contains {only!r}")
    needed = {run for c in claims for run in c.runs.values()}
    scenarios = {}
    for path in shipped_scenarios(folder).values():
        try:
            s = load_scenario(str(path))
        except ScenarioError:
            continue  # reproduce reports it; a claim needing it is then not tested
        if (s.experiment, s.variant) in needed and (s.experiment, s.variant) not in scenarios:
            scenarios[(s.experiment, s.variant)] = (s, str(Path(path).resolve()))
    base = {Probe(path, ()): s for s, path in scenarios.values()}

    def counted(done, n, probe, result):
        if progress is not None:
            progress(probe, result)

    known = dict(known or {})
    results = {p: known[p.path] for p in base if p.path in known}
    results.update(run_probes([p for p in base if p not in results], jobs, family_modules,
                              counted))
    runs = Runs([_Run(s, p.path, results[p]) for p, s in base.items()])
    probed = claims
    if holding_only:
        probed = [c for c in claims
                  if judge(c, {a: runs.metrics(*r) for a, r in c.runs.items()}).verdict
                  in ("holds", "fragile")]
    results.update(run_probes(plan_probes(probed, runs, tuning=tuning), jobs,
                              family_modules, counted))
    return claims, runs, results


def falsify(out_dir=None, only: Optional[str] = None, jobs: int = 1,
            folder: Optional[Path] = None, family_modules: tuple = (),
            progress=None, force: bool = False) -> Tuple[List[dict], List[dict]]:
    """Run the claims' scenarios and every falsifier (:func:`collect`); return ``(rows,
    table)`` (the evaluator's rows without tuning ranges, and
    :func:`~diagrams.claims.falsify_table`) and, with ``out_dir``, write ``falsify.json``
    and ``falsify.csv`` there (atomically, recorded as the project's own; a foreign file
    under those names is refused unless ``force``: :func:`diagrams.files.write_owned`)."""
    claims, runs, results = collect(only, jobs, folder, family_modules, progress)
    rows = evaluate([dc.replace(c, tuning=()) for c in claims], runs, results)
    table = falsify_table(rows)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_owned(out / "falsify.json",
                    lambda p: write_json(p, {"rows": table, "claims": rows}), "falsify", force)
        write_owned(out / "falsify.csv", lambda p: write_text(p, _csv(table)), "falsify", force)
    return rows, table


def _csv(table: Sequence[dict]) -> str:
    buffer = io.StringIO()
    columns = ["key", "claim", "perturbation", "edits", "verdict_shipped",
               "verdict_perturbed", "flipped", "status"]
    writer = csv.DictWriter(buffer, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    for line in table:
        writer.writerow(line)
    return buffer.getvalue()
