"""Bad input never ends in a traceback, a hang or lost files (issue 9, findings 5-10):
values checked when the file is read, run budgets, joint limits, progress and Ctrl-C,
``reproduce`` isolating every scenario with a report that always matches its folders,
robot files loaded as Drake loads them."""

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from diagrams import cli, runner
from diagrams.cli import main
from diagrams.errors import ScenarioError
from diagrams.execution import execute
from diagrams.files import MANIFEST, remove_stale
from diagrams.robots import RobotModelError, RobotSource, add_robot_plant, make_controller_model
from diagrams.runner import reproduce
from diagrams.scenario import load_scenario, parse_scenario
from diagrams.simulation import simulate
from pydrake.geometry import Role
from pydrake.systems.framework import DiagramBuilder
from systems.resolved_acceleration.damping import GaussianShoulderDamping
from systems.common.validation import ParameterError

from model_helpers import TINY_PD_YAML, shipped

TINY = TINY_PD_YAML
#: A run of TINY that lasts tens of seconds on any machine (at most 0.1 ms steps), so an
#: interrupt or a kill always lands in the middle of it.
LONG = "duration: 110\nsimulation: {max_step: 1.0e-4, budget: {max_steps: 1.0e9}}"




def refused(text, field):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "x")
    message = str(info.value)
    assert info.value.field == field, message
    assert "\n" not in message and len(message) < 300, message
    return message


# ------------------------------------------------------- finding 5: values checked on reading


@pytest.mark.parametrize("name,edit,field", [
    ("puma_pd_gravity", ("  period: 0.003", "  period: 0.003\n  model: {payload_kg: .nan}"),
     "controller.model.payload_kg"),
    ("wu_lin_ex1_drrac", ("  sigma_0: 0.02", "  sigma_0: 0.02\n  model: {mass_scale: .inf}"),
     "controller.model.mass_scale"),
    ("wu_lin_ex1_drrac", ("sigma_0: 0.02", "sigma_0: 1e-300"), "controller.sigma_0"),
    ("puma_ik_near_wrist", ("rpy: [-8.841847", "rpy: [.inf"), "command.rpy[0]"),
    ("three_link_mrac", ("R_gains: [2.0,", "R_gains: [1.0e300,"), "controller.R_gains[0]"),
    ("puma_pd_gravity", ("  reflected_inertia: true",
                         "  reflected_inertia: true\n  packages: {1: here}"), "robot.packages"),
    ("puma_pd_gravity", ("name: puma_pd_gravity", "name: " + "a" * 250), "name"),
    ("puma_pd_gravity", ("duration: 4.0", "duration: 4.0\nsimulation: {log_period: .nan}"),
     "simulation.log_period"),
    ("puma_pd_gravity", ("K_P: [400", "K_P: [-400"), "controller.K_P"),
    ("puma_pd_gravity", ("K_P: [400", "K_P: [true"), "controller.K_P[0]"),
])
def test_values_that_crashed_later_are_refused_when_read(name, edit, field):
    refused(shipped(name, edit), field)


def test_a_tiny_sigma_0_is_a_parameter_error_of_the_schedule():
    with pytest.raises(ParameterError) as info:
        GaussianShoulderDamping(sigma_0=1e-300)
    assert info.value.parameter == "sigma_0"


def test_a_run_that_stops_before_two_samples_has_a_status_and_no_metrics(tmp_path):
    """Adaptation gains of 1e15 and no voltage rating (the thesis's runs have none; a
    saturation would keep the run bounded): the run stops at t = 0; metrics must not
    crash."""
    text = shipped("three_link_mrac", ("R_gains: [2.0, 3.0, 1.0]",
                                       "R_gains: [1.0e15, 1.0e15, 1.0e15]"),
                   ("duration: 8.0", "duration: 0.05"))
    outcome = runner.run_scenario(parse_scenario(text, "x"), tmp_path)
    assert outcome.status != "ok" and outcome.metrics == {}
    record = json.loads((tmp_path / "three_link_mrac" / "metrics.json").read_text())
    assert record["status"] == outcome.status


# ------------------------------------------------------------------- finding 6: budgets


def test_a_long_duration_is_refused_unless_the_budget_is_raised():
    message = refused(TINY.replace("duration: 1.5", "duration: 1e9"), "duration")
    assert "simulation.budget.max_duration_s" in message
    longer = TINY.replace("duration: 1.5", "duration: 1e9\nsimulation: {budget: "
                                           "{max_duration_s: 2e9, max_steps: 1e15}}")
    assert parse_scenario(longer, "x").duration == 1e9


@pytest.mark.parametrize("simulation,expected", [
    ("{plant_time_step: -0.001}", "expected a step >= 0 s"),
    ("{plant_time_step: 1.5}", "shorter than the 1.5 s run"),
    ("{plant_time_step: 1.0e-9}", "simulation.budget.max_steps"),
    ("{plant_time_step: 0.001, plant_approximation: implicit}", "['tamsi', 'sap', 'similar', "
                                                                "'lagged']"),
])
def test_a_bad_plant_time_step_is_refused_when_read(simulation, expected):
    field = ("simulation.plant_approximation" if "approximation" in simulation
             else "simulation.plant_time_step")
    message = refused(TINY.replace("duration: 1.5", f"duration: 1.5\nsimulation: {simulation}"),
                      field)
    assert expected in message


def test_a_plant_time_step_is_refused_for_a_family_without_a_discrete_plant():
    text = shipped("puma_ik_near_wrist") + "\nsimulation: {plant_time_step: 0.001}\n"
    assert "DISCRETE_PLANT" in refused(text, "simulation.plant_time_step")


def test_a_plant_time_step_over_the_budget_is_named_before_the_run_starts():
    """A budget lowered after reading (as a sweep does) is held by ``check_run_size``,
    which names the plant's step, not the controller's period."""
    scenario = parse_scenario(TINY.replace("duration: 1.5", "duration: 1.5\nsimulation: "
                                           "{plant_time_step: 0.001}"), "x")
    built = __import__("diagrams.experiments", fromlist=["family"]).family(scenario).build(
        scenario)
    assert built.plant.time_step() == 0.001
    scenario.simulation.budget.max_steps = 1000  # 1.5 s / 1 ms = 1500 steps
    from diagrams.scenario import check_run_size
    with pytest.raises(ScenarioError) as info:
        check_run_size(scenario, built.diagram)
    assert info.value.field == "simulation.plant_time_step"


@pytest.mark.parametrize("edit,field", [
    (("duration: 1.5", "duration: 1.5\nsimulation: {max_step: 1e-300}"), "simulation.max_step"),
    (("duration: 1.5", "duration: 1.5\nsimulation: {log_period: 1e-9}"),
     "simulation.log_period"),
])
def test_a_tiny_step_is_refused_when_read(edit, field):
    message = refused(TINY.replace(*edit), field)
    assert "simulation.budget.max_steps" in message


@pytest.mark.parametrize("name,edit,field", [
    ("puma_pd_gravity", ("period: 0.003", "period: 1e-300"), "controller.period"),
    ("t3_776_mrac_50hz", ("refresh_rate_hz: 50.0", "refresh_rate_hz: 1.0e9"),
     "controller.refresh_rate_hz"),
    ("t3_776_mrac_delay", ("measurement_delay_s: 0.001", "measurement_delay_s: 1.0e-9"),
     "controller.measurement_delay_s"),
])
def test_a_run_with_too_many_samples_is_refused_before_it_starts(name, edit, field):
    scenario = parse_scenario(shipped(name, edit), name)
    with pytest.raises(ScenarioError) as info:
        execute(scenario)
    assert info.value.field == field and "simulation.budget.max_steps" in str(info.value)
    scenario.simulation.budget.max_steps = 1e301  # raised: it would run (not run here)
    from diagrams.experiments import family
    from diagrams.scenario import check_run_size
    check_run_size(scenario, family(scenario).build(scenario).diagram)


def test_the_cli_refuses_an_oversized_run_with_exit_2_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(TINY.replace("period: 0.0", "period: 1e-12"))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: controller.period: ") and "\n" not in err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_run_that_takes_more_steps_than_its_budget_stops_with_a_status():
    scenario = parse_scenario(TINY, "x")
    from diagrams.experiments import family
    built = family(scenario).build(scenario)
    result = simulate(built.diagram, 1.5, built.context(), max_steps=10)
    assert result.status.startswith("budget: more than 10 steps")
    assert result.end_time_s < 1.5


@pytest.mark.parametrize("edit,field", [
    (("q: [20, -60, 60, 20, 30, 20]", "q: [720, -60, 60, 20, 30, 20]"), "initial.q"),
    (("configuration: ready", "q: [0, -90, 90, 0, 400, 0]"), "command.q"),
])
def test_joints_outside_their_limits_are_an_error_unless_allowed(edit, field):
    text = shipped("puma_pd_gravity", edit)
    scenario = parse_scenario(text, "x")
    from diagrams.experiments import family
    with pytest.raises(ScenarioError) as info:
        family(scenario).build(scenario)
    assert info.value.field == field and "robot.joint_limits: warn" in str(info.value)
    assert "outside its limits" in str(info.value)
    allowed = parse_scenario(text.replace("  reflected_inertia: true",
                                          "  reflected_inertia: true\n  joint_limits: warn"), "x")
    with pytest.warns(RuntimeWarning, match=f"{field}: joint 'joint"):
        family(allowed).build(allowed)
    refused(text.replace("  reflected_inertia: true",
                         "  reflected_inertia: true\n  joint_limits: maybe"), "robot.joint_limits")


def test_simulate_reports_progress_of_a_long_run_only():
    scenario = parse_scenario(TINY, "x")
    from diagrams.experiments import family
    built = family(scenario).build(scenario)
    seen = []
    simulate(built.diagram, 0.5, built.context(), progress=seen.append, progress_interval_s=0.0)
    assert seen and all(0 <= t <= 0.5 for t in seen) and seen == sorted(seen)
    quiet = []
    simulate(built.diagram, 0.5, built.context(), progress=quiet.append)
    assert quiet == []  # a short run prints nothing


def test_the_cli_run_prints_progress_on_stderr(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "PROGRESS_INTERVAL_S", 0.0)
    path = tmp_path / "s.yaml"
    path.write_text(TINY)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.startswith("tiny_pd: t = ")]
    assert lines and "of 1.5 s simulated" in lines[-1]
    assert captured.out.startswith("tiny_pd: ok")


def test_exit_1_for_a_failed_run_and_for_an_unexpected_error(tmp_path, capsys, monkeypatch):
    path = tmp_path / "s.yaml"
    path.write_text(TINY.replace("duration: 1.5", "duration: 1.5\nsimulation: "
                                                  "{state_bound: 0.01}"))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 1
    assert "bound:" in capsys.readouterr().out

    def boom(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(runner, "execute", boom)
    path.write_text(TINY)
    assert main(["run", str(path), "--out", str(tmp_path / "out2")]) == 1
    err = capsys.readouterr().err.strip()
    assert err == "tiny_pd: failed: ZeroDivisionError: float division by zero"


def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "diagrams", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _wait_for_line(stream, prefix, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = stream.readline()
        if not line:
            break
        if line.startswith(prefix):
            return line
    raise AssertionError(f"no line starting with {prefix!r}")


def test_ctrl_c_ends_a_run_with_one_line_exit_130_and_nothing_written(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(TINY.replace("name: tiny_pd", "name: long_pd")
                    .replace("duration: 1.5", LONG))
    proc = _start(["run", str(path), "--out", str(tmp_path / "out")], tmp_path)
    try:
        _wait_for_line(proc.stderr, "long_pd: t = ")  # a progress line: it is simulating
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert err.strip() == "interrupted: no result was written"
    out_dir = tmp_path / "out"
    assert not out_dir.exists() or list(out_dir.iterdir()) == []


def test_ctrl_c_ends_a_reproduce_with_the_rest_pending_in_the_report(tmp_path):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "a_quick.yaml").write_text(TINY.replace("name: tiny_pd", "name: a_quick"))
    (folder / "b_long.yaml").write_text(TINY.replace("name: tiny_pd", "name: b_long")
                                        .replace("duration: 1.5", LONG))
    out = tmp_path / "out"
    proc = _start(["reproduce", "--scenarios", str(folder), "--out", str(out)], tmp_path)
    try:
        _wait_for_line(proc.stdout, "[1/2] a_quick: ok")
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert err.strip() == "interrupted: the report lists the scenarios not run as pending"
    summary = _report_matches_folders(out)
    assert summary["interrupted"] is True and summary["pending"] == ["b_long"]
    assert sorted(p.name for p in out.iterdir()) == ["a_quick", "index.html", MANIFEST,
                                                     "report.foundation.html", "summary.json"]


# --------------------------------------------- findings 7, 8, 10: reproduce and its report


def _report_matches_folders(out: Path) -> dict:
    """The report describes exactly the result folders of ``out``; returns the summary."""
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "index.html").read_text().endswith("</html>")
    hidden = [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert hidden == [], hidden
    results = {p.name for p in out.iterdir() if (p / "metrics.json").is_file()}
    rows = {s["folder"]: s for s in summary["scenarios"] if s["folder"]}
    earlier = {e["folder"]: e for e in summary["earlier_runs"]}
    assert results == {f for f, s in rows.items() if (out / f).is_dir()} | set(earlier)
    for folder, row in rows.items():
        if row["status"] == "pending":
            holds = "earlier run" if (out / folder / "metrics.json").is_file() else None
            assert row["folder_holds"] == holds, row
        else:
            record = json.loads((out / folder / "metrics.json").read_text())
            assert record["status"] == row["status"], (record, row)
    for folder, entry in earlier.items():
        assert json.loads((out / folder / "metrics.json").read_text())["status"] == entry["status"]
    return summary


def test_reproduce_isolates_any_exception_and_reports_one_failure_and_two_results(
        tmp_path, capsys, monkeypatch):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    for name in ("good_a", "broken", "good_b"):
        (folder / f"{name}.yaml").write_text(TINY.replace("name: tiny_pd", f"name: {name}"))
    original = runner.execute

    def execute_or_fail(scenario, **kwargs):  # an exception none of the three types
        if scenario.name == "broken":
            raise ZeroDivisionError("float division by zero")
        return original(scenario, **kwargs)

    monkeypatch.setattr(runner, "execute", execute_or_fail)
    out = tmp_path / "out"
    assert main(["reproduce", "--scenarios", str(folder), "--out", str(out)]) == 1
    summary = _report_matches_folders(out)
    status = {s["scenario"]: s["status"] for s in summary["scenarios"]}
    assert status == {"broken": "failed: ZeroDivisionError: float division by zero",
                      "good_a": "ok", "good_b": "ok"}
    assert summary["failed"] == ["broken"] and summary["pending"] == []
    assert "1 failed: broken" in capsys.readouterr().out


def test_output_names_are_checked_and_other_folders_never_touched(tmp_path):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    for file_name in ("..yaml", "summary.json.yaml", "index.html.yaml", ".hidden.yaml",
                      "good.yaml"):
        (folder / file_name).write_text(TINY.replace("name: tiny_pd\n", ""))
    (folder / "slash.yaml").write_text(TINY.replace("name: tiny_pd", "name: a/b"))
    (folder / "twin.yaml").write_text(TINY.replace("name: tiny_pd", "name: good"))
    out = tmp_path / "out"
    (out / "mine").mkdir(parents=True)
    (out / "mine" / "data.txt").write_text("mine")
    (out / "notes.txt").write_text("notes")
    assert main(["reproduce", "--scenarios", str(folder), "--out", str(out)]) == 1
    summary = _report_matches_folders(out)
    rows = {s["scenario"]: s for s in summary["scenarios"]}
    for stem in (".", "summary.json", "index.html", ".hidden"):
        assert rows[stem]["status"].startswith("failed: name: expected letters"), rows[stem]
        assert rows[stem]["folder"] is None
    assert rows["good"]["status"] == "ok"
    assert rows["slash"]["status"].startswith("failed: name: expected letters")
    assert rows["twin"]["status"] == "failed: name: 'good' is also the name of good.yaml"
    assert rows["twin"]["folder"] is None
    assert (out / "mine" / "data.txt").read_text() == "mine"
    assert (out / "notes.txt").read_text() == "notes"
    assert sorted(p.name for p in out.iterdir()) == [
        "good", "index.html", MANIFEST, "mine", "notes.txt", "report.foundation.html",
        "report.unknown.html", "slash", "summary.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scenarios"]


def test_a_reproduce_of_a_subset_keeps_the_rows_of_the_other_folders(tmp_path):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    for name in ("first", "second"):
        (folder / f"{name}.yaml").write_text(TINY.replace("name: tiny_pd", f"name: {name}")
                                             .replace("duration: 1.5", "duration: 0.1"))
    out = tmp_path / "out"
    reproduce(out, folder=folder, animate=False)
    before = {s["scenario"]: s for s in json.loads((out / "summary.json").read_text())
              ["scenarios"]}
    assert [o.scenario for o in reproduce(out, folder=folder, only="second",
                                          animate=False)] == ["second"]
    summary = _report_matches_folders(out)
    rows = {s["scenario"]: s for s in summary["scenarios"]}
    assert sorted(rows) == ["first", "second"] and summary["earlier_runs"] == []
    assert rows["first"]["kept"] is True and rows["second"]["kept"] is False
    assert rows["first"]["ran_at"] == before["first"]["ran_at"]  # when it ran, not now
    assert rows["first"]["scenario_path"] == str((folder / "first.yaml").resolve())
    for key in ("status", "experiment", "variant", "final_joint_error_deg", "figures"):
        assert rows["first"][key] == before["first"][key], key
    assert "kept: the result of an earlier run" in (
        out / summary["pages"]["foundation"]).read_text()


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_remove_stale_deletes_only_temporaries_of_processes_that_ended(tmp_path):
    dead = _dead_pid()
    token = "manipulator-diagrams"
    stale = [f".a.{token}-tmp-{dead}-x1", f".a.{token}-old-{dead}-123",
             f".summary.json.{token}-tmp-{dead}-y", f".b.{token}-old-{dead}-link"]
    (tmp_path / stale[0]).mkdir()
    (tmp_path / stale[0] / "metrics.json").write_text("{}")
    (tmp_path / stale[1]).mkdir()
    (tmp_path / stale[2]).write_text("half")
    target = tmp_path.parent / f"{tmp_path.name}-target"  # a link is removed, not followed
    target.mkdir()
    (target / "canary").write_text("kept")
    (tmp_path / stale[3]).symlink_to(target)
    # a running process's temporaries, a user's files, and names like our temporaries
    # without the project's token (those of versions before it, or a user's) stay
    kept = [f".b.{token}-tmp-{os.getpid()}-z", ".mine", "a", "notes.tmp-1-2",
            f".a.tmp-{dead}-x1", f".a.old-{dead}-123", f".summary.json.tmp-{dead}-y"]
    for name in kept[:3]:
        (tmp_path / name).mkdir()
    for name in kept[3:]:
        (tmp_path / name).write_text("user")
    assert sorted(remove_stale(tmp_path)) == sorted(stale)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(kept)
    assert (target / "canary").read_text() == "kept"


def test_sigkill_in_the_middle_then_a_rerun_leaves_no_temporaries_and_a_matching_report(
        tmp_path):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "a_broken.yaml").write_text(TINY.replace("name: tiny_pd", "name: a_broken")
                                          .replace("K_P: [50]", "K_P: [x]"))
    (folder / "b_good.yaml").write_text(TINY.replace("name: tiny_pd", "name: b_good"))
    (folder / "c_long.yaml").write_text(TINY.replace("name: tiny_pd", "name: c_long")
                                        .replace("duration: 1.5", LONG))
    out = tmp_path / "out"
    proc = _start(["reproduce", "--scenarios", str(folder), "--out", str(out)], tmp_path)
    try:
        _wait_for_line(proc.stdout, "[2/3] b_good: ok")
        time.sleep(0.5)  # c_long is running
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
        proc.communicate()
    # what a kill while c_long was being written leaves: a hidden half-written folder
    (out / f".c_long.manipulator-diagrams-tmp-{proc.pid}-k9").mkdir()
    (out / f".c_long.manipulator-diagrams-tmp-{proc.pid}-k9" / "timeseries.npz").write_bytes(
        b"half")
    (out / f".summary.json.manipulator-diagrams-tmp-{proc.pid}-k9").write_text("{")
    summary = json.loads((out / "summary.json").read_text())  # written as results landed
    assert {s["scenario"]: s["status"][:7] for s in summary["scenarios"]} == {
        "a_broken": "failed:", "b_good": "ok", "c_long": "pending"}
    (folder / "c_long.yaml").write_text(TINY.replace("name: tiny_pd", "name: c_long"))
    outcomes = reproduce(out, folder=folder, animate=False)
    assert [o.status[:7] for o in outcomes] == ["failed:", "ok", "ok"]
    summary = _report_matches_folders(out)
    assert summary["pending"] == [] and summary["earlier_runs"] == []
    assert sorted(p.name for p in out.iterdir()) == [
        "a_broken", "b_good", "c_long", "index.html", MANIFEST, "report.foundation.html",
        "report.unknown.html", "summary.json"]


# -------------------------------------------------------------- finding 9: robot files


def _arm(tmp_path, extra_link2="", limits=None):
    """The planar two-link arm with ``extra_link2`` in link 2 (meshes beside the file)."""
    import trimesh

    from diagrams.robots import urdf_dir

    (tmp_path / "meshes").mkdir(exist_ok=True)
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    for suffix in ("stl", "obj"):
        box.export(tmp_path / "meshes" / f"box.{suffix}")
    import matplotlib.pyplot as plt
    plt.imsave(tmp_path / "meshes" / "skin.png", np.ones((4, 4, 3)))
    text = (urdf_dir() / "planar_2link.urdf").read_text()
    text = text.replace('<link name="link2">', '<link name="link2">' + extra_link2, 1)
    if limits is not None:
        text = text.replace('lower="-3.141592653589793" upper="3.141592653589793"', limits, 1)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    return path


def test_a_urdf_with_collision_meshes_and_plain_paths_loads_as_from_the_file(
        tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    absolute = str(tmp_path / "meshes" / "box.obj")
    path = _arm(tmp_path,
                '<visual><geometry><mesh filename="meshes/box.obj"/></geometry>'
                '<material name="skin"><texture filename="meshes/skin.png"/></material>'
                '</visual><visual><geometry><mesh filename="' + absolute + '"/></geometry>'
                '</visual><collision><geometry><mesh filename="meshes/box.stl"/></geometry>'
                '</collision>')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Drake's note on the texture it does not draw
        plant, scene_graph, robot = add_robot_plant(DiagramBuilder(), RobotSource(file=str(path)))
    assert plant.num_positions() == 2
    inspector = scene_graph.model_inspector()
    assert inspector.NumGeometriesWithRole(Role.kProximity) == 1  # the collision mesh


def test_inverted_joint_limits_are_an_error_naming_the_file_and_the_joint(tmp_path, capsys):
    path = _arm(tmp_path, limits='lower="1" upper="-1"')
    for load in (lambda: make_controller_model(RobotSource(file=str(path))),
                 lambda: add_robot_plant(DiagramBuilder(), RobotSource(file=str(path)))):
        with pytest.raises(RobotModelError) as info:
            load()
        assert info.value.field == "robot.file"
        assert str(path) in str(info.value) and "joint 'joint1'" in str(info.value)
        assert "lower limit 1 is above the upper limit -1" in str(info.value)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(TINY.replace("{name: planar_2link}", "{file: arm.urdf}"))
    assert main(["run", str(scenario), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: robot.file: ") and "joint 'joint1'" in err


CRASHING_FAMILY = '''
import dataclasses as dc
import os

from diagrams.experiments import joint_pd


@dc.dataclass(frozen=True)
class CrashingPd(joint_pd.JointPd):
    """A joint PD whose build ends its process (as a native crash would)."""


CONFIG = CrashingPd
SOURCE = joint_pd.SOURCE
metrics, figures = joint_pd.metrics, joint_pd.figures


def build(scenario, meshcat=None):
    os._exit(134)
'''


def test_a_worker_that_dies_fails_only_its_own_scenario(tmp_path, monkeypatch):
    (tmp_path / "crashing_family.py").write_text(CRASHING_FAMILY)
    monkeypatch.syspath_prepend(str(tmp_path))  # spawned workers inherit sys.path
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "crash.yaml").write_text(TINY.replace("name: tiny_pd", "name: crash")
                                       .replace("!JointPd", "!CrashingPd"))
    (folder / "good.yaml").write_text(TINY.replace("name: tiny_pd", "name: good"))
    out = tmp_path / "out"
    outcomes = reproduce(out, folder=folder, jobs=2, animate=False,
                         family_modules=("crashing_family",))
    assert [(o.scenario, o.status) for o in outcomes] == [
        ("crash", "failed: worker failed: its process died"), ("good", "ok")]
    _report_matches_folders(out)
