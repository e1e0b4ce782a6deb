"""The report of a ``reproduce`` run: ``summary.json`` and a self-contained ``index.html``.

One section per source document (the registered families' ``SOURCE``, with its
citation): each scenario's status, task, metrics and figures, the variants of one
experiment side by side, and the paper's claims as rows *claim / what we measured /
condition and its basis / margin / verdict / falsifier* (every family's declared
``CLAIMS``, judged by the one evaluator :func:`diagrams.claims.evaluate`; the falsifiers'
and tuning ranges' verdicts come from the probes ``reproduce`` runs after the scenarios).

The report describes exactly the result folders of its output folder: each row names its
``folder`` (``null`` when it wrote none); a row still ``pending`` says whether its folder
holds an earlier run's result; a row read back from the folder of an earlier run (one a
``reproduce --only`` did not repeat) is ``kept``, with the time it ran (``ran_at``); the
project's result folders that no row describes (their ``metrics.json`` unreadable) are
listed as ``earlier_runs``. Only what the project wrote is replaced or deleted
(:mod:`diagrams.files`): a figure name holding someone else's file is not written (listed
under ``figures_not_written``).
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Dict, List

from diagrams import experiments
from diagrams.claims import VERDICTS, Runs, declared, evaluate
from diagrams.errors import ScenarioError
from diagrams.files import (owned, remove_owned, write_figure, write_json, write_owned,
                            write_text)

#: The status of a row of ``reproduce`` not run (yet).
PENDING = "pending"
#: The report's own files in its output folder.
REPORT_FILES = ("index.html", "summary.json")


def claims(outcomes, probes=None) -> List[dict]:
    """Every family's claim rows for these outcomes (:func:`diagrams.claims.evaluate`;
    ``probes``: the probe results of the falsifiers and tuning ranges, or ``None``: not
    run). A row *not tested* (its runs are missing or failed) is kept only in the sections
    this report has scenarios of: a report of other documents does not list a family's
    untested claims."""
    runs = Runs(outcomes)
    sections = {o.source for o in outcomes}
    rows = evaluate(declared(experiments.families()), runs, probes)
    return [r for r in rows if r["verdict"] != "not tested" or r["section"] in sections]


def comparison_groups(items) -> List[list]:
    """Successful runs that declare the same ``experiment`` (e.g. ``wu_lin_ex1`` with
    variants ``darac`` and ``drrac``): shown side by side, in the order given."""
    groups: Dict[str, list] = {}
    for o in items:
        if o.status == "ok" and o.experiment:
            groups.setdefault(o.experiment, []).append(o)
    return [members for members in groups.values() if len(members) > 1]


def _ours(out_dir) -> Dict[str, dict]:
    try:
        return owned(out_dir)
    except ScenarioError:  # a foreign manifest: the commands refuse it before they run
        return {}


def read_summary(out_dir):
    """The ``summary.json`` the project wrote in ``out_dir``, or ``None``."""
    out_dir = Path(out_dir)
    path = out_dir / "summary.json"
    if not out_dir.is_dir() or "summary.json" not in _ours(out_dir) or path.is_symlink():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def earlier_runs(out_dir, outcomes) -> List[dict]:
    """The project's result folders in ``out_dir`` (by its manifest, :mod:`diagrams.files`)
    holding a ``metrics.json`` that none of ``outcomes`` describes: ``{"folder",
    "scenario", "status"}`` each, by name."""
    out_dir = Path(out_dir)
    described = {o.folder for o in outcomes if o.folder}
    found = []
    if not out_dir.is_dir():
        return found
    ours = {n for n, e in _ours(out_dir).items() if e.get("kind") == "result"}
    for entry in sorted(out_dir.iterdir()):
        record = entry / "metrics.json"
        if entry.name.startswith(".") or entry.name in described or entry.name not in ours \
                or entry.is_symlink() or not record.is_file():
            continue
        try:
            data = json.loads(record.read_text(encoding="utf-8"))
            scenario, status = str(data.get("scenario", "")), str(data.get("status", ""))
        except (OSError, ValueError, AttributeError):
            scenario, status = "", "unreadable metrics.json"
        found.append({"folder": entry.name, "scenario": scenario, "status": status})
    return found


def _folder_state(out_dir, o) -> str:
    """What the folder of a pending row holds: an earlier run's result, or nothing."""
    if o.folder and (Path(out_dir) / o.folder / "metrics.json").is_file():
        return "earlier run"
    return ""


def summary(outcomes, out_dir=None, interrupted: bool = False, probes=None,
            rows=None) -> dict:
    rows = claims(outcomes, probes) if rows is None else rows
    return {
        "scenarios": [dict(o.record(), source=o.source, figures=o.figures,
                           animation=o.animation, folder=o.folder or None,
                           scenario_file=o.scenario_file or None,
                           scenario_path=o.scenario_path or None,
                           ran_at=o.ran_at or None, kept=bool(o.kept),
                           **({"folder_holds": _folder_state(out_dir, o) or None}
                              if o.status == PENDING else {}))
                      for o in outcomes],
        "claims": rows,
        "failed": [o.scenario for o in outcomes if o.status not in ("ok", PENDING)],
        "task_not_achieved": [o.scenario for o in outcomes
                              if o.status == "ok" and o.task.startswith("not achieved")],
        "pending": [o.scenario for o in outcomes if o.status == PENDING],
        "interrupted": bool(interrupted),
        "earlier_runs": earlier_runs(out_dir, outcomes) if out_dir is not None else [],
        "claim_counts": {v: sum(r["verdict"] == v for r in rows) for v in VERDICTS},
        "claims_failing": [r["claim"] for r in rows if r["verdict"] == "does not hold"],
        "claims_fragile": [r["claim"] for r in rows if r["verdict"] == "fragile"],
        "claims_not_tested": [r["claim"] for r in rows if r["verdict"] == "not tested"],
        "falsifiers_not_flipped": [f"{r['key']}: {f['why']}" for r in rows
                                   for f in r["falsifiers"] if f["flipped"] is False],
    }


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return html.escape(str(value))


def _is_table(value) -> bool:
    """A metric that is a table: ``{row: {column: value}}`` (e.g. one row per strategy)."""
    return (isinstance(value, dict) and bool(value)
            and all(isinstance(row, dict) for row in value.values()))


def _table(name: str, rows: dict) -> str:
    columns = list(dict.fromkeys(c for row in rows.values() for c in row))
    out = [f"<table class='metrics-table'><caption>{html.escape(name)}</caption><tr><th></th>"
           + "".join(f"<th>{html.escape(c)}</th>" for c in columns) + "</tr>"]
    for label, row in rows.items():
        out.append(f"<tr><td>{html.escape(str(label))}</td>"
                   + "".join(f"<td>{_fmt(row.get(c, ''))}</td>" for c in columns) + "</tr>")
    out.append("</table>")
    return "".join(out)


_PLURAL = {"holds": "hold", "fragile": "fragile", "does not hold": "do not hold",
           "not tested": "not tested"}
_VERDICT_CLASS = {"holds": "ok", "fragile": "untested", "does not hold": "bad",
                  "not tested": "untested"}


def _falsifier_text(f: dict) -> str:
    edits = "; ".join(f"{a}: {', '.join(e)}" for a, e in f["edits"].items())
    result = {True: "flipped", False: "did not flip", None: f["verdict"]}[f["flipped"]]
    if f["flipped"] is not None:
        result += f" ({f['verdict']})"
    if f.get("status"):
        result += f"; {f['status']}"
    return f"{f['why']} [{edits}]: {result}"


def _claims_table(rows) -> str:
    out = ["<table class='claims'><tr><th>claim</th><th>where</th><th>what we measured</th>"
           "<th>condition (basis)</th><th>margin</th><th>verdict</th><th>falsifier</th></tr>"]
    for r in rows:
        verdict = r["verdict"]
        if r.get("fragile_because"):
            verdict += ": " + "; ".join(r["fragile_because"])
        conditions = "<br>".join(
            html.escape(f"{c['quantity']} {c['op']} {c['threshold']:g}"
                        + (f" {c['unit']}" if c["unit"] else "")
                        + f" ({c['basis_kind']}: {c['basis']})") for c in r["conditions"])
        tuning = "".join(f"<br>{html.escape(t['param'])}: holds over "
                         f"{html.escape(t['holds_over'] or 'not run')}" for t in r["tuning"])
        out.append(f"<tr><td>{html.escape(r['claim'])}</td>"
                   f"<td>{html.escape(r.get('source', ''))}</td>"
                   f"<td>{html.escape(r['measured'])}</td>"
                   f"<td>{conditions}</td>"
                   f"<td>{html.escape(r.get('margin', ''))}</td>"
                   f"<td class='{_VERDICT_CLASS[r['verdict']]}'>{html.escape(verdict)}"
                   f"{tuning}</td>"
                   f"<td>{'<br>'.join(html.escape(_falsifier_text(f)) for f in r['falsifiers'])}"
                   "</td></tr>")
    out.append("</table>")
    return "".join(out)


def render(outcomes, rows, earlier=(), interrupted: bool = False, figures=()) -> str:
    """The report page; ``figures``: ``(section, file name)`` of figures across runs,
    shown under their section's claims."""
    by_source: Dict[str, list] = {}
    for o in outcomes:
        by_source.setdefault(o.source or "unknown", []).append(o)
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        "<title>manipulator-diagrams: reproduction report</title>",
        "<style>body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;"
        "padding:0 1em;color:#222}table{border-collapse:collapse;margin:.5em 0}"
        "td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:left}"
        ".ok{color:#17702b}.untested{color:#8a6d00}.bad{color:#b00020;font-weight:bold}img{max-width:48%;"
        "margin:4px}h3{margin-top:1.5em}table.cmp td{border:none;padding:0}"
        "table.cmp img{max-width:100%}.cite{color:#555;font-size:13px}"
        "caption{text-align:left;font-weight:bold}</style></head><body>",
        "<h1>manipulator-diagrams: reproduction report</h1>",
        f"<p>{len(outcomes)} scenarios, "
        f"{sum(o.status == 'ok' for o in outcomes)} ok"
        + (f", {sum(o.status == PENDING for o in outcomes)} pending"
           + (" (interrupted)" if interrupted else " (running)")
           if any(o.status == PENDING for o in outcomes) else "")
        + f"; {len(rows)} claims: "
        + ", ".join(f"{sum(r['verdict'] == v for r in rows)} {_PLURAL[v]}" for v in VERDICTS
                    if v in ("holds", "does not hold") or any(r["verdict"] == v for r in rows))
        + ".</p>",
        "<p class='cite'>A claim is judged by its conditions (quantity, comparison, threshold "
        "and the threshold's basis); <i>fragile</i>: it holds, but by less than a tenth of a "
        "threshold, inside the numerical noise band, or not over the whole range of a value "
        "of ours it depends on. Each falsifier is a perturbation of the claim's runs that "
        "removes the physics the claim is about: the claim must then not hold.</p>",
    ]
    documents = experiments.sources()
    order = list(documents)  # the registry's order; unknown (failed) runs last
    for source, items in sorted(by_source.items(),
                                key=lambda kv: order.index(kv[0]) if kv[0] in order
                                else len(order)):
        document = documents.get(source)
        parts.append(f"<h2>{html.escape(document.title if document else source)}</h2>")
        if document is not None and document.citation:
            parts.append(f"<p class='cite'>{html.escape(document.citation)}</p>")
        source_rows = [r for r in rows if r.get("section") == source]
        if source_rows:
            parts.append(_claims_table(source_rows))
        for section, name in figures:
            if section == source:
                parts.append(f"<img src='{html.escape(name)}' alt='{html.escape(name)}'>")
        groups = comparison_groups(items)
        shown_in_comparison = set()
        for members in groups:
            common = [f for f in members[0].figures if all(f in m.figures for m in members)]
            if not common:
                continue
            names = " vs ".join(html.escape(m.scenario) for m in members)
            parts.append(f"<h3>side by side: {names}</h3><table class='cmp'><tr>"
                         + "".join(f"<th>{html.escape(m.scenario)}</th>" for m in members)
                         + "</tr>")
            for fig in common:
                parts.append("<tr>" + "".join(
                    f"<td><img src='{html.escape(m.scenario)}/{html.escape(fig)}' "
                    f"alt='{html.escape(m.scenario)}/{html.escape(fig)}'></td>"
                    for m in members) + "</tr>")
            parts.append("</table>")
            shown_in_comparison.update((m.scenario, f) for m in members for f in common)
        for o in items:
            cls = "ok" if o.status == "ok" else "bad"
            parts.append(f"<h3 id='{html.escape(o.scenario)}'>{html.escape(o.scenario)}</h3>")
            if o.description:
                parts.append(f"<p>{html.escape(o.description)}</p>")
            if o.status == PENDING:
                parts.append("<p>status: pending (not run yet; its folder, if any, holds an "
                             "earlier run's result)</p>")
                continue
            kept = (f" (kept: the result of an earlier run, written {html.escape(o.ran_at)})"
                    if o.kept else "")
            task = o.task or "not judged"
            task_cls = ("ok" if task == "achieved" else
                        "bad" if task.startswith("not achieved") else "untested")
            parts.append(f"<p>status: <span class='{cls}'>{html.escape(o.status)}</span>; "
                         f"task: <span class='{task_cls}'>{html.escape(task)}</span>; "
                         f"simulated {o.duration_s:.3g} s in {o.wall_time_s:.3g} s wall time"
                         f"{kept}</p>")
            if o.metrics:
                parts.append("<table><tr><th>metric</th><th>value</th></tr>")
                for k, v in o.metrics.items():
                    if not _is_table(v):
                        parts.append(f"<tr><td>{html.escape(k)}</td><td>{_fmt(v)}</td></tr>")
                parts.append("</table>")
                for k, v in o.metrics.items():
                    if _is_table(v):
                        parts.append(_table(k, v))
            if o.animation:
                href = html.escape(f"{o.scenario}/{o.animation}")
                parts.append(f"<p><a href='{href}'>3-D animation (Meshcat)</a></p>")
            for fig in o.figures:
                if (o.scenario, fig) in shown_in_comparison:
                    continue
                src = html.escape(f"{o.scenario}/{fig}")
                parts.append(f"<img src='{src}' alt='{src}'>")
    if earlier:
        parts.append("<h2>Results of earlier runs in this folder</h2><table><tr><th>folder"
                     "</th><th>status</th></tr>")
        for e in earlier:
            parts.append(f"<tr><td>{html.escape(e['folder'])}</td>"
                         f"<td>{html.escape(e['status'])}</td></tr>")
        parts.append("</table>")
    parts.append("</body></html>")
    return "\n".join(parts)


def summary_figures(outcomes) -> List[tuple]:
    """``(section, file name, Figure)`` of every family's figures across runs
    (``summary_figures(runs)``, optional in a family module), e.g. a measure against a
    parameter that varies over the runs of one experiment. File names are
    ``<section>.<name>.png``: the dot keeps them apart from any result folder."""
    runs = Runs(outcomes)
    out = []
    for module in experiments.families():
        if hasattr(module, "summary_figures"):
            for name, fig in module.summary_figures(runs).items():
                out.append((module.SOURCE.key, f"{module.SOURCE.key}.{name}.png", fig))
    return out


def write_report(out_dir: Path, outcomes, interrupted: bool = False, probes=None,
                 force: bool = False) -> None:
    """Write ``summary.json`` and ``index.html`` (atomically) for ``outcomes``, the rows of
    the report (a run's first: their runs are the ones the claims read; then the rows
    kept from earlier runs), and the project's result folders no row describes; and the
    families' figures across runs (:func:`summary_figures`), removing those the project
    wrote before and no longer draws. Only the project's files are replaced
    (:func:`diagrams.files.owning`): ``index.html`` or ``summary.json`` of someone else is
    a :class:`ScenarioError` (unless ``force``); a figure name holding someone else's file
    is left alone and the figure not written (``figures_not_written``)."""
    out_dir = Path(out_dir)
    rows = claims(outcomes, probes)
    data = summary(outcomes, out_dir, interrupted, rows=rows)
    drawn, not_written = [], []
    for section, name, fig in summary_figures(outcomes):
        try:
            write_owned(out_dir / name, lambda path: write_figure(path, fig), "figure", force)
            drawn.append((section, name))
        except ScenarioError as exc:
            not_written.append({"file": name, "why": exc.detail})
    current = {name for _, name in drawn}
    for name, entry in _ours(out_dir).items():
        if entry.get("kind") == "figure" and name not in current:
            remove_owned(out_dir, name)
    data["figures"] = sorted(current)
    data["figures_not_written"] = not_written
    write_owned(out_dir / "summary.json", lambda path: write_json(path, data), "report", force)
    page = render(outcomes, rows, data["earlier_runs"], interrupted, drawn)
    write_owned(out_dir / "index.html", lambda path: write_text(path, page), "report", force)
