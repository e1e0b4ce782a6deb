"""The benchmark harness: ``python -m bench [--repeat 5] [--only TEXT] [--sections ...]``.

Prints each figure and writes them all to ``bench/results.json`` (written to a temporary
file, then renamed: :func:`diagrams.files.write_json`).  Every timing is the median of ``--repeat`` runs (at least 5 for the
published numbers) after one warm-up run, in this process unless stated.

Sections (``--sections``, default all):

``scenarios``
    For every shipped scenario (``--only``: those whose name contains the text): the
    real-time factor (simulated seconds per wall second) of the simulation alone
    (:func:`diagrams.simulation.simulate`, timed inside the run) and of the whole run
    (:func:`diagrams.runner.run_scenario` into a temporary folder: build, simulation,
    metrics, figures and, for spatial robots, the animation, as ``reproduce`` does).
    For the inverse-kinematics comparisons (``puma_ik_*``, ``ur5_ik_*``) also the
    simulation's wall time per strategy sample (strategies × samples, the initial one
    included).
``blocks``
    The per-sample cost of each controller block's law (the ``_law`` its ports and
    updates evaluate) and of the raw Drake calls that sample needs, measured at the
    scenario's initial state in the same process, and their ratio (the block's overhead
    factor).
``peer``
    Wu & Lin's DRRAC loop (``wu_lin_ex1_drrac``) in the Robotics Toolbox for Python
    (:mod:`bench.peer`, the ``bench`` extra) against the same loop as a Drake diagram: the
    model match, the wall times, their ratio and the largest joint-angle difference.
``floor``
    The same PUMA, target joints and duration under Drake's C++
    ``InverseDynamicsController`` (joint-space PD + inverse dynamics, gains 64/16, torque
    held 3 ms by a ``ZeroOrderHold``): a loop with no Python in it, for scale.
``trussarm``
    The 3¹² Trussarm workspace sweep, vectorised, against a per-configuration loop on a
    random subset (extrapolated), as a ratio.
``process``
    Import time of the CLI (a fresh interpreter, ``import diagrams.cli``) and the peak
    resident memory of a 100 s run (``puma_pd_gravity`` lengthened, in a subprocess).
``budget``
    Where the simulation time of the slowest kinds of scenario goes: the controller
    laws' share (every law evaluation of the run timed in place, and counted) and the
    rest (the plant's integration, Drake's event and port machinery, the loggers), with
    the real-time factor each share alone would allow.  A target is out of reach of
    per-block speed-ups when the law alone, or the rest alone, is slower than it.  The
    inverse-kinematics comparison samples all its strategies in one call of its bank's
    law (:meth:`systems.singularity_robust.blocks.StrategyBank.evaluate`): its row also gives the
    law's and the simulation's time per strategy sample.
``reproduce``
    ``python -m diagrams reproduce --jobs 2`` of every shipped scenario into a temporary
    folder, in a subprocess, once: its wall time, the number of scenarios, the peak
    resident memory of its largest process (the main one or a worker) and a calibration
    (a fixed pure-Python loop) that says how fast the machine was meanwhile.

Targets (:data:`TARGETS`, :func:`judge_targets`): after the sections, each target of the
speed issue is printed with its measured value and verdict (``holds``, ``does not hold``,
or ``not measured`` when its section did not run), and ``results.json`` keeps them under
``targets`` for comparison over time.

A section that needs an optional extra which is not installed (the peer's Robotics
Toolbox) is skipped, said so on the console and in ``results.json`` (``skipped``), and its
targets are ``not measured``; the other sections still run and are written.

Not part of the test suite: a slow or busy machine must never fail CI.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from diagrams.files import write_json

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.json"
SECTIONS = ("scenarios", "blocks", "peer", "floor", "trussarm", "process", "budget",
            "reproduce")


def _median(fn, repeat):
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _timed(original, record):
    """``original`` wrapped so that each call's wall time (s) is passed to ``record``."""
    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            record(time.perf_counter() - start)
    return timed


# ------------------------------------------------------------------------------ scenarios


def scenarios(repeat, only=""):
    import diagrams.execution as execution
    from diagrams.animation import spatial
    from diagrams.runner import run_scenario
    from diagrams.scenario import load_scenario, shipped_scenarios

    original = execution.simulate
    sim_times = []
    execution.simulate = _timed(original, sim_times.append)
    rows = {}
    try:
        for name in shipped_scenarios():
            if only not in name:
                continue
            scenario = load_scenario(name)
            whole, sim, status = [], [], ""
            with tempfile.TemporaryDirectory() as tmp:
                for k in range(repeat + 1):
                    sim_times.clear()
                    start = time.perf_counter()
                    outcome = run_scenario(scenario, Path(tmp),
                                           animate=spatial(scenario))
                    if k:  # the first is the warm-up
                        whole.append(time.perf_counter() - start)
                        sim.append(sum(sim_times))
                    status = outcome.status
            w, s = statistics.median(whole), statistics.median(sim)
            rows[name] = {"duration_s": scenario.duration, "status": status,
                          "simulation_wall_s": s, "run_wall_s": w,
                          "simulation_rtf": scenario.duration / s,
                          "run_rtf": scenario.duration / w}
            per = ""
            strategy_samples = _strategy_samples(scenario)
            if strategy_samples:
                rows[name]["simulation_us_per_strategy_sample"] = s / strategy_samples * 1e6
                per = f", {s / strategy_samples * 1e6:.1f} us per strategy sample"
            print(f"  {name:36s} simulation {scenario.duration / s:8.2f}x  "
                  f"run {scenario.duration / w:8.2f}x real time  ({status}){per}", flush=True)
    finally:
        execution.simulate = original
    return rows


def _strategy_samples(scenario) -> int:
    """Strategy samples of an inverse-kinematics comparison (``!DifferentialIk``, sampled):
    strategies × (samples of the run, the initial one included); 0 for other scenarios."""
    c = scenario.controller
    if type(c).__name__ != "DifferentialIk" or not c.period > 0:
        return 0
    return len(c.strategies) * (int(round(scenario.duration / c.period)) + 1)


# --------------------------------------------------------------------------------- blocks


def _raw_calls(block, context):
    """The Drake calls one sample of ``block`` makes, as a function of nothing, in the
    block's scratch model Context of ``context`` (the block's own)."""
    from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

    plant, ctx = block.model_plant, block.model_context(context)
    if type(block).__name__.startswith("ResolvedAcceleration"):
        frame, world = block.end_effector_frame, plant.world_frame()
        forces = MultibodyForces(plant)
        n = plant.num_velocities()
        x = plant.GetPositionsAndVelocities(ctx).copy()
        qdd = np.zeros(n)

        def calls():
            plant.SetPositionsAndVelocities(ctx, x)
            frame.CalcPoseInWorld(ctx)
            plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame,
                                              np.zeros(3), world, world)
            plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, frame,
                                              np.zeros(3), world, world)
            plant.CalcForceElementsContribution(ctx, forces)
            plant.CalcInverseDynamics(ctx, qdd, forces)
        return calls
    x = plant.GetPositionsAndVelocities(ctx).copy()

    def model_terms():
        plant.SetPositionsAndVelocities(ctx, x)
        plant.CalcMassMatrix(ctx)
        plant.CalcBiasTerm(ctx)
        plant.CalcGravityGeneralizedForces(ctx)
    return model_terms


BLOCK_SCENARIOS = ("wu_lin_ex1_drrac", "wu_lin_ex3_darac", "xarm7_drrac_pose",
                   "t3_776_mrac_200hz", "three_link_mrac")


def blocks(repeat, samples=300):
    from diagrams.experiments import family
    from diagrams.scenario import load_scenario, shipped_scenarios
    from systems.common.scratch import ModelLaw

    rows = {}
    shipped = shipped_scenarios()
    for name in BLOCK_SCENARIOS:
        if name not in shipped:
            continue
        scenario = load_scenario(name)
        built = family(scenario).build(scenario)
        root = built.context()
        for system in built.diagram.GetSystems():
            if not isinstance(system, ModelLaw):
                continue
            ctx = system.GetMyContextFromRoot(root)
            system.evaluate_law(ctx)
            raw = _raw_calls(system, ctx)

            def law_loop():
                for _ in range(samples):
                    system.evaluate_law(ctx)

            def raw_loop():
                for _ in range(samples):
                    raw()
            law = _median(law_loop, repeat) / samples
            drake = _median(raw_loop, repeat) / samples
            key = f"{name}:{type(system).__name__.split('_')[0]}"
            rows[key] = {"law_us": law * 1e6, "drake_calls_us": drake * 1e6,
                         "overhead_factor": law / drake}
            print(f"  {key:60s} law {law * 1e6:7.1f} us, Drake calls {drake * 1e6:6.1f} us, "
                  f"overhead x{law / drake:.2f}", flush=True)
    return rows


# ----------------------------------------------------------------------------- peer, floor


def _drake_loop(name):
    from diagrams.experiments import family
    from diagrams.scenario import load_scenario
    from diagrams.simulation import simulate

    scenario = load_scenario(name)
    sim = scenario.simulation

    def run():
        built = family(scenario).build(scenario)
        context = built.context()
        start = time.perf_counter()
        result = simulate(built.diagram, scenario.duration, context,
                          integrator=sim.integrator, accuracy=sim.accuracy,
                          max_step=sim.max_step, check_period=sim.log_period)
        return time.perf_counter() - start, result
    return scenario, run


def peer(repeat, name="wu_lin_ex1_drrac"):
    from bench.peer import make_robot, model_match, run_peer
    from diagrams.robots import RobotSource, make_controller_model

    scenario, drake_run = _drake_loop(name)
    robot = make_robot()
    match = model_match(robot, make_controller_model(RobotSource(name="puma560")).plant)
    drake_run()
    run_peer(scenario, robot)  # warm-ups
    drake_times, peer_times = [], []
    for _ in range(repeat):
        wall, result = drake_run()
        drake_times.append(wall)
        wall, t, q = run_peer(scenario, robot)
        peer_times.append(wall)
    tq, qq = result["state"].t, result["state"].data[:, :6]
    q_drake = np.column_stack([np.interp(t, tq, qq[:, j]) for j in range(6)])
    dq = float(np.abs(q_drake - q).max())
    d, p = statistics.median(drake_times), statistics.median(peer_times)
    out = {"scenario": name, "duration_s": scenario.duration, "drake_wall_s": d,
           "peer_wall_s": p, "ratio_peer_over_drake": p / d, "max_abs_dq_rad": dq,
           "model_match": match}
    print(f"  {name}: Drake {d:.3f} s, RTB {p:.3f} s, ratio x{p / d:.2f}, "
          f"max |dq| {dq:.2e} rad; model match {match}", flush=True)
    return out


def floor(repeat, name="wu_lin_ex1_drrac"):
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.controllers import InverseDynamicsController
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, ZeroOrderHold

    from diagrams.robots import RobotSource, make_controller_model
    from diagrams.scenario import load_scenario

    scenario, drake_run = _drake_loop(name)
    _, result = drake_run()
    q_target = result["state"].data[-1, :6]
    q0 = np.deg2rad(scenario.initial.q)
    c = scenario.controller
    source = RobotSource(name="puma560")

    def build():
        builder = DiagramBuilder()
        plant = builder.AddSystem(make_controller_model(source).plant)
        model = make_controller_model(source).plant
        n = plant.num_velocities()
        ctrl = builder.AddSystem(InverseDynamicsController(
            model, np.full(n, c.K_P), np.zeros(n), np.full(n, c.K_D), False))
        zoh = builder.AddSystem(ZeroOrderHold(c.period, n))
        target = builder.AddSystem(ConstantVectorSource(np.concatenate([q_target,
                                                                         np.zeros(n)])))
        builder.Connect(plant.get_state_output_port(), ctrl.get_input_port_estimated_state())
        builder.Connect(target.get_output_port(), ctrl.get_input_port_desired_state())
        builder.Connect(ctrl.get_output_port_control(), zoh.get_input_port())
        builder.Connect(zoh.get_output_port(), plant.get_actuation_input_port())
        diagram = builder.Build()
        sim = Simulator(diagram)
        ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
        plant.SetPositions(ctx, q0)
        sim.get_mutable_integrator().set_target_accuracy(scenario.simulation.accuracy)
        sim.get_mutable_integrator().set_maximum_step_size(scenario.simulation.max_step)
        return sim, plant

    def run():
        sim, plant = build()
        sim.Initialize()
        start = time.perf_counter()
        sim.AdvanceTo(scenario.duration)
        wall = time.perf_counter() - start
        q = plant.GetPositions(plant.GetMyContextFromRoot(sim.get_context()))
        return wall, float(np.abs(q - q_target).max())
    run()
    walls, errors = zip(*(run() for _ in range(repeat)))
    ours = statistics.median(drake_run()[0] for _ in range(repeat))
    w = statistics.median(walls)
    out = {"scenario": name, "duration_s": scenario.duration, "cpp_wall_s": w,
           "cpp_rtf": scenario.duration / w, "ours_wall_s": ours,
           "ours_rtf": scenario.duration / ours, "ours_over_cpp": ours / w,
           "cpp_final_joint_error_rad": errors[0]}
    print(f"  C++ InverseDynamicsController {scenario.duration / w:.1f}x real time, ours "
          f"{scenario.duration / ours:.1f}x: ours takes x{ours / w:.2f} as long", flush=True)
    return out


# ------------------------------------------------------------------------ trussarm, process


def trussarm(repeat, subset=1000):
    from systems.trussarm.measures import extension_workspace, workspace_loop

    vectorised = _median(extension_workspace, repeat)
    workspace = extension_workspace()
    total = len(workspace.points)
    idx = np.random.default_rng(0).choice(total, size=subset, replace=False)
    start = time.perf_counter()
    points = workspace_loop(indices=idx)
    loop = (time.perf_counter() - start) * total / subset
    out = {"vectorised_s": vectorised, "loop_extrapolated_s": loop,
           "ratio": loop / vectorised, "subset": subset,
           "max_point_difference_m": float(np.abs(points - workspace.points[idx]).max())}
    print(f"  workspace 3^12: vectorised {vectorised:.3f} s, loop ~{loop:.0f} s "
          f"(extrapolated from {subset}), ratio x{loop / vectorised:.0f}", flush=True)
    return out


# The peak is read from /proc/self/status (VmHWM, this process's address space only):
# getrusage's ru_maxrss survives exec and would report the harness's own size at the fork.
_MEMORY_RUN = """
from diagrams.runner import execute
from diagrams.scenario import load_scenario
s = load_scenario("puma_pd_gravity"); s.duration = 100.0
built, result, metrics = execute(s)
hwm = [line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM")]
print(result.status, hwm[0])
"""


def process(repeat):
    env = dict(os.environ, PYTHONPATH=str(HERE.parent))
    cmd = [sys.executable, "-X", "importtime", "-c", "import diagrams.cli"]
    subprocess.run(cmd[:1] + cmd[3:], env=env, check=True)  # warm the file cache
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd[:1] + cmd[3:], env=env, check=True)
        times.append(time.perf_counter() - start)
    out = subprocess.run([sys.executable, "-c", _MEMORY_RUN], env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    result = {"import_cli_s": statistics.median(times), "run_100s_status": out[0],
              "run_100s_peak_rss_mb": int(out[1]) / 1024.0}
    print(f"  import diagrams.cli {result['import_cli_s']:.2f} s; 100 s run peak RSS "
          f"{result['run_100s_peak_rss_mb']:.0f} MB ({out[0]})", flush=True)
    return result


# ---------------------------------------------------------------------------- budget

#: Scenarios of each target the budget section takes apart (the slowest of each kind).
BUDGET_SCENARIOS = ("wu_lin_ex1_drrac", "wu_lin_ex3_darac", "puma_ik_through_wrist",
                    "xarm7_drrac_pose", "t3_776_mrac_200hz", "t3_776_mrac_delay",
                    "three_link_mrac_hand")


def _law_methods():
    """The (class, method name, samples) triples that are a controller's law: what one
    sample (or one evaluation of a continuous block) computes, and how many strategy
    samples one call is (``samples(args)``: 1 for a block with one law; for the
    inverse-kinematics bank, which samples every strategy in one call, the number of
    strategies, the rows of its ``Q``)."""
    from systems.adaptive_control.blocks import ModelReferenceAdaptiveController_
    from systems.singularity_robust.blocks import StrategyBank, TaskRateLaw
    from systems.resolved_acceleration.blocks import ResolvedAccelerationController_

    one = lambda args: 1  # noqa: E731
    return [(ResolvedAccelerationController_[float], "_law", one),
            (ModelReferenceAdaptiveController_[float], "_law", one),
            (TaskRateLaw, "evaluate", one),
            (StrategyBank, "evaluate", lambda args: len(args[1]))]


def _timed_samples(original, record, samples):
    """``original`` wrapped so that each call's wall time (s) and its number of strategy
    samples (``samples(args)``) are passed to ``record``."""
    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            record((time.perf_counter() - start, samples(args)))
    return timed


def budget(repeat):
    from diagrams.scenario import shipped_scenarios

    shipped = shipped_scenarios()
    rows = {}
    laws = []  # wall time of each law evaluation of the current run

    saved = [(cls, attr, getattr(cls, attr), samples)
             for cls, attr, samples in _law_methods()]
    try:
        for cls, attr, original, samples in saved:
            setattr(cls, attr, _timed_samples(original, laws.append, samples))
        for name in BUDGET_SCENARIOS:
            if name not in shipped:
                continue
            scenario, run = _drake_loop(name)
            runs = []
            for k in range(repeat + 1):
                laws.clear()
                wall, _ = run()
                if k:  # the first is the warm-up
                    runs.append((wall, sum(t for t, _ in laws), len(laws),
                                 sum(n for _, n in laws)))
            wall = statistics.median(r[0] for r in runs)
            law = statistics.median(r[1] for r in runs)
            calls, samples = runs[0][2], runs[0][3]
            rest = max(wall - law, 1e-12)
            d = scenario.duration
            rows[name] = {"duration_s": d, "simulation_wall_s": wall,
                          "simulation_rtf": d / wall, "law_s": law, "law_calls": calls,
                          "law_us_per_call": law / calls * 1e6, "law_samples": samples,
                          "law_us_per_sample": law / samples * 1e6,
                          "simulation_us_per_sample": wall / samples * 1e6, "rest_s": rest,
                          "rtf_if_rest_were_free": d / law, "rtf_if_law_were_free": d / rest}
            per = (f"; per strategy sample ({samples} of them) law {law / samples * 1e6:.1f} "
                   f"us, simulation {wall / samples * 1e6:.1f} us" if samples != calls else "")
            print(f"  {name:32s} {d / wall:6.2f}x: laws {law:.3f} s ({calls} calls, "
                  f"{law / calls * 1e6:.0f} us each), rest {rest:.3f} s; each alone allows "
                  f"{d / law:.1f}x and {d / rest:.1f}x{per}", flush=True)
    finally:
        for cls, attr, original, _ in saved:
            setattr(cls, attr, original)
    return rows


# ------------------------------------------------------------------------- reproduce

_CALIBRATION = "s = 0\nfor i in range(3_000_000):\n    s += i * i"


def _calibration_s() -> float:
    start = time.perf_counter()
    exec(_CALIBRATION, {})
    return time.perf_counter() - start


def reproduce(repeat, jobs=2):
    from diagrams.scenario import shipped_scenarios

    env = dict(os.environ, PYTHONPATH=str(HERE.parent))
    before = _calibration_s()
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", PEAK_WRAPPER, sys.executable, "-m",
                               "diagrams", "reproduce", "--jobs", str(jobs), "--out", tmp],
                              env=env, capture_output=True, text=True)
        wall = time.perf_counter() - start
    after = _calibration_s()
    count = len(shipped_scenarios())
    peak = peak_rss_mb(done.stderr)
    phases = phase_line(done.stdout)
    out = {"jobs": jobs, "scenarios": count, "wall_s": wall, "per_scenario_s": wall / count,
           "exit_code": done.returncode, "peak_rss_mb": peak, "phases_s": phases,
           "calibration_loop_s": [before, after]}
    print(f"  reproduce --jobs {jobs}: {count} scenarios in {wall:.1f} s "
          f"({wall / count:.2f} s each; exit {done.returncode}; largest process "
          f"{peak:.0f} MB); calibration loop {before:.3f} / {after:.3f} s", flush=True)
    if phases:
        print("  " + ", ".join(f"{k} {v:.1f} s" for k, v in phases.items()), flush=True)
    return out


def phase_line(stdout: str) -> dict:
    """The phases of ``reproduce``'s last line (``time: T s (scenarios A s, claims'
    probes B s, last report C s)``) as ``{phase: seconds}``; empty if absent."""
    import re

    for line in reversed(stdout.splitlines()):
        if line.startswith("time: "):
            values = [float(v) for v in re.findall(r"([0-9.]+) s", line)]
            if len(values) == 4:
                return dict(zip(("total", "scenarios", "probes", "last_report"), values))
    return {}


#: Runs a command and prints, last on stderr, the peak resident memory (MB) of the largest
#: process of its tree (``RUSAGE_CHILDREN``: every waited-for descendant; Linux, KiB).
PEAK_WRAPPER = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
         "print('peak_rss_kb', resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, "
         "file=sys.stderr); sys.exit(r.returncode)")


def peak_rss_mb(stderr: str) -> float:
    """The peak resident memory (MB) :data:`PEAK_WRAPPER` printed last in ``stderr``, or
    NaN when it printed none (not measured)."""
    for line in reversed(stderr.splitlines()):
        if line.startswith("peak_rss_kb "):
            return float(line.split()[1]) / 1024.0
    return float("nan")


# ------------------------------------------------------------------------------ targets

#: The speed issue's targets: ``(name, section, what is measured, comparison, bound)``;
#: the values come from :func:`_target_values`.
TARGETS = (
    ("PUMA DRRAC loop within 1.5x of the C++ floor", "floor", "ours / C++ wall time",
     "<=", 1.5),
    ("every controller block's overhead <= 2", "blocks", "largest overhead factor",
     "<=", 2.0),
    ("every puma_ik_* and ur5_ik_* scenario >= 5x real time", "scenarios",
     "slowest simulation real-time factor", ">=", 5.0),
    ("every CLIK and Trussarm scenario >= 10x real time", "scenarios",
     "slowest simulation real-time factor", ">=", 10.0),
    ("xarm7_drrac_pose >= 3x real time", "scenarios", "simulation real-time factor",
     ">=", 3.0),
    ("every adaptive scenario >= 10x real time", "scenarios",
     "slowest simulation real-time factor", ">=", 10.0),
    ("reproduce --jobs 2 of all shipped scenarios < 45 s", "reproduce", "wall time (s)",
     "<", 45.0),
    ("the peer ratio stays >= 10x", "peer", "RTB / Drake wall time", ">=", 10.0),
    ("the peer's joint angles within 1e-3 rad", "peer", "max |dq| (rad)", "<", 1e-3),
    ("peak memory of reproduce below 600 MB", "reproduce",
     "largest process's peak resident memory (MB)", "<", 600.0),
)


def _kind(name: str) -> str:
    if name.startswith(("puma_ik_", "ur5_ik_")):
        return "ik"
    if "_clik" in name or name.startswith("trussarm_"):
        return "clik_trussarm"
    if "mrac" in name or name.startswith("three_link_initial"):
        return "adaptive"
    return name


def _target_values(results: dict) -> dict:
    """The measured value of each target (:data:`TARGETS`) whose section is in
    ``results``; a target with nothing measured is left out."""
    out = {}
    floor_ = results.get("floor")
    if floor_:
        out[TARGETS[0][0]] = floor_["ours_over_cpp"]
    blocks_ = results.get("blocks")
    if blocks_:
        out[TARGETS[1][0]] = max(r["overhead_factor"] for r in blocks_.values())
    rows = results.get("scenarios") or {}
    by_kind = {}
    for name, row in rows.items():
        by_kind.setdefault(_kind(name), []).append(row["simulation_rtf"])
    for target, kind in ((TARGETS[2][0], "ik"), (TARGETS[3][0], "clik_trussarm"),
                         (TARGETS[4][0], "xarm7_drrac_pose"), (TARGETS[5][0], "adaptive")):
        if by_kind.get(kind):
            out[target] = min(by_kind[kind])
    rep_ = results.get("reproduce")
    if rep_:
        out[TARGETS[6][0]] = rep_["wall_s"]
        if "peak_rss_mb" in rep_:
            out[TARGETS[9][0]] = rep_["peak_rss_mb"]
    peer_ = results.get("peer")
    if peer_:
        out[TARGETS[7][0]] = peer_["ratio_peer_over_drake"]
        out[TARGETS[8][0]] = peer_["max_abs_dq_rad"]
    return out


def judge_targets(results: dict) -> list:
    """One row per target: ``{target, measured, comparison, bound, value, verdict}``
    (``verdict``: ``holds``, ``does not hold`` or ``not measured``)."""
    values = _target_values(results)
    rows = []
    for target, _, measured, op, bound in TARGETS:
        value = values.get(target)
        if value is None or not np.isfinite(value):
            verdict = "not measured"
        else:
            ok = {"<=": value <= bound, "<": value < bound, ">=": value >= bound}[op]
            verdict = "holds" if ok else "does not hold"
        rows.append({"target": target, "measured": measured, "comparison": op,
                     "bound": bound, "value": value, "verdict": verdict})
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per figure (median)")
    parser.add_argument("--only", default="", help="scenarios whose name contains this")
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    parser.add_argument("--out", default=str(RESULTS), help="JSON file to write")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat: expected a count >= 1, got {args.repeat}")
    import platform
    # This machine's speed drifts (shared host): the calibration loop's time before and
    # after says how fast it was while these figures were taken.
    results = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                           "platform": platform.platform(),
                           "calibration_loop_s_before": _calibration_s()},
               "repeat": args.repeat, "date": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                             time.gmtime())}
    skipped = {}
    for section in args.sections:
        print(f"{section}:", flush=True)
        fn = globals()[section]
        try:
            results[section] = fn(args.repeat, args.only) if section == "scenarios" \
                else fn(args.repeat)
        except ModuleNotFoundError as exc:  # an optional extra (the peer's toolbox)
            skipped[section] = (f"needs {exc.name}: pip install -e '.[bench]' (the "
                                "project's optional extras)")
            print(f"  skipped: {skipped[section]}", flush=True)
    if skipped:
        results["skipped"] = skipped
    results["machine"]["calibration_loop_s_after"] = _calibration_s()
    out = Path(args.out)
    if out.exists():  # keep sections measured earlier and not rerun now
        try:
            earlier = json.loads(out.read_text())
            results = {**{k: v for k, v in earlier.items() if k in SECTIONS}, **results}
        except ValueError:
            pass
    results["targets"] = judge_targets(results)
    print("targets:")
    for row in results["targets"]:
        value = "—" if row["value"] is None else f"{row['value']:.4g}"
        print(f"  {row['verdict']:>14s}: {row['target']} ({row['measured']} = {value}, "
              f"target {row['comparison']} {row['bound']:g})", flush=True)
    write_json(out, results)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
