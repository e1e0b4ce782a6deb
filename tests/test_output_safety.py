"""Nothing leaks, nothing is lost, nothing hangs: the output folders of ``run``,
``reproduce``, ``sweep`` and ``falsify`` are the user's too.

* the project writes and deletes only what its manifest says it wrote: a user's folder or
  file under one of its names is refused (exit 2, before anything runs) unless
  ``--force``; a user's hidden files named like old temporaries, a user's
  ``<family>.<name>.png`` and the targets of symbolic links survive;
* an ``--out`` that is a file or cannot be written is one line and exit 2, before anything
  runs, for every command;
* ``summary.json`` never contradicts a result folder: ``run`` into a report's folder
  rewrites that row, ``reproduce --only`` keeps the rows (and the claims) of the folders it
  did not repeat;
* a sweep's rows are bound to their scenario; pool workers die with their parent.
"""

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from diagrams import files, report, runner
from diagrams import sweep as sw
from diagrams.cli import main
from diagrams.errors import ScenarioError
from diagrams.files import MANIFEST, is_temporary
from model_helpers import TINY_PD_YAML

REPO = Path(__file__).resolve().parent.parent
TINY = TINY_PD_YAML.replace("duration: 1.5", "duration: 0.2")
# 0.2 s: the arm does not settle (its task is not what these tests are about)
TINY += "task_expected: false\n"
LONG = "duration: 110\nsimulation: {max_step: 1.0e-4, budget: {max_steps: 1.0e9}}"


@pytest.fixture
def scenarios(tmp_path):
    """A folder of two tiny scenario files."""
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "tiny_pd.yaml").write_text(TINY)
    (folder / "tiny_b.yaml").write_text(TINY.replace("name: tiny_pd", "name: tiny_b"))
    return folder


def _reproduce(scenarios, out, *extra):
    return main(["reproduce", "--scenarios", str(scenarios), "--out", str(out),
                 "--no-falsify", *extra])


def _one_error_line(capsys, *parts):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    for part in parts:
        assert part in err[0], (part, err[0])
    return err[0]


def _tree(folder: Path) -> dict:
    """``{relative path: bytes or link target}`` of everything under ``folder``."""
    out = {}
    for root, dirs, names in os.walk(folder):
        for name in dirs + names:
            path = Path(root) / name
            rel = str(path.relative_to(folder))
            if path.is_symlink():
                out[rel] = "-> " + os.readlink(path)
            elif path.is_file():
                out[rel] = path.read_bytes()
    return out


def _no_temporaries(folder: Path):
    return [p.name for p in folder.iterdir() if is_temporary(p.name)]


@pytest.fixture
def no_runs(monkeypatch):
    """Fail the test if anything is simulated."""
    def refuse(*args, **kwargs):
        raise AssertionError("a scenario ran although the output was refused")
    monkeypatch.setattr(runner, "execute", refuse)


# ----------------------------------------------------------------------------- A: user files


def test_a_user_folder_under_a_scenario_name_is_refused_before_anything_runs(
        scenarios, tmp_path, capsys, no_runs):
    out = tmp_path / "out"
    (out / "tiny_pd").mkdir(parents=True)
    (out / "tiny_pd" / "thesis.tex").write_text("mine")
    before = _tree(out)
    assert _reproduce(scenarios, out, "--only", "tiny_pd") == 2
    _one_error_line(capsys, str(out / "tiny_pd"), "did not write", "--force")
    assert main(["run", str(scenarios / "tiny_pd.yaml"), "--out", str(out)]) == 2
    _one_error_line(capsys, str(out / "tiny_pd"))
    assert _tree(out) == before  # nothing written, nothing deleted


def test_with_force_the_user_folder_is_replaced(scenarios, tmp_path):
    out = tmp_path / "out"
    (out / "tiny_pd").mkdir(parents=True)
    (out / "tiny_pd" / "thesis.tex").write_text("mine")
    assert _reproduce(scenarios, out, "--only", "tiny_pd", "--force") == 0
    assert sorted(p.name for p in (out / "tiny_pd").iterdir())[0] != "thesis.tex"
    assert not (out / "tiny_pd" / "thesis.tex").exists()
    assert "tiny_pd" in json.loads((out / MANIFEST).read_text())["entries"]
    assert _reproduce(scenarios, out, "--only", "tiny_pd") == 0  # ours now: no --force


def test_hidden_files_named_like_old_temporaries_survive(scenarios, tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "out"
    out.mkdir()
    names = [f".tiny_pd.tmp-{dead.pid}-notes", f".tiny_pd.old-{dead.pid}-1",
             f".summary.json.tmp-{dead.pid}-x", f".index.html.old-{dead.pid}-y"]
    (out / names[0]).mkdir()
    (out / names[0] / "draft.txt").write_text("mine")
    for name in names[1:]:
        (out / name).write_text("mine")
    assert _reproduce(scenarios, out) == 0
    assert main(["run", str(scenarios / "tiny_b.yaml"), "--out", str(out)]) == 0
    assert (out / names[0] / "draft.txt").read_text() == "mine"
    for name in names[1:]:
        assert (out / name).read_text() == "mine"
    assert _no_temporaries(out) == []


def _truss_outcomes(errors=(0.09, 0.035, 0.018, 0.012, 0.009, 0.002)):
    from diagrams.experiments import trussarm

    return [runner.RunOutcome(
        scenario=f"trussarm_velocity_nt{n}", source="trussarm", status="ok",
        duration_s=6.28, wall_time_s=1.0, metrics={"velocity_tracking_error_norm": e},
        figures=[], experiment="trussarm_velocity", variant=f"nt{n}")
        for n, e in zip(trussarm.VELOCITY_POINTS, errors)]


def test_a_users_family_figures_survive_and_are_never_overwritten(tmp_path):
    drawn = "trussarm.velocity_error_vs_points.png"
    (tmp_path / "trussarm.foo.png").write_bytes(b"mine")
    (tmp_path / "resolved_acceleration.mine.png").write_bytes(b"mine too")
    report.write_report(tmp_path, _truss_outcomes())
    assert (tmp_path / drawn).stat().st_size > 1000  # ours: drawn, then removed
    report.write_report(tmp_path, _truss_outcomes()[:1])
    assert not (tmp_path / drawn).exists()
    assert (tmp_path / "trussarm.foo.png").read_bytes() == b"mine"
    assert (tmp_path / "resolved_acceleration.mine.png").read_bytes() == b"mine too"
    # a user's file under the very name the report would draw: left alone, not shown
    (tmp_path / drawn).write_bytes(b"my own plot")
    report.write_report(tmp_path, _truss_outcomes())
    assert (tmp_path / drawn).read_bytes() == b"my own plot"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [f["file"] for f in summary["figures_not_written"]] == [drawn]
    assert drawn not in summary["figures"] and drawn not in (tmp_path / "index.html").read_text()
    report.write_report(tmp_path, _truss_outcomes()[:1])  # and never deleted
    assert (tmp_path / drawn).read_bytes() == b"my own plot"


@pytest.mark.parametrize("name", ["index.html", "summary.json"])
def test_a_users_report_files_are_refused_and_survive(scenarios, tmp_path, capsys, name,
                                                     no_runs):
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text("<p>my notes</p>" if name == "index.html" else '{"mine": 1}')
    before = _tree(out)
    assert _reproduce(scenarios, out) == 2
    _one_error_line(capsys, str(out / name), "did not write")
    assert _tree(out) == before


def test_a_users_falsify_table_is_refused_before_the_probes_run(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "falsify.csv").write_text("my,own,table\n")
    assert main(["falsify", "--only", "no such claim", "--out", str(out)]) == 2
    _one_error_line(capsys, str(out / "falsify.csv"), "did not write")
    assert (out / "falsify.csv").read_text() == "my,own,table\n"


def test_a_corrupt_manifest_is_refused(scenarios, tmp_path, capsys, no_runs):
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST).write_text("my own notes")
    assert _reproduce(scenarios, out) == 2
    _one_error_line(capsys, str(out / MANIFEST), "is not the list")
    assert main(["run", str(scenarios / "tiny_pd.yaml"), "--out", str(out)]) == 2
    assert (out / MANIFEST).read_text() == "my own notes"


def test_a_folder_of_a_version_before_manifests_is_recognised(scenarios, tmp_path):
    out = tmp_path / "out"
    assert _reproduce(scenarios, out) == 0
    (out / MANIFEST).unlink()  # as an older version left it
    assert _reproduce(scenarios, out, "--only", "tiny_pd") == 0  # no --force needed
    entries = json.loads((out / MANIFEST).read_text())["entries"]
    assert {"tiny_pd", "tiny_b", "index.html", "summary.json"} <= set(entries)
    # but a folder holding a user's file too is not taken for a result
    (out / MANIFEST).unlink()
    (out / "tiny_b" / "notes.txt").write_text("mine")
    assert _reproduce(scenarios, out) == 2
    assert (out / "tiny_b" / "notes.txt").read_text() == "mine"


# ----------------------------------------------------------------------------- symlinks


def _canary(tmp_path) -> Path:
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "canary.txt").write_text("precious")
    (target / "metrics.json").write_text('{"scenario": "tiny_pd", "status": "ok"}')
    return target


def test_a_symlinked_result_folder_is_refused_and_its_target_never_deleted(
        scenarios, tmp_path, capsys):
    target = _canary(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "tiny_pd").symlink_to(target)
    assert _reproduce(scenarios, out) == 2
    _one_error_line(capsys, str(out / "tiny_pd"), "symbolic link")
    assert main(["run", str(scenarios / "tiny_pd.yaml"), "--out", str(out)]) == 2
    assert (out / "tiny_pd").is_symlink()
    # with --force the link itself is replaced; its target is left as it was
    before = _tree(target)
    assert _reproduce(scenarios, out, "--force") == 0
    assert not (out / "tiny_pd").is_symlink() and (out / "tiny_pd" / "metrics.json").is_file()
    assert _tree(target) == before
    assert _no_temporaries(out) == [] and not [p for p in out.iterdir() if p.is_symlink()]
    # and a link put in place of a folder the project wrote is foreign again
    shutil.rmtree(out / "tiny_b")
    (out / "tiny_b").symlink_to(target)
    assert main(["run", str(scenarios / "tiny_b.yaml"), "--out", str(out)]) == 2
    assert main(["run", str(scenarios / "tiny_b.yaml"), "--out", str(out), "--force"]) == 0
    assert _tree(target) == before and _no_temporaries(out) == []


def test_a_symlinked_report_file_is_refused_and_its_target_kept(scenarios, tmp_path):
    target = _canary(tmp_path) / "canary.txt"
    out = tmp_path / "out"
    out.mkdir()
    (out / "index.html").symlink_to(target)
    assert _reproduce(scenarios, out) == 2
    assert _reproduce(scenarios, out, "--force") == 0
    assert not (out / "index.html").is_symlink() and target.read_text() == "precious"


# ------------------------------------------------------------------- hypothesis: any state

_STATES = ("absent", "user file", "user folder", "link to folder", "link to file")


@settings(max_examples=20, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(states=st.fixed_dictionaries({
    name: st.sampled_from(_STATES)
    for name in ("result", "index.html", "summary.json", "trussarm.x.png", MANIFEST)}),
    force=st.booleans())
def test_whatever_the_folder_holds_nothing_of_the_user_is_lost(tmp_path_factory, states,
                                                              force):
    """The writers of :mod:`diagrams.files` on a folder holding a user's files, folders and
    links under the project's names: without ``force`` every one of them is refused and
    survives byte for byte; with ``force`` they may be replaced, but the links' targets
    never change."""
    base = tmp_path_factory.mktemp("state")
    out, target = base / "out", base / "target"
    out.mkdir()
    target.mkdir()
    (target / "canary.txt").write_text("precious")
    for name, state in states.items():
        path = out / name
        if state == "user file":
            path.write_text("mine")
        elif state == "user folder":
            path.mkdir()
            (path / "mine.txt").write_text("mine")
        elif state == "link to folder":
            path.symlink_to(target)
        elif state == "link to file":
            path.symlink_to(target / "canary.txt")
    before, targets = _tree(out), _tree(target)
    if states[MANIFEST] == "user folder" or (states[MANIFEST] != "absent" and not force):
        with pytest.raises(ScenarioError, match=MANIFEST):  # even forced: not replaced
            files.owned(out, force)
        with pytest.raises(ScenarioError, match=MANIFEST):
            files.write_owned(out / "index.html", lambda p: files.write_text(p, "ours"),
                              "report", force)
        assert _tree(out) == before and _tree(target) == targets
        return
    refused = []

    def attempt(write):
        try:
            write()
        except ScenarioError:
            refused.append(True)

    def publish():
        tmp = files.temporary_dir(out, "result")
        (tmp / "metrics.json").write_text("{}")
        try:
            files.publish_owned(tmp, out / "result", force=force)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    attempt(publish)
    for name in ("index.html", "summary.json", "trussarm.x.png"):
        attempt(lambda: files.write_owned(out / name, lambda p: files.write_text(p, "ours"),
                                          "report", force))
    files.remove_owned(out, "trussarm.x.png")
    files.remove_stale(out)
    assert _tree(target) == targets
    assert _no_temporaries(out) == []
    if not force:
        after = _tree(out)
        for rel, data in before.items():
            assert after.get(rel) == data, rel
        foreign = [n for n, s in states.items() if s != "absent" and n != MANIFEST]
        assert len(refused) == len(foreign)


# ----------------------------------------------------------------------------- B: --out


def test_an_out_that_is_a_file_is_one_line_and_exit_2_before_anything_runs(
        scenarios, tmp_path, capsys, no_runs):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    assert main(["run", str(scenarios / "tiny_pd.yaml"), "--out", str(afile)]) == 2
    _one_error_line(capsys, "--out", str(afile), "is a file, not a folder")
    assert _reproduce(scenarios, afile) == 2
    _one_error_line(capsys, "--out", str(afile), "is a file")
    assert main(["falsify", "--only", "no such claim", "--out", str(afile)]) == 2
    _one_error_line(capsys, "--out", str(afile), "is a file")
    assert main(["run", str(scenarios / "tiny_pd.yaml"), "--out", str(afile / "sub")]) == 2
    _one_error_line(capsys, "--out", "is a file, not a folder")
    tiny = str(scenarios / "tiny_pd.yaml")
    assert main(["sweep", tiny, "--param", "duration=0.1", "--out",
                 str(afile / "rows.csv")]) == 2
    _one_error_line(capsys, "--out", str(afile / "rows.csv"), "is a file, not a folder")
    assert main(["sweep", tiny, "--param", "duration=0.1", "--out", str(tmp_path)]) == 2
    _one_error_line(capsys, "--out", "is a folder, not a file")
    assert main(["sweep", tiny, "--param", "initial.q[0]=1,2", "--param", "initial.q[1]=1,2",
                 "--out", str(tmp_path / "m.csv"), "--map", str(afile / "m.png")]) == 2
    _one_error_line(capsys, "--map", "is a file, not a folder")
    assert afile.read_text() == "mine"


def test_the_cli_prints_no_traceback_for_an_out_that_is_a_file(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    for args in (["run", "puma_pd_gravity"], ["reproduce", "--only", "wu_lin_ex3"]):
        proc = subprocess.run([sys.executable, "-m", "diagrams", *args, "--out", str(afile)],
                              capture_output=True, text=True, timeout=120, cwd=REPO)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip() == f"error: --out: {str(afile)!r} is a file, not a folder"


def test_check_output_dir_refuses_what_cannot_be_written(tmp_path, monkeypatch):
    (tmp_path / "ok").mkdir()
    assert files.check_output_dir(tmp_path / "ok") == tmp_path / "ok"
    assert files.check_output_dir(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()  # checked, not made
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(ScenarioError, match="dangling symbolic link"):
        files.check_output_dir(tmp_path / "dangling")
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: False if "ok" in str(path)
                        else real_access(path, mode))
    with pytest.raises(ScenarioError, match=r"^--out: cannot write in .*ok'?: permission denied"):
        files.check_output_dir(tmp_path / "ok")
    with pytest.raises(ScenarioError, match=r"cannot make .*: cannot write in"):
        files.check_output_dir(tmp_path / "ok" / "sub")
    monkeypatch.setattr(os, "access", real_access)

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    with pytest.raises(ScenarioError, match="Read-only file system"):
        files.check_output_dir(tmp_path / "ok")
    with pytest.raises(ScenarioError, match=r"^--out: .*rows.csv.*Read-only file system"):
        files.check_output_file(tmp_path / "ok" / "rows.csv")


def _read_only_commands(tmp_path, scenarios):
    tiny = str(scenarios / "tiny_pd.yaml")
    return {"run": ["run", tiny, "--out", "{ro}"],
            "reproduce": ["reproduce", "--scenarios", str(scenarios), "--out", "{ro}",
                          "--no-falsify"],
            "sweep": ["sweep", tiny, "--param", "duration=0.1", "--out", "{ro}/rows.csv"],
            "falsify": ["falsify", "--only", "no such claim", "--out", "{ro}"]}


@pytest.mark.parametrize("command", ["run", "reproduce", "sweep", "falsify"])
def test_a_read_only_out_is_one_line_and_exit_2(tmp_path, scenarios, command):
    """As a user, a folder without write permission; as root (who may write anyway), a
    read-only bind mount in a mount namespace of the command's own (Linux, ``unshare``)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "kept.txt").write_text("mine")
    args = [a.replace("{ro}", str(ro)) for a in _read_only_commands(tmp_path, scenarios)[command]]
    python = [sys.executable, "-m", "diagrams", *args]
    if os.geteuid() != 0:
        ro.chmod(0o555)
        try:
            proc = subprocess.run(python, capture_output=True, text=True, timeout=120, cwd=REPO)
        finally:
            ro.chmod(0o755)
    else:
        if shutil.which("unshare") is None:
            pytest.skip("running as root without unshare: no read-only folder to test with")
        script = (f"mount --bind {ro} {ro} && mount -o remount,bind,ro {ro} {ro} "
                  "|| exit 99; exec \"$@\"")
        proc = subprocess.run(["unshare", "--mount", "--propagation", "private", "sh", "-c",
                               script, "sh", *python], capture_output=True, text=True,
                              timeout=120, cwd=REPO)
        if proc.returncode == 99 or "unshare:" in proc.stderr:
            pytest.skip(f"running as root and cannot make a read-only mount: {proc.stderr}")
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(err) == 1 and err[0].startswith("error: --out: ") and str(ro) in err[0], err
    assert "Read-only file system" in err[0] or "permission denied" in err[0], err
    assert sorted(p.name for p in ro.iterdir()) == ["kept.txt"]


# ----------------------------------------------------------------------------- C: the report


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def _consistent(out: Path) -> dict:
    """Every result folder the project wrote is a row whose status is its metrics.json's."""
    summary = _summary(out)
    entries = json.loads((out / MANIFEST).read_text())["entries"]
    ours = {n for n, e in entries.items() if e["kind"] == "result" and (out / n).is_dir()}
    rows = {s["folder"]: s for s in summary["scenarios"] if s["folder"]}
    assert set(rows) == ours and summary["earlier_runs"] == []
    for folder, row in rows.items():
        record = json.loads((out / folder / "metrics.json").read_text())
        assert record["status"] == row["status"], (folder, record["status"], row["status"])
    return summary


def _claims(summary) -> dict:
    return {r["key"]: (r["verdict"], r["measured"], r["margin"]) for r in summary["claims"]
            if r["key"].startswith("wu_lin.ex3")}


def test_run_and_reproduce_only_keep_the_report_consistent_with_every_folder(tmp_path):
    """reproduce both runs of Wu & Lin example 3, run one of them again (a copy stopped by
    a state bound) into the folder, then reproduce each of them alone: the report always
    lists both folders with their own status, and the claims of the kept run are judged
    again (the same as the full report's once both runs are as shipped)."""
    out = tmp_path / "out"
    assert main(["reproduce", "--only", "wu_lin_ex3", "--out", str(out), "--no-falsify"]) == 0
    full = _consistent(out)
    claims = _claims(full)
    assert claims and all(v[0] in ("holds", "fragile", "does not hold") for v in claims.values())

    bounded = tmp_path / "bounded.yaml"
    text = runner.shipped_scenarios()["wu_lin_ex3_darac"].read_text()
    bounded.write_text(text.replace("simulation: {accuracy: 1.0e-4}",
                                    "simulation: {accuracy: 1.0e-4, state_bound: 1.0}"))
    assert main(["run", str(bounded), "--out", str(out)]) == 1
    summary = _consistent(out)
    row = {s["scenario"]: s for s in summary["scenarios"]}["wu_lin_ex3_darac"]
    assert row["status"].startswith("bound: ") and row["kept"] is False
    assert row["scenario_path"] == str(bounded.resolve())
    assert all(v[0] == "not tested" for v in _claims(summary).values())  # darac not ok

    assert main(["reproduce", "--only", "wu_lin_ex3_drrac", "--out", str(out),
                 "--no-falsify"]) == 0
    summary = _consistent(out)
    rows = {s["scenario"]: s for s in summary["scenarios"]}
    assert rows["wu_lin_ex3_darac"]["kept"] is True
    assert rows["wu_lin_ex3_darac"]["status"].startswith("bound: ")
    assert all(v[0] == "not tested" for v in _claims(summary).values())

    assert main(["reproduce", "--only", "wu_lin_ex3_darac", "--out", str(out),
                 "--no-falsify"]) == 0
    summary = _consistent(out)
    rows = {s["scenario"]: s for s in summary["scenarios"]}
    assert rows["wu_lin_ex3_drrac"]["kept"] is True and rows["wu_lin_ex3_darac"]["kept"] is False
    assert rows["wu_lin_ex3_drrac"]["scenario_path"] == str(
        runner.shipped_scenarios()["wu_lin_ex3_drrac"].resolve())
    assert _claims(summary) == claims  # the kept run's claims judged again, as before


def test_run_into_a_report_folder_rewrites_its_row(scenarios, tmp_path):
    out = tmp_path / "out"
    assert _reproduce(scenarios, out) == 0
    bounded = tmp_path / "tiny_pd.yaml"
    bounded.write_text(TINY + "simulation: {state_bound: 0.3}\n")
    assert main(["run", str(bounded), "--out", str(out)]) == 1
    summary = _consistent(out)
    rows = {s["scenario"]: s for s in summary["scenarios"]}
    assert rows["tiny_pd"]["status"].startswith("bound: ") and summary["failed"] == ["tiny_pd"]
    assert rows["tiny_b"]["status"] == "ok" and rows["tiny_b"]["kept"] is True
    assert "bound: " in (out / summary["pages"]["foundation"]).read_text()


# ----------------------------------------------------------------------------- D: sweeps


def test_resuming_into_another_scenarios_sweep_file_is_refused(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "tiny.yaml").write_text(TINY)
    (b / "tiny.yaml").write_text(TINY.replace("K_D: [10]", "K_D: [12]"))  # same name
    (b / "other.yaml").write_text(TINY)                                   # same text
    rows = tmp_path / "rows.csv"
    params = ["--param", "duration=0.1,0.2", "--jobs", "0", "--out", str(rows)]
    assert main(["sweep", str(a / "tiny.yaml"), *params]) == 0
    capsys.readouterr()
    reference = rows.read_bytes()
    assert main(["sweep", str(b / "tiny.yaml"), *params]) == 2
    _one_error_line(capsys, "--out", str(rows), "another text of the scenario file")
    assert main(["sweep", str(b / "other.yaml"), *params]) == 2
    _one_error_line(capsys, "--out", str(rows), "another scenario")
    meta = json.loads(sw.meta_path(rows).read_text())
    sw.meta_path(rows).write_text(json.dumps(dict(meta, project_version="0.0.0")))
    assert main(["sweep", str(a / "tiny.yaml"), *params]) == 2
    _one_error_line(capsys, "another version of this project")
    sw.meta_path(rows).unlink()
    assert main(["sweep", str(a / "tiny.yaml"), *params]) == 2
    _one_error_line(capsys, "has no rows.csv.meta.json")
    assert rows.read_bytes() == reference
    sw.meta_path(rows).write_text(json.dumps(meta))
    assert main(["sweep", str(a / "tiny.yaml"), *params]) == 0  # its own: resumed
    assert "0 run now, 2 already there" in capsys.readouterr().out


def _children(pid: int) -> list:
    psutil = pytest.importorskip("psutil")
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


@pytest.mark.parametrize("command", ["sweep", "reproduce"])
def test_a_killed_parent_leaves_no_worker_running(tmp_path, command):
    psutil = pytest.importorskip("psutil")
    long = tmp_path / "scenarios"
    long.mkdir()
    for name in ("long_a", "long_b"):
        (long / f"{name}.yaml").write_text(TINY.replace("name: tiny_pd", f"name: {name}")
                                           .replace("duration: 0.2", LONG))
    if command == "sweep":
        args = ["sweep", str(long / "long_a.yaml"), "--param", "controller.K_D=[9],[10],[11]",
                "--jobs", "2", "--out", str(tmp_path / "rows.csv")]
    else:
        args = ["reproduce", "--scenarios", str(long), "--jobs", "2", "--out",
                str(tmp_path / "out"), "--no-falsify"]
    proc = subprocess.Popen([sys.executable, "-m", "diagrams", *args], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    children = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # two workers running (and the tracker)
            children = _children(proc.pid)
            workers = [c for c in children if "resource_tracker" not in " ".join(c.cmdline())]
            if len(workers) >= 2 and all(c.cpu_times().user > 0.5 for c in workers):
                break
            time.sleep(0.2)
        assert len(children) >= 2, children
        os.kill(proc.pid, signal.SIGKILL)  # the parent only, not its process group
        proc.wait(timeout=30)
        gone, alive = psutil.wait_procs(children, timeout=10)
        assert alive == [], [(p.pid, p.cmdline()) for p in alive]
    finally:
        for child in children:
            try:
                child.kill()
            except psutil.NoSuchProcess:
                pass
        if proc.poll() is None:
            proc.kill()
            proc.wait()
