"""The report of a ``reproduce`` run: ``summary.json`` and a self-contained ``index.html``.

One section per source document (the registered families' ``SOURCE``, with its
citation): each scenario's status, metrics and figures, the variants of one experiment side
by side, and the paper's claims as rows *claim / what we measured / holds?* (from each
experiment family's ``claims(runs)``, when it has one).

The report describes exactly the result folders of its output folder: each row names its
``folder`` (``null`` when it wrote none); a row still ``pending`` says whether its folder
holds an earlier run's result; the result folders that no row of this run owns are listed
as ``earlier_runs`` (from their own ``metrics.json``).
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Dict, List

from diagrams import experiments
from diagrams.experiments.common import Runs
from diagrams.files import write_figure, write_json, write_text

#: The status of a row of ``reproduce`` not run (yet).
PENDING = "pending"


def claims(outcomes) -> List[dict]:
    """Every family's claim rows for these outcomes.  A row *not tested* (its runs are
    missing or failed) is kept only in the sections this report has scenarios of: a report
    of other documents does not list a family's untested claims."""
    runs = Runs(outcomes)
    sections = {o.source for o in outcomes}
    rows = []
    for module in experiments.families():
        if hasattr(module, "claims"):
            rows.extend(r for r in module.claims(runs)
                        if r["holds"] is not None or r.get("section") in sections)
    return rows


def comparison_groups(items) -> List[list]:
    """Successful runs that declare the same ``experiment`` (e.g. ``wu_lin_ex1`` with
    variants ``darac`` and ``drrac``): shown side by side, in the order given."""
    groups: Dict[str, list] = {}
    for o in items:
        if o.status == "ok" and o.experiment:
            groups.setdefault(o.experiment, []).append(o)
    return [members for members in groups.values() if len(members) > 1]


def earlier_runs(out_dir, outcomes) -> List[dict]:
    """The result folders in ``out_dir`` (visible folders holding a ``metrics.json``)
    that none of ``outcomes`` owns: ``{"folder", "scenario", "status"}`` each, by name."""
    out_dir = Path(out_dir)
    owned = {o.folder for o in outcomes if o.folder}
    found = []
    if not out_dir.is_dir():
        return found
    for entry in sorted(out_dir.iterdir()):
        record = entry / "metrics.json"
        if entry.name.startswith(".") or entry.name in owned or not record.is_file():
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


def summary(outcomes, out_dir=None, interrupted: bool = False) -> dict:
    rows = claims(outcomes)
    return {
        "scenarios": [dict(o.record(), source=o.source, figures=o.figures,
                           animation=o.animation, folder=o.folder or None,
                           **({"folder_holds": _folder_state(out_dir, o) or None}
                              if o.status == PENDING else {}))
                      for o in outcomes],
        "claims": rows,
        "failed": [o.scenario for o in outcomes if o.status not in ("ok", PENDING)],
        "pending": [o.scenario for o in outcomes if o.status == PENDING],
        "interrupted": bool(interrupted),
        "earlier_runs": earlier_runs(out_dir, outcomes) if out_dir is not None else [],
        "claims_failing": [r["claim"] for r in rows if r["holds"] is False],
        "claims_not_tested": [r["claim"] for r in rows if r["holds"] is None],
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
        f"{sum(r['holds'] is True for r in rows)} hold, "
        f"{sum(r['holds'] is False for r in rows)} do not hold"
        + (f", {sum(r['holds'] is None for r in rows)} not tested"
           if any(r["holds"] is None for r in rows) else "") + ".</p>",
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
            parts.append("<table><tr><th>claim</th><th>where</th><th>what we measured</th>"
                         "<th>condition</th><th>margin</th><th>holds?</th></tr>")
            for r in source_rows:
                cls, verdict = {True: ("ok", "holds"), False: ("bad", "does not hold"),
                                None: ("untested", "not tested")}[r["holds"]]
                parts.append(f"<tr><td>{html.escape(r['claim'])}</td>"
                             f"<td>{html.escape(r.get('source', ''))}</td>"
                             f"<td>{html.escape(r['measured'])}</td>"
                             f"<td>{html.escape(r.get('condition', ''))}</td>"
                             f"<td>{html.escape(r.get('margin', ''))}</td>"
                             f"<td class='{cls}'>{verdict}</td></tr>")
            parts.append("</table>")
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
            parts.append(f"<p>status: <span class='{cls}'>{html.escape(o.status)}</span>; "
                         f"simulated {o.duration_s:.3g} s in {o.wall_time_s:.3g} s wall time</p>")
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


def write_report(out_dir: Path, outcomes, interrupted: bool = False) -> None:
    """Write ``summary.json`` and ``index.html`` (atomically) for ``outcomes``, the rows of
    this run, and the result folders of earlier runs in ``out_dir``; and the families'
    figures across runs (:func:`summary_figures`), removing those no longer produced."""
    out_dir = Path(out_dir)
    rows = claims(outcomes)
    data = summary(outcomes, out_dir, interrupted)
    figures = summary_figures(outcomes)
    for _, name, fig in figures:
        write_figure(out_dir / name, fig)
    keys = {m.SOURCE.key for m in experiments.families()}
    current = {name for _, name, _ in figures}
    for old in out_dir.glob("*.*.png"):
        if old.name.split(".")[0] in keys and old.name not in current:
            old.unlink()
    data["figures"] = sorted(current)
    write_json(out_dir / "summary.json", data)
    write_text(out_dir / "index.html", render(outcomes, rows, data["earlier_runs"],
                                              interrupted,
                                              [(section, name) for section, name, _ in figures]))
