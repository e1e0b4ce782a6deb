"""The report's pages, rendered from synthetic outcomes (no simulation): an index and one
page per document, each with a table of contents whose anchors exist, the claims before
the runs, figures in rows of at most three with their captions, every metric with its
unit, pages of documents no longer present removed, and every ``src``/``href`` naming a
file the report folder holds."""

from __future__ import annotations

import html.parser
from html import escape
import json
import re
from pathlib import Path
from urllib.parse import unquote, urlsplit

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imsave

from diagrams import report
from diagrams.experiments import joint_pd, resolved_acceleration
from diagrams.files import MANIFEST, owned
from diagrams.runner import RunOutcome

FOUNDATION = joint_pd.SOURCE.key
WU_LIN = resolved_acceleration.SOURCE.key

#: The keys of ``summary.json`` before the report had pages (tests and tools read them).
SUMMARY_KEYS = {"scenarios", "claims", "failed", "task_not_achieved", "pending",
                "interrupted", "earlier_runs", "claim_counts", "claims_failing",
                "claims_fragile", "claims_not_tested", "falsifiers_not_flipped", "figures",
                "figures_not_written"}


class Page(html.parser.HTMLParser):
    """The tags of a page: its ``ids``, every ``src``/``href`` (``links``), those of its
    table of contents (``toc_links``), its ``<figure>`` elements (``figures``: images,
    caption text, class, the grid they sit in) and the tables outside a scrolling box."""

    def __init__(self, text: str):
        super().__init__()
        self.ids, self.links, self.toc_links, self.figures = set(), [], [], []
        self.tables_outside_box = 0
        self._open, self._figures, self._captions = [], [], []
        self.feed(text)

    def _inside(self, tag, cls) -> bool:
        return any(t == tag and cls in a.get("class", "").split() for t, a in self._open)

    def handle_starttag(self, tag, attrs):
        attrs = {k: v or "" for k, v in attrs}
        if "id" in attrs:
            assert attrs["id"] not in self.ids, f"duplicate id {attrs['id']}"
            self.ids.add(attrs["id"])
        for key in ("src", "href"):
            if key in attrs:
                self.links.append(attrs[key])
                if key == "href" and self._inside("nav", "toc"):
                    self.toc_links.append(attrs[key])
        if tag == "table" and not self._inside("div", "wide"):
            self.tables_outside_box += 1
        if tag == "img":
            assert self._figures, f"an <img> outside a <figure>: {attrs}"
            self._figures[-1]["img"] += 1
        if tag == "figure":
            grids = [a["class"] for t, a in self._open
                     if t == "div" and "grid" in a.get("class", "").split()]
            figure = {"img": 0, "caption": "", "class": attrs.get("class", ""),
                      "grid": grids[-1] if grids else ""}
            self.figures.append(figure)
            self._figures.append(figure)
        if tag == "figcaption":
            self._captions.append(self._figures[-1])
        if tag not in ("img", "br", "wbr", "meta"):
            self._open.append((tag, attrs))

    def handle_endtag(self, tag):
        if tag == "figure":
            self._figures.pop()
        if tag == "figcaption":
            self._captions.pop()
        while self._open and self._open.pop()[0] != tag:
            pass

    def handle_data(self, data):
        if self._captions:
            self._captions[-1]["caption"] += data


def _png(path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    imsave(path, np.array([[0.0, 1.0], [1.0, 0.0]]))


def _outcome(out: Path, name: str, source: str, experiment: str = "", variant: str = "",
             figures=("joints.png",), metrics=None, animation: bool = False) -> RunOutcome:
    for fig in figures:
        _png(out / name / fig)
    if animation:
        (out / name / "animation.html").write_text("<html></html>")
    return RunOutcome(scenario=name, source=source, status="ok", duration_s=1.0,
                      wall_time_s=0.5, metrics=dict(metrics or {}), figures=list(figures),
                      experiment=experiment, variant=variant, folder=name,
                      animation="animation.html" if animation else "", task="achieved")


def _two_documents(out: Path):
    """Two runs of Wu & Lin's ex. 3 (a claim judged on them) and one PD run."""
    return [
        _outcome(out, "ex3_darac", WU_LIN, "wu_lin_ex3", "darac", ("path.png", "q.png"),
                 {"q4_q6_counter_rotation": 0.2}),
        _outcome(out, "ex3_drrac", WU_LIN, "wu_lin_ex3", "drrac", ("path.png",),
                 {"q4_q6_counter_rotation": 0.05}),
        _outcome(out, "pd", FOUNDATION, figures=("joints.png", "torques.png"),
                 metrics={"final_joint_error_deg": 0.5}, animation=True),
    ]


def _pages(out: Path):
    summary = json.loads((out / "summary.json").read_text())
    return summary, {name: Page((out / name).read_text())
                     for name in ["index.html", *summary["pages"].values()]}


def _check_links(out: Path, pages) -> int:
    """Every ``src``/``href`` of every page names a file of ``out`` (and its ``#anchor``
    an id of that page); returns how many were checked."""
    checked = 0
    for name, page in pages.items():
        for link in page.links:
            parts = urlsplit(link)
            assert not parts.scheme and not parts.netloc, f"{name}: external link {link}"
            target = name if not parts.path else unquote(parts.path)
            assert (out / target).is_file(), f"{name}: {link} names no file"
            if parts.fragment:
                other = pages.get(target) or Page((out / target).read_text())
                assert parts.fragment in other.ids, f"{name}: {link}: no such anchor"
            checked += 1
    return checked


def test_an_index_and_one_page_per_document(tmp_path):
    outcomes = _two_documents(tmp_path)
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    assert SUMMARY_KEYS <= set(summary)
    assert summary["pages"] == {WU_LIN: f"report.{WU_LIN}.html",
                                FOUNDATION: f"report.{FOUNDATION}.html"}
    entries = owned(tmp_path)
    for name in summary["pages"].values():
        assert entries[name]["kind"] == "report"  # the project's file, by its manifest
    index = (tmp_path / "index.html").read_text()
    assert "<title>manipulator-diagrams: reproduction report</title>" in index
    # the index holds the verdicts and links to each page, not the runs themselves
    counts = summary["claim_counts"]
    assert counts["does not hold"] == 1  # 0.2 vs 0.05 rad/s: 4x, the paper says 10x
    verdicts = index.split("id='sec-verdicts'")[1].split("</table>")[0]
    assert re.findall(r"<td class='num [a-z]+'>(\d+)</td>", verdicts) == [
        str(counts[v]) for v in ("holds", "fragile", "does not hold", "not tested")]
    for name in summary["pages"].values():
        assert f"href='{name}'" in index
    assert "ex3_darac/path.png" not in index and "q4_q6" not in index
    # each page is its document: the title, the claims first, then the runs
    wu_lin = (tmp_path / summary["pages"][WU_LIN]).read_text()
    assert escape(resolved_acceleration.SOURCE.title) in wu_lin and "pd/joints.png" not in wu_lin
    claims = wu_lin.index("id='sec-claims'")
    side = wu_lin.index("id='cmp-wu_lin_ex3'")
    first_run = wu_lin.index("id='run-ex3_darac'")
    assert claims < side < first_run
    row = wu_lin.split("joints 4 and 6 keep rotating")[1].split("</tr>")[0]
    assert "does not hold" in row
    foundation = (tmp_path / summary["pages"][FOUNDATION]).read_text()
    assert "pd/animation.html" in foundation and "ex3_darac" not in foundation
    assert _check_links(tmp_path, pages) > 10


def test_the_tables_of_contents_link_to_what_is_on_the_page(tmp_path):
    outcomes = _two_documents(tmp_path)
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    for name, page in pages.items():
        assert page.toc_links, f"{name}: no table of contents"
        for link in page.toc_links:
            if link.startswith("#"):
                assert link[1:] in page.ids, f"{name}: {link} has no target"
    wu_lin = pages[summary["pages"][WU_LIN]]
    toc = set(wu_lin.toc_links)
    assert {"#sec-claims", "#cmp-wu_lin_ex3", "#run-ex3_darac", "#run-ex3_drrac"} <= toc
    # every claim row has its anchor, and the index links the failing one to it
    assert {f"claim-{r['key']}" for r in summary["claims"]
            if r["section"] == WU_LIN} <= wu_lin.ids
    index = pages["index.html"]
    failing = [r for r in summary["claims"] if r["verdict"] == "does not hold"]
    assert f"report.{WU_LIN}.html#claim-{failing[0]['key']}" in index.links
    _check_links(tmp_path, pages)


@pytest.mark.parametrize("runs, columns", [(2, 2), (3, 3), (7, 3)])
def test_runs_side_by_side_come_in_rows_of_at_most_three(tmp_path, runs, columns):
    outcomes = [_outcome(tmp_path, f"ex1_v{i}", WU_LIN, "wu_lin_ex1", f"v{i}",
                         ("path_xy.png",)) for i in range(runs)]
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    page = pages[summary["pages"][WU_LIN]]
    grids = [f for f in page.figures if f["img"] == 1 and "cols-" in f["grid"]]
    assert len(grids) == runs
    assert {f["grid"] for f in grids} == {f"grid cols-{columns}"}
    for figure in grids:  # each figure of the grid names its run
        assert re.match(r"ex1_v\d \(v\d\)", figure["caption"].strip()), figure
    # the group's caption names the figure; the runs' own sections do not repeat it
    [group] = [f for f in page.figures if "group" in f["class"]]
    assert "path_xy.png" in group["caption"]
    text = (tmp_path / summary["pages"][WU_LIN]).read_text()
    assert text.count("src='ex1_v0/path_xy.png'") == 1
    _check_links(tmp_path, pages)


def test_every_figure_has_its_caption(tmp_path, monkeypatch):
    monkeypatch.setattr(joint_pd, "FIGURE_CAPTIONS",
                        {"joints": "Joint angles; dashed: the commanded angles."})
    outcomes = [_outcome(tmp_path, "pd", FOUNDATION, figures=("joints.png", "extra.png"))]
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    page = pages[summary["pages"][FOUNDATION]]
    captions = {f["caption"].split(":")[0]: f["caption"] for f in page.figures if f["img"]}
    assert captions["joints.png"] == "joints.png: Joint angles; dashed: the commanded angles."
    assert captions["extra.png"] == "extra.png"  # none declared: its name alone
    assert all(f["img"] == 1 for f in page.figures)
    # single runs' figures come two a row, each at most its own size
    assert {f["grid"] for f in page.figures} == {"grid cols-2"}


def test_small_multiples_replace_the_grid_of_an_experiment(tmp_path, monkeypatch):
    def panels(runs):  # drawn when the experiment's runs are there
        if runs.metrics("pd_sweep", "k0") is None:
            return {}
        fig = Figure()
        fig.subplots(1, 3)
        return {"runs_pd_sweep": fig}

    monkeypatch.setattr(joint_pd, "summary_figures", panels, raising=False)
    monkeypatch.setattr(joint_pd, "SMALL_MULTIPLES", {"pd_sweep": "runs_pd_sweep"},
                        raising=False)
    monkeypatch.setattr(joint_pd, "FIGURE_CAPTIONS", {"runs_pd_sweep": "One panel a run."})
    outcomes = [_outcome(tmp_path, f"pd_{i}", FOUNDATION, "pd_sweep", f"k{i}",
                         metrics={"final_joint_error_deg": 0.1 * i}) for i in range(5)]
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    name = f"{FOUNDATION}.runs_pd_sweep.png"
    assert summary["figures"] == [name]
    text = (tmp_path / summary["pages"][FOUNDATION]).read_text()
    group = text.split("id='cmp-pd_sweep'")[1].split("<h2")[0].split("id='run-")[0]
    assert f"src='{name}'" in group and "joints.png" not in group
    assert "One panel a run." in group
    assert text.count(f"src='{name}'") == 1  # not repeated under the figures across runs
    # the runs keep their own figures in their sections
    assert all(f"src='pd_{i}/joints.png'" in text for i in range(5))
    _check_links(tmp_path, pages)
    # declared, but not drawn (a user's file under its name): the grid again
    report.write_report(tmp_path, [])
    assert not (tmp_path / name).exists()
    (tmp_path / name).write_bytes(b"my own plot")
    report.write_report(tmp_path, outcomes)
    text = (tmp_path / f"report.{FOUNDATION}.html").read_text()
    assert f"src='{name}'" not in text
    assert text.count("<figure class='group'>") == 1  # joints.png of the five runs


def test_every_metric_shows_its_unit(tmp_path):
    metrics = {"final_joint_error_deg": 0.5, "zz_unitless_quantity": 2.0,
               "zz_table": {"a": {"max_joint_speed_rad_s": 1.0, "zz_column": 3.0},
                            "b": {"max_joint_speed_rad_s": 2.0, "zz_column": 4.0}}}
    report.write_report(tmp_path, [_outcome(tmp_path, "pd", FOUNDATION, metrics=metrics)])
    summary = json.loads((tmp_path / "summary.json").read_text())
    text = (tmp_path / summary["pages"][FOUNDATION]).read_text()
    assert "<th>metric</th><th>value</th><th>unit</th>" in text
    rows = dict(re.findall(r"<tr><td>([^<]*(?:<wbr>[^<]*)*)</td><td class='value'>[^<]*</td>"
                           r"<td>([^<]*)</td></tr>", text))
    rows = {k.replace("<wbr>", ""): v for k, v in rows.items()}
    assert rows == {"final_joint_error_deg": "deg", "zz_unitless_quantity": "—"}
    table = text.split("zz_<wbr>table</caption>")[1].split("</table>")[0]
    assert "(rad/s)" in table and "(—)" in table
    assert summary["metrics_without_unit"] == [f"{FOUNDATION}: zz_table.zz_column",
                                               f"{FOUNDATION}: zz_unitless_quantity"]


def test_wide_content_scrolls_in_its_own_box_and_long_words_wrap(tmp_path):
    many_columns = {"q": {f"c{i}": float(i) for i in range(14)}}
    outcomes = _two_documents(tmp_path)
    outcomes.append(_outcome(tmp_path, "pd_wide", FOUNDATION, metrics=many_columns))
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    style = (tmp_path / "index.html").read_text().split("<style>")[1].split("</style>")[0]
    assert ".wide{overflow-x:auto" in style and "overflow-wrap:anywhere" in style
    for name, page in pages.items():
        assert page.tables_outside_box == 0, name


def test_pages_of_documents_no_longer_present_are_removed(tmp_path):
    outcomes = _two_documents(tmp_path)
    report.write_report(tmp_path, outcomes)
    foundation = tmp_path / f"report.{FOUNDATION}.html"
    assert foundation.is_file()
    report.write_report(tmp_path, outcomes[:2])
    summary, pages = _pages(tmp_path)
    assert not foundation.exists() and f"report.{FOUNDATION}.html" not in owned(tmp_path)
    assert list(summary["pages"]) == [WU_LIN]
    assert f"report.{FOUNDATION}.html" not in (tmp_path / "index.html").read_text()
    _check_links(tmp_path, pages)
    # a user's file under a page's name: never overwritten, never deleted, not linked
    foundation.write_text("my notes")
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    assert foundation.read_text() == "my notes"
    assert [p["file"] for p in summary["pages_not_written"]] == [foundation.name]
    assert FOUNDATION not in summary["pages"]
    assert foundation.name not in pages["index.html"].links
    _check_links(tmp_path, pages)
    report.write_report(tmp_path, outcomes[:2])
    assert foundation.read_text() == "my notes"
    assert MANIFEST in {p.name for p in tmp_path.iterdir()}


def test_a_page_name_never_collides_with_a_result_folder_or_a_figure():
    from diagrams.files import check_name
    from diagrams.errors import ScenarioError

    for section in (FOUNDATION, WU_LIN, "odd key/with spaces", ""):
        name = report.page_name(section)
        assert re.fullmatch(r"report\.[A-Za-z0-9_-]+\.html", name), name
        with pytest.raises(ScenarioError):
            check_name(name)  # a result folder's name has no dot
        assert not name.endswith(".png")
    assert report.page_name("a b") != report.page_name("a_b")


def test_pending_and_failed_rows_link_nothing_that_is_not_there(tmp_path):
    outcomes = _two_documents(tmp_path)
    pending = RunOutcome(scenario="later", source=FOUNDATION, status=report.PENDING,
                         duration_s=0.0, wall_time_s=0.0, metrics={}, figures=[],
                         folder="later")
    broken = RunOutcome(scenario="summary.json", source="", status="failed: name: bad",
                        duration_s=0.0, wall_time_s=0.0, metrics={}, figures=["x.png"])
    report.write_report(tmp_path, [*outcomes, pending, broken], interrupted=True)
    summary, pages = _pages(tmp_path)
    assert summary["pages"][report.UNKNOWN] == "report.unknown.html"
    index = (tmp_path / "index.html").read_text()
    assert "1 pending (interrupted)" in index
    assert "report.unknown.html#run-summary.json" in pages["index.html"].links
    _check_links(tmp_path, pages)


def test_a_wide_figure_takes_a_whole_row(tmp_path):
    outcome = _outcome(tmp_path, "pd", FOUNDATION, figures=("joints.png", "panels.png"))
    imsave(tmp_path / "pd" / "panels.png", np.zeros((300, 1400)))  # 1400 x 300 px
    twins = [_outcome(tmp_path, f"wide_{v}", WU_LIN, "wide", v, ("panels.png",))
             for v in ("a", "b", "c")]
    for twin in twins:
        imsave(tmp_path / twin.folder / "panels.png", np.zeros((300, 1000)))
    report.write_report(tmp_path, [outcome, *twins])
    summary, pages = _pages(tmp_path)
    text = (tmp_path / summary["pages"][FOUNDATION]).read_text()
    assert "<figure class='span'><a href='pd/panels.png'>" in text
    assert "<figure><a href='pd/joints.png'>" in text  # 2 x 2 px: half a row
    # 1000 px wide runs side by side: two a row, not three
    page = pages[summary["pages"][WU_LIN]]
    assert {f["grid"] for f in page.figures if f["img"]} == {"grid cols-2"}


def test_a_family_table_across_runs_is_on_its_page_and_in_the_summary(tmp_path, monkeypatch):
    """A family with ``summary_tables`` gets its table (caption, headings with units,
    numbers as :func:`diagrams.tables.cell_text` writes them, every text escaped, a
    contents link) on its page and as a record in ``summary.json``; a family without the
    hook gets neither."""
    from diagrams.tables import Column, SummaryTable

    def tables(runs):
        rows = []
        for i in range(3):
            m = runs.metrics("pd_sweep", f"k{i}")
            if m:
                rows.append((f"k{i} <b>", m["final_joint_error_deg"], i, i == 1, None))
        table = SummaryTable("PD gain sweep & <its> error",
                             (Column("run"), Column("error", "deg", 3), Column("n", "count"),
                              Column("middle"), Column("missing", "s")),
                             tuple(rows), note="regime <derived>")
        return {"pd_table": table} if rows else {}

    monkeypatch.setattr(joint_pd, "summary_tables", tables, raising=False)
    outcomes = [_outcome(tmp_path, f"pd_{i}", FOUNDATION, "pd_sweep", f"k{i}",
                         metrics={"final_joint_error_deg": 0.123456 * (i + 1)})
                for i in range(3)]
    outcomes.append(_outcome(tmp_path, "ex3_darac", WU_LIN, "wu_lin_ex3", "darac",
                             metrics={"q4_q6_counter_rotation": 0.2}))
    report.write_report(tmp_path, outcomes)
    summary, pages = _pages(tmp_path)
    record = summary["summary_tables"][FOUNDATION]["pd_table"]
    assert set(summary["summary_tables"]) == {FOUNDATION}     # the other family: none
    assert record["caption"] == "PD gain sweep & <its> error"
    assert record["columns"][1] == {"name": "error", "unit": "deg"}
    assert record["rows"][1] == ["k1 <b>", pytest.approx(0.246912), 1, True, None]
    assert record["note"] == "regime <derived>"
    text = (tmp_path / summary["pages"][FOUNDATION]).read_text()
    section = text.split("Tables across runs</h2>")[1].split("<h2")[0]
    assert escape("PD gain sweep & <its> error") in section and "<its>" not in section
    assert "<td>k1 &lt;b&gt;</td>" in section and "<b>" not in section.split("</caption>")[1]
    assert "<td class='num'>0.247</td>" in section                # 3 significant digits
    assert "<td class='num'>2</td>" in section and "<td>yes</td>" in section
    assert section.count("<td>—</td>") == 3                        # None: a dash
    assert "error <span class='unit'>(deg)</span>" in section
    assert escape("regime <derived>") in section
    assert section.index("k0") < section.index("k1") < section.index("k2")
    page = pages[summary["pages"][FOUNDATION]]
    assert any(link.startswith("#sec-tables") for link in page.toc_links)
    assert page.tables_outside_box == 0
    other = (tmp_path / summary["pages"][WU_LIN]).read_text()
    assert "Tables across runs" not in other
    _check_links(tmp_path, pages)
    monkeypatch.delattr(joint_pd, "summary_tables")
    report.write_report(tmp_path, outcomes)
    summary, _ = _pages(tmp_path)
    assert summary["summary_tables"] == {}
    assert "Tables across runs" not in (tmp_path / summary["pages"][FOUNDATION]).read_text()


def test_a_table_across_runs_refuses_malformed_rows():
    from diagrams.tables import Column, SummaryTable, cell_text
    from systems.common.validation import ParameterError

    with pytest.raises(ParameterError) as err:
        SummaryTable("t", (Column("a"), Column("b")), ((1, 2, 3),))
    assert err.value.parameter == "rows"
    with pytest.raises(ParameterError) as err:
        SummaryTable("t", (Column("a"),), (([1],),))
    assert err.value.parameter == "rows"
    with pytest.raises(ParameterError) as err:
        SummaryTable("t", (Column("a"), Column("a")), ())
    assert err.value.parameter == "columns"
    table = SummaryTable("t", (Column("a", "m"),), ((np.float64(1.5),), (float("nan"),)))
    assert type(table.rows[0][0]) is float                # numpy scalars stored as floats
    assert table.record()["rows"] == [[1.5], [None]]
    assert [cell_text(v) for v in (None, float("nan"), True, 7, 1234.5678, "x")] == \
        ["—", "—", "yes", "7", "1235", "x"]
    assert cell_text(float("inf")) == "inf"


def test_a_report_without_figures_leaves_them_as_they_are_and_links_none(tmp_path,
                                                                         monkeypatch):
    """The reports ``reproduce`` writes while it runs (``figures=False``) draw no figure
    across runs: the file on disk is neither rewritten nor removed nor linked, and the
    run's last report draws it again."""
    drawn = []

    def panels(runs):
        drawn.append(runs)
        fig = Figure()
        fig.subplots(1, 2)
        return {"runs_pd_sweep": fig}

    monkeypatch.setattr(joint_pd, "summary_figures", panels, raising=False)
    outcomes = [_outcome(tmp_path, f"pd_{i}", FOUNDATION, "pd_sweep", f"k{i}",
                         metrics={"final_joint_error_deg": 0.1 * i}) for i in range(3)]
    report.write_report(tmp_path, outcomes)
    name = f"{FOUNDATION}.runs_pd_sweep.png"
    first = (tmp_path / name).read_bytes()
    calls = len(drawn)
    stamp = (tmp_path / name).stat().st_mtime_ns
    report.write_report(tmp_path, outcomes[:2], figures=False)
    assert len(drawn) == calls  # the family was not asked for its figures
    assert (tmp_path / name).read_bytes() == first
    assert (tmp_path / name).stat().st_mtime_ns == stamp
    summary, pages = _pages(tmp_path)
    assert summary["figures"] == []
    assert all(f"src='{name}'" not in (tmp_path / page).read_text() for page in pages)
    _check_links(tmp_path, pages)
    # the last report draws (and links) it again; with nothing to draw it is removed
    report.write_report(tmp_path, outcomes)
    summary, _ = _pages(tmp_path)
    assert summary["figures"] == [name] and len(drawn) == calls + 1
    monkeypatch.setattr(joint_pd, "summary_figures", lambda runs: {}, raising=False)
    report.write_report(tmp_path, outcomes)
    assert not (tmp_path / name).exists()
