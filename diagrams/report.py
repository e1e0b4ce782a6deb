"""The report of a ``reproduce`` run: ``summary.json`` and a self-contained ``index.html``.

One section per source document (the registered families' ``SOURCE``, with its
citation): each scenario's status, metrics and figures, the variants of one experiment side
by side, and the paper's claims as rows *claim / what we measured / holds?* (from each
experiment family's ``claims(runs)``, when it has one).
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Dict, List

from diagrams import experiments
from diagrams.experiments.common import Runs
from diagrams.files import write_json, write_text


def claims(outcomes) -> List[dict]:
    """Every family's claim rows for these outcomes."""
    runs = Runs(outcomes)
    rows = []
    for module in experiments.families():
        if hasattr(module, "claims"):
            rows.extend(module.claims(runs))
    return rows


def comparison_groups(items) -> List[list]:
    """Successful runs that declare the same ``experiment`` (e.g. ``wu_lin_ex1`` with
    variants ``darac`` and ``drrac``): shown side by side, in the order given."""
    groups: Dict[str, list] = {}
    for o in items:
        if o.status == "ok" and o.experiment:
            groups.setdefault(o.experiment, []).append(o)
    return [members for members in groups.values() if len(members) > 1]


def summary(outcomes) -> dict:
    rows = claims(outcomes)
    return {
        "scenarios": [dict(o.record(), source=o.source, figures=o.figures,
                           animation=o.animation) for o in outcomes],
        "claims": rows,
        "failed": [o.scenario for o in outcomes if o.status != "ok"],
        "claims_failing": [r["claim"] for r in rows if not r["holds"]],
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


def render(outcomes, rows) -> str:
    by_source: Dict[str, list] = {}
    for o in outcomes:
        by_source.setdefault(o.source or "unknown", []).append(o)
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        "<title>manipulator-diagrams: reproduction report</title>",
        "<style>body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;"
        "padding:0 1em;color:#222}table{border-collapse:collapse;margin:.5em 0}"
        "td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:left}"
        ".ok{color:#17702b}.bad{color:#b00020;font-weight:bold}img{max-width:48%;"
        "margin:4px}h3{margin-top:1.5em}table.cmp td{border:none;padding:0}"
        "table.cmp img{max-width:100%}.cite{color:#555;font-size:13px}"
        "caption{text-align:left;font-weight:bold}</style></head><body>",
        "<h1>manipulator-diagrams: reproduction report</h1>",
        f"<p>{len(outcomes)} scenarios, "
        f"{sum(o.status == 'ok' for o in outcomes)} ok; {len(rows)} claims checked, "
        f"{sum(bool(r['holds']) for r in rows)} hold.</p>",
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
                cls = "ok" if r["holds"] else "bad"
                parts.append(f"<tr><td>{html.escape(r['claim'])}</td>"
                             f"<td>{html.escape(r.get('source', ''))}</td>"
                             f"<td>{html.escape(r['measured'])}</td>"
                             f"<td>{html.escape(r.get('condition', ''))}</td>"
                             f"<td>{html.escape(r.get('margin', ''))}</td>"
                             f"<td class='{cls}'>{'holds' if r['holds'] else 'does not hold'}"
                             "</td></tr>")
            parts.append("</table>")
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
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(out_dir: Path, outcomes) -> None:
    out_dir = Path(out_dir)
    rows = claims(outcomes)
    write_json(out_dir / "summary.json", summary(outcomes))
    write_text(out_dir / "index.html", render(outcomes, rows))
