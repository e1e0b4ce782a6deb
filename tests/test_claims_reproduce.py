"""A user's perturbation study works as ours: ``reproduce --scenarios DIR`` on edited copies
of shipped scenarios judges the claims of the edited runs, and runs the falsifiers on those
copies (not on the shipped files)."""

import json
from pathlib import Path

from diagrams.runner import reproduce
from diagrams.scenario import shipped_scenarios


def _copy(name: str, folder: Path, replace=()):
    text = shipped_scenarios()[name].read_text(encoding="utf-8")
    for old, new in replace:
        assert old in text
        text = text.replace(old, new)
    (folder / f"{name}.yaml").write_text(text, encoding="utf-8")


def _row(out: Path, key: str) -> dict:
    summary = json.loads((out / "summary.json").read_text())
    [row] = [r for r in summary["claims"] if r["key"] == key]
    return row


def test_edited_copies_are_judged_and_falsified_on_their_own_files(tmp_path):
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    _copy("wu_lin_ex1_drrac", scenarios)
    out = tmp_path / "as_shipped"
    reproduce(out, folder=scenarios, animate=False)
    row = _row(out, "wu_lin.ex1.drrac_one_touch")
    assert row["verdict"] == "holds"
    [falsifier] = row["falsifiers"]
    assert falsifier["flipped"] is True and falsifier["verdict"] == "does not hold"
    # the claims of the other documents' runs, absent here, are not listed
    assert all(r["section"] == "resolved_acceleration" for r in
               json.loads((out / "summary.json").read_text())["claims"])
    # the same file with DRRAC's damped rate removed: the edited run is what is judged
    _copy("wu_lin_ex1_drrac", scenarios, [("method: drrac", "method: darac")])
    edited = tmp_path / "edited"
    reproduce(edited, folder=scenarios, animate=False)
    row = _row(edited, "wu_lin.ex1.drrac_one_touch")
    assert row["verdict"] == "does not hold"
    touches = [c for c in row["conditions"] if "touches" in c["quantity"]][0]
    assert touches["value"] > 1 and touches["holds"] is False
    # the claim that needs a run the folder does not hold is named as not tested
    other = _row(edited, "wu_lin.ex1.darac_several_touches")
    assert other["verdict"] == "not tested" and "wu_lin_ex1/darac" in other["measured"]
    page = (edited / "report.resolved_acceleration.html").read_text()
    assert "does not hold" in page and "did not flip" not in page
