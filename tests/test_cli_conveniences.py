"""Issue #27, item 6: ``run --set`` one-off edits, robot files named inside an installed
package, the wrist counter-rotation metric only for wrists that have that singularity,
and ``plots.joint_traces`` taking a ``Signal``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

from diagrams import plots
from diagrams.cli import EDITED_SUFFIX, main
from diagrams.execution import execute
from diagrams.experiments.resolved_acceleration import counter_rotating_wrist
from diagrams.falsify import run_probe
from diagrams.robots import RobotModelError, RobotSource, add_robot, example_robot_data_dir
from diagrams.scenario import parse_scenario, shipped_scenarios
from diagrams.simulation import Signal

UR5_FILE = "robots/ur_description/urdf/ur5_robot.urdf"

#: A 0.2 s joint PD step of the planar two-link arm: the cheapest run with a report row.
TINY = """name: tiny_pd
description: "two-link PD step"
experiment: tiny
robot: {name: planar_2link}
controller: !JointPd {K_P: [40, 20], K_D: [8, 4]}
initial: {q: [0, 0]}
command: {q: [10, 20]}
duration: 0.2
"""


# ----------------------------------------------------------------------------- run --set


@pytest.mark.parametrize("edit, named", [
    ("duration=-1", "--set duration=-1: duration: expected a time > 0 s"),
    ("nope=1", "--set nope: 'nope' is no field of the scenario"),
    ("duration=1,2", "--set duration: expected one value, got 2"),
    ("initial.q[5]=1", "--set initial.q[5]: initial.q has 2 values"),
    ("duration", "--set duration: expected NAME=VALUE"),
])
def test_a_bad_edit_exits_2_naming_it(tmp_path, capsys, edit, named):
    (tmp_path / "tiny.yaml").write_text(TINY)
    code = main(["run", str(tmp_path / "tiny.yaml"), "--set", edit, "--out",
                 str(tmp_path / "out")])
    assert code == 2
    assert capsys.readouterr().err.startswith(f"error: {named}")
    assert not (tmp_path / "out" / f"tiny_pd{EDITED_SUFFIX}").exists()


def test_run_set_writes_an_edited_row_beside_the_shipped_one(tmp_path, capsys):
    from diagrams import report
    from diagrams.runner import run_scenario

    (tmp_path / "tiny.yaml").write_text(TINY)
    out = tmp_path / "out"
    shipped = run_scenario(parse_scenario(TINY, name="tiny"), out, figures=False)
    report.write_report(out, [shipped])  # a folder holding a report of the shipped row
    code = main(["run", str(tmp_path / "tiny.yaml"), "--out", str(out),
                 "--set", "duration=0.1", "--set", "command.q[1]=30"])
    assert code in (0, 3)  # ok; the shortened step may not settle (task not achieved)
    record = json.loads((out / "tiny_pd-edited" / "metrics.json").read_text())
    assert record["edits"] == ["duration=0.1", "command.q[1]=30"]
    assert record["duration_s"] == pytest.approx(0.1)
    assert record["experiment"] == ""  # no claim or comparison reads an edited run
    # the shipped folder still holds the 0.2 s run
    assert json.loads((out / "tiny_pd" / "metrics.json").read_text())["duration_s"] \
        == pytest.approx(0.2)
    summary = json.loads((out / "summary.json").read_text())
    rows = {r["scenario"]: r for r in summary["scenarios"]}
    assert set(rows) == {"tiny_pd", "tiny_pd-edited"}
    assert rows["tiny_pd"]["duration_s"] == pytest.approx(0.2) and "edits" not in rows["tiny_pd"]
    assert rows["tiny_pd-edited"]["edits"] == record["edits"]
    assert "edited (duration=0.1, command.q[1]=30)" in "".join(
        p.read_text() for p in out.glob("*.html"))


def test_run_set_edits_exactly_as_a_falsifier_probe_does(tmp_path):
    """The same edit through ``run --set`` and through ``run_probe`` (the sweep's editor
    both): the same metrics, the edited duration simulated."""
    (tmp_path / "tiny.yaml").write_text(TINY)
    main(["run", str(tmp_path / "tiny.yaml"), "--out", str(tmp_path / "out"),
          "--set", "controller.K_P=[80,40]"])
    record = json.loads((tmp_path / "out" / "tiny_pd-edited" / "metrics.json").read_text())
    probe = run_probe(str(tmp_path / "tiny.yaml"), ("controller.K_P=[80,40]",))
    assert probe.status == "ok"
    for key in ("final_joint_error_deg", "max_torque"):
        assert record[key] == pytest.approx(probe.metrics[key], rel=1e-12)
    # doubled K_P: the first torque is K_P (q_d - q0), 80 N m/rad x 10 deg on joint 1
    assert record["max_torque"] >= 80 * np.radians(10) - 1e-9


# ----------------------------------------------------------------------------- package files


needs_erd = pytest.mark.skipif(example_robot_data_dir() is None,
                               reason="example-robot-data is not installed")

UR5_PD = """name: ur5_pkg
robot: {ROBOT}
controller: !JointPd
  K_P: [140, 180, 55, 15, 16, 1.1]
  K_D: [35, 49, 14, 3.9, 4.0, 0.27]
initial: {q: [0, -60, 60, -90, -90, 0]}
command: {q: [30, -90, 90, -60, -60, 30]}
duration: 0.05
"""


@needs_erd
def test_a_ur5_named_in_its_package_runs_as_the_catalogue_ur5():
    runs = {}
    for key, robot in (("catalogue", "{name: ur5}"),
                       ("package", f"{{package: example-robot-data, file: {UR5_FILE}}}"),
                       ("uri", f"{{file: 'package://example-robot-data/{UR5_FILE}'}}")):
        scenario = parse_scenario(UR5_PD.replace("{ROBOT}", robot), name="ur5_pkg")
        if key != "catalogue":
            assert Path(scenario.robot.file) == example_robot_data_dir() / UR5_FILE
        _, result, _ = execute(scenario)
        assert result.ok and result.end_time_s == pytest.approx(0.05)
        runs[key] = result.signals["state"]
    ref = runs["catalogue"]
    # PD from rest: every joint has moved toward its target, +30 deg or -30 deg
    moved = np.degrees(ref.data[-1, :6] - ref.data[0, :6])
    assert np.all(moved * np.array([1, -1, 1, 1, 1, 1]) > 0)
    for key in ("package", "uri"):
        assert np.array_equal(runs[key].t, ref.t)
        np.testing.assert_allclose(runs[key].data, ref.data, rtol=0, atol=1e-12)


@pytest.mark.parametrize("robot, field, detail", [
    ("{package: nope, file: x.urdf}", "robot.package", "unknown package 'nope'"),
    ("{file: 'package://nope/x.urdf'}", "robot.file", "unknown package 'nope'"),
    ("{package: example-robot-data, file: robots/none.urdf}", "robot.file",
     "no such file 'robots/none.urdf' in the package 'example-robot-data'"),
    ("{package: example-robot-data, file: " + "../" * 3 + "x.urdf}", "robot.file",
     "leaves the folder of the package"),
    ("{package: example-robot-data}", "robot.package", "give robot.file"),
])
@needs_erd
def test_a_bad_package_file_names_the_field(tmp_path, capsys, robot, field, detail):
    (tmp_path / "bad.yaml").write_text(UR5_PD.replace("{ROBOT}", robot))
    assert main(["run", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{field}: " in err and detail in err, err


@needs_erd
def test_a_package_file_keeps_the_confinement_of_any_file():
    """The package form finds the file; what the file names is checked as before: a
    ``package://`` of ``robot.packages`` resolves (and is allowed) as for a plain path."""
    plain = RobotSource(file=str(example_robot_data_dir() / UR5_FILE))
    packaged = RobotSource(package="example-robot-data", file=UR5_FILE)
    assert plain.resolve()[0] == packaged.resolve()[0]
    with pytest.raises(RobotModelError) as err:
        # an absolute path (built here: the repository's files cite no place outside it)
        RobotSource(package="example-robot-data", file=str(Path("/").joinpath("etc", "hosts"))).resolve()
    assert err.value.field == "robot.file"


# ----------------------------------------------------------------------------- wrist metric


def _plant(name):
    plant = MultibodyPlant(0.0)
    with pytest.warns() if name == "xarm7" else _nothing():
        add_robot(plant, RobotSource(name=name))
    plant.Finalize()
    return plant


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _tool_pose(plant, q, frame) -> RigidTransform:
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    return plant.GetFrameByName(frame).CalcPoseInWorld(ctx)


@needs_erd
def test_counter_rotation_is_a_null_motion_exactly_where_the_condition_says():
    """At the posture the test returns, q4 + d, q6 - d moves nothing (the null motion the
    metric measures); the UR5's axes 4 and 6 are parallel at q5 = 0 but 94.65 mm apart
    (ur5_robot.urdf), so the same motion translates its tool by 2 d sin(delta/2)."""
    delta = 0.3
    puma = _plant("puma560")
    q5 = counter_rotating_wrist(puma)
    assert q5 == pytest.approx(0.0, abs=1e-12)  # Wu & Lin's q5 = 0
    q = np.radians([10, -40, 30, 20, 0, 15])
    q[4] = q5
    p = q.copy()
    p[3] += delta
    p[5] -= delta
    a, b = _tool_pose(puma, q, "wrist_center"), _tool_pose(puma, p, "wrist_center")
    assert a.IsNearlyEqualTo(b, 1e-12)
    assert counter_rotating_wrist(_plant("t3_776")) is not None
    ur5 = _plant("ur5")
    assert counter_rotating_wrist(ur5) is None
    q = np.radians([10, -40, 30, 20, 0, 15])
    p = q.copy()
    p[3] += delta
    p[5] -= delta
    a, b = _tool_pose(ur5, q, "tool0"), _tool_pose(ur5, p, "tool0")
    np.testing.assert_allclose(a.rotation().matrix(), b.rotation().matrix(), rtol=0, atol=1e-12)
    assert np.linalg.norm(a.translation() - b.translation()) == pytest.approx(
        2 * 0.09465 * np.sin(delta / 2), rel=1e-9)
    assert counter_rotating_wrist(_plant("xarm7")) is None  # seven joints


@needs_erd
def test_the_metric_is_reported_for_the_puma_and_not_for_the_ur5():
    path = str(shipped_scenarios()["wu_lin_ex3_darac"])
    puma = run_probe(path, ("duration=0.05",))
    assert puma.status == "ok" and "q4_q6_counter_rotation" in puma.metrics
    ur5 = run_probe(path, ("duration=0.05", "robot.name=ur5", "robot.end_effector=tool0",
                           "initial.q=[0,-60,60,-90,-90,0]",
                           "command.position=[0.3,0.2,0.4]"))
    assert ur5.status == "ok", ur5.status
    assert "q4_q6_counter_rotation" not in ur5.metrics and "max_joint_speed" in ur5.metrics


# ----------------------------------------------------------------------------- plots


def test_joint_traces_takes_a_signal_as_t_or_as_values():
    t = np.linspace(0.0, 1.0, 11)
    data = np.column_stack([np.sin(t), t ** 2])
    signal = Signal(t, data)
    figures = [plots.joint_traces(signal, "angle (deg)", "from a Signal", scale=2.0),
               plots.joint_traces(t, signal, "angle (deg)", "from a Signal", scale=2.0),
               plots.joint_traces(None, signal, "angle (deg)", "from a Signal", scale=2.0),
               plots.joint_traces(t, data, "angle (deg)", "from a Signal", scale=2.0)]
    for fig in figures:
        ax = fig.axes[0]
        assert ax.get_ylabel() == "angle (deg)" and ax.get_title() == "from a Signal"
        lines = ax.get_lines()
        assert len(lines) == 2
        for j, line in enumerate(lines):
            np.testing.assert_array_equal(line.get_xdata(), t)
            np.testing.assert_array_equal(line.get_ydata(), 2.0 * data[:, j])


def test_joint_traces_refuses_what_it_cannot_plot():
    t = np.linspace(0.0, 1.0, 11)
    signal = Signal(t, np.ones((11, 2)))
    with pytest.raises(TypeError, match="values: t is a Signal"):
        plots.joint_traces(signal, np.ones((11, 2)), "y", "title")
    with pytest.raises(ValueError, match="t: 5 times for a Signal of 11 samples"):
        plots.joint_traces(t[:5], signal, "y", "title")
    with pytest.raises(TypeError, match="values: expected the values to plot"):
        plots.joint_traces(t, ylabel="y", title="title")
    with pytest.raises(ValueError, match=r"values: expected one row per time \(11 rows\)"):
        plots.joint_traces(t, np.ones((10, 2)), "y", "title")


def test_progress_is_a_bar_on_a_terminal_and_plain_lines_elsewhere():
    """reproduce's and sweep's progress: one plain line per item on a pipe or a log (what
    CI and the tests read), a tqdm bar on a terminal with each failure on its own line
    above it, closed once the last item is in."""
    import io

    from diagrams.cli import Progress

    lines = [("[1/3] a: ok (1.0 s)", False), ("[2/3] b: failed: boom (2.0 s)", True),
             ("[3/3] c: ok (1.5 s)", False)]
    plain = io.StringIO()
    p = Progress(plain)
    for i, (line, note) in enumerate(lines, 1):
        p.update(i, 3, line, note=note)
    assert not p.terminal and plain.getvalue().splitlines() == [l for l, _ in lines]

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    p = Progress(tty, "run")
    for i, (line, note) in enumerate(lines, 1):
        p.update(i, 3, line, note=note)
    text = tty.getvalue()
    assert p.terminal and not p.bar_open                        # closed after 3 of 3
    assert "[2/3] b: failed: boom (2.0 s)\n" in text             # the failure, kept
    assert "3/3" in text and "\r" in text                        # a bar redrawn in place
    assert "[1/3] a: ok (1.0 s)\n" not in text                   # ok items only on the bar
