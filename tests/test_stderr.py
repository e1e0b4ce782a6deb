"""What the command line prints on stderr (issue #24, "quiet, useful stderr").

* A model warning is one line, ``warning: <scenario>: <file or field>: <detail>``, printed
  once per command although several scenarios (and several worker processes) repeat it;
  Drake's and Meshcat's INFO lines are off unless ``--verbose``.
* A malformed scenario file, or a field the schema refuses, is reported as
  ``error: <file>:<line>:<column>: ...`` (exit status 2); the error carries the position
  as data (``path``, ``line``, ``column``), its message is unchanged.
* As a library, the warnings stay Python warnings of their own category, which a user's
  filters control.
"""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from diagrams.errors import ScenarioError
from diagrams.robots import ScenarioWarning
from diagrams.scenario import load_scenario, parse_scenario, scenarios_dir, written_at

ROOT = Path(__file__).resolve().parents[1]

#: Two scenarios of the published xArm7 (whose URDF has elements Drake ignores) and one
#: whose initial joints lie outside the PUMA's limits (``robot.joint_limits: warn``).
XARM = ("xarm7_clik_sphere", "xarm7_clik_sphere_unconstrained")
OUTSIDE_LIMITS = "puma_ik_near_wrist"


def _short_copy(name: str, folder: Path, duration: float) -> Path:
    """The shipped scenario ``name`` copied into ``folder`` with a shorter ``duration``."""
    text = (scenarios_dir() / f"{name}.yaml").read_text()
    text, count = re.subn(r"(?m)^duration: .*$", f"duration: {duration}", text)
    assert count == 1, name
    path = folder / f"{name}.yaml"
    path.write_text(text)
    return path


def _cli(*args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "diagrams", *args], cwd=cwd, text=True,
                          capture_output=True, timeout=240)


def test_reproduce_prints_each_model_warning_once_naming_scenario_and_file(tmp_path):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    for name in XARM:
        _short_copy(name, folder, 0.3)
    _short_copy(OUTSIDE_LIMITS, folder, 0.3)
    proc = _cli("reproduce", "--scenarios", str(folder), "--jobs", "2", "--no-falsify",
                "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode in (0, 3), proc.stdout + proc.stderr
    lines = proc.stderr.splitlines()
    # one line per warning: no source path or echoed source line, no INFO line
    assert lines and all(line.startswith("warning: ") for line in lines), proc.stderr
    assert not [line for line in lines if "INFO" in line], proc.stderr
    urdf = [line for line in lines if "xarm7.urdf: Drake ignored" in line]
    assert len(urdf) == 1, proc.stderr  # 2 scenarios, 2 workers, 3 parses each: once
    assert re.match(rf"warning: ({'|'.join(XARM)}): xarm7\.urdf: Drake ignored 14 "
                    r"unsupported element\(s\): 7 x .*friction", urdf[0]), urdf[0]
    limits = [line for line in lines if "outside its limits" in line]
    assert limits == [f"warning: {OUTSIDE_LIMITS}: initial.q: joint 'joint4' at -142.7 deg "
                      "is outside its limits [-110, 170] deg"], proc.stderr
    assert len(lines) == 2, proc.stderr


def test_verbose_brings_back_meshcat_info_lines(tmp_path):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    _short_copy("puma_pd_gravity", folder, 0.2)
    common = ("--scenarios", str(folder), "--no-falsify", "--force")
    quiet = _cli("reproduce", *common, "--out", str(tmp_path / "quiet"), cwd=tmp_path)
    assert quiet.returncode in (0, 3), quiet.stderr  # (3: 0.2 s is short of the target)
    # an animation was recorded (Meshcat started), and nothing said so
    assert (tmp_path / "quiet" / "puma_pd_gravity" / "animation.html").is_file()
    assert quiet.stderr == "", quiet.stderr
    loud = _cli("reproduce", "--verbose", *common, "--out", str(tmp_path / "loud"),
                cwd=tmp_path)
    assert loud.returncode in (0, 3), loud.stderr
    assert re.search(r"(?m)^INFO:drake:Meshcat listening for connections at http://",
                     loud.stderr), loud.stderr


def test_verbose_is_a_global_option_also_after_the_command():
    from diagrams.cli import build_parser

    assert build_parser().parse_args(["--verbose", "list"]).verbose is True
    assert build_parser().parse_args(["run", "x", "--verbose"]).verbose is True
    assert build_parser().parse_args(["reproduce"]).verbose is False


#: (file text, line, column, what the message says): a bad indentation, an unclosed
#: bracket, a tab, an unknown key (at the key), a wrong type and a bad value (at the value)
MALFORMED = {
    "indent": ("name: a\nrobot:\n  name: puma560\n   end_effector: x\n", 4, 16,
               "mapping values are not allowed here"),
    "bracket": ("name: a\nrobot: {name: puma560}\ninitial:\n  q: [1, 2, 3\nduration: 2\n",
                5, 9, "while parsing a flow sequence at line 4, column 6"),
    "tab": ("name: a\nrobot:\n\tname: puma560\n", 3, 1, "found character '\\t'"),
    "unknown": ("name: a\nrobot: {name: puma560}\ninitial:\n  q: [0, 0, 0, 0, 0, 0]\n"
                "  velocity: [1]\n", 5, 3, "initial.velocity: unknown field; expected one of"),
    "type": ("name: a\nrobot: {name: puma560}\nduration: soon\n", 3, 11,
             "duration: expected a number"),
    "value": ("name: a\nrobot:\n  name: puma560\n  gravity: [0, 0]\n", 4, 12,
              "robot.gravity: expected 3 values"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_bad_scenario_file_is_reported_at_its_line_and_column(tmp_path, case):
    text, line, column, says = MALFORMED[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(path))
    error = info.value
    assert (error.path, error.line, error.column) == (str(path), line, column), str(error)
    assert written_at(error) == f"{path}:{line}:{column}"
    assert says in str(error) and "\n" not in str(error), str(error)
    assert str(error) == f"{error.field}: {error.detail}"  # the message as before
    with pytest.raises(ScenarioError) as bare:  # the same text, from no file
        parse_scenario(text, "a")
    assert written_at(bare.value) == f"line:{line}:{column}"


def test_the_command_line_prints_file_line_and_column(tmp_path):
    text, line, column, says = MALFORMED["bracket"]
    (tmp_path / "my.yaml").write_text(text)
    proc = _cli("run", "my.yaml", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"error: my.yaml:{line}:{column}: scenario: malformed YAML")
    assert says in proc.stderr and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert not (tmp_path / "out").exists()


def test_library_users_filter_the_warnings_with_their_category():
    from diagrams.experiments import family

    text = (scenarios_dir() / "puma_pd_gravity.yaml").read_text().replace(
        "q: [20, -60, 60, 20, 30, 20]", "q: [20, -60, 60, 200, 30, 20]").replace(
        "  reflected_inertia: true", "  reflected_inertia: true\n  joint_limits: warn")
    scenario = parse_scenario(text, "mine")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        family(scenario).build(scenario)
    found = [w for w in caught if issubclass(w.category, ScenarioWarning)]
    assert len(found) == 1 and issubclass(found[0].category, RuntimeWarning)
    warning = found[0].message
    assert (warning.scenario, warning.where) == ("puma_pd_gravity", "initial.q")
    assert str(warning).startswith("puma_pd_gravity: initial.q: joint 'joint4' at 200 deg")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", ScenarioWarning)
        family(scenario).build(scenario)
    assert not [w for w in caught if issubclass(w.category, ScenarioWarning)]


def test_the_warning_records_of_a_killed_command_are_removed_by_the_next(tmp_path):
    """A command killed with SIGKILL cannot remove its folder of warning records; the next
    command removes it (its process is gone, it holds only empty 40-hex-digit records),
    and leaves alone a live command's folder and a folder holding anything else."""
    import os
    import subprocess
    import sys

    from diagrams.workers import RECORDS_PREFIX, remove_dead_records

    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    dead = tmp_path / f"{RECORDS_PREFIX}{gone.pid}-abc"
    dead.mkdir()
    (dead / ("0" * 40)).touch()
    mine = tmp_path / f"{RECORDS_PREFIX}{os.getpid()}-abc"  # a live command's
    mine.mkdir()
    other = tmp_path / f"{RECORDS_PREFIX}{gone.pid}-xyz"  # holds a file of someone else
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    assert remove_dead_records(str(tmp_path)) == [str(dead)]
    assert not dead.exists() and mine.is_dir() and (other / "notes.txt").is_file()
