"""Model-reference adaptive control with DC-motor actuators (Tosunoglu 1986): the family.

Builds :func:`diagrams.builders.build_adaptive_loop` from a ``!ModelReferenceAdaptive``
scenario; measures tracking errors, overshoot, voltages and the Lyapunov function; plots
joint responses, tracking errors and input voltages; checks the thesis's claims.

Lyapunov check along the nonlinear run: with ``z′`` defined by the error equation itself,
``ė₂ = K₁e₁ + K₂e₂ (+ K₃e₃) + z′``, i.e. ``z′ = θ̈_r − θ̈_p − (K₁e₁ + K₂e₂ + K₃e₃)`` from
the logged accelerations, ``V̇ = −eᵀQe + 2vᵀz′`` (3.72) holds at every instant; the logged
``V = eᵀPe`` differentiated numerically is compared with it, and outside the region
``‖e‖ ≤ 2 λ_max(P) ‖z′‖ / λ_min(Q)`` V must decrease.
"""

from __future__ import annotations

import numpy as np

from diagrams import plots
from diagrams.actuator_data import MOTOR_TABLES
from diagrams.builders import begin_loop, build_adaptive_loop
from diagrams.experiments.common import end_effector, initial_state, joint_target
from diagrams.scenario import ScenarioError
from systems.adaptive_control import error_system_design

#: Window (s) over which steady-state errors are averaged.
STEADY_STATE_WINDOW_S = 0.5


def design_of(c):
    """The :class:`~systems.adaptive_control.ErrorSystemDesign` of a config."""
    try:
        return error_system_design(c.K1, c.K2, c.Q, K3=c.K3 or None)
    except ValueError as exc:
        raise ScenarioError(f"controller.{exc}") from None


def _per_joint(values, n, field):
    values = np.asarray(values, float)
    if values.size == 1:
        return np.full(n, values[0])
    if values.size != n:
        raise ScenarioError(f"controller.{field}: expected 1 or {n} values, got {values.size}")
    return values


def build(scenario, meshcat=None):
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, gravity=scenario.robot.gravity, with_model=False)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    n = plant.num_velocities()
    q_command = joint_target(scenario, plant, robot)
    design = design_of(c)
    if design.n_joints != n:
        raise ScenarioError(f"controller.K1: expected {n} gains (one per joint), "
                            f"got {design.n_joints}")
    plant_motors, reference_motors = (f() for f in MOTOR_TABLES[c.motors])
    ref = c.reference
    reference_q0 = None
    if ref.q0:
        if len(ref.q0) != n:
            raise ScenarioError(f"controller.reference.q0: expected {n} joint values")
        reference_q0 = np.deg2rad(ref.q0)
    hand = None
    if c.coordinates == "hand":
        from systems.adaptive_controller import HandCoordinates

        hand = HandCoordinates(frame=end_effector(scenario, robot).name(), rows=c.task,
                               min_singular_value=c.min_singular_value,
                               stop_after_s=c.stop_after_s, stop_tolerance=c.stop_tolerance)
    try:
        return build_adaptive_loop(
            source, design, plant_motors, reference_motors, x0[:n], q_command,
            reference_q0=reference_q0,
            reference_K_P=_per_joint(ref.K_P, n, "reference.K_P"),
            reference_K_D=_per_joint(ref.K_D, n, "reference.K_D"),
            plant_actuator=c.plant_actuator, adaptation=c.adaptation,
            R_gains=tuple(c.R_gains), S_gains=tuple(c.S_gains),
            refresh_period=0.0 if c.refresh_rate_hz is None else 1.0 / c.refresh_rate_hz,
            measurement_delay_s=c.measurement_delay_s,
            implementation_delay_s=c.implementation_delay_s,
            reference_payload_kg=ref.payload_kg, payload_frame=ref.payload_frame,
            payload_step_kg=ref.payload_step_kg, payload_step_time_s=ref.payload_step_time_s,
            gravity=scenario.robot.gravity, log_period=scenario.simulation.log_period,
            meshcat=meshcat, start=start, hand=hand,
        )
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


def lyapunov_check(built, result):
    """``(t, V̇_numeric, V̇_bound, outside)`` along the run (see the module docstring).

    ``outside`` marks the samples with ``‖e‖ > 2 λ_max(P) ‖z′‖ / λ_min(Q)``.
    """
    design = built.parts["design"]
    n = design.n_joints
    t = result["lyapunov"].t
    V = result["lyapunov"].data[:, 0]
    e = result["error"].data
    v = result["v"].data
    z = result["reference_acceleration"].data - result["plant_acceleration"].data
    hand = built.controller._hand
    if hand is not None:
        z = _task_acceleration(built, hand, result["reference_state"].data,
                               result["reference_acceleration"].data) \
            - _task_acceleration(built, hand, result["state"].data,
                                 result["plant_acceleration"].data)
    K = [design.K1, design.K2] + ([design.K3] if design.augmented else [])
    for j, gain in enumerate(K):
        gain = np.asarray(gain, float)
        gain = np.diag(gain) if gain.ndim == 1 else gain
        z = z - e[:, j * n:(j + 1) * n] @ gain.T
    Q = design.Q
    bound = -np.einsum("ki,ij,kj->k", e, Q, e) + 2.0 * np.einsum("ki,ki->k", v, z)
    Vdot = np.gradient(V, t)
    P_max = float(np.linalg.eigvalsh(design.P).max())
    Q_min = float(np.linalg.eigvalsh(Q).min())
    outside = np.linalg.norm(e, axis=1) > 2.0 * P_max * np.linalg.norm(z, axis=1) / Q_min
    return t, Vdot, bound, outside


def _task_acceleration(built, hand, states, accelerations):
    """``ẍ = J θ̈ + J̇ θ̇`` of the hand frame along logged joint states (hand coordinates)."""
    from systems.kinematics import jacobian, jdot_v

    plant = built.plant
    ctx = plant.CreateDefaultContext()
    frame = built.robot.frame(hand.frame)
    out = np.empty((len(states), accelerations.shape[1]))
    for k, (x, qdd) in enumerate(zip(states, accelerations)):
        plant.SetPositionsAndVelocities(ctx, x)
        out[k] = jacobian(plant, ctx, frame, hand.rows) @ qdd + jdot_v(plant, ctx, frame, hand.rows)
    return out


def metrics(scenario, built, result) -> dict:
    n = built.plant.num_velocities()
    # joint-space tracking error q_r − q_p (deg), whatever coordinates the controller uses
    t = result["state"].t
    e = np.rad2deg(result["reference_state"].data[:, :n] - result["state"].data[:, :n])
    keep = t >= t[-1] - STEADY_STATE_WINDOW_S
    e0 = e[0]
    overshoot = np.maximum(0.0, np.max(-e * np.sign(np.where(e0 == 0, 1.0, e0)), axis=0))
    tl, Vdot, bound, outside = lyapunov_check(built, result)
    interior = slice(1, -1)  # np.gradient is one-sided at the ends
    out_mask = outside[interior]
    decrease = Vdot[interior][out_mask] <= 1e-9 * max(1.0, np.abs(Vdot).max())
    scale = np.abs(bound[interior]) + 1e-12
    return {
        "max_tracking_error_deg": np.max(np.abs(e), axis=0).tolist(),
        "steady_state_error_deg": np.mean(np.abs(e[keep]), axis=0).tolist(),
        "max_steady_state_error_deg": float(np.max(np.mean(np.abs(e[keep]), axis=0))),
        "overshoot_deg": overshoot.tolist(),
        "max_overshoot_deg": float(overshoot.max()),
        "max_voltage": float(np.max(np.abs(result["voltage"].data))),
        "max_torque": float(np.max(np.abs(result["torque"].data))),
        "lyapunov_decrease_fraction": float(np.mean(decrease)) if decrease.size else 1.0,
        "lyapunov_bound_median_rel_error": float(np.median(
            np.abs(Vdot[interior] - bound[interior]) / scale)),
        "final_lyapunov": float(result["lyapunov"].data[-1, 0]),
        "final_controller_error": float(np.max(np.abs(result["error"].data[-1, :n]))),
    }


def figures(scenario, built, result) -> dict:
    n = built.plant.num_velocities()
    t = result["state"].t
    deg = 180.0 / np.pi
    fig, axes = plots.figure(1, 3, width=13.0, height=3.6)
    ax = axes[0, 0]
    for j in range(n):
        line, = ax.plot(t, result["state"].data[:, j] * deg, label=f"$q_{{p{j + 1}}}$")
        ax.plot(result["reference_state"].t, result["reference_state"].data[:, j] * deg, "--",
                color=line.get_color(), lw=0.9)
    ax.set(xlabel="time $t$ (s)", ylabel="joint angle (deg)",
           title="plant (solid) and reference model (dashed)")
    ax.legend(ncols=min(n, 3))
    ax = axes[0, 1]
    joint_error = result["reference_state"].data[:, :n] - result["state"].data[:, :n]
    for j in range(n):
        ax.plot(t, joint_error[:, j] * deg, label=f"$e_{{{j + 1}}}$")
    ax.set(xlabel="time $t$ (s)", ylabel=r"tracking error $e_1 = q_r - q_p$ (deg)",
           title="tracking errors")
    ax.legend(ncols=min(n, 3))
    ax = axes[0, 2]
    for j in range(n):
        ax.plot(result["voltage"].t, result["voltage"].data[:, j], label=f"$V_{{{j + 1}}}$")
    ax.set(xlabel="time $t$ (s)", ylabel="input voltage (V)", title="actuator inputs")
    ax.legend(ncols=min(n, 3))
    fig2, axes2 = plots.figure()
    tl, Vdot, bound, _ = lyapunov_check(built, result)
    ax = axes2[0, 0]
    ax.plot(tl, Vdot, label=r"$\dot V$ (numerical, from logged $V = e^T P e$)")
    ax.plot(tl, bound, "--", label=r"$-e^T Q e + 2 v^T z'$")
    ax.set(xlabel="time $t$ (s)", ylabel=r"$\dot V$", title=f"{scenario.name}: Lyapunov rate")
    ax.legend()
    return {"response": fig, "lyapunov": fig2}


def _m(outcomes, name):
    o = outcomes.get(name)
    return o.metrics if o is not None and o.status == "ok" and o.metrics else None


def claims(outcomes_by_name) -> list:
    """Claim rows of Tosunoglu 1986 from the outcomes present."""
    rows = []

    def row(reference, claim, measured, holds):
        rows.append({"section": "adaptive_control", "source": f"Tosunoglu 1986, {reference}",
                     "claim": claim, "measured": measured, "holds": bool(holds)})

    plain, integral = _m(outcomes_by_name, "three_link_mrac"), _m(outcomes_by_name,
                                                                  "three_link_mrac_integral")
    if plain and integral:
        a, b = plain["max_steady_state_error_deg"], integral["max_steady_state_error_deg"]
        row("ch. 3, 3-link simulations",
            "with a parameter mismatch a steady-state offset remains without integral "
            "feedback; the integral feedback removes it",
            f"largest steady-state error {a:.3g} deg without, {b:.3g} deg with",
            a > 0.1 and b < 0.1)
    runs = {k: _m(outcomes_by_name, f"t3_776_mrac_{k}") for k in ("50hz", "200hz", "delay")}
    for key, m in runs.items():
        if m:
            row(f"ch. 6, T3-776 ({key})",
                "with the payload discrepancy the system stays stable, tracks the reference "
                "and the steady-state error vanishes with integral feedback",
                f"largest steady-state error {m['max_steady_state_error_deg']:.3g} deg, "
                f"V decreasing outside the bound region in "
                f"{100 * m['lyapunov_decrease_fraction']:.1f} % of samples",
                m["max_steady_state_error_deg"] < 0.1 and m["lyapunov_decrease_fraction"] > 0.99)
    if runs["50hz"] and runs["200hz"]:
        a, b = runs["50hz"]["max_overshoot_deg"], runs["200hz"]["max_overshoot_deg"]
        row("ch. 6, Figs. 6.15-6.20",
            "refreshing the nonlinear terms at 200 Hz instead of 50 Hz gives a smoother "
            "response with smaller overshoot",
            f"peak overshoot {a:.3g} deg at 50 Hz, {b:.3g} deg at 200 Hz", b <= a)
    return rows
