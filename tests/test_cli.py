"""Scenario files and the command line: list, run, bad input (exit 2), atomic outputs."""

import json
import re
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.scenario import ScenarioError, load_scenario, parse_scenario, shipped_scenarios
from model_helpers import TINY_PD_YAML

GOOD = TINY_PD_YAML


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("edit,field", [
    (("duration: 1.5", "duration: 1.5\nspeed: 3"), "speed: unknown field"),
    (("K_P: [50]", "K_P: [fifty]"), r"controller.K_P\[0\]: expected a number"),
    (("duration: 1.5", "duration: soon"), "duration: expected a number"),
    (("duration: 1.5", "duration: -1"), "duration: expected a time > 0"),
    (("{name: planar_2link}", "{name: planar_9link}"), "robot.name: unknown robot 'planar_9link'"),
    (("{name: planar_2link}", "{name: planar_2link, end_effector: hand}"),
     "robot.end_effector: unknown frame 'hand'"),
    (("{name: planar_2link}", "{name: planar_2link, colour: red}"), "robot.colour: unknown field"),
    (("!JointPd", "!Magic"), "controller: unknown tag .!Magic.; expected one of !JointPd"),
    (("initial: {q: [10, 20]}", "initial: {q: [10, 20, 30]}"), "initial.q: expected 2 joint values"),
    (("period: 0.0", "period: -0.1"), "controller.period: expected a finite period >= 0"),
])
def test_bad_yaml_exits_2_naming_the_field(tmp_path, capsys, edit, field):
    path = write(tmp_path, GOOD.replace(*edit))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, "one line"
    assert re_search(field, err), err
    assert not out.exists() or not any(out.iterdir()), "nothing written on bad input"


def re_search(pattern, text):
    import re

    return re.search(pattern, text) is not None


def test_list_into_a_closed_pipe_ends_quietly():
    """``python -m diagrams list | head -1``: the reader has left (here before the first
    line: the pipe's read end is closed, so the first write fails); the command stops
    without an error message and exits 0 (the reader did not want the rest)."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        lister = subprocess.run([sys.executable, "-m", "diagrams", "list"], stdout=write_end,
                                stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(write_end)
    assert lister.returncode == 0, lister.stderr
    assert lister.stderr == ""


def test_malformed_yaml_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="malformed YAML"):
        parse_scenario("name: [unclosed", name="x")


def test_run_writes_metrics_figures_and_timeseries(tmp_path):
    path = write(tmp_path, GOOD)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    folder = out / "tiny_pd"
    metrics = json.loads((folder / "metrics.json").read_text())
    for key in ("scenario", "status", "duration_s", "wall_time_s"):
        assert key in metrics
    assert metrics["status"] == "ok" and metrics["duration_s"] == pytest.approx(1.5)
    # PD + exact gravity compensation converges to the command (planar arm: no gravity torque)
    assert metrics["final_joint_error_deg"] < 0.05
    data = np.load(folder / "timeseries.npz")
    assert data["state"].shape[1] == 4 and data["state_t"][-1] == pytest.approx(1.5, abs=0.01)
    assert (folder / "joints.png").stat().st_size > 1000
    # only finished folders are visible: no temporary names left behind; the manifest
    # says what the project wrote there
    assert sorted(p.name for p in out.iterdir()) == ["manipulator-diagrams.json", "tiny_pd"]


def test_rerun_replaces_the_folder_atomically(tmp_path):
    path = write(tmp_path, GOOD)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    (out / "tiny_pd" / "stale.txt").write_text("old")
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert not (out / "tiny_pd" / "stale.txt").exists()
    assert sorted(p.name for p in out.iterdir()) == ["manipulator-diagrams.json", "tiny_pd"]


def test_relative_robot_file_resolves_against_the_yaml(tmp_path):
    from diagrams.robots import urdf_dir

    (tmp_path / "arm.urdf").write_text((urdf_dir() / "planar_2link.urdf").read_text())
    text = GOOD.replace("{name: planar_2link}", "{file: arm.urdf, end_effector: tip}")
    scenario = load_scenario(str(write(tmp_path, text)))
    assert Path(scenario.robot.file) == (tmp_path / "arm.urdf").resolve()


def test_every_shipped_scenario_loads():
    names = shipped_scenarios()
    assert "puma_pd_gravity" in names
    for name in names:
        scenario = load_scenario(name)
        assert scenario.name == name and scenario.description


def test_shipped_puma_pd_scenario_runs_ok(tmp_path):
    """The foundation's 'done when': the shipped PUMA PD scenario, via the real CLI."""
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "diagrams", "run", "puma_pd_gravity",
                           "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "puma_pd_gravity" / "metrics.json").read_text())
    assert metrics["status"] == "ok"
    assert metrics["final_position_error_m"] < 1e-4
    assert metrics["residual_joint_speed"] < 1e-2
    bad = subprocess.run([sys.executable, "-m", "diagrams", "run", "no_such_scenario"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "no_such_scenario" in bad.stderr


def test_list_shows_descriptions(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "puma_pd_gravity" in out and "PUMA 560" in out


def test_reproduce_reports_a_broken_scenario_and_runs_the_others(tmp_path, capsys):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    write(folder, GOOD, "tiny_pd.yaml")
    write(folder, GOOD.replace("name: tiny_pd", "name: broken").replace("K_P: [50]", "K_P: [x]"),
          "broken.yaml")
    out = tmp_path / "out"
    assert main(["reproduce", "--scenarios", str(folder), "--out", str(out)]) == 1
    summary = json.loads((out / "summary.json").read_text())
    status = {s["scenario"]: s["status"] for s in summary["scenarios"]}
    assert status["tiny_pd"] == "ok"
    assert status["broken"].startswith("failed: controller.K_P[0]: expected a number")
    assert summary["failed"] == ["broken"]
    page = (out / summary["pages"]["foundation"]).read_text()  # the document's page
    assert "tiny_pd" in page and "tiny_pd/joints.png" in page
    assert "broken" in (out / summary["pages"]["unknown"]).read_text()
    assert json.loads((out / "broken" / "metrics.json").read_text())["status"].startswith("failed")
    lines = capsys.readouterr().out.strip().splitlines()
    assert any(line.startswith("[") and "broken: failed" in line for line in lines)
    # the last line says where the time went; its three parts add up to the whole
    parts = [float(x) for x in re.findall(r"([0-9.]+) s", lines[-1])]
    assert lines[-1].startswith("time: ") and len(parts) == 4
    assert abs(sum(parts[1:]) - parts[0]) <= 0.15 and min(parts) >= 0


def test_report_shows_the_paper_claims_in_their_section(tmp_path):
    from diagrams.report import write_report
    from diagrams.runner import RunOutcome

    def outcome(name, variant, rate):
        return RunOutcome(scenario=name, source="resolved_acceleration", status="ok",
                          duration_s=4.0, wall_time_s=1.0, figures=[],
                          metrics={"q4_q6_counter_rotation": rate},
                          experiment="wu_lin_ex3", variant=variant)

    # DARAC 0.2 rad/s vs DRRAC 0.05: only 4x, so the 10x claim must be reported as failing;
    # the runs are found by experiment and variant, whatever their file names
    write_report(tmp_path, [outcome("my_darac_copy", "darac", 0.2),
                            outcome("another_name", "drrac", 0.05)])
    summary = json.loads((tmp_path / "summary.json").read_text())
    section = (tmp_path / summary["pages"]["resolved_acceleration"]).read_text()
    row = section.split("joints 4 and 6 keep rotating")[1].split("</tr>")[0]
    assert "does not hold" in row
    tested = [r for r in summary["claims"] if r["holds"] is not None]
    assert len(tested) == 1 and tested[0]["holds"] is False
    assert summary["claims_failing"] == [tested[0]["claim"]]


def test_a_scenario_build_parses_the_robot_once_per_plant(monkeypatch):
    """Simulated plant + controller model: two parses, no throw-away plant."""
    import diagrams.robots as robots
    from diagrams.experiments import family

    calls = []
    original = robots.add_robot
    monkeypatch.setattr(robots, "add_robot", lambda *a, **k: calls.append(1) or original(*a, **k))
    for name in ("puma_pd_gravity", "wu_lin_ex1_drrac"):
        calls.clear()
        scenario = load_scenario(name)
        family(scenario).build(scenario)
        assert len(calls) == 2, name


def test_reproduce_in_parallel_matches_serial(tmp_path):
    from diagrams.runner import reproduce

    folder = tmp_path / "scenarios"
    folder.mkdir()
    write(folder, GOOD, "tiny_pd.yaml")
    write(folder, GOOD.replace("name: tiny_pd", "name: tiny_pd_b").replace("[30, -20]", "[-10, 40]"),
          "tiny_pd_b.yaml")
    serial = reproduce(tmp_path / "serial", folder=folder, jobs=1)
    parallel = reproduce(tmp_path / "parallel", folder=folder, jobs=2)
    assert [o.scenario for o in parallel] == [o.scenario for o in serial] == ["tiny_pd", "tiny_pd_b"]
    for a, b in zip(serial, parallel):
        assert a.status == b.status == "ok"
        assert a.metrics["final_joint_error_deg"] == b.metrics["final_joint_error_deg"]
    assert json.loads((tmp_path / "parallel" / "summary.json").read_text())["failed"] == []
    with pytest.raises(ValueError, match="jobs: expected a whole number >= 1"):
        reproduce(tmp_path / "x", folder=folder, jobs=0)


def test_a_second_reproduce_schedules_the_longest_runs_first(tmp_path):
    """The pool takes the scenarios in the order of the wall times an earlier run
    recorded (longest first); scenarios with no record (or an unreadable one) go first,
    in file-name order."""
    from diagrams.runner import longest_first

    todo = [(n, f"{n}.yaml", n) for n in ("a", "b", "c", "d", "e")]
    for name, wall in (("a", 1.0), ("b", 9.0), ("d", 4.0)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text(json.dumps({"wall_time_s": wall}))
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / "metrics.json").write_text("not json")
    assert [t[0] for t in longest_first(todo, tmp_path)] == ["c", "e", "b", "d", "a"]


def test_report_puts_variants_of_one_experiment_side_by_side(tmp_path):
    from diagrams.report import comparison_groups, render_document
    from diagrams.runner import RunOutcome

    def outcome(name, experiment, figures):
        return RunOutcome(scenario=name, source="resolved_acceleration", status="ok",
                          duration_s=1.0, wall_time_s=1.0, metrics={}, figures=figures,
                          experiment=experiment, variant=name[-5:])

    # grouped by the declared experiment, not by the names (ex2_darac is another experiment)
    items = [outcome("ex1_darac", "ex1", ["path.png", "q.png"]),
             outcome("ex1_drrac", "ex1", ["path.png"]),
             outcome("ex2_drrac", "ex2", ["path.png"]), outcome("ex1_rac", "", ["path.png"])]
    groups = comparison_groups(items)
    assert [[o.scenario for o in g] for g in groups] == [["ex1_darac", "ex1_drrac"]]
    for o in items:
        o.folder = o.scenario
    page = render_document("resolved_acceleration", items, [])
    row = page.split("id='cmp-ex1'")[1].split("</figure></div>")[0]
    assert "ex1_darac/path.png" in row and "ex1_drrac/path.png" in row
    assert "q.png" not in row                     # only figures both runs have
    assert page.count("src='ex1_darac/path.png'") == 1  # once: not repeated below
    assert "src='ex1_darac/q.png'" in page and "src='ex2_drrac/path.png'" in page
