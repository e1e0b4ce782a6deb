"""The peer: Wu & Lin's PUMA 560 DRRAC loop run with the Robotics Toolbox for Python.

The same loop as the shipped scenario ``wu_lin_ex1_drrac`` (its gains, target, damping
schedule, 3 ms sampling with the torque held between samples, held wrist, duration), with
every robot computation done by ``roboticstoolbox-python`` (installed by the ``bench``
extra only):

* the robot is a ``DHRobot`` of ``RevoluteMDH`` links built from the *same table*: the
  modified-DH parameters and the inertial parameters are read from the project's
  ``urdf/puma560.urdf`` (each joint origin is ``xyz = (a, −d sin α, d cos α)``,
  ``rpy = (α, 0, 0)``; each link's centre of mass, mass and principal inertias), and
  :func:`model_match` checks M(q), g(q), the wrist-centre Jacobian and ``J̇q̇`` against
  Drake's at random states;
* per 3 ms sample: ``fkine`` (wrist centre), ``jacob0`` and ``jacob0_dot`` (the bias
  ``J̇q̇``), the task law and DRRAC solve (the project's NumPy kernel
  :func:`systems.resolved_acceleration.kernels.resolve_acceleration`: the law itself is the same
  arithmetic, the comparison is of the robot libraries and the loop machinery), and
  ``rne`` for the computed torque;
* between samples the plant is integrated with the torque held, ``q̈ = accel(q, q̇, τ)``,
  by SciPy's RK45 at rtol 1e-9.

:func:`run_peer` returns the wall time of the loop and the joint trajectory at the
samples; the harness compares it with Drake's and reports the wall-time ratio and the
largest joint-angle difference.
"""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

URDF = Path(__file__).resolve().parents[1] / "urdf" / "puma560.urdf"
GRAVITY = np.array([0.0, 0.0, -9.81])


def _floats(text):
    return np.array([float(x) for x in text.split()])


def dh_table(urdf=URDF):
    """``[(alpha, a, d, m, r, (Ixx, Iyy, Izz)), ...]`` for joint1..joint6 from the URDF."""
    root = ET.parse(urdf).getroot()
    joints = {j.get("name"): j for j in root.findall("joint")}
    links = {link.get("name"): link for link in root.findall("link")}
    rows = []
    for i in range(1, 7):
        joint = joints[f"joint{i}"]
        origin = joint.find("origin")
        x, y, z = _floats(origin.get("xyz"))
        alpha, pitch, yaw = _floats(origin.get("rpy"))
        if abs(pitch) > 0 or abs(yaw) > 0:
            raise ValueError(f"joint{i}: not a modified-DH origin (rpy {pitch}, {yaw})")
        s, c = np.sin(alpha), np.cos(alpha)
        d = -y / s if abs(s) > 0.5 else z / c
        inertial = links[joint.find("child").get("link")].find("inertial")
        r = _floats(inertial.find("origin").get("xyz"))
        m = float(inertial.find("mass").get("value"))
        inertia = inertial.find("inertia")
        principal = tuple(float(inertia.get(k)) for k in ("ixx", "iyy", "izz"))
        rows.append((float(alpha), float(x), float(d), m, r, principal))
    return rows


def make_robot(urdf=URDF):
    """The PUMA 560 as an RTB ``DHRobot`` of ``RevoluteMDH`` links (no rotor inertia, no
    friction, as the project's loader builds the Drake model by default)."""
    import roboticstoolbox as rtb

    links = [rtb.RevoluteMDH(alpha=alpha, a=a, d=d, m=m, r=r, I=list(inertia), Jm=0.0,
                             G=1.0, B=0.0, Tc=[0.0, 0.0])
             for alpha, a, d, m, r, inertia in dh_table(urdf)]
    robot = rtb.DHRobot(links, name="puma560_akb")
    robot.gravity = GRAVITY  # gravitational acceleration in the base frame (m/s²)
    return robot


def _bias(robot, q, qd):
    return (robot.jacob0_dot(q, qd) @ qd)[:3]


def model_match(robot, plant, seed: int = 0, samples: int = 5) -> dict:
    """Largest differences between RTB and Drake at random states: M(q), g(q), the
    wrist-centre translational Jacobian, ``J̇q̇`` and the wrist-centre position."""
    from pydrake.multibody.tree import JacobianWrtVariable

    rng = np.random.default_rng(seed)
    ctx = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("wrist_center")
    world = plant.world_frame()
    out = {"mass_matrix": 0.0, "gravity": 0.0, "jacobian": 0.0, "bias": 0.0,
           "position": 0.0}
    for _ in range(samples):
        q = rng.uniform(-1.5, 1.5, 6)
        qd = rng.uniform(-1.0, 1.0, 6)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, qd)
        M = plant.CalcMassMatrix(ctx)
        g = -plant.CalcGravityGeneralizedForces(ctx)
        J = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, frame,
                                                    np.zeros(3), world, world)
        a = plant.CalcBiasTranslationalAcceleration(ctx, JacobianWrtVariable.kV, frame,
                                                    np.zeros(3), world, world)[:, 0]
        p = frame.CalcPoseInWorld(ctx).translation()
        out["mass_matrix"] = max(out["mass_matrix"], float(np.abs(robot.inertia(q) - M).max()))
        out["gravity"] = max(out["gravity"], float(np.abs(robot.gravload(q) - g).max()))
        out["jacobian"] = max(out["jacobian"],
                              float(np.abs(robot.jacob0(q)[:3] - J).max()))
        out["bias"] = max(out["bias"], float(np.abs(_bias(robot, q, qd) - a).max()))
        out["position"] = max(out["position"], float(np.abs(robot.fkine(q).t - p).max()))
    return out


def run_peer(scenario, robot=None, rtol: float = 1e-9):
    """Run the loop of ``scenario`` (a ``!ResolvedAcceleration`` PUMA scenario with a
    position task) with RTB; returns ``(wall_s, t, q)`` at the samples."""
    from scipy.integrate import solve_ivp

    from systems.resolved_acceleration.kernels import commanded_task_acceleration, resolve_acceleration

    robot = robot or make_robot()
    c = scenario.controller
    if c.task != "position":
        raise ValueError("the peer implements the position task only")
    dt = float(c.period)
    steps = int(round(scenario.duration / dt))
    damping = c.damping_schedule()
    p_d = np.asarray(scenario.command.position, float)
    q = np.deg2rad(scenario.initial.q) if scenario.initial.unit == "deg" \
        else np.asarray(scenario.initial.q, float)
    qd = np.zeros(6)
    held = list(c.held_joints)
    active = [j for j in range(6) if j not in held]
    hold = q[held].copy()
    kp_h = c.hold_K_P if c.hold_K_P is not None else c.K_P
    kd_h = c.hold_K_D if c.hold_K_D is not None else c.K_D

    def plant(_, x, tau):
        return np.concatenate([x[6:], robot.accel(x[:6], x[6:], tau)])

    ts, qs = [0.0], [q.copy()]
    start = time.perf_counter()
    for k in range(steps):
        p = robot.fkine(q).t
        J = robot.jacob0(q)[:3]
        a = commanded_task_acceleration(p_d - p, J @ qd, _bias(robot, q, qd), c.K_P, c.K_D,
                                        check=False)
        qdd = np.empty(6)
        if held:
            qdd[held] = kp_h * (hold - q[held]) - kd_h * qd[held]
            a = a - J[:, held] @ qdd[held]
        res = resolve_acceleration(c.method, J[:, active], a, qd[active], dt, damping,
                                   check=False)
        qdd[active] = res.qdd_star
        tau = robot.rne(q, qd, qdd, gravity=robot.gravity)
        sol = solve_ivp(plant, (k * dt, (k + 1) * dt), np.concatenate([q, qd]),
                        method="RK45", rtol=rtol, atol=rtol, args=(tau,))
        q, qd = sol.y[:6, -1], sol.y[6:, -1]
        ts.append((k + 1) * dt)
        qs.append(q.copy())
    return time.perf_counter() - start, np.array(ts), np.array(qs)
