"""The report of a ``reproduce`` run: ``summary.json``, an index page and one page per document.

``index.html`` is the verdict summary: how many claims hold, are fragile, do not hold or
were not tested; the scenarios counted by status and by task; a table of the source
documents (the registered families' ``SOURCE``) with their counts (claims, and the
comparisons with the document's own numbers by verdict), each linking to its
page; the claims that do not hold or are fragile and the runs that failed or missed their
task, each linked to its row; and the result folders of earlier runs no row describes.

Each document has its own page, ``report.<section>.html`` (:func:`page_name`: its dots
keep it apart from any result folder, and its ``.html`` from the figures
``<section>.<name>.png``), which reads like a paper: a table of contents (anchored links
to the claims, the figures across runs, each comparison group and each scenario); the
claims as rows *claim / what we measured / condition and its basis / margin / verdict /
falsifier* (every family's declared ``CLAIMS``, judged by the one evaluator
:func:`diagrams.claims.evaluate`; the falsifiers' and tuning ranges' verdicts come from the
probes ``reproduce`` runs after the scenarios), under them a figure per claim judged over a
scanned value of ours (``tuning.<claim key>.png``, :func:`tuning_figures`), then, when the
family declares ``COMPARISONS``, the table *<document> vs ours*: each number the document
states beside ours, their ratio and the verdict (:func:`diagrams.claims.evaluate_comparisons`;
``fitted`` marked as no evidence); the document's figures across runs; the
runs of one experiment side by side (at most three figures a row, two for a wide figure,
or the family's small-multiples figure in their place when it declares one,
:func:`diagrams.experiments.small_multiples`); then each scenario's status, task, metrics
(each with its unit, :func:`diagrams.experiments.metric_unit`, or "—" where none is known:
``summary.json`` lists those under ``metrics_without_unit``) and figures. Every figure is a
``<figure>`` with its caption (:func:`diagrams.experiments.figure_caption`, else its file
name). Nothing is wider than a 1280 px window: tables scroll inside their own box and long
words wrap. Every ``src`` and ``href`` of every page names a file of the report folder.

The report describes exactly the result folders of its output folder: each row names its
``folder`` (``null`` when it wrote none); a row still ``pending`` says whether its folder
holds an earlier run's result; a row read back from the folder of an earlier run (one a
``reproduce --only`` did not repeat) is ``kept``, with the time it ran (``ran_at``); the
project's result folders that no row describes (their ``metrics.json`` unreadable) are
listed as ``earlier_runs``. Only what the project wrote is replaced or deleted
(:mod:`diagrams.files`; the pages are recorded as kind ``report``): a figure or page name
holding someone else's file is neither written nor linked (``figures_not_written``,
``pages_not_written``), and the figures and pages the project wrote before and no longer
draws are removed. ``summary.json`` lists the pages written (``pages``: ``{section: file}``),
the figures (``figures``: the families' figures across runs and the claims' scan figures),
the comparison rows (``comparisons``, counted by verdict in ``comparison_counts``) and the
families' tables across runs (``summary_tables``: ``{section: {name: record}}``,
:func:`summary_tables`), which each page prints under "Tables across runs" (before the
figures across runs), every cell escaped and its number written by
:func:`diagrams.tables.cell_text`.
"""

from __future__ import annotations

import hashlib
import html
import json
import math
import re
from pathlib import Path
from typing import Dict, List
from urllib.parse import quote

import jinja2
from markupsafe import Markup

from diagrams import experiments, plots
from diagrams.claims import (COMPARISON_VERDICTS, VERDICTS, Runs, declared,
                             declared_comparisons, evaluate, evaluate_comparisons)
from diagrams.errors import ScenarioError
from diagrams.execution import intended
from diagrams.files import (owned, refuse_foreign, remove_owned, write_figure, write_json,
                            write_owned, write_text)
from diagrams.tables import SummaryTable, cell_text

#: The status of a row of ``reproduce`` not run (yet).
PENDING = "pending"
#: The report's own files in its output folder (besides its pages, :func:`page_name`).
REPORT_FILES = ("index.html", "summary.json")
#: The section of the rows whose document is not known (a file that did not load).
UNKNOWN = "unknown"
#: The title of the index page (also how :mod:`diagrams.files` recognises it).
TITLE = "manipulator-diagrams: reproduction report"
_PAGE = re.compile(r"report\.[A-Za-z0-9_-]+\.html")


def page_name(section: str) -> str:
    """The file name of the page of document ``section``: ``report.<section>.html`` (a
    section key that is not letters, digits, ``_`` and ``-`` is spelled with ``_`` and a
    short hash of the key, so two keys never share a page)."""
    if re.fullmatch(r"[A-Za-z0-9_-]+", section or ""):
        return f"report.{section}.html"
    digest = hashlib.sha1((section or "").encode("utf-8")).hexdigest()[:8]
    return f"report.{re.sub(r'[^A-Za-z0-9_-]', '_', section or '')}_{digest}.html"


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


def document_comparisons(outcomes) -> List[dict]:
    """Every family's comparison rows for these outcomes, the document's numbers next to
    ours (:func:`diagrams.claims.evaluate_comparisons` of each family's ``COMPARISONS``);
    like :func:`claims`, a row *not tested* is kept only in the sections this report has
    scenarios of."""
    runs = Runs(outcomes)
    sections = {o.source for o in outcomes}
    rows = evaluate_comparisons(declared_comparisons(experiments.families()), runs)
    return [r for r in rows if r["verdict"] != "not tested" or r["section"] in sections]


def tuning_figure_name(key: str) -> str:
    """The file of the scan figure of claim ``key``: ``tuning.<key>.png`` (a character of
    the key that is not a letter, digit, ``_``, ``-`` or ``.`` spelled ``_``)."""
    return f"tuning.{re.sub(r'[^A-Za-z0-9_.-]', '_', key)}.png"


def _scans_drawn(row) -> list:
    """The scan tunings of claim ``row`` with at least one condition value at a point."""
    return [t for t in row.get("tuning", ()) if t.get("scan")
            and any(v is not None for p in t["points"] for v in p.get("values", ()))]


def tuning_figures(rows) -> List[tuple]:
    """``(section, file name, Figure)`` of each claim row with a scan that has values
    (:func:`tuning_figure_name`): one column per scanned value, one row of axes per
    condition, its value at each scan point against the scanned value. The threshold is a
    horizontal line, the shipped value a dotted vertical one, the shipped run's own value
    a star; filled dots: the claim holds at that point (or is fragile), open ones: it does
    not; a red ``x`` at the bottom of the axes: the probe's run failed or was unstable (no
    value). A log axis where every value (and the threshold) is positive and they span
    more than a decade."""
    out = []
    for row in rows:
        scans = _scans_drawn(row)
        if scans:
            out.append((row["section"], tuning_figure_name(row["key"]),
                        _tuning_figure(row, scans)))
    return out


def _decades(values) -> bool:
    return bool(values) and min(values) > 0 and max(values) / min(values) > 10


def _tuning_figure(row, scans):
    conditions = row["conditions"]
    fig, axes = plots.figure(len(conditions), len(scans), width=max(6.4, 4.2 * len(scans)),
                             height=max(3.0, 2.6 * len(conditions)))
    for col, t in enumerate(scans):
        xs = [float(p["value"]) for p in t["points"]]
        log_x = _decades(xs + [float(t["shipped"])])
        for i, c in enumerate(conditions):
            ax = axes[i, col]
            ys = [p["values"][i] if i < len(p["values"]) else None for p in t["points"]]
            good = [(x, y) for x, y, p in zip(xs, ys, t["points"])
                    if y is not None and p["verdict"] in ("holds", "fragile")]
            bad = [(x, y) for x, y, p in zip(xs, ys, t["points"])
                   if y is not None and p["verdict"] not in ("holds", "fragile")]
            failed = [x for x, y in zip(xs, ys) if y is None]
            known = [y for y in ys if y is not None]
            unit = f" ({c['unit']})" if c.get("unit") else ""
            ax.plot(xs, [math.nan if y is None else y for y in ys], "-", color="0.6",
                    lw=0.8)  # broken where a run failed
            if good:
                ax.plot(*zip(*good), "o", color="C0", label="claim holds")
            if bad:
                ax.plot(*zip(*bad), "o", mfc="white", color="C3", label="claim does not hold")
            shipped_value = c.get("value")
            if isinstance(shipped_value, float):
                ax.plot([float(t["shipped"])], [shipped_value], "*", color="k", ms=9,
                        label="shipped run")
                known = known + [shipped_value]
            ax.axhline(float(c["threshold"]), color="C2", ls="--", lw=1.0,
                       label=f"threshold {c['op']} {c['threshold']:g}")
            ax.axvline(float(t["shipped"]), color="k", ls=":", lw=1.0,
                       label=f"shipped {t['label']} = {t['shipped']:g}")
            if failed:
                ax.plot(failed, [0.03] * len(failed), "x", color="red", ms=8, mew=2,
                        transform=ax.get_xaxis_transform(), clip_on=False,
                        label="run failed/unstable")
            if _decades(known + [float(c["threshold"])]):
                ax.set_yscale("log")
            if log_x:
                ax.set_xscale("log")
            ax.set_xlabel(t["label"])
            ax.set_ylabel(f"{c['quantity']}{unit}", wrap=True)
            ax.legend(loc="best", fontsize=7)
        axes[0, col].set_title(f"{t['label']} scan: holds for {t['holds_range']}"
                               if t.get("holds_ranges") else f"{t['label']} scan")
    return fig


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


def _section(o) -> str:
    return o.source or UNKNOWN


def _is_table(value) -> bool:
    """A metric that is a table: ``{row: {column: value}}`` (e.g. one row per strategy)."""
    return (isinstance(value, dict) and bool(value)
            and all(isinstance(row, dict) for row in value.values()))


def _columns(rows: dict) -> List[str]:
    return list(dict.fromkeys(c for row in rows.values() for c in row))


def metric_names(o) -> List[str]:
    """The metric names of outcome ``o`` as the units know them: a scalar's name, and
    ``"<metric>.<column>"`` for each column of a table metric."""
    names = []
    for k, v in o.metrics.items():
        if _is_table(v):
            names.extend(f"{k}.{c}" for c in _columns(v))
        else:
            names.append(k)
    return names


def metrics_without_unit(outcomes) -> List[str]:
    """``"section: name"`` of every metric of ``outcomes`` whose unit is not known
    (:func:`diagrams.experiments.metric_unit` returns ``None``), sorted, each once."""
    return sorted({f"{_section(o)}: {name}" for o in outcomes for name in metric_names(o)
                   if experiments.metric_unit(o.source, name) is None})


def summary(outcomes, out_dir=None, interrupted: bool = False, probes=None,
            rows=None, comparisons=None, tables=None) -> dict:
    """The data of ``summary.json`` (module docstring); ``tables``: the families' tables
    across runs, ``(section, name, SummaryTable)`` (default: :func:`summary_tables` of
    ``outcomes``)."""
    rows = claims(outcomes, probes) if rows is None else rows
    comparisons = document_comparisons(outcomes) if comparisons is None else comparisons
    tables = summary_tables(outcomes) if tables is None else tables
    by_section: Dict[str, dict] = {}
    for section, name, table in tables:
        by_section.setdefault(section, {})[name] = table.record()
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
        "failed": [o.scenario for o in outcomes
                   if o.status not in ("ok", PENDING) and not intended(o)],
        "unstable_as_intended": [o.scenario for o in outcomes
                                 if o.status not in ("ok", PENDING) and intended(o)],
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
        "metrics_without_unit": metrics_without_unit(outcomes),
        "comparisons": comparisons,
        "comparison_counts": {v: sum(r["verdict"] == v for r in comparisons)
                              for v in COMPARISON_VERDICTS},
        "summary_tables": by_section,
    }


# ----------------------------------------------------------------------------- rendering
#
# The pages are laid out by the jinja2 templates of ``diagrams/templates`` (``index.html.j2``,
# ``document.html.j2`` and the shared ``macros.html.j2``); the functions below compute what
# they show (rows, counts, anchors, figure sizes) as plain text, and the templates escape
# every value they print.


def _escaped(value):
    """The environment's ``finalize``: every value a template prints, escaped as
    :func:`html.escape` does (``'`` as ``&#x27;``, ``"`` as ``&quot;``, the spelling of the
    pages before they were templates); a :class:`markupsafe.Markup` (a macro's output, or
    :func:`_wbr`'s) is already HTML and is kept."""
    if hasattr(value, "__html__"):
        return value
    return Markup(html.escape(str(value)))


def _wbr(text) -> Markup:
    """``text`` escaped, with a line-break opportunity (``<wbr>``) after each ``_`` and
    ``.``: safe HTML, as the escaping came first."""
    return Markup(re.sub(r"([_.])", r"\1<wbr>", html.escape(str(text))))


#: The templates of the pages, in the package (``diagrams/templates``, shipped as package
#: data); undefined names are errors, and every printed value is escaped (:func:`_escaped`).
TEMPLATE_ENVIRONMENT = jinja2.Environment(
    loader=jinja2.PackageLoader("diagrams", "templates"), autoescape=True,
    undefined=jinja2.StrictUndefined, keep_trailing_newline=True, trim_blocks=True,
    lstrip_blocks=True, finalize=_escaped)
TEMPLATE_ENVIRONMENT.filters["wbr"] = _wbr


def render_template(template: str, **context) -> str:
    """The page ``template`` (a name in ``diagrams/templates``) of
    :data:`TEMPLATE_ENVIRONMENT` rendered with ``context`` (a missing variable raises
    ``jinja2.UndefinedError``); every page of the report is written through this."""
    return str(TEMPLATE_ENVIRONMENT.get_template(template).render(**context))


def _fmt(value) -> str:
    """``value`` as the text of a cell (a float to four digits, a list as ``[a, b]``)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def _cell(value, number_class: str = "num") -> dict:
    """A table cell of ``value``: a number on one line (class ``number_class``), anything
    else (a list, a label) wrapping."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return {"cls": number_class if number else "", "text": _fmt(value)}


def _url(*parts) -> str:
    """A relative URL of a file of the report folder (each path part percent-encoded)."""
    return "/".join(quote(str(p), safe="") for p in parts)


def _unit(section: str, name: str) -> str:
    unit = experiments.metric_unit(section, name)
    return "—" if unit is None else unit


class _Ids:
    """Unique, valid HTML ids for the anchors of one page."""

    def __init__(self):
        self.used = set()

    def __call__(self, prefix: str, name: str) -> str:
        base = f"{prefix}-{re.sub(r'[^A-Za-z0-9_.-]', '-', str(name)) or 'x'}"
        anchor, n = base, 1
        while anchor in self.used:
            n += 1
            anchor = f"{base}-{n}"
        self.used.add(anchor)
        return anchor


_STYLE = (
    "*{box-sizing:border-box}"
    "body{font-family:system-ui,sans-serif;max-width:1200px;margin:1.5em auto;padding:0 16px;"
    "color:#222;line-height:1.4;overflow-wrap:anywhere}"
    "h1,h2,h3{line-height:1.25}h2{margin-top:1.6em;border-bottom:1px solid #ddd}"
    "h3{margin-top:1.5em}"
    "table{border-collapse:collapse;margin:.5em 0}"
    "td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:left;"
    "vertical-align:top}th{overflow-wrap:normal}"
    ".wide{overflow-x:auto;max-width:100%;margin:.5em 0}.wide>table{margin:0}"
    "table.claims{width:100%}table.claims td:nth-child(1){min-width:14em}"
    "table.metrics td,table.metrics th{overflow-wrap:normal}"
    "td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}"
    "td.value{font-variant-numeric:tabular-nums;white-space:nowrap}"
    ".pair{display:flex;flex-wrap:wrap;gap:0 16px;align-items:flex-start}"
    ".pair>.wide{flex:1 1 480px;margin:.5em 0}.pair table{width:100%}"
    "caption{text-align:left;font-weight:bold;padding:2px 0}"
    ".grid{display:grid;gap:14px;margin:.6em 0;align-items:start}"
    ".cols-1{grid-template-columns:minmax(0,1fr)}"
    ".cols-2{grid-template-columns:repeat(2,minmax(0,1fr))}"
    ".cols-3{grid-template-columns:repeat(3,minmax(0,1fr))}"
    ".grid>figure.span{grid-column:1/-1}"
    "figure{margin:0}figure img{display:block;max-width:100%;height:auto;"
    "border:1px solid #eee}"
    "figure.group{margin:.8em 0 1.4em}figure.group>figcaption{margin-top:2px}"
    "figcaption{font-size:13px;color:#444;margin-top:4px}"
    "nav.toc{background:#f7f7f7;border:1px solid #ddd;padding:.4em 1.2em;margin:1em 0}"
    "nav.toc ul{margin:.2em 0;padding-left:1.2em}nav.toc ul.runs{columns:3 16em}"
    "nav.docs{font-size:14px;margin-bottom:1em}"
    ".ok{color:#17702b}.untested{color:#8a6d00}.bad{color:#b00020;font-weight:bold}"
    ".cite{color:#555;font-size:13px}.unit{color:#555;font-weight:normal}"
    "table.comparisons{width:100%}.fitted{color:#555;font-style:italic}"
)

_PLURAL = {"holds": "hold", "fragile": "fragile", "does not hold": "do not hold",
           "not tested": "not tested"}
_VERDICT_CLASS = {"holds": "ok", "fragile": "untested", "does not hold": "bad",
                  "not tested": "untested"}
_COMPARISON_CLASS = {"reproduced": "ok", "not reproduced": "bad", "fitted": "fitted",
                     "not tested": "untested"}
_RELATION_SIGN = {"=": "", ">=": "> ", "<=": "< "}


def _kind(text: str) -> str:
    """The kind of a status or task: the words before its first ``:``."""
    return (text or "").split(":", 1)[0].strip() or "not run"


def _counts(values) -> Dict[str, int]:
    out: Dict[str, int] = {}
    for v in values:
        out[v] = out.get(v, 0) + 1
    return out


def _count_text(counts: Dict[str, int]) -> str:
    return ", ".join(f"{n} {k}" for k, n in counts.items()) or "none"


def _unstable_text(outcomes) -> str:
    """``", 2 unstable as intended"`` for the runs that diverged as their scenarios say
    (``stable_expected: false``), else ``""``."""
    n = sum(o.status != "ok" and intended(o) for o in outcomes)
    return f", {n} unstable as intended" if n else ""


def _verdict_text(rows) -> str:
    return ", ".join(f"{sum(r['verdict'] == v for r in rows)} {_PLURAL[v]}" for v in VERDICTS)


def _comparison_text(rows) -> str:
    """``"3 reproduced, 2 not reproduced, 1 fitted"``: the comparison verdicts that occur."""
    return ", ".join(f"{n} {v}" for v in COMPARISON_VERDICTS
                     for n in [sum(r["verdict"] == v for r in rows)] if n)


def _pending_text(items, interrupted: bool) -> str:
    pending = sum(o.status == PENDING for o in items)
    if not pending:
        return ""
    return f", {pending} pending" + (" (interrupted)" if interrupted else " (running)")


def _task_of(o) -> str:
    if o.status == PENDING:
        return ""
    return o.task or "not judged"


def _falsifier_text(f: dict) -> str:
    edits = "; ".join(f"{a}: {', '.join(e)}" for a, e in f["edits"].items())
    result = {True: "flipped", False: "did not flip", None: f["verdict"]}[f["flipped"]]
    if f["flipped"] is not None:
        result += f" ({f['verdict']})"
    if f.get("status"):
        result += f"; {f['status']}"
    return f"{f['why']} [{edits}]: {result}"


def _claims_table(rows, anchors: Dict[str, str]) -> List[dict]:
    """The rows of the claims table (``macros.html.j2``, ``claims_table``): each claim,
    where it is stated, what we measured, its conditions with their basis, its margin, its
    verdict (with why it is fragile and where over its tunings it holds) and its
    falsifiers."""
    out = []
    for r in rows:
        verdict = r["verdict"]
        if r.get("fragile_because"):
            verdict += ": " + "; ".join(r["fragile_because"])
        out.append({
            "anchor": anchors[r["key"]], "claim": r["claim"], "source": r.get("source", ""),
            "measured": r["measured"], "margin": r.get("margin", ""),
            "conditions": [f"{c['quantity']} {c['op']} {c['threshold']:g}"
                           + (f" {c['unit']}" if c["unit"] else "")
                           + f" ({c['basis_kind']}: {c['basis']})" for c in r["conditions"]],
            "cls": _VERDICT_CLASS[r["verdict"]], "verdict": verdict,
            "tuning": [{"param": t["param"], "text": tuning_text(t)} for t in r["tuning"]],
            "falsifiers": [_falsifier_text(f) for f in r["falsifiers"]]})
    return out


def tuning_text(t: dict) -> str:
    """What a claim's row says of one tuning: where over its points the claim holds."""
    if not t.get("scan"):
        return f"holds over {t['holds_over'] or 'not run'}"
    shipped = f" (shipped {t['label']} = {_fmt(t['shipped'])})"
    if not t["points"]:
        return f"scan not run{shipped}"
    if t["holds_ranges"]:
        return f"holds for {t['holds_range']}{shipped}"
    return f"holds at {t['holds_range']}{shipped}"


def _document_value(r: dict) -> str:
    unit = f" {r['unit']}" if r.get("unit") else ""
    return f"{_RELATION_SIGN.get(r['relation'], '')}{r['document']:.4g}{unit}"


def _comparisons_table(rows, anchors: Dict[str, str]) -> List[dict]:
    """The document's numbers next to ours: one row per comparison (``macros.html.j2``,
    ``comparisons_table``)."""
    out = []
    for r in rows:
        unit = f" {r['unit']}" if r.get("unit") else ""
        ours = (f"{r['ours']:.4g}{unit}" if isinstance(r["ours"], float)
                else str(r["ours"]) if r["ours"] is not None else r["measured"])
        ratio = f"{r['ratio']:.3g}" if r["ratio"] is not None else "—"
        verdict = r["verdict"]
        if verdict == "fitted":
            verdict = "fitted: not evidence (the document's number set a value of ours)"
        elif verdict in ("reproduced", "not reproduced"):
            verdict += (f" (within ×{r['factor']:g})" if r["relation"] == "=" else
                        f" ({'lower' if r['relation'] == '>=' else 'upper'} bound, "
                        f"×{r['factor']:g} tolerance)")
        out.append({"anchor": anchors[r["key"]], "source": r["source"],
                    "quantity": r["quantity"], "document": _document_value(r), "ours": ours,
                    "ratio": ratio, "cls": _COMPARISON_CLASS[r["verdict"]],
                    "verdict": verdict, "note": r.get("note", "")})
    return out


def _tuning_caption(row) -> str:
    scans = [t for t in row["tuning"] if t.get("scan")]
    ranges = "; ".join(tuning_text(t) for t in scans)
    return (f"{row['claim']} ({row['key']}): each condition's value over the scan of "
            + ", ".join(t["label"] for t in scans)
            + "; dashed: its threshold; dotted: the shipped value, star: the shipped run; "
              "filled dots: the claim holds there, open: it does not; red x: the run "
              f"failed or was unstable. {ranges}.")


def _metrics_tables(section: str, metrics: dict) -> dict:
    """The scalar metrics as rows *metric / value / unit* (``halves``: a long list in two
    tables side by side, one below the other in a narrow window), then each table metric
    (``tables``: one row per label, each column headed with its unit), each in a box of
    its own that scrolls (``macros.html.j2``, ``metrics_tables``)."""
    scalars = [{"name": k, "cell": _cell(v, "value"), "unit": _unit(section, k)}
               for k, v in metrics.items() if not _is_table(v)]
    half = (len(scalars) + 1) // 2
    halves = [] if not scalars else [scalars] if len(scalars) <= 10 else [scalars[:half],
                                                                         scalars[half:]]
    tables = []
    for k, rows in metrics.items():
        if not _is_table(rows):
            continue
        columns = _columns(rows)
        tables.append({"name": k,
                       "columns": [{"name": c, "unit": _unit(section, f"{k}.{c}")}
                                   for c in columns],
                       "rows": [{"label": label, "cells": [_cell(row.get(c, ""))
                                                           for c in columns]}
                                for label, row in rows.items()]})
    return {"halves": halves, "tables": tables}


def _summary_table(table: SummaryTable, anchor: str) -> dict:
    """One table across runs: its caption, a heading per column with its unit, one row per
    run (numbers right-aligned, :func:`diagrams.tables.cell_text`), its note below
    (``macros.html.j2``, ``summary_table``)."""
    rows = []
    for row in table.rows:
        cells = []
        for c, v in zip(table.columns, row):
            number = isinstance(v, (int, float)) and not isinstance(v, bool)
            cells.append({"cls": "num" if number else "", "text": cell_text(v, c.digits)})
        rows.append(cells)
    return {"anchor": anchor, "caption": table.caption, "note": table.note or "",
            "columns": [{"name": c.name, "unit": c.unit or ""} for c in table.columns],
            "rows": rows}


#: A figure at least this wide (px, as drawn) takes a whole row of a grid of single
#: runs' figures; in a comparison, a row holds two of them (one above twice as wide).
WIDE_FIGURE_PX = 800


def _png_size(path: Path):
    """``(width, height)`` in pixels of the PNG file ``path`` (its header), or ``None``."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError:
        return None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _width(sizes, *parts) -> int:
    size = (sizes or {}).get("/".join(parts))
    return size[0] if size else 0


def _figure(src: str, label: str, caption: str, variant: str = "", span: bool = False) -> dict:
    """One figure: the image (a link to itself at full size) and its caption (with the
    run's ``variant`` in a comparison); ``span``: it takes a whole row of its grid
    (``macros.html.j2``, ``figure``)."""
    return {"src": src, "label": label, "caption": caption or "", "variant": variant or "",
            "span": bool(span)}


def _grid(cells: List[dict], columns: int = 3) -> dict:
    """``cells`` (:func:`_figure`) in rows of at most ``columns`` (three at most)."""
    return {"columns": max(1, min(columns, 3, len(cells))), "figures": cells}


def _stem(figure_file: str) -> str:
    return figure_file[:-4] if figure_file.endswith(".png") else figure_file


def _summary_stem(section: str, name: str) -> str:
    """``name`` of a figure across runs ``<section>.<name>.png``."""
    return _stem(name)[len(section) + 1:] if name.startswith(section + ".") else _stem(name)


def _short(title: str) -> str:
    short = title.split(":", 1)[0]
    return short.split(", ", 1)[0] if len(short) > 40 else short


def _documents(outcomes, rows) -> List[str]:
    """The sections of this report, in the registry's order, unknown ones last."""
    order = list(experiments.sources())
    present = list(dict.fromkeys([*(_section(o) for o in outcomes),
                                  *(r.get("section") for r in rows if r.get("section"))]))
    return sorted(present, key=lambda s: order.index(s) if s in order else len(order))


def _title(section: str) -> str:
    document = experiments.sources().get(section)
    if document is not None:
        return document.title
    return "Runs of no known document" if section == UNKNOWN else section


def _docs_nav(pages: Dict[str, str], current: str = "") -> List[dict]:
    """The links of a document page's navigation: the index, then every document's page
    (the current one in bold, not a link)."""
    links = [{"label": "report index", "href": "index.html", "current": False}]
    for section, name in pages.items():
        links.append({"label": _short(_title(section)), "href": _url(name),
                      "current": section == current})
    return links


def _toc(anchor: str, title: str, note: str = "", children=(), children_class: str = ""):
    return {"anchor": anchor, "title": title, "note": note, "children": list(children),
            "children_class": children_class}


def render_document(section: str, items, rows, figures=(), pages=None,
                    interrupted: bool = False, sizes=None, comparisons=(),
                    tables=()) -> str:
    """The page of document ``section``: its runs ``items``, its claim ``rows`` and its
    figures across runs ``figures`` (``(section, file name)``; others' are ignored; the
    scan figures of its claims, :func:`tuning_figure_name`, are shown under the claims);
    ``pages``: ``{section: page file}`` of the pages written (the links between them);
    ``sizes``: ``{figure path: (width, height)}`` in pixels (a wide figure takes a whole
    row, :data:`WIDE_FIGURE_PX`); ``comparisons``: its rows of the document's numbers next
    to ours (:func:`document_comparisons`), a table after the claims; ``tables``:
    ``(section, name, SummaryTable)`` of the tables across runs (others' are ignored),
    under "Tables across runs" before the figures across runs. Laid out by the template
    ``document.html.j2``."""
    pages = dict(pages or {})
    ids = _Ids()
    document = experiments.sources().get(section)
    title = _title(section)
    ok = sum(o.status == "ok" for o in items)
    intro = (f"{len(items)} scenarios, {ok} ok" + _unstable_text(items)
             + _pending_text(items, interrupted)
             + (f"; {len(rows)} claims: {_verdict_text(rows)}" if rows else "")
             + (f"; {len(comparisons)} comparisons with the document: "
                f"{_comparison_text(comparisons)}" if comparisons else "") + ".")
    toc: List[dict] = []
    drawn = {name for s, name in figures if s == section}
    scan_figures = {}
    claims_part = None
    if rows:
        anchor = ids("sec", "claims")
        keys = [r["key"] for r in rows]
        claim_ids = dict(zip(keys, _anchors("claim", keys)))
        toc.append(_toc(anchor, "Claims", _verdict_text(rows)))
        claims_part = {"anchor": anchor, "rows": _claims_table(rows, claim_ids), "scans": None}
        scan_figures = {tuning_figure_name(r["key"]): r for r in rows
                        if tuning_figure_name(r["key"]) in drawn}
        if scan_figures:
            anchor = ids("sec", "tuning")
            toc.append(_toc(anchor, "Claims over a scanned value of ours",
                            f"{len(scan_figures)} figure{'s' if len(scan_figures) > 1 else ''}"))
            claims_part["scans"] = {"anchor": anchor, "grid": _grid(
                [_figure(_url(n), n, _tuning_caption(r),
                         span=_width(sizes, n) >= WIDE_FIGURE_PX)
                 for n, r in scan_figures.items()], 2)}
    comparisons_part = None
    if comparisons:
        anchor = ids("sec", "vs-ours")
        keys = [r["key"] for r in comparisons]
        heading = f"{_short(title)} vs ours"
        toc.append(_toc(anchor, heading, _comparison_text(comparisons)))
        comparisons_part = {"anchor": anchor, "heading": heading, "rows": _comparisons_table(
            comparisons, dict(zip(keys, _anchors("vs", keys))))}
    run_ids = {id(o): a for o, a in zip(items, _anchors("run", [o.scenario for o in items]))}
    groups = comparison_groups(items)
    multiples = experiments.small_multiples(section)
    in_groups = {}
    for members in groups:
        name = multiples.get(members[0].experiment)
        file = f"{section}.{name}.png" if name else ""
        if file in drawn:
            in_groups[members[0].experiment] = file
    mine = [(name, table) for s, name, table in tables if s == section]
    tables_part = None
    if mine:
        anchor = ids("sec", "tables")
        table_ids = _anchors("table", [name for name, _ in mine])
        toc.append(_toc(anchor, "Tables across runs", children=[
            _toc(a, t.caption) for a, (_, t) in zip(table_ids, mine)]))
        tables_part = {"anchor": anchor,
                       "tables": [_summary_table(t, a) for a, (_, t) in zip(table_ids, mine)]}
    across = [name for s, name in figures if s == section and name not in in_groups.values()
              and name not in scan_figures]
    across_part = None
    if across:
        anchor = ids("sec", "figures")
        toc.append(_toc(anchor, "Figures across runs"))
        across_part = {"anchor": anchor, "grid": _grid(
            [_figure(_url(n), n, experiments.figure_caption(section, _summary_stem(section, n)),
                     span=_width(sizes, n) >= WIDE_FIGURE_PX) for n in across], 2)}
    shown_in_comparison = set()
    group_toc, group_parts = [], []
    cmp_ids = {id(g): a
               for g, a in zip(groups, _anchors("cmp", [g[0].experiment for g in groups]))}
    side_by_side = ids("sec", "comparisons")
    for members in groups:
        experiment = members[0].experiment
        anchor = cmp_ids[id(members)]
        group_toc.append(_toc(anchor, experiment, f"{len(members)} runs"))
        part = {"anchor": anchor, "experiment": experiment, "multiples": None, "figures": [],
                "runs": [{"anchor": run_ids[id(m)], "scenario": m.scenario} for m in members]}
        group_parts.append(part)
        if experiment in in_groups:
            file = in_groups[experiment]
            part["multiples"] = _grid([_figure(_url(file), file, experiments.figure_caption(
                section, _summary_stem(section, file)))], 1)
            continue
        common = [f for f in members[0].figures
                  if all(f in m.figures and m.folder for m in members)]
        for fig in common:
            cells = [_figure(_url(m.folder, fig), m.scenario, "", m.variant) for m in members]
            width = max(_width(sizes, m.folder, fig) for m in members)
            columns = 1 if width >= 2 * WIDE_FIGURE_PX else 2 if width >= WIDE_FIGURE_PX else 3
            part["figures"].append({"grid": _grid(cells, columns), "file": fig,
                                    "caption": experiments.figure_caption(section, _stem(fig))
                                    or ""})
        shown_in_comparison.update((id(m), f) for m in members for f in common)
    if group_toc:
        toc.append(_toc(side_by_side, "Runs side by side", children=group_toc))
    scenarios_part = None
    if items:
        scenarios_part = {"anchor": ids("sec", "scenarios")}
        toc.append(_toc(scenarios_part["anchor"], "Scenarios", children=[
            _toc(run_ids[id(o)], o.scenario) for o in items], children_class="runs"))
    return render_template(
        "document.html.j2", style=_STYLE, head_title=f"{title}: {TITLE}",
        nav=_docs_nav(pages, section), title=title,
        citation=document.citation if document is not None and document.citation else "",
        intro=intro, toc=toc, claims=claims_part, comparisons=comparisons_part,
        tables=tables_part, across=across_part, side_by_side=side_by_side,
        groups=group_parts, scenarios=scenarios_part,
        runs=[_scenario(section, o, run_ids[id(o)], shown_in_comparison, sizes)
              for o in items])


def _scenario(section: str, o, anchor: str, shown_in_comparison, sizes=None) -> dict:
    """What the page shows of run ``o``: its name and description, then (unless it is
    pending) its status, task, times, metrics (:func:`_metrics_tables`), animation and the
    figures not already shown side by side with other runs."""
    out = {"anchor": anchor, "scenario": o.scenario, "description": o.description or "",
           "pending": o.status == PENDING}
    if out["pending"]:
        return out
    task = o.task or "not judged"
    figures = [f for f in o.figures if (id(o), f) not in shown_in_comparison] \
        if o.folder else []
    out.update(
        cls="ok" if o.status == "ok" else "bad", status=o.status, task=task,
        task_cls=("ok" if task == "achieved" else
                  "bad" if task.startswith("not achieved") else "untested"),
        duration=f"{o.duration_s:.3g}", wall_time=f"{o.wall_time_s:.3g}",
        kept=bool(o.kept), ran_at=o.ran_at or "",
        metrics=_metrics_tables(o.source, o.metrics) if o.metrics else None,
        animation=_url(o.folder, o.animation) if o.animation and o.folder else "",
        figures=_grid([_figure(_url(o.folder, f), f,
                               experiments.figure_caption(section, _stem(f)),
                               span=_width(sizes, o.folder, f) >= WIDE_FIGURE_PX)
                       for f in figures], 2) if figures else None)
    return out


def render_index(outcomes, rows, earlier=(), interrupted: bool = False, pages=None,
                 not_written=(), comparisons=()) -> str:
    """The index page: the verdicts, the scenarios by status and by task, the claims
    that do not hold or are fragile, the documents (``pages``: ``{section: page file}``
    written; ``not_written``: ``{"file", "why"}`` of those not) with their claims' and
    ``comparisons``' counts, and the earlier runs. Laid out by the template
    ``index.html.j2``."""
    pages = dict(pages or {})
    ids = _Ids()
    sections = _documents(outcomes, [*rows, *comparisons])
    intro = (f"{len(outcomes)} scenarios of {len(sections)} documents, "
             f"{sum(o.status == 'ok' for o in outcomes)} ok" + _unstable_text(outcomes)
             + _pending_text(outcomes, interrupted)
             + f"; {len(rows)} claims: {_verdict_text(rows)}"
             + (f"; {len(comparisons)} comparisons with the documents: "
                f"{_comparison_text(comparisons)}" if comparisons else "") + ".")
    attention = [r for r in rows if r["verdict"] in ("does not hold", "fragile")]
    problems = [o for o in outcomes if o.status not in ("ok", PENDING)
                or o.task.startswith("not achieved")]
    titles = {"verdicts": "Verdicts", "scenarios": "Scenarios by status and task",
              "documents": "Documents", "attention": "Claims that do not hold or are fragile",
              "problems": "Runs that failed or missed their task",
              "earlier": "Results of earlier runs in this folder"}
    present = {"attention": bool(attention), "problems": bool(problems),
               "earlier": bool(earlier)}
    anchors, toc = {}, []
    for key, title in titles.items():
        if present.get(key, True):
            anchors[key] = ids("sec", key)
            toc.append(_toc(anchors[key], title))
    status = _counts(_kind(o.status) for o in outcomes)
    task = _counts(_kind(_task_of(o)) for o in outcomes)
    documents = []
    for key in sections:
        items = [o for o in outcomes if _section(o) == key]
        doc_rows = [r for r in rows if r.get("section") == key]
        doc_comparisons = [r for r in comparisons if r.get("section") == key]
        document = experiments.sources().get(key)
        documents.append({
            "title": _title(key), "href": _url(pages[key]) if key in pages else "",
            "citation": document.citation if document is not None and document.citation
            else "", "scenarios": len(items),
            "status": _count_text(_counts(_kind(o.status) for o in items)),
            "task": _count_text(_counts(_kind(_task_of(o)) for o in items)),
            "claims": _verdict_text(doc_rows) if doc_rows else "none",
            "comparisons": _comparison_text(doc_comparisons) if doc_comparisons else ""})
    return render_template(
        "index.html.j2", style=_STYLE, title=TITLE, intro=intro, toc=toc, anchors=anchors,
        verdicts=[{"verdict": v, "cls": _VERDICT_CLASS[v],
                   "count": sum(r["verdict"] == v for r in rows)} for v in VERDICTS],
        status={"name": "status", "kinds": list(status), "numbers": list(status.values())},
        task={"name": "task", "kinds": list(task), "numbers": list(task.values())},
        documents=documents,
        not_written=[{"file": f["file"], "why": f["why"]} for f in not_written],
        attention=[{"cls": _VERDICT_CLASS[r["verdict"]], "verdict": r["verdict"],
                    "claim": r["claim"],
                    "href": (f"{_url(pages[r.get('section', '')])}#{_claim_anchor(rows, r)}"
                             if r.get("section", "") in pages else ""),
                    "document": _short(_title(r.get("section", "")))} for r in attention],
        problems=[{"scenario": o.scenario, "status": o.status,
                   "task": o.task or "not judged",
                   "href": (f"{_url(pages[_section(o)])}#"
                            f"{_run_anchor(outcomes, _section(o), o)}"
                            if _section(o) in pages else "")} for o in problems],
        earlier=[{"folder": e["folder"], "status": e["status"]} for e in earlier])


def _anchors(prefix: str, names) -> List[str]:
    """The ids of anchors ``prefix-<name>`` for ``names``, in order, each unique (the same
    on the document page and in the index's links to it)."""
    ids = _Ids()
    return [ids(prefix, n) for n in names]


def _claim_anchor(rows, row) -> str:
    same = [r for r in rows if r.get("section") == row.get("section")]
    return _anchors("claim", [r["key"] for r in same])[next(
        i for i, r in enumerate(same) if r is row)]


def _run_anchor(outcomes, section: str, outcome) -> str:
    items = [o for o in outcomes if _section(o) == section]
    return _anchors("run", [o.scenario for o in items])[next(
        i for i, o in enumerate(items) if o is outcome)]


def render_pages(outcomes, rows, earlier=(), interrupted: bool = False, figures=(),
                 pages=None, not_written=(), sizes=None, comparisons=None,
                 tables=None) -> Dict[str, str]:
    """Every page of the report, ``{file name: HTML}``: ``index.html``
    (:func:`render_index`) and one page per document (:func:`render_document`, named by
    :func:`page_name`); ``pages``: ``{section: file}`` of the pages to render (default:
    every document's), ``figures``: ``(section, file name)`` of the figures across runs
    and the claims' scan figures, ``sizes``: ``{figure path: (width, height)}``
    (:func:`render_document`), ``comparisons``: the comparison rows (default: those of
    :func:`document_comparisons` on ``outcomes``), ``tables``: the tables across runs
    (default: :func:`summary_tables` of ``outcomes``)."""
    if comparisons is None:
        comparisons = document_comparisons(outcomes)
    if tables is None:
        tables = summary_tables(outcomes)
    if pages is None:
        pages = {s: page_name(s) for s in _documents(outcomes, [*rows, *comparisons])}
    out = {}
    for section, name in pages.items():
        out[name] = render_document(section, [o for o in outcomes if _section(o) == section],
                                    [r for r in rows if r.get("section") == section],
                                    figures, pages, interrupted, sizes,
                                    [r for r in comparisons if r.get("section") == section],
                                    tables)
    out["index.html"] = render_index(outcomes, rows, earlier, interrupted, pages, not_written,
                                     comparisons)
    return out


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


def summary_tables(outcomes) -> List[tuple]:
    """``(section, name, SummaryTable)`` of every family's tables across runs
    (``summary_tables(runs) -> {name: SummaryTable}``, optional in a family module,
    :mod:`diagrams.tables`), in the registry's order; a value that is not a
    :class:`~diagrams.tables.SummaryTable` is a :class:`TypeError` naming the family."""
    runs = Runs(outcomes)
    out = []
    for module in experiments.families():
        if hasattr(module, "summary_tables"):
            for name, table in module.summary_tables(runs).items():
                if not isinstance(table, SummaryTable):
                    raise TypeError(f"{module.__name__}.summary_tables: {name!r} is a "
                                    f"{type(table).__name__}, expected a SummaryTable")
                out.append((module.SOURCE.key, str(name), table))
    return out


def _writable(out_dir: Path, name: str, force: bool) -> str:
    """Why the project may not write ``out_dir/name`` (``""``: it may)."""
    try:
        refuse_foreign(out_dir, [name], force)
    except ScenarioError as exc:
        return exc.detail
    return ""


def write_report(out_dir: Path, outcomes, interrupted: bool = False, probes=None,
                 force: bool = False, figures: bool = True) -> None:
    """Write the report (atomically) for ``outcomes``, the rows of the report (a run's
    first: their runs are the ones the claims read; then the rows kept from earlier runs),
    and the project's result folders no row describes: the families' figures across runs
    (:func:`summary_figures`) and the claims' scan figures (:func:`tuning_figures`), the
    document pages (:func:`page_name`, with the families' tables across runs,
    :func:`summary_tables`), ``summary.json``
    and ``index.html``, removing the figures and pages the project wrote before and no
    longer draws. Only the project's files are replaced (:func:`diagrams.files.owning`):
    ``index.html`` or ``summary.json`` of someone else is a :class:`ScenarioError`
    (unless ``force``); a figure or page name holding someone else's file is left alone,
    not written (``figures_not_written``, ``pages_not_written``) and not linked.

    ``figures=False`` (the reports a run writes while it runs): the figures across runs
    are not drawn, and those on disk are left as they are and not linked. Drawing them is
    most of the cost of a report (about 90 % of 4–7 s for the 84 shipped scenarios), and
    ``reproduce`` writes one as each of its results lands; the run's last report draws
    them."""
    out_dir = Path(out_dir)
    rows = claims(outcomes, probes)
    compared = document_comparisons(outcomes)
    tables = summary_tables(outcomes)
    data = summary(outcomes, out_dir, interrupted, rows=rows, comparisons=compared,
                   tables=tables)
    drawn, not_written = [], []
    across = [*summary_figures(outcomes), *tuning_figures(rows)] if figures else []
    for section, name, fig in across:
        try:
            write_owned(out_dir / name, lambda path: write_figure(path, fig), "figure", force)
            drawn.append((section, name))
        except ScenarioError as exc:
            not_written.append({"file": name, "why": exc.detail})
    current = {name for _, name in drawn}
    for name, entry in _ours(out_dir).items():
        if figures and entry.get("kind") == "figure" and name not in current:
            remove_owned(out_dir, name)
    data["figures"] = sorted(current)
    data["figures_not_written"] = not_written
    pages, pages_not_written = {}, []
    for section in _documents(outcomes, [*rows, *compared]):
        name = page_name(section)
        why = _writable(out_dir, name, force)
        if why:
            pages_not_written.append({"file": name, "why": why})
        else:
            pages[section] = name
    sizes = {}
    for path in [*(f"{o.folder}/{f}" for o in outcomes if o.folder for f in o.figures),
                 *(name for _, name in drawn)]:
        size = _png_size(out_dir / path)
        if size:
            sizes[path] = size
    html_pages = render_pages(outcomes, rows, data["earlier_runs"], interrupted, drawn,
                              pages, pages_not_written, sizes, compared, tables)
    written = {}
    for section, name in pages.items():
        try:
            write_owned(out_dir / name, lambda path: write_text(path, html_pages[name]),
                        "report", force)
            written[section] = name
        except ScenarioError as exc:  # became someone else's meanwhile
            pages_not_written.append({"file": name, "why": exc.detail})
    for name, entry in _ours(out_dir).items():
        if entry.get("kind") == "report" and _PAGE.fullmatch(name) \
                and name not in written.values():
            remove_owned(out_dir, name)
    data["pages"] = written
    data["pages_not_written"] = pages_not_written
    write_owned(out_dir / "summary.json", lambda path: write_json(path, data), "report", force)
    write_owned(out_dir / "index.html", lambda path: write_text(path, html_pages["index.html"]),
                "report", force)
