"""The report's pages come from the jinja2 templates of the package: every printed value
is escaped, every template variable is one the page functions pass (and the reverse), and
the templates ship with the package."""

from __future__ import annotations

import fnmatch
import html
import html.parser
import importlib.resources
import tomllib
from pathlib import Path

import jinja2
import jinja2.meta
import pytest

from diagrams import report
from diagrams.runner import RunOutcome
from diagrams.tables import Column, SummaryTable

HOSTILE = "<script>alert(\"x\")</script> & 'q' </td></tr>"
SECTION = "<b>doc & 'co'</b>"
TEMPLATES = ("document.html.j2", "index.html.j2", "macros.html.j2")


def _run(name, **kw) -> RunOutcome:
    fields = dict(scenario=name, source=SECTION, status="ok", duration_s=1.5,
                  wall_time_s=0.25, metrics={}, figures=[], task="achieved")
    fields.update(kw)
    return RunOutcome(**fields)


def _outcomes():
    table = {HOSTILE: {HOSTILE: 1.5, "b_c.d": "x<y"}}
    return [
        _run(HOSTILE, description=HOSTILE, folder="f1", experiment="e&1", variant=HOSTILE,
             metrics={HOSTILE: 2.0, "t": table, "n": [1.0, "a&b"]}, figures=["a&b.png"],
             animation="anim'.html", kept=True, ran_at=HOSTILE),
        _run("second", folder="f2", experiment="e&1", variant="v2", figures=["a&b.png"],
             status="unstable: <x>", task="not achieved: 'late' & <far>"),
        _run("later", status=report.PENDING, duration_s=0.0, wall_time_s=0.0, task=""),
    ]


def _claim_row():
    return {"key": "k<1>", "section": SECTION, "claim": HOSTILE, "source": HOSTILE,
            "measured": HOSTILE, "margin": "& 'm'", "verdict": "fragile",
            "fragile_because": [HOSTILE],
            "conditions": [{"quantity": HOSTILE, "op": "<", "threshold": 2.0, "unit": "m&s",
                            "basis_kind": "guess", "basis": HOSTILE}],
            "tuning": [{"param": HOSTILE, "scan": False, "holds_over": HOSTILE}],
            "falsifiers": [{"why": HOSTILE, "edits": {"a": ["x<1"]}, "flipped": True,
                            "verdict": "does not hold", "status": ""}]}


def _comparison_row():
    return {"key": "c&1", "section": SECTION, "source": HOSTILE, "quantity": HOSTILE,
            "relation": ">=", "document": 3.0, "unit": "<u>", "ours": 4.0, "ratio": 1.33,
            "verdict": "reproduced", "factor": 2.0, "note": HOSTILE, "measured": HOSTILE}


def _pages():
    outcomes, rows, comparisons = _outcomes(), [_claim_row()], [_comparison_row()]
    pages = {SECTION: report.page_name(SECTION)}
    return report.render_pages(
        outcomes, rows, earlier=[{"folder": HOSTILE, "status": HOSTILE}], interrupted=True,
        pages=pages, not_written=[{"file": HOSTILE, "why": HOSTILE}],
        sizes={"f1/a&b.png": (900, 400)}, comparisons=comparisons,
        tables=[(SECTION, "t", SummaryTable(HOSTILE, (Column(HOSTILE, "<u>"), Column("n")),
                                             ((HOSTILE, 1.25),), note=HOSTILE))])


class _Text(html.parser.HTMLParser):
    """The text and the attribute values of a page, as a browser decodes them, and its
    elements."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.text, self.attrs, self.tags = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.attrs += [v for _, v in attrs if v is not None]

    def handle_data(self, data):
        self.text.append(data)


def test_hostile_text_is_escaped_and_reads_back_unchanged():
    pages = _pages()
    assert set(pages) == {"index.html", report.page_name(SECTION)}
    for name, page in pages.items():
        # no tag of the hostile text reaches the page: every '<' of it is escaped
        assert "<script>" not in page and "</script>" not in page
        assert "<b>doc" not in page
        parser = _Text()
        parser.feed(page)
        assert "script" not in parser.tags
        text = "".join(parser.text)
        # the browser reads the hostile strings back exactly (escaping is lossless)
        assert HOSTILE in text, name
        assert SECTION in text, name
    document = pages[report.page_name(SECTION)]
    # html.escape's spelling (quotes included), independent of the template engine
    assert html.escape(HOSTILE, quote=True) in document
    assert "&#x27;q&#x27;" in document and "&quot;x&quot;" in document
    # a metric name gets its line-break opportunities after the escaping, not inside it
    assert "b_<wbr>c.<wbr>d" in document
    # URLs are percent-encoded: a quote in a file name cannot end the attribute
    assert "href='f1/anim%27.html'" in document and "src='f1/a%26b.png'" in document
    parser = _Text()
    parser.feed(document)
    assert "f1/anim%27.html" in parser.attrs


def test_every_template_variable_is_passed_and_every_passed_value_is_used(monkeypatch):
    env = report.TEMPLATE_ENVIRONMENT
    assert env.undefined is jinja2.StrictUndefined and env.autoescape is True
    seen = {}
    render = report.render_template

    def recording(template, **context):
        seen.setdefault(template, set()).update(context)
        return render(template, **context)

    monkeypatch.setattr(report, "render_template", recording)
    _pages()
    assert set(seen) == {"index.html.j2", "document.html.j2"}
    for template, passed in seen.items():
        source = env.loader.get_source(env, template)[0]
        assert jinja2.meta.find_undeclared_variables(env.parse(source)) == passed, template


def test_a_missing_variable_is_an_error_not_an_empty_string():
    with pytest.raises(jinja2.UndefinedError):
        report.TEMPLATE_ENVIRONMENT.get_template("index.html.j2").render(style="", title="t")
    macros = report.TEMPLATE_ENVIRONMENT.get_template("macros.html.j2").module
    with pytest.raises(jinja2.UndefinedError):
        str(macros.figure({"src": "a.png", "label": "a"}))  # no caption, variant, span


def test_the_templates_ship_in_the_package():
    folder = importlib.resources.files("diagrams") / "templates"
    found = sorted(p.name for p in folder.iterdir() if p.name.endswith(".html.j2"))
    assert found == sorted(TEMPLATES)
    assert sorted(report.TEMPLATE_ENVIRONMENT.list_templates()) == sorted(TEMPLATES)
    # the wheel's package data lists them (setuptools matches these globs per package)
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["setuptools"]["package-data"]["diagrams"]
    for name in found:
        assert any(fnmatch.fnmatch(f"templates/{name}", p) for p in patterns), name
    assert any(d.split(">")[0].strip().lower() == "jinja2"
               for d in pyproject["project"]["dependencies"])
