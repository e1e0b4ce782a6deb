"""The benchmark harness runs and writes its JSON (two of its sections, one timed run each:
its timings are never asserted, only what must hold on any machine)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.__main__ import main  # noqa: E402


def test_harness_writes_blocks_and_trussarm_sections(tmp_path):
    out = tmp_path / "results.json"
    assert main(["--sections", "blocks", "trussarm", "--repeat", "1", "--out", str(out)]) == 0
    results = json.loads(out.read_text())
    assert set(results) >= {"machine", "repeat", "blocks", "trussarm"}
    # each shipped controller law was found and timed beside its raw Drake calls
    assert results["blocks"], "no controller block measured"
    for key, row in results["blocks"].items():
        assert row["law_us"] > 0 and row["drake_calls_us"] > 0, key
    # the per-configuration loop computes the same workspace points as the sweep
    truss = results["trussarm"]
    assert truss["max_point_difference_m"] < 1e-9
    assert truss["ratio"] > 1.0
    # a second run keeps the sections it does not rerun
    assert main(["--sections", "trussarm", "--repeat", "1", "--out", str(out)]) == 0
    assert "blocks" in json.loads(out.read_text())
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]  # written, then renamed


def test_budget_splits_the_simulation_time_between_the_law_and_the_rest(monkeypatch,
                                                                        tmp_path):
    """The budget section times every evaluation of the controller law inside the run:
    a sampled block's law runs once per sample plus once at initialization, and the
    law's share and the rest add up to the simulation's wall time."""
    import bench.__main__ as harness
    from diagrams.scenario import load_scenario

    monkeypatch.setattr(harness, "BUDGET_SCENARIOS", ("wu_lin_ex1_drrac",))
    out = tmp_path / "results.json"
    assert main(["--sections", "budget", "--repeat", "1", "--out", str(out)]) == 0
    row = json.loads(out.read_text())["budget"]["wu_lin_ex1_drrac"]
    scenario = load_scenario("wu_lin_ex1_drrac")
    samples = round(scenario.duration / scenario.controller.period)
    assert row["law_calls"] == samples + 1
    assert row["law_s"] + row["rest_s"] == pytest.approx(row["simulation_wall_s"], rel=1e-9)
    assert row["rtf_if_rest_were_free"] > row["simulation_rtf"]
    assert row["rtf_if_law_were_free"] > row["simulation_rtf"]
