"""Parameter sweeps (diagrams.sweep, ``python -m diagrams sweep``): value syntax, bad input
named before anything runs, failing variants as rows, identical rows from the process
pool and a Dask cluster, resuming after removed rows and after a kill, the stability map's
physics, and the exit codes."""

import csv
import os
import signal
import subprocess
import sys
import time
import json
from pathlib import Path

import numpy as np
import pytest

from diagrams import sweep as sw
from diagrams.cli import main
from diagrams.errors import ScenarioError
from diagrams.files import is_temporary
from model_helpers import TINY_PD_YAML

TINY = TINY_PD_YAML

#: Example 1's parameters (README), on a shorter run: 4 DRRAC variants of about 0.3 s.
DRRAC = ["controller.sigma_0=0.005,0.08", "controller.rho_max=0.01,0.04", "duration=2"]


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return str(path)


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def no_temporaries(folder):
    return [p.name for p in Path(folder).iterdir() if is_temporary(p.name)]


@pytest.fixture(scope="module")
def drrac_reference(tmp_path_factory):
    """Example 1 run in this process, one variant after the other: the reference file."""
    out = tmp_path_factory.mktemp("reference") / "drrac.csv"
    result = sw.sweep("wu_lin_ex2_drrac", DRRAC, out, jobs=0)
    return out, result


# ----------------------------------------------------------------------------- values


def test_value_syntax():
    p = sw.parse_param("controller.sigma_0=0.01,linspace(0.02,0.05,4),1e-3")
    assert p.segments == ["controller", "sigma_0"]
    assert p.values == [0.01, 0.02, 0.03, 0.04, 0.05, 0.001]  # rounded, YAML 1.2 numbers
    assert sw.parse_param("x=geomspace(0.001,0.1,3)").values == [0.001, 0.01, 0.1]
    lists = sw.parse_param("initial.q[1]=[0,10,0],[1,2,3];[4,5,6]")
    assert lists.segments == ["initial", "q", 1]
    assert lists.values == [[0, 10, 0], [1, 2, 3], [4, 5, 6]]
    assert sw.parse_param("controller.damping='a,b',yes,true").values == ["a,b", "yes", True]
    assert [sw.value_text(v) for v in (0.1, 3, True, [0, 1.5], "x")] == \
        ["0.1", "3", "true", "[0, 1.5]", "x"]
    for bad in ("novalue", "a=", "a=1,,2", "a=linspace(1,2)", "a=[1,2", "a=geomspace(0,1,3)",
                "a..b=1", "a={b: 1}"):
        with pytest.raises(ScenarioError, match=r"^--param"):
            sw.parse_param(bad)


@pytest.mark.parametrize("param,message", [
    ("controller.sigma_00=1", (r"--param controller.sigma_00: 'sigma_00' is no field of "
                               r"controller; expected one of \[.*'sigma_0'")),
    ("controller.sigma_0=abc", (r"--param controller.sigma_0=abc: controller.sigma_0: "
                                r"expected a number")),
    ("controller.sigma_0=-1,0.02", (r"--param controller.sigma_0=-1: controller.sigma_0: "
                                    r"expected a finite number > 0")),
    ("initial.q[6]=1", r"--param initial.q\[6\]: initial.q has 6 values in this scenario"),
    ("controller=1", r"--param controller: controller is a group of fields"),
    ("duration=linspace(1,2)", r"--param duration: cannot read the values"),
    ("robot.name.colour=red", r"--param robot.name.colour: robot.name is a single value"),
])
def test_bad_name_or_value_exits_2_naming_the_parameter(tmp_path, capsys, param, message):
    import re

    out = tmp_path / "rows.csv"
    assert main(["sweep", "wu_lin_ex2_drrac", "--param", param, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: --param"), err
    assert re.search(message, err), err
    assert not out.exists(), "nothing runs, nothing is written"


def test_overlapping_and_repeated_parameters_are_refused(tiny):
    with pytest.raises(ScenarioError, match=r"--param initial.q\[1\]: overlaps the swept"):
        sw.plan_sweep(tiny, ["initial.q=[1,2],[3,4]", "initial.q[1]=5,6"])
    with pytest.raises(ScenarioError, match="--param duration: given twice"):
        sw.plan_sweep(tiny, ["duration=1", "duration=2"])
    # a fixed edit first, then a swept item of the list it set: allowed
    plan = sw.plan_sweep(tiny, ["initial.q=[0,0]", "initial.q[1]=5,6"])
    assert [v.error for v in plan.variants] == ["", ""]
    assert "q: [0, 5]" in plan.variants[0].text.replace("\n", " ")


# ----------------------------------------------------------------------------- rows


def test_failing_variants_are_rows_with_their_status(tiny, tmp_path, capsys):
    """A variant rejected by the model's checks, one rejected only in combination with
    another parameter, and one that diverges: rows, while the others run."""
    out = tmp_path / "rows.csv"
    code = main(["sweep", tiny, "--jobs", "0", "--out", str(out),
                 "--param", "initial.q=[10,20],[10,20,30]",
                 "--param", "controller.period=0,0.5",
                 "--param", "duration=1.5,3",
                 "--param", "simulation.budget.max_duration_s=2,5",
                 "--param", "simulation.budget.max_steps=5000"])
    assert code == 1, "a row that is not ok: exit 1"
    rows = {int(r["index"]): r for r in read_rows(out)}
    assert sorted(rows) == list(range(16))
    status = {i: r["status"] for i, r in rows.items()}
    assert status[0] == status[1] == status[3] == "ok"  # q ok, continuous
    assert status[2] == ("invalid: duration: 3 s is over the budget of 2 s (raise "
                         "simulation.budget.max_duration_s to run it)")
    assert status[8] == "invalid: initial.q: expected 2 joint values, got 3"
    assert status[4].startswith("budget: more than 5e+03 steps")  # period 0.5 s diverges
    assert float(rows[4]["duration_s"]) < 1.5 and float(rows[0]["duration_s"]) == 1.5
    assert float(rows[0]["final_joint_error_deg"]) < 0.1
    assert rows[8]["final_joint_error_deg"] == ""  # no run, no metrics
    assert "16 rows" in capsys.readouterr().out
    assert no_temporaries(tmp_path) == []


def test_a_run_that_raises_is_a_failed_row(monkeypatch, tiny):
    plan = sw.plan_sweep(tiny, ["duration=1"])

    def boom(scenario):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(sw, "execute", boom)
    result = sw.sweep(tiny, ["duration=1"], None, jobs=0, plan=plan)
    assert result.rows[0]["status"] == "failed: RuntimeError: solver exploded"
    assert result.failed == [0]


# ----------------------------------------------------------------------------- executors


def test_process_pool_and_dask_cluster_give_identical_rows(drrac_reference, tmp_path):
    from dask.distributed import LocalCluster

    reference, result = drrac_reference
    assert [r["status"] for r in result.rows] == ["ok"] * 4
    sigma_small, sigma_large = result.rows[0], result.rows[2]  # rho_max 0.01 both
    assert sigma_small["min_sigma_min"] != sigma_large["min_sigma_min"]

    pool = tmp_path / "pool.csv"
    start = time.perf_counter()
    assert sw.sweep("wu_lin_ex2_drrac", DRRAC, pool, jobs=2).ran == [0, 1, 2, 3]
    pool_s = time.perf_counter() - start
    cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                           dashboard_address=None)
    try:
        dask = tmp_path / "dask.csv"
        start = time.perf_counter()
        got = sw.sweep("wu_lin_ex2_drrac", DRRAC, dask, scheduler=cluster.scheduler_address)
        dask_s = time.perf_counter() - start
    finally:
        cluster.close()
    assert [r["index"] for r in got.rows] == [0, 1, 2, 3]
    assert read_rows(pool) == read_rows(dask) == read_rows(reference)
    assert pool.read_bytes() == dask.read_bytes() == reference.read_bytes()
    print(f"4 rows: in-process {result.wall_time_s:.1f} s, pool {pool_s:.1f} s, "
          f"dask {dask_s:.1f} s")


def test_python_blocks_outlive_their_diagram_in_this_drake():
    """The reason pool workers are replaced (``sweep.RUNS_PER_WORKER``): a Python
    LeafSystem that went into a built diagram is never freed, even with no callback.
    When a Drake release fixes this, this test fails and the recycling can go."""
    import gc
    import weakref

    from pydrake.systems.framework import DiagramBuilder, LeafSystem

    class Block(LeafSystem):
        pass

    refs = []
    for _ in range(3):
        block = Block()
        refs.append(weakref.ref(block))
        builder = DiagramBuilder()
        builder.AddSystem(block)
        diagram = builder.Build()
        del block, builder, diagram
    gc.collect()
    assert sum(r() is not None for r in refs) == 3


def test_replaced_workers_give_the_same_rows(tiny, tmp_path, monkeypatch):
    """Every run on a fresh worker (one run per worker) writes the same file as the
    in-process sweep."""
    params = ["duration=0.3,0.4,0.5"]
    inline = tmp_path / "inline.csv"
    sw.sweep(tiny, params, inline, jobs=0)
    monkeypatch.setattr(sw, "RUNS_PER_WORKER", 1)
    made = []
    pool_type = sw.cf.ProcessPoolExecutor

    def spy(*args, **kwargs):  # the pool the sweep asks for (the executor replaces)
        made.append(kwargs.get("max_tasks_per_child"))
        return pool_type(*args, **kwargs)

    monkeypatch.setattr(sw.cf, "ProcessPoolExecutor", spy)
    fresh = tmp_path / "fresh.csv"
    assert sw.sweep(tiny, params, fresh, jobs=1).ran == [0, 1, 2]
    assert made == [1]
    assert fresh.read_bytes() == inline.read_bytes()


def test_dask_is_not_imported_without_a_scheduler(tiny, tmp_path):
    code = ("import sys; from diagrams import cli, sweep; "
            f"sweep.sweep({tiny!r}, ['duration=0.5'], {str(tmp_path / 'r.csv')!r}, jobs=0); "
            "assert not [m for m in sys.modules if m.startswith(('dask', 'distributed'))]")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


# ----------------------------------------------------------------------------- resume


def test_resume_runs_only_the_missing_rows(tiny, tmp_path, capsys):
    params = ["controller.K_P=[30],[50],[80]", "controller.K_D=[5],[10]"]
    full = tmp_path / "full.csv"
    first = sw.sweep(tiny, params, full, jobs=0)
    assert first.ran == list(range(6)) and first.skipped == []
    reference = full.read_bytes()

    lines = reference.decode().splitlines(keepends=True)  # header + 6 rows
    cut = tmp_path / "cut.csv"
    cut.write_text("".join(line for i, line in enumerate(lines) if i not in (2, 5)))
    sw.meta_path(cut).write_bytes(sw.meta_path(full).read_bytes())  # the same scenario's
    again = sw.sweep(tiny, params, cut, jobs=0)
    assert again.ran == [1, 4] and again.skipped == [0, 2, 3, 5]
    assert cut.read_bytes() == reference
    assert sw.sweep(tiny, params, cut, jobs=0).ran == []  # complete: nothing to do

    # the file of another sweep is refused, not mixed in
    assert main(["sweep", tiny, "--param", "controller.K_P=[30],[60],[80]", "--param",
                 "controller.K_D=[5],[10]", "--out", str(cut), "--jobs", "0"]) == 2
    err = capsys.readouterr().err
    assert "error: --out: " in err and "row 2 has controller.K_P='[50]', this sweep " \
        "'[60]': another sweep's file" in err, err
    assert cut.read_bytes() == reference


def test_killed_sweep_resumes_to_the_uninterrupted_file(drrac_reference, tmp_path):
    """SIGKILL a sweep (its process group) after its first rows, rerun: only the missing
    rows run and the file equals the uninterrupted one."""
    reference, _ = drrac_reference
    out = tmp_path / "killed.csv"
    args = [sys.executable, "-m", "diagrams", "sweep", "wu_lin_ex2_drrac", "--jobs", "1",
            "--out", str(out)] + [a for p in DRRAC for a in ("--param", p)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists() and len(read_rows(out)) >= 1:
                break
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    present = [int(r["index"]) for r in read_rows(out)]
    assert 1 <= len(present) < 4, present
    for row in read_rows(out):  # only complete rows
        assert row["status"] == "ok" and row["max_torque"] != ""
    result = sw.sweep("wu_lin_ex2_drrac", DRRAC, out, jobs=0)
    assert result.skipped == present
    assert result.ran == sorted(set(range(4)) - set(present))
    assert out.read_bytes() == reference.read_bytes()
    assert no_temporaries(tmp_path) == []


def test_parquet_rows_and_resume(tiny, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    params = ["duration=0.5,1", "controller.K_D=[5],[10]"]
    out = tmp_path / "rows.parquet"
    first = sw.sweep(tiny, params, out, jobs=0)
    table = pq.read_table(out)
    assert table.column("index").to_pylist() == [0, 1, 2, 3]
    assert table.column("duration").to_pylist() == [0.5, 0.5, 1.0, 1.0]
    assert table.column("status").to_pylist() == ["ok"] * 4
    reference = table.to_pylist()
    pq.write_table(table.filter(table.column("index").to_numpy() != 2), out)
    again = sw.sweep(tiny, params, out, jobs=0)
    assert again.ran == [2] and again.skipped == [0, 1, 3]
    assert pq.read_table(out).to_pylist() == reference
    assert first.rows[2]["final_joint_error_deg"] == again.rows[2]["final_joint_error_deg"]


# ----------------------------------------------------------------------------- examples


def test_t3_776_payload_example_on_a_short_run(tmp_path, capsys):
    """Example 2 (README) with --param duration=0.8: the payload step at 0.7 s is in."""
    out = tmp_path / "payload.csv"
    assert main(["sweep", "t3_776_mrac_200hz", "--jobs", "0", "--out", str(out),
                 "--param", "controller.reference.payload_step.mass_kg=0,4.53592",
                 "--param", "duration=0.8"]) == 0
    rows = read_rows(out)
    assert [r["controller.reference.payload_step.mass_kg"] for r in rows] == ["0", "4.53592"]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert [float(r["duration_s"]) for r in rows] == [0.8, 0.8]


def test_stability_map_runs_inside_the_estimate_converge_with_V_decreasing(tmp_path):
    """Example 3 on a 3 x 3 grid of initial errors of PUMA joint 2 (position, velocity)
    about the ready pose, under joint PD + gravity compensation sampled at 3 ms."""
    png = tmp_path / "map.png"
    made = sw.stability_map("puma_pd_gravity", [
        "initial.q=[0,-90,90,0,0,0]", "initial.q[1]=-210,-90,30",
        "initial.v=[0,0,0,0,0,0]", "initial.v[1]=-1500,0,1500"], tmp_path / "map.csv",
        png, jobs=0)
    region = made.region
    # the equilibrium found by the loop itself is the commanded ready pose at rest
    np.testing.assert_allclose(region.x_eq, np.deg2rad([0, -90, 90, 0, 0, 0] + [0] * 6),
                               atol=1e-9)
    assert np.all(np.linalg.eigvalsh(region.P) > 0)
    rows = made.result.rows
    V0 = np.array([r["map.V0"] for r in rows])
    assert not region.bounded and 0 < region.c < V0.max(), "a finite estimate, inside the grid"
    inside = [r for r in rows if r["map.inside"]]
    outside = [r for r in rows if not r["map.inside"]]
    assert len(inside) >= 3 and outside
    for r in inside:  # the physical claim: inside {V <= c}, runs converge and V decreases
        assert r["status"] == "ok" and r["map.converged"] and r["map.V_decreasing"], r
        assert r["map.V_end"] <= 1e-6 * max(r["map.V0"], 1e-12) or r["map.V0"] == 0
    for r in rows:  # the estimate is the slice of {V <= c} drawn: V0 matches V_at
        assert region.V_at(r["initial.q[1]"], r["initial.v[1]"]) == \
            pytest.approx(r["map.V0"], rel=1e-6, abs=1e-12)
    assert png.stat().st_size > 10_000 and no_temporaries(tmp_path) == []
    counts = made.counts()
    assert counts["inside"] == counts["inside_converged"] == len(inside)


def test_map_needs_two_initial_state_axes(capsys, tmp_path):
    assert main(["sweep", "puma_pd_gravity", "--param", "initial.q[1]=-100,-80",
                 "--map", str(tmp_path / "m.png"), "--out", str(tmp_path / "m.csv")]) == 2
    assert "error: --map: needs exactly two swept parameters" in capsys.readouterr().err


def test_cli_exit_codes(tiny, tmp_path, capsys):
    out = tmp_path / "ok.csv"
    assert main(["sweep", tiny, "--param", "duration=0.5,1", "--jobs", "0",
                 "--out", str(out)]) == 0
    assert "2 rows (2 run now, 0 already there), 2 ok" in capsys.readouterr().out
    assert main(["sweep", tiny, "--param", "duration=1", "--out", str(tmp_path / "x.txt")]) == 2
    assert "error: --out: expected a file ending in .csv or .parquet" in \
        capsys.readouterr().err
    assert main(["sweep", tiny, "--param", "duration=1", "--jobs", "-1"]) == 2
    assert main(["sweep", "no_such_scenario", "--param", "duration=1"]) == 2
    assert "scenario: 'no_such_scenario' is neither" in capsys.readouterr().err


def test_scheduler_without_dask_is_bad_input(tiny, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # as if not installed
    out = tmp_path / "rows.csv"
    assert main(["sweep", tiny, "--param", "duration=1", "--scheduler", "tcp://127.0.0.1:1",
                 "--out", str(out)]) == 2
    assert "error: --scheduler: needs dask.distributed" in capsys.readouterr().err
    assert main(["sweep", tiny, "--param", "duration=1", "--scheduler", "tcp://127.0.0.1:1",
                 "--jobs", "2"]) == 2
    assert "error: --jobs: not used with --scheduler" in capsys.readouterr().err
    assert not out.exists()


def test_reproduce_on_a_dask_cluster_gives_the_local_verdicts(tmp_path):
    """``reproduce --scheduler``: the scenarios and the claims' probes run on the workers
    of a LocalCluster, each scenario in a temporary folder of its worker whose files come
    back and are published here; the report's verdicts (claims, falsifiers, comparisons),
    the rows' statuses and every metric equal those of a local run, and the result
    folders hold the same files."""
    from dask.distributed import LocalCluster

    from diagrams.runner import reproduce

    only = "planar_2link_boundary"
    local = reproduce(tmp_path / "local", only=only)
    cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                           dashboard_address=None)
    try:
        remote = reproduce(tmp_path / "dask", only=only, scheduler=cluster.scheduler_address)
    finally:
        cluster.close()
    assert [o.scenario for o in local] == [o.scenario for o in remote] and len(local) == 2
    assert [o.status for o in remote] == ["ok", "ok"]
    for a, b in zip(local, remote):
        assert a.metrics == b.metrics, a.scenario
        files = lambda root, o: sorted(p.name for p in (root / o.folder).iterdir())  # noqa: E731
        assert files(tmp_path / "local", a) == files(tmp_path / "dask", b)
    summaries = [json.loads((tmp_path / k / "summary.json").read_text())
                 for k in ("local", "dask")]
    verdicts = [[(c["key"], c["verdict"], [(f["why"], f.get("verdict"))
                                            for f in c.get("falsifiers", [])])
                 for c in s["claims"]] for s in summaries]
    assert verdicts[0] == verdicts[1] and verdicts[0]
    assert any(f[1] for c in verdicts[0] for f in c[2])  # some falsifier was probed
    assert summaries[0]["claim_counts"] == summaries[1]["claim_counts"]
