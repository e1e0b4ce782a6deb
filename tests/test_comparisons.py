"""The document's numbers next to ours (:class:`diagrams.claims.Comparison`) and claims
judged over a scanned value of ours (a :class:`diagrams.claims.Tuning` with ``scan``), on
hand-made metrics and probe results (no simulation), and both on a report's pages."""

from __future__ import annotations

import dataclasses as dc
import json
import math

import pytest

from diagrams import claims as cl
from diagrams import report
from diagrams.claims import (Claim, Comparison, Condition, Falsifier, Probe, ProbeResult,
                             Quantity, Runs, Tuning, evaluate, evaluate_comparisons, physical)
from diagrams.experiments import joint_pd
from diagrams.runner import RunOutcome


class _Outcome:
    def __init__(self, experiment, variant, metrics, path="", status="ok"):
        self.experiment, self.variant, self.metrics = experiment, variant, metrics
        self.status, self.scenario_path = status, path


def _comparison(document=10.0, **kw):
    fields = dict(key="toy.offset", section="toy", source="Toy 2026, Fig. 1",
                  quantity="steady-state offset", unit="deg", document=document,
                  runs={"a": ("exp", "a")}, of=lambda m: m["a"]["offset_deg"])
    fields.update(kw)
    return Comparison(**fields)


def _row(comparison, metrics, status="ok"):
    return evaluate_comparisons([comparison], Runs([_Outcome("exp", "a", metrics,
                                                             status=status)]))[0]


# ----------------------------------------------------------------------------- comparisons


@pytest.mark.parametrize("ours, verdict", [
    (10.0, "reproduced"), (14.9, "reproduced"), (15.0, "reproduced"),   # 1.5 x: the edge
    (10 / 1.5, "reproduced"), (15.1, "not reproduced"), (6.6, "not reproduced"),
    (-10.0, "not reproduced"),                                          # the wrong sign
])
def test_a_value_is_reproduced_within_the_factor_either_way(ours, verdict):
    row = _row(_comparison(), {"offset_deg": ours})
    assert row["verdict"] == verdict
    assert row["ours"] == pytest.approx(ours)
    assert row["ratio"] == pytest.approx(ours / 10.0)
    assert row["document"] == 10.0 and row["factor"] == 1.5 and row["fitted"] is False


def test_a_tighter_factor_and_a_negative_document_value():
    tight = _comparison(factor=1.1)
    assert _row(tight, {"offset_deg": 10.9})["verdict"] == "reproduced"
    assert _row(tight, {"offset_deg": 11.2})["verdict"] == "not reproduced"
    negative = _comparison(document=-4.0)
    assert _row(negative, {"offset_deg": -5.0})["verdict"] == "reproduced"   # ratio 1.25
    assert _row(negative, {"offset_deg": 5.0})["verdict"] == "not reproduced"


def test_a_lower_bound_of_the_document_is_met_from_above():
    # "more than 9 deg": ours >= 9 / 1.5 = 6 deg, however large
    bound = _comparison(document=9.0, relation=">=")
    for ours, verdict in [(6.0, "reproduced"), (40.0, "reproduced"), (5.9, "not reproduced")]:
        assert _row(bound, {"offset_deg": ours})["verdict"] == verdict, ours
    assert bound.bound() == pytest.approx(6.0)
    # "less than 2 deg": ours <= 3 deg, however small
    upper = _comparison(document=2.0, relation="<=")
    for ours, verdict in [(3.0, "reproduced"), (0.0, "reproduced"), (-7.0, "reproduced"),
                          (3.01, "not reproduced")]:
        assert _row(upper, {"offset_deg": ours})["verdict"] == verdict, ours
    # a negative lower bound is loosened downwards: -2 x 1.5 = -3
    assert _comparison(document=-2.0, relation=">=").bound() == pytest.approx(-3.0)
    assert _row(_comparison(document=-2.0, relation=">="),
                {"offset_deg": -2.9})["verdict"] == "reproduced"


def test_a_fitted_number_is_no_evidence_whatever_the_ratio():
    fitted = _comparison(fitted=True, note="the gain was set so that the offset is 10 deg")
    for ours in (10.0, 100.0):
        row = _row(fitted, {"offset_deg": ours})
        assert row["verdict"] == "fitted" and row["fitted"] is True
        assert row["ratio"] == pytest.approx(ours / 10.0)
        assert row["note"].startswith("the gain was set")
    # a fitted comparison without its run is not tested, like any other
    assert _row(fitted, {"offset_deg": 10.0}, status="diverged")["verdict"] == "not tested"


def test_a_missing_or_failed_run_or_an_uncomputable_value_is_not_tested():
    c = _comparison()
    missing = evaluate_comparisons([c], Runs([]))[0]
    assert missing["verdict"] == "not tested" and missing["ours"] is None
    assert missing["ratio"] is None
    assert missing["measured"] == "not tested: no successful run of exp/a"
    failed = _row(c, {"offset_deg": 10.0}, status="diverged: t = 1 s")
    assert failed["verdict"] == "not tested" and failed["ours"] is None
    for metrics, error in [({"other": 1.0}, "KeyError"), ({"offset_deg": "n/a"}, "ValueError")]:
        row = _row(c, metrics)
        assert row["verdict"] == "not tested" and row["ours"] is None
        assert error in row["measured"] and "steady-state offset" in row["measured"]
    divides = _comparison(of=lambda m: 1.0 / m["a"]["offset_deg"])
    assert "ZeroDivisionError" in _row(divides, {"offset_deg": 0})["measured"]
    # a value that is not a number: measured, but never agreeing
    row = _row(c, {"offset_deg": math.nan})
    assert row["verdict"] == "not reproduced" and row["ratio"] is None


@pytest.mark.parametrize("change, field", [
    ({"document": math.inf}, "Comparison.document"),
    ({"document": 0.0}, "Comparison.document"),
    ({"document": "ten"}, "Comparison.document"),
    ({"factor": 1.0}, "Comparison.factor"),
    ({"factor": 0.5}, "Comparison.factor"),
    ({"relation": ">"}, "Comparison.relation"),
    ({"key": ""}, "Comparison.key"),
    ({"source": "  "}, "Comparison.source"),
    ({"quantity": ""}, "Comparison.quantity"),
    ({"runs": {}}, "Comparison.runs"),
    ({"of": 3.0}, "Comparison.of"),
])
def test_a_bad_declaration_names_its_field(change, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        _comparison(**change)


def test_keys_declared_twice_are_refused():
    class Family:
        COMPARISONS = (_comparison(), _comparison())

    with pytest.raises(ValueError, match="toy.offset"):
        cl.declared_comparisons([Family])
    with pytest.raises(ValueError, match="twice"):
        evaluate_comparisons(Family.COMPARISONS, Runs([]))
    assert cl.declared_comparisons([object()]) == []  # a family without COMPARISONS


# ----------------------------------------------------------------------------- scans

BASIS = physical("a tolerance")
SCAN = (-2.0, -1.5, -0.5, 0.0, 0.5, 1.0, 2.0)


def _scan_claim(values=SCAN, shipped=0.0, label=""):
    x = Quantity("x of a", "m", lambda m: m["a"]["x"])
    return Claim(key="t.scan", section="toy", source="Toy, eq. 1", statement="x stays small",
                 runs={"a": ("exp", "a")}, conditions=(Condition(x, "<", 1.0, BASIS),),
                 falsifiers=(Falsifier("x made large", {"a": ("controller.k=9",)}),),
                 tuning=(Tuning("controller.k", ("a",), values=values, scan=True,
                                shipped=shipped, label=label),))


def _scan_row(x_at, claim=None):
    """The claim's row with the scan point at ``k`` measuring ``x_at[k]`` (``None``: the
    probe's run failed)."""
    claim = claim or _scan_claim()
    runs = Runs([_Outcome("exp", "a", {"x": 0.1}, path="a.yaml")])
    results = {}
    for k in claim.tuning[0].values:
        probe = Probe("a.yaml", (f"controller.k={k!r}",))
        results[probe] = (ProbeResult("ok", {"x": x_at[k]}) if x_at[k] is not None
                          else ProbeResult("diverged: t = 0.2 s", {}))
    assert set(cl.plan_probes([claim], runs, falsifiers=False)) == set(results)
    return evaluate([claim], runs, results)[0]


def test_a_scan_names_the_ranges_where_the_claim_holds():
    x = {-2.0: 3.0, -1.5: 0.2, -0.5: 0.3, 0.0: 0.1, 0.5: 0.4, 1.0: 2.0, 2.0: 0.5}
    row = _scan_row(x)
    t = row["tuning"][0]
    assert t["scan"] is True and t["shipped"] == 0.0 and t["label"] == "k"
    assert t["holds_ranges"] == [[-1.5, 0.5], [2.0, 2.0]]
    assert t["holds_range"] == "k ∈ [-1.5, 0.5] ∪ {2}"
    assert t["holds_over"].startswith("5 of 7 points")
    # the far points narrow the range; the neighbours of k = 0 hold: not fragile
    assert row["verdict"] == "holds" and row["fragile_because"] == []
    assert [p["values"] for p in t["points"]] == [[x[k]] for k in SCAN]
    assert [p["verdict"] for p in t["points"]] == [
        "does not hold", "holds", "holds", "holds", "holds", "does not hold", "holds"]
    assert "holds for k ∈ [-1.5, 0.5] ∪ {2} (shipped k = 0)" in report.tuning_text(t)


@pytest.mark.parametrize("bad_k", [-0.5, 0.5, 0.0])
def test_a_scan_is_fragile_only_when_a_neighbour_of_the_shipped_value_fails(bad_k):
    x = {k: 0.1 for k in SCAN}
    x[bad_k] = 5.0
    row = _scan_row(x)
    assert row["verdict"] == "fragile"
    [why] = row["fragile_because"]
    assert f"k = {bad_k:g} (does not hold)" in why and "shipped k = 0" in why


def test_a_failed_probe_next_to_the_shipped_value_is_a_knife_edge_too():
    x = {k: 0.1 for k in SCAN}
    x[0.5] = None
    row = _scan_row(x)
    assert row["verdict"] == "fragile"
    t = row["tuning"][0]
    assert t["points"][4]["values"] == [None] and "diverged" in t["points"][4]["status"]
    assert t["holds_range"] == "k ∈ [-2, 0] ∪ [1, 2]"


def test_a_shipped_value_between_or_beyond_the_scan_values():
    claim = _scan_claim(values=(1.0, 2.0, 4.0, 8.0), shipped=3.0, label="gain g")
    far = _scan_row({1.0: 5.0, 2.0: 0.1, 4.0: 0.1, 8.0: 5.0}, claim)
    assert far["verdict"] == "holds"
    assert far["tuning"][0]["holds_range"] == "gain g ∈ [2, 4]"
    near = _scan_row({1.0: 0.1, 2.0: 0.1, 4.0: 5.0, 8.0: 0.1}, claim)
    assert near["verdict"] == "fragile"
    beyond = _scan_claim(values=(1.0, 2.0, 4.0), shipped=10.0)
    assert _scan_row({1.0: 5.0, 2.0: 5.0, 4.0: 0.1}, beyond)["verdict"] == "holds"
    nowhere = _scan_row({1.0: 5.0, 2.0: 5.0, 4.0: 5.0}, beyond)
    assert nowhere["verdict"] == "fragile"
    assert nowhere["tuning"][0]["holds_range"] == "none of the scanned k"


def test_a_scan_declaration_is_checked():
    with pytest.raises(ValueError, match="Tuning.shipped"):
        Tuning("controller.k", ("a",), values=(1.0, 2.0), scan=True)
    with pytest.raises(ValueError, match="Tuning.shipped"):
        Tuning("controller.k", ("a",), values=(1.0, 2.0), shipped=1.0)  # not a scan
    with pytest.raises(ValueError, match="ascending"):
        Tuning("controller.k", ("a",), values=(2.0, 1.0), scan=True, shipped=1.0)
    with pytest.raises(ValueError, match="finite numbers"):
        Tuning("controller.k", ("a",), values=(1.0, "x"), scan=True, shipped=1.0)
    with pytest.raises(ValueError, match="at least two"):
        Tuning("controller.k", ("a",), values=(1.0,), scan=True, shipped=1.0)
    assert Tuning("controller.strategies[2].damping", ("a",)).label == "damping"


def test_a_tuning_without_a_scan_keeps_its_rule_and_gains_its_values():
    claim = Claim(key="t.claim", section="toy", source="Toy", statement="toy",
                  runs={"a": ("exp", "a")},
                  conditions=(Condition(Quantity("x", "m", lambda m: m["a"]["x"]), "<", 1.0,
                                        BASIS),),
                  falsifiers=(Falsifier("x large", {"a": ("duration=1",)}),),
                  tuning=(Tuning("controller.k", ("a",), factors=(0.3, 3.0)),))
    runs = Runs([_Outcome("exp", "a", {"x": 0.1}, path="a.yaml")])
    low, high = (Probe("a.yaml", (f"controller.k*={f!r}",)) for f in (0.3, 3.0))
    # far from the shipped value, yet fragile: the rule of a tuning that is no scan
    row = evaluate([claim], runs, {low: ProbeResult("ok", {"x": 0.2}),
                                   high: ProbeResult("ok", {"x": 5.0})})[0]
    assert row["verdict"] == "fragile"
    assert [p["values"] for p in row["tuning"][0]["points"]] == [[0.2], [5.0]]
    assert "holds_range" not in row["tuning"][0]


# ----------------------------------------------------------------------------- the report


def _pd_outcome(out, metrics):
    (out / "pd").mkdir(parents=True, exist_ok=True)
    return RunOutcome(scenario="pd", source=joint_pd.SOURCE.key, status="ok",
                      duration_s=1.0, wall_time_s=0.5, metrics=metrics, figures=[],
                      experiment="exp", variant="a", folder="pd", scenario_path="a.yaml",
                      task="achieved")


def test_the_page_shows_the_document_against_ours_and_the_scan_figure(tmp_path, monkeypatch):
    section = joint_pd.SOURCE.key
    claim = dc.replace(_scan_claim(), section=section)
    comparisons = (
        _comparison(key="pd.offset", section=section, document=0.12, unit="m",
                    of=lambda m: m["a"]["x"], source="Doc 2026, Fig. 2 <b>"),
        _comparison(key="pd.bound", section=section, document=9.0, relation=">=",
                    of=lambda m: m["a"]["x"]),
        _comparison(key="pd.fit", section=section, fitted=True, of=lambda m: m["a"]["x"],
                    note="k set from this figure"),
    )
    monkeypatch.setattr(joint_pd, "CLAIMS", (claim,), raising=False)
    monkeypatch.setattr(joint_pd, "COMPARISONS", comparisons, raising=False)
    x = {k: 0.1 for k in SCAN}
    x[-2.0], x[1.0] = None, 20.0  # a failed run far down, a failing point far up
    probes = {Probe("a.yaml", (f"controller.k={k!r}",)):
              ProbeResult("ok", {"x": x[k]}) if x[k] is not None else ProbeResult("diverged",
                                                                                   {})
              for k in SCAN}
    report.write_report(tmp_path, [_pd_outcome(tmp_path, {"x": 0.1})], probes=probes)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [r["verdict"] for r in summary["comparisons"]] == [
        "reproduced", "not reproduced", "fitted"]
    assert summary["comparison_counts"] == {"reproduced": 1, "not reproduced": 1,
                                            "fitted": 1, "not tested": 0}
    figure = "tuning.t.scan.png"
    assert figure in summary["figures"]
    assert (tmp_path / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    [row] = summary["claims"]
    assert row["tuning"][0]["holds_range"] == "k ∈ [-1.5, 0.5] ∪ {2}"
    page = (tmp_path / summary["pages"][section]).read_text()
    claims_at, figure_at = page.index("id='sec-claims'"), page.index(f"src='{figure}'")
    table_at = page.index("id='sec-vs-ours'")
    assert claims_at < figure_at < table_at
    assert "holds for k ∈ [-1.5, 0.5] ∪ {2} (shipped k = 0)" in page
    assert "Doc 2026, Fig. 2 &lt;b&gt;" in page  # escaped
    assert "<td class='value'>&gt; 9 deg</td>" in page  # a lower bound, with its sign
    assert "<td class='value'>0.12 m</td>" in page
    assert "fitted: not evidence" in page and "class='fitted'" in page
    assert "k set from this figure" in page
    toc = page.split("<nav class='toc'>")[1].split("</nav>")[0]
    assert "href='#sec-vs-ours'" in toc and "href='#sec-tuning'" in toc
    caption = page.split(f"src='{figure}'")[1].split("</figcaption>")[0]
    assert "red x: the run failed" in caption and "holds for k ∈ [-1.5, 0.5]" in caption
    index = (tmp_path / "index.html").read_text()
    assert "comparisons: 1 reproduced, 1 not reproduced, 1 fitted" in index
    # declared no more: the figure and the table go
    monkeypatch.setattr(joint_pd, "CLAIMS", (), raising=False)
    monkeypatch.setattr(joint_pd, "COMPARISONS", (), raising=False)
    report.write_report(tmp_path, [_pd_outcome(tmp_path, {"x": 0.1})], probes=probes)
    assert not (tmp_path / figure).exists()
    page = (tmp_path / f"report.{section}.html").read_text()
    assert "sec-vs-ours" not in page and "sec-tuning" not in page


def test_the_scan_figure_marks_failed_runs_threshold_and_shipped_value():
    x = {k: 0.1 * 10 ** k for k in SCAN}  # 1e-3 ... 10: more than a decade, all positive
    x[-1.5] = None
    row = _scan_row(x)
    [(section, name, fig)] = report.tuning_figures([row])
    assert (section, name) == ("toy", "tuning.t.scan.png")
    [ax] = fig.axes
    assert ax.get_yscale() == "log" and ax.get_xscale() == "linear"
    labels = ax.get_legend_handles_labels()[1]
    assert "run failed/unstable" in labels and "shipped k = 0" in labels
    assert "threshold < 1" in labels
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert list(lines["run failed/unstable"].get_xdata()) == [-1.5]
    assert list(lines["shipped k = 0"].get_xdata()) == [0.0, 0.0]
    assert list(lines["threshold < 1"].get_ydata()) == [1.0, 1.0]
    held = lines["claim holds"]
    assert list(held.get_xdata()) == [-2.0, -0.5, 0.0, 0.5]  # x < 1 there
    # no values at any point: no figure
    assert report.tuning_figures([_scan_row({k: None for k in SCAN})]) == []
