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
    from bench.__main__ import TARGETS
    targets = json.loads(out.read_text())["targets"]
    assert [r["target"] for r in targets] == [t[0] for t in TARGETS]
    blocks = [r for r in targets if r["target"] == TARGETS[1][0]][0]
    assert blocks["value"] == max(r["overhead_factor"] for r in results["blocks"].values())


def test_the_reproduce_memory_is_the_largest_process_of_its_tree():
    """The wrapper that runs ``reproduce`` reports the peak resident memory of the largest
    process it waited for: a child that allocates 80 MB reports at least that."""
    import subprocess

    from bench.__main__ import PEAK_WRAPPER, peak_rss_mb

    done = subprocess.run([sys.executable, "-c", PEAK_WRAPPER, sys.executable, "-c",
                           "x = bytearray(80 * 2**20); x[::4096] = b'1' * len(x[::4096])"],
                          capture_output=True, text=True)
    assert done.returncode == 0
    assert 80.0 <= peak_rss_mb(done.stderr) < 400.0
    assert peak_rss_mb("no such line") != peak_rss_mb("no such line")  # NaN: not measured


def test_the_bench_reads_the_phases_reproduce_prints():
    from bench.__main__ import phase_line
    from diagrams.cli import reproduce_phases

    line = reproduce_phases(10.0, {"scenarios": 40.0, "probes": 95.5}, 97.0)
    assert phase_line(f"report: x\n{line}\n") == {"total": 87.0, "scenarios": 30.0,
                                                   "probes": 55.5, "last_report": 1.5}
    # no probes ran (--no-falsify): all of it after the scenarios is the last report
    assert phase_line(reproduce_phases(0.0, {"scenarios": 5.0}, 6.0))["probes"] == 0.0
    assert phase_line("no such line") == {}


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


def test_the_targets_are_judged_from_the_sections_that_ran():
    """Each target of the speed issue from its section's figures: the slowest scenario of
    each kind, the largest block overhead, the floor and peer ratios, the reproduce wall
    time and memory; a section that did not run leaves its targets not measured."""
    from bench.__main__ import TARGETS, judge_targets

    results = {
        "floor": {"ours_over_cpp": 1.4},
        "blocks": {"a": {"overhead_factor": 1.5}, "b": {"overhead_factor": 2.5}},
        "scenarios": {"puma_ik_through_wrist": {"simulation_rtf": 6.0},
                      "ur5_ik_near_wrist": {"simulation_rtf": 4.0},
                      "planar_4link_clik_both": {"simulation_rtf": 30.0},
                      "trussarm_square_fine": {"simulation_rtf": 12.0},
                      "xarm7_drrac_pose": {"simulation_rtf": 3.5},
                      "three_link_mrac": {"simulation_rtf": 11.0},
                      "t3_776_mrac_50hz": {"simulation_rtf": 9.0},
                      "puma_pd_gravity": {"simulation_rtf": 0.1}},
    }
    rows = {r["target"]: r for r in judge_targets(results)}
    assert len(rows) == len(TARGETS)
    verdict = {k: r["verdict"] for k, r in rows.items()}
    names = [t[0] for t in TARGETS]
    assert verdict[names[0]] == "holds"                      # 1.4 <= 1.5
    assert verdict[names[1]] == "does not hold"              # the worst block, 2.5
    assert rows[names[2]]["value"] == 4.0 and verdict[names[2]] == "does not hold"
    assert rows[names[3]]["value"] == 12.0 and verdict[names[3]] == "holds"
    assert verdict[names[4]] == "holds"
    assert rows[names[5]]["value"] == 9.0 and verdict[names[5]] == "does not hold"
    for name in names[6:]:                                   # reproduce, peer: not run
        assert verdict[name] == "not measured" and rows[name]["value"] is None
    results["reproduce"] = {"wall_s": 44.0, "peak_rss_mb": 700.0}
    results["peer"] = {"ratio_peer_over_drake": 13.3, "max_abs_dq_rad": 1.7e-6}
    verdict = {r["target"]: r["verdict"] for r in judge_targets(results)}
    assert [verdict[n] for n in names[6:]] == ["holds", "holds", "holds", "does not hold"]


def test_a_section_whose_extra_is_missing_is_skipped_and_the_rest_written(tmp_path,
                                                                           monkeypatch):
    import bench.__main__ as harness

    def peer(repeat):
        raise ModuleNotFoundError("No module named 'roboticstoolbox'", name="roboticstoolbox")

    monkeypatch.setattr(harness, "peer", peer)
    out = tmp_path / "results.json"
    assert main(["--sections", "peer", "trussarm", "--repeat", "1", "--out", str(out)]) == 0
    results = json.loads(out.read_text())
    assert "roboticstoolbox" in results["skipped"]["peer"] and "peer" not in results
    assert results["trussarm"]["max_point_difference_m"] < 1e-9
    verdicts = {r["target"]: r["verdict"] for r in results["targets"]}
    assert verdicts["the peer ratio stays >= 10x"] == "not measured"
