"""Trussarm: kinematic control of a variable-geometry-truss arm (Lee 2000).

Config ``!Trussarm``. The arm is built from its truss modules
(:mod:`systems.trussarm`), not from a robot file: scenarios of this family leave
``robot`` out (``USES_ROBOT = False``). Three studies, chosen by ``study``:

``tracking`` (thesis chapter 6) — :func:`build_tracking_loop`
    The two-layer loop of Figure 6.1: coarse positioning (configuration optimisation with
    actuator limits at control points, actuators ramped at ``Δk/ΔT``) drives rate-limited
    actuator servos of a kinematic arm built with imperfections (``imperfections``: module
    dimensions, actuator zeros, encoder counts, :mod:`systems.trussarm.imperfections`;
    optionally a linear ``error_model`` on top) that the model does not know; with
    ``fine: {enabled: true}`` a Cartesian position sensor (``sensor``) feeds fine
    positioning (``δq = W_e⁻¹[v − v̂; 0]`` every ``fine.period``, 0.1 s by default). The
    path is the thesis's square or
    circle in the xz-plane (10 cm, 1.25 cm/s), after a dwell at its first point.
``velocity`` (thesis section 5.6) — :func:`build_velocity_loop`
    Resolved-motion-rate control ``q̇ = W_e⁻¹[v̇; 0]`` of the equivalent discrete model
    driven by the circle's velocity held between ``points`` trajectory points (the
    thesis's ``n_t``), from the optimal configuration at the circle's first point.
``performance`` (thesis chapter 5) — :func:`build_performance`
    The arm held at its home posture (a diagram of the arm and its servos), with the
    performance measures of the same model computed by :mod:`systems.trussarm.measures`:
    the module geometry checks, the reachable workspace (extension method, the full 3¹²
    set and the xz-section), the controllable and reach-hierarchy fractions, dexterity and
    actuator-limited tip speed.

Metrics
    tracking: ``max_tracking_error_mm`` (and ``max_tracking_error_coarse_mm`` or
    ``max_tracking_error_fine_mm``), ``rms_tracking_error_mm``,
    ``max_model_tracking_error_mm`` (the model's tip: the coarse layer's own error, from
    ramping the actuators between control points), ``max_arm_error_mm`` (the built arm's tip
    minus the model's), ``max_actuator_speed_mm_s``,
    ``max_actuator_extension_mm``, ``within_limits``, ``unreachable_point`` (0: none);
    velocity: ``velocity_tracking_error_norm`` (m, RMS of the tip error over the lap),
    ``final_position_error_m``, ``max_position_error_m``, ``max_actuator_extension_m``,
    ``trajectory_points``; performance: see :func:`performance_metrics`.

Task (:func:`task`): tracking, every point reachable, the actuators within their stroke
and the error the layer answers for within its bound (coarse: the model's tip on every
control point, to the log's resolution and 0.1 mm; fine: the real tip within twice the
thesis's 0.2 mm);
velocity, the tip within 1.25 arcs of one trajectory interval; performance, the tip held
at home.
"""

import dataclasses as dc
import time
from typing import List, Optional

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams import plots
from diagrams.builders import Built, add_command_inputs, add_logger
from diagrams.errors import fields_of
from diagrams.claims import (
    Claim, Comparison, Condition, Falsifier, Quantity, document, noise, physical)
from diagrams.experiments.common import SourceDocument, verdict
from systems.trussarm import chain, geometry, measures, redundancy
from systems.trussarm.measures import actuator_speed_limits
from systems.trussarm.blocks import (
    ActuatorServos,
    CoarsePositioning,
    FineParams,
    FinePositioning,
    LinearErrorModel,
    PositionSensor,
    RateResolution,
    SensorParams,
    ServoParams,
    TrussarmArm,
)
from systems.trussarm.imperfections import Imperfections, realise
from systems.trussarm.paths import (
    CircleParams,
    CircularReference,
    circle_control_points,
    square_control_points,
)
from systems.trussarm.view import TrussarmVisualizer
from systems.common.validation import ParameterError, as_finite_vector, one_of

SOURCE = SourceDocument(
    "trussarm",
    "Lee 2000: kinematic control of Trussarm, a variable-geometry-truss manipulator",
    "M. F. Lee, \u201cKinematic control experiments with Trussarm, a variable-geometry-"
    "truss manipulator\u201d, PhD thesis, University of Toronto, 2000.")

#: This family builds its arm from truss modules; scenarios give no ``robot``.
USES_ROBOT = False

STUDIES = ("tracking", "velocity", "performance")
#: The most modules of a performance study: the extension method enumerates 27ⁿ
#: configurations (3 settings of 3 actuators per module), 531,441 for the thesis's 4.
MAX_PERFORMANCE_MODULES = 4
SHAPES = ("square", "circle")


def _whole(name: str, value, low: int, high: int) -> int:
    """``value`` as a whole number in ``low..high`` (booleans refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
            or not low <= value <= high:
        raise ParameterError(name, f"expected a whole number in {low}..{high}, got {value!r}")
    return int(value)


def _number_above(name: str, value, low: float = 0.0) -> float:
    """``value`` as a finite number > ``low``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
            or not (np.isfinite(value) and value > low):
        raise ParameterError(name, f"expected a finite number > {low:g}, got {value!r}")
    return float(value)


def _flag(name: str, value) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(name, f"expected true or false, got {value!r}")


def _below(field: str, check):
    """Run ``check``; a :class:`ParameterError` it raises names its field below ``field``
    (a check of a nested record that needs the rest of the config)."""
    try:
        return check()
    except ParameterError as exc:
        raise ParameterError(f"{field}.{exc.parameter}", exc.detail) from None


@dc.dataclass(frozen=True)
class ErrorModelConfig:
    """The real arm's difference from its model, ``x_real = x + G (x − x_ref) + b``
    (:class:`systems.trussarm.blocks.LinearErrorModel`, the arm block's record, made by
    :meth:`model`): ``gain`` G (3×3, its 9 entries row by row), ``offset`` b (m) and
    ``reference`` x_ref (m; empty = the path's centre), on top of the built arm's
    imperfections, checked once, on construction (by the block's record). The thesis's
    fitted model is not in its text; the shipped scenarios leave this at zero (for a user
    who has measured one)."""

    gain: List[float] = dc.field(default_factory=lambda: [0.0] * 9)
    offset: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    reference: List[float] = dc.field(default_factory=list)

    def __post_init__(self):
        self.model((0.0, 0.0, 0.0))

    def model(self, centre) -> LinearErrorModel:
        """The arm's error model, its reference ``centre`` when none is given."""
        gain = as_finite_vector("gain", self.gain, 9).reshape(3, 3)
        return LinearErrorModel(gain=tuple(map(tuple, gain)), offset=tuple(self.offset),
                                reference=tuple(self.reference or centre))


@dc.dataclass(frozen=True)
class ImperfectionConfig(Imperfections):
    """The real arm's imperfections: the record
    :class:`systems.trussarm.imperfections.Imperfections` (each module's dimensions
    ``h1``, ``lm``, ``δ1``, ``δ2`` drawn within ``±dimension_tolerance`` (m), each
    actuator's zero length within ``±zero_tolerance`` (m), the extensions rounded to the
    encoder count (``counts_per_metre``, one per module; empty: the thesis's ratios of the
    first ``modules`` modules, as the actuator speed limits), all from ``seed``) and
    ``enabled``: whether the built arm has them. The defaults read the precision the
    thesis gives the constants in as their tolerance (0.1 mm → ±0.05 mm, the actuator
    length's 1 mm → ±0.5 mm): a reading, since no tolerance is stated [G]. Off by default
    (the model's own arm)."""

    enabled: bool = False

    def __post_init__(self):
        super().__post_init__()
        _flag("enabled", self.enabled)


@dc.dataclass(frozen=True)
class FineConfig(FineParams):
    """Fine positioning: the layer's record :class:`systems.trussarm.blocks.FineParams`
    (``period``, s, 0.1 the thesis's; ``gain``, the step fraction in (0, 1], 1 the
    thesis's full step) and ``enabled``: whether the loop has the layer and its sensor."""

    enabled: bool = False

    def __post_init__(self):
        super().__post_init__()
        _flag("enabled", self.enabled)


@dc.dataclass(frozen=True)
class PathConfig:
    """The tracking path in the xz-plane: ``shape`` (``square``: side ``size``;
    ``circle``: radius ``size``, m) about ``centre`` (m), at ``speed`` (m/s), with
    ``points`` control points per lap (the thesis: 8, 4 s apart; at most 10,000, which
    keeps a run to minutes; a multiple of 4 for a square), after a ``dwell`` (s) at the
    first point; checked once, on construction."""

    shape: str = "square"
    centre: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.9])
    size: float = 0.10
    speed: float = 0.0125
    points: int = 8
    dwell: float = 4.0

    def __post_init__(self):
        one_of("shape", self.shape, SHAPES)
        as_finite_vector("centre", self.centre, 3)
        _number_above("size", self.size)
        _number_above("speed", self.speed)
        if isinstance(self.dwell, bool) or not (np.isfinite(self.dwell) and self.dwell >= 0):
            raise ParameterError("dwell", f"expected a finite time >= 0 s, got {self.dwell!r}")
        _whole("points", self.points, 3, 10_000)
        if self.shape == "square" and self.points % 4:
            raise ParameterError("points", "expected a multiple of 4 for a square (points "
                                           f"per side), got {self.points!r}")
        self.control_points()  # the dwell's steps, bounded by the kernel that makes them

    def control_points(self):
        """``(times, points, path_start)``: the control points of the path and their
        times, the first repeated over the dwell, and the time the path leaves it."""
        if self.shape == "square":
            times, points = square_control_points(self.centre, self.size, self.speed,
                                                  self.points // 4, self.dwell)
        else:
            times, points = circle_control_points(self.centre, self.size, self.speed,
                                                  self.points, self.dwell)
        same = np.all(points == points[0], axis=1)
        repeats = int(np.argmin(same)) - 1  # the leading copies of the first point: the dwell
        return times, points, float(times[max(repeats, 0)])


@dc.dataclass(frozen=True)
class WorkspaceStudyConfig:
    """The free choices of the controllable and reach-hierarchy fractions (thesis
    5.1.4–5.1.5; :func:`systems.trussarm.measures.section_reach`, whose docstrings say
    what each rests on).  Goals: ``goals`` (``extension``: the 9ⁿ extension-method
    section points, the thesis's Fig. 5.2; ``grid``: a regular grid of spacing
    ``grid_step`` m over the swept section's interior), subsampled by ``sampling``
    (``spread``: farthest-point; ``random``: uniform, ``seed``) to
    ``performance.section_samples`` goals.  ``limit`` (m): the actuator limit both methods
    enforce (the stroke 0.0762; the thesis's workspace experiments used 0.04–0.06).  The
    limited inverse kinematics (``redundancy.solve_within_limits``): ``start``
    (``home`` or ``previous``), Broyden's ``tol`` and ``max_iterations``, the penalty's
    first ``r_p``, growth ``gamma``, ``max_stages`` and ``r_p_max`` (the solver's
    defaults; the thesis gives none of them).  The reach hierarchy: ``search_levels``
    (in-plane grid searched per module), ``branching`` (settings tried per module; 1 is
    the thesis's single pass), and the sub-chain workspaces: ``last_levels`` (extension
    settings of the last module; 3 is the thesis's), ``sweep_levels``, ``bins`` and
    ``with_extension`` (add the 3-setting extension points to each boundary).  Beside it
    the run measures the hierarchy on the same goals with an accurate workspace model
    (the thesis's remedy for its missing 8 %): ``accurate_last_levels`` extension
    settings of the last module, the extension points added, ``accurate_branching``
    settings tried per module; the exact-model claim reads that one, the reach-hierarchy
    claim the thesis's single pass.  Checked once, on construction.

    The shipped reading (measures module docstring, "Which reading"): extension goals,
    spread, the full stroke, the solver from home at its defaults, and the thesis's
    single-pass hierarchy on its coarse workspace model (``branching`` 1,
    ``last_levels`` 3, no added extension points)."""

    goals: str = "extension"
    grid_step: float = 0.02
    sampling: str = "spread"
    seed: int = 0
    limit: float = geometry.TRUSSARM_II.stroke
    start: str = "home"
    tol: float = 1e-10
    max_iterations: int = 200
    r_p: float = 1.0
    gamma: float = 3.0
    max_stages: int = 60
    r_p_max: float = 1e13
    search_levels: int = 21
    branching: int = 1
    last_levels: int = 3
    sweep_levels: int = 11
    bins: int = 90
    with_extension: bool = False
    accurate_last_levels: int = 31
    accurate_branching: int = 4

    def __post_init__(self):
        one_of("goals", self.goals, measures.GOAL_SETS)
        one_of("sampling", self.sampling, measures.SAMPLINGS)
        one_of("start", self.start, measures.STARTS)
        stroke = geometry.TRUSSARM_II.stroke
        if not (_number_above("limit", self.limit) <= stroke):
            raise ParameterError("limit", f"expected an actuator limit in (0, {stroke:g}] m, "
                                          f"got {self.limit!r}")
        for name, low in (("grid_step", 0.0), ("tol", 0.0), ("r_p", 0.0), ("r_p_max", 0.0),
                          ("gamma", 1.0)):
            _number_above(name, getattr(self, name), low)
        if not self.grid_step >= 0.002:
            raise ParameterError("grid_step", "expected a grid spacing >= 0.002 m (finer "
                                              f"grids have millions of points), got "
                                              f"{self.grid_step!r}")
        for name, low, high in (("seed", 0, 2 ** 32 - 1), ("max_iterations", 1, 10_000),
                                ("max_stages", 1, 1_000), ("search_levels", 2, 201),
                                ("branching", 1, 100), ("last_levels", 2, 101),
                                ("sweep_levels", 2, 51), ("bins", 1, 3_600),
                                ("accurate_last_levels", 2, 101),
                                ("accurate_branching", 1, 100)):
            _whole(name, getattr(self, name), low, high)
        _flag("with_extension", self.with_extension)

    def solver_options(self) -> dict:
        """The keyword arguments of ``redundancy.solve_within_limits``."""
        return dict(tol=float(self.tol), max_iterations=int(self.max_iterations),
                    r_p=float(self.r_p), gamma=float(self.gamma),
                    max_stages=int(self.max_stages), r_p_max=float(self.r_p_max))


@dc.dataclass(frozen=True)
class PerformanceConfig:
    """Sizes of the performance measures: the number of xz-section points on which the
    controllable and reach-hierarchy fractions are measured (an even, deterministic
    subsample of the 9ⁿ section), the number of samples along the dexterity curve
    and line, and the number of random reachable goals (fixed seed) on which Broyden's
    method is compared with ``scipy.optimize``; ``optimisation_iterations``, the cap on each
    Broyden run of that comparison (scipy gets 5× as many); ``amplifier_limit``
    (counts/s), the amplifiers' limit that sets the actuator speeds of the tip-speed
    measure (thesis 5.4.1: 37,440); ``workspace``, the choices of the two workspace
    fractions (:class:`WorkspaceStudyConfig`). Checked once, on construction; the upper
    bounds keep the analysis of one run to minutes (a limited IK solve takes up to a few
    tenths of a second; the section has 9⁴ points)."""

    section_samples: int = 120
    dexterity_samples: int = 41
    optimisation_goals: int = 20
    optimisation_iterations: int = 200
    amplifier_limit: float = measures.AMPLIFIER_LIMIT_COUNTS_PER_SECOND
    workspace: WorkspaceStudyConfig = dc.field(default_factory=WorkspaceStudyConfig)

    def __post_init__(self):
        for name, low, high in (("section_samples", 1, 500), ("dexterity_samples", 2, 10_000),
                                ("optimisation_goals", 1, 200),
                                ("optimisation_iterations", 1, 10_000)):
            _whole(name, getattr(self, name), low, high)
        _number_above("amplifier_limit", self.amplifier_limit)
        if not isinstance(self.workspace, WorkspaceStudyConfig):
            raise ParameterError("workspace", f"expected a WorkspaceStudyConfig, got "
                                              f"{self.workspace!r}")


@dc.dataclass(frozen=True)
class Trussarm:
    """A Trussarm experiment (module docstring), checked once, on construction. The
    blocks' records, each as its block takes it: ``servos``
    (:class:`~systems.trussarm.blocks.ServoParams`: ``gain``, 1/s), ``sensor``
    (:class:`~systems.trussarm.blocks.SensorParams`: ``period``, ``noise``, ``seed``),
    ``fine`` (:class:`FineConfig`: the fine layer's ``period`` and ``gain``, and whether
    it is ``enabled``), ``velocity`` (:class:`~systems.trussarm.paths.CircleParams`, the
    velocity study's circle), ``error_model`` and ``imperfections`` (the built arm's,
    :class:`ErrorModelConfig`, :class:`ImperfectionConfig`); and what no block holds
    alone: ``study``; ``modules``, the number of truss modules; ``tool``, the tool offset
    in the last module's top frame (m; the thesis's pen is (−0.15, 0.28, 0), the shipped
    studies use the tip, 0); ``cost_weights``, the diagonal of the
    configuration-optimisation cost per module joint (θ, φ, l), repeated on every module
    (empty: the kernel's default; the thesis's cost (3.7) is lost, so this is a guess);
    the tracking ``path`` and the ``performance`` study's sizes."""

    study: str = "tracking"
    modules: int = 2
    tool: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    cost_weights: List[float] = dc.field(default_factory=list)
    path: PathConfig = dc.field(default_factory=PathConfig)
    error_model: ErrorModelConfig = dc.field(default_factory=ErrorModelConfig)
    imperfections: ImperfectionConfig = dc.field(default_factory=ImperfectionConfig)
    servos: ServoParams = dc.field(default_factory=ServoParams)
    sensor: SensorParams = dc.field(default_factory=SensorParams)
    fine: FineConfig = dc.field(default_factory=FineConfig)
    velocity: CircleParams = dc.field(default_factory=CircleParams)
    performance: PerformanceConfig = dc.field(default_factory=PerformanceConfig)

    def __post_init__(self):
        one_of("study", self.study, STUDIES)
        _whole("modules", self.modules, 1, 8)
        if self.study == "performance" and self.modules > MAX_PERFORMANCE_MODULES:
            raise ParameterError(
                "modules", f"expected 1..{MAX_PERFORMANCE_MODULES} modules for the "
                "performance study (its workspace enumerates 27^n configurations: 531,441 "
                f"at n = 4, 14 million at 5), got {self.modules!r}")
        as_finite_vector("tool", self.tool, 3)
        if self.cost_weights:
            w = np.asarray(self.cost_weights, float)
            if w.shape != (3,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
                raise ParameterError("cost_weights", "expected 3 positive weights (θ, φ, l), "
                                                     f"got {self.cost_weights!r}")
        for name, kind in (("path", PathConfig), ("error_model", ErrorModelConfig),
                           ("imperfections", ImperfectionConfig), ("servos", ServoParams),
                           ("sensor", SensorParams), ("fine", FineConfig),
                           ("velocity", CircleParams), ("performance", PerformanceConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ParameterError(name, f"expected a {kind.__name__}, got "
                                           f"{getattr(self, name)!r}")
        if self.imperfections.enabled:  # the encoders of this many modules
            _below("imperfections", lambda: self.imperfections.counts_for(self.modules))

    def validate(self) -> None:
        """Nothing more: the record and its records checked their fields when made."""

    def cost(self) -> "redundancy.QuadraticCost":
        """The redundancy cost of the arm (:class:`~systems.trussarm.redundancy.QuadraticCost`):
        ``cost_weights`` repeated for every module about the default home, or, without
        weights, the default cost of ``modules`` Trussarm II modules."""
        if self.cost_weights:
            return redundancy.QuadraticCost(
                weights=np.tile(np.asarray(self.cost_weights, float), self.modules),
                modules=self.modules)
        return redundancy.QuadraticCost.home(self.modules, geometry.TRUSSARM_II)

    def built_imperfections(self) -> Optional[ImperfectionConfig]:
        """The imperfections of the built arm, or None (the model's own arm)."""
        return self.imperfections if self.imperfections.enabled else None


CONFIG = Trussarm


# --------------------------------------------------------------------------- building


@dc.dataclass(kw_only=True)
class TrussarmBuilt(Built):
    """A Trussarm diagram: ``plant`` is the kinematic arm block (:class:`TrussarmArm` or
    the :class:`RateResolution` integrator), which starts at the configuration it was
    built with; ``study`` and the handles the metrics read."""

    study: str
    modules: int
    geometry: object
    tool: np.ndarray
    coarse: Optional[CoarsePositioning] = None
    reference: Optional[CircularReference] = None
    path_start: float = 0.0
    fine: bool = False
    speed_limits: Optional[np.ndarray] = None
    trajectory_points: int = 0
    #: the built arm's imperfections (tracking with ``imperfections.enabled``), or None
    imperfections: Optional[Imperfections] = None
    #: the tracking path's control points and their times
    control_times: np.ndarray = dc.field(default_factory=lambda: np.zeros(0))
    control_points: np.ndarray = dc.field(default_factory=lambda: np.zeros((0, 3)))
    #: the performance measures, computed once (:func:`performance_analysis`)
    analysis: Optional[dict] = None

    def context(self, x0=None, *, fix_commands: bool = True):
        if x0 is not None:
            raise ValueError("x0: the arm starts at the configuration it was built with")
        context = self.diagram.CreateDefaultContext()
        if fix_commands:
            self.fix_commands(context)
        return context

    def shown_positions(self, result):
        signal = result["configuration"]
        return signal.t, signal.data

    def add_view(self, builder, q_port, meshcat):
        view = builder.AddSystem(TrussarmVisualizer(meshcat, self.modules, self.geometry,
                                                    tool=self.tool))
        builder.Connect(q_port, view.get_input_port())
        return view


def build_tracking_loop(config: Trussarm, *, log_period: float = 0.05, meshcat=None,
                        export_command: bool = False) -> TrussarmBuilt:
    """The two-layer tracking loop (module docstring) of ``config`` (a :class:`Trussarm`:
    its ``path``'s control points, its arm, and its blocks' records, each passed to its
    block as is); coarse positioning only unless ``config.fine.enabled``. Loggers:
    ``desired``, ``tip`` (the real arm), ``model_tip``, ``lengths``, ``command``,
    ``configuration``, ``coarse_status`` and, with fine positioning, ``measured`` and
    ``correction``. Raises :class:`~systems.common.validation.ParameterError` (``path``)
    when the path's first point cannot be reached within the actuator limits.

    ``export_command=True``: the coarse positioning (the path, resolved into actuator
    commands open loop: it reads nothing from the arm) is left out of the diagram, which
    takes its outputs on the input ports ``command`` (actuator lengths, m, 3n),
    ``command_rate`` (m/s, 3n) and ``desired_position`` (the path, m); the block is kept
    as ``built.command_source`` (and ``built.coarse``), whose ports of the same names wired
    to them give the same run; the loop then has no ``coarse_status`` output."""
    modules, module_geometry, tool = config.modules, geometry.TRUSSARM_II, config.tool
    times, points, path_start = config.path.control_points()
    cost = config.cost()
    builder = DiagramBuilder()
    try:
        coarse = CoarsePositioning(times, points, modules, module_geometry, tool, cost)
    except ParameterError as exc:  # the control points are the path's
        raise ParameterError("path", exc.detail) from None
    coarse.set_name("coarse_positioning")
    path = add_command_inputs(builder, coarse, ("command", "command_rate", "desired_position"),
                              export_command)
    limits = actuator_speed_limits(modules)
    servos = builder.AddSystem(ActuatorServos(coarse.initial_lengths(), limits, config.servos))
    servos.set_name("actuator_servos")
    imperfections = config.built_imperfections()
    real_arm = None if imperfections is None else realise(imperfections, modules,
                                                          module_geometry)
    arm = builder.AddSystem(TrussarmArm(modules, module_geometry, tool,
                                        config.error_model.model(config.path.centre),
                                        real_arm))
    arm.set_name("trussarm")
    builder.Connect(servos.GetOutputPort("lengths"), arm.GetInputPort("actuator_lengths"))
    builder.Connect(path["command_rate"], servos.GetInputPort("command_rate"))
    loggers = {"desired": path["desired_position"],
               "tip": arm.GetOutputPort("tip_position"),
               "model_tip": arm.GetOutputPort("model_tip_position"),
               "lengths": servos.GetOutputPort("lengths"),
               "configuration": arm.GetOutputPort("configuration")}
    if not export_command:
        loggers["coarse_status"] = coarse.GetOutputPort("status")
    controller = coarse
    fine = bool(config.fine.enabled)
    if fine:
        sensor = builder.AddSystem(PositionSensor(config.sensor))
        sensor.set_name("position_sensor")
        layer = builder.AddSystem(FinePositioning(modules, config.fine, module_geometry, tool,
                                                  cost))
        layer.set_name("fine_positioning")
        builder.Connect(arm.GetOutputPort("tip_position"), sensor.get_input_port())
        builder.Connect(path["command"], layer.GetInputPort("coarse_command"))
        builder.Connect(path["desired_position"], layer.GetInputPort("desired_position"))
        builder.Connect(sensor.GetOutputPort("measured"), layer.GetInputPort("measured_position"))
        builder.Connect(arm.GetOutputPort("configuration"), layer.GetInputPort("configuration"))
        builder.Connect(layer.GetOutputPort("command"), servos.GetInputPort("command"))
        loggers["command"] = layer.GetOutputPort("command")
        loggers["measured"] = sensor.GetOutputPort("measured")
        loggers["correction"] = layer.GetOutputPort("correction_norm")
        controller = layer
    else:
        builder.Connect(path["command"], servos.GetInputPort("command"))
        loggers["command"] = path["command"]
    for name, port in loggers.items():
        add_logger(builder, port, name, log_period)
    built_fields = dict(study="tracking", modules=modules, geometry=module_geometry,
                        tool=np.asarray(tool, float), coarse=coarse, path_start=path_start,
                        fine=fine, speed_limits=limits, imperfections=imperfections,
                        control_times=np.asarray(times, float),
                        control_points=np.asarray(points, float),
                        command_source=coarse if export_command else None)
    return _finish(builder, arm, controller, coarse.initial_configuration(), meshcat,
                   arm.GetOutputPort("configuration"), "trussarm_tracking", built_fields)


def _finish(builder, plant, controller, q0, meshcat, q_port, name, fields) -> TrussarmBuilt:
    view = None
    if meshcat is not None:
        view = TrussarmVisualizer(meshcat, fields["modules"], fields["geometry"],
                                  tool=fields["tool"])
        builder.AddSystem(view)
        builder.Connect(q_port, view.get_input_port())
    diagram = builder.Build()
    diagram.set_name(name)
    return TrussarmBuilt(diagram=diagram, plant=plant, scene_graph=None, robot=None,
                         controller=controller, model=None, x0=np.asarray(q0, float),
                         **fields)


def build_velocity_loop(config: Trussarm, *, log_period: float = 0.01, meshcat=None,
                        export_command: bool = False) -> TrussarmBuilt:
    """The velocity-tracking study (module docstring) of ``config`` (a :class:`Trussarm`):
    a :class:`CircularReference` of ``config.velocity`` (passed as is) whose held
    velocity drives a :class:`RateResolution` integrator started at the optimal
    configuration at the circle's first point. Loggers ``desired``, ``tip``,
    ``configuration``. Raises :class:`~systems.common.validation.ParameterError`
    (``velocity.centre``) when the first point cannot be reached. ``export_command=True``:
    the circle is left out of the diagram, which takes its ``held_velocity`` (m/s) and
    ``position`` (m) on input ports of those names; it is kept as
    ``built.command_source``."""
    modules, module_geometry, tool = config.modules, geometry.TRUSSARM_II, config.tool
    reference = CircularReference(config.velocity)
    task = chain.Task(modules=modules, tool=tuple(np.asarray(tool, float)))
    cost = config.cost()
    start = reference.position_at(0.0)
    solution = redundancy.solve_configuration(start, task, cost, cost.home)
    if solution.status != "ok":
        raise ParameterError(
            "velocity.centre", f"the circle's first point {start.tolist()} is not reachable "
                               f"({solution.status}: {solution.message})")
    builder = DiagramBuilder()
    reference.set_name("circle")
    circle = add_command_inputs(builder, reference, ("held_velocity", "position"),
                                export_command)
    rmrc = builder.AddSystem(RateResolution(solution.q, modules, module_geometry, tool, cost))
    rmrc.set_name("rate_resolution")
    builder.Connect(circle["held_velocity"], rmrc.GetInputPort("desired_velocity"))
    for logger, port in (("desired", circle["position"]),
                         ("tip", rmrc.GetOutputPort("tip_position")),
                         ("configuration", rmrc.GetOutputPort("configuration"))):
        add_logger(builder, port, logger, log_period)
    fields = dict(study="velocity", modules=modules, geometry=module_geometry,
                  tool=np.asarray(tool, float), reference=reference,
                  trajectory_points=int(config.velocity.points),
                  command_source=reference if export_command else None)
    return _finish(builder, rmrc, rmrc, solution.q, meshcat,
                   rmrc.GetOutputPort("configuration"), "trussarm_velocity", fields)


def build_performance(config: Trussarm, *, log_period: float = 0.05, meshcat=None,
                      export_command: bool = False) -> TrussarmBuilt:
    """The arm of the performance study of ``config`` (a :class:`Trussarm`: its
    ``modules``, ``tool`` and ``servos``) held at its home posture: servos commanded to
    the home actuator lengths (every extension 0) and the kinematic arm. The measures
    are computed on the same model by :func:`performance_metrics`. ``export_command=True``:
    the servos' ``command`` (actuator lengths, m) is an input port of that name, fixed at
    the home lengths by ``built.context()`` (``built.commands``)."""
    modules, module_geometry, tool = config.modules, geometry.TRUSSARM_II, config.tool
    home = np.tile(geometry.home_configuration(module_geometry), modules)
    builder = DiagramBuilder()
    lengths = geometry.actuator_lengths(home.reshape(modules, 3), module_geometry).reshape(-1)
    command = builder.AddSystem(ConstantVectorSource(lengths))
    command.set_name("home_command")
    servos = builder.AddSystem(ActuatorServos(lengths, actuator_speed_limits(modules),
                                              config.servos))
    arm = builder.AddSystem(TrussarmArm(modules, module_geometry, tool))
    arm.set_name("trussarm")
    commands = {}
    if export_command:
        commands["command"] = np.array(lengths, float)
        builder.RemoveSystem(command)
        builder.ExportInput(servos.GetInputPort("command"), "command")
    else:
        builder.Connect(command.get_output_port(), servos.GetInputPort("command"))
    builder.Connect(servos.GetOutputPort("lengths"), arm.GetInputPort("actuator_lengths"))
    for logger, port in (("tip", arm.GetOutputPort("tip_position")),
                         ("configuration", arm.GetOutputPort("configuration"))):
        add_logger(builder, port, logger, log_period)
    fields = dict(study="performance", modules=modules, geometry=module_geometry,
                  tool=np.asarray(tool, float), commands=commands)
    return _finish(builder, arm, command, home, meshcat, arm.GetOutputPort("configuration"),
                   "trussarm_performance", fields)


#: The loop of each study (:func:`build`).
BUILDERS = {"tracking": build_tracking_loop, "velocity": build_velocity_loop,
            "performance": build_performance}


def build(scenario, meshcat=None, *, export_command: bool = False) -> TrussarmBuilt:
    """The loop of the scenario's study, built from ``scenario.controller`` as is;
    ``export_command``: the path (tracking: inputs ``command``, ``command_rate``,
    ``desired_position``), the circle (velocity: ``held_velocity``, ``position``) or the
    home command (performance: ``command``) on input ports (:func:`build_tracking_loop`,
    :func:`build_velocity_loop`, :func:`build_performance`); a builder's
    :class:`~systems.common.validation.ParameterError` names its controller field."""
    c = scenario.controller
    with fields_of("controller"):
        return BUILDERS[c.study](c, log_period=scenario.simulation.log_period,
                                 meshcat=meshcat, export_command=export_command)


# --------------------------------------------------------------------------- metrics


def metrics(scenario, built: TrussarmBuilt, result) -> dict:
    if built.study == "tracking":
        return tracking_metrics(built, result)
    if built.study == "velocity":
        return velocity_metrics(built, result)
    return performance_metrics(scenario.controller, built)


def _extensions(built: TrussarmBuilt, q) -> np.ndarray:
    return geometry.actuator_extensions(np.asarray(q).reshape(len(q), built.modules, 3),
                                        built.geometry).reshape(len(q), -1)


def tracking_metrics(built: TrussarmBuilt, result) -> dict:
    desired, tip = result["desired"], result["tip"]
    on_path = desired.t >= built.path_start - 1e-9
    error = np.linalg.norm(tip.data - desired.data, axis=1)[on_path]
    model_tip = result["model_tip"].data[on_path]
    # the logged sample nearest each control time (the task allows for the distance)
    at_points = [result["model_tip"].at(t) - x for t, x in zip(built.control_times,
                                                                built.control_points)]
    model_error = np.linalg.norm(model_tip - desired.data[on_path], axis=1)
    arm_error = np.linalg.norm(tip.data[on_path] - model_tip, axis=1)
    lengths = result["lengths"]
    speed = np.abs(np.diff(lengths.data, axis=0)) / np.diff(lengths.t)[:, None]
    ext = lengths.data - built.geometry.actuator_base
    layer = "fine" if built.fine else "coarse"
    out = {
        "max_tracking_error_mm": 1e3 * float(np.max(error)),
        f"max_tracking_error_{layer}_mm": 1e3 * float(np.max(error)),
        "rms_tracking_error_mm": 1e3 * float(np.sqrt(np.mean(error ** 2))),
        "max_model_tracking_error_mm": 1e3 * float(np.max(model_error)),
        "max_arm_error_mm": 1e3 * float(np.max(arm_error)),
        "max_model_error_at_control_points_mm":
            1e3 * float(np.max(np.linalg.norm(at_points, axis=1))),
        "error_at_path_start_mm": 1e3 * float(error[0]),
        "max_actuator_speed_mm_s": 1e3 * float(np.max(speed)) if len(speed) else 0.0,
        "max_actuator_extension_mm": 1e3 * float(np.max(np.abs(ext))),
        "within_limits": bool(np.max(np.abs(ext)) <= built.geometry.stroke + 1e-9),
        "unreachable_point": int(result["coarse_status"].data[-1, 0]),
    }
    if built.fine:
        out["final_correction_mm"] = 1e3 * float(result["correction"].data[-1, 0])
    elif built.imperfections is not None:
        out["max_tracking_error_other_arms_mm"] = other_arms(built, result)
    return out


#: Coarse runs on a built arm also measure :data:`OTHER_ARMS` further arms of the same
#: tolerances (the next seeds), at every :data:`OTHER_ARMS_STRIDE`-th logged sample: coarse
#: positioning reads nothing from the tip, so each arm's error follows from the same servo
#: lengths.
OTHER_ARMS = 10
OTHER_ARMS_STRIDE = 4


def other_arms(built: TrussarmBuilt, result) -> dict:
    """The largest coarse tracking error (mm) of :data:`OTHER_ARMS` further built arms
    (seeds ``seed + 1 …``) for the run's servo lengths: ``min``, ``median``, ``max`` over
    the arms."""
    desired, lengths = result["desired"], result["lengths"]
    keep = np.flatnonzero(desired.t >= built.path_start - 1e-9)[::OTHER_ARMS_STRIDE]
    q_model = result["configuration"].data
    worst = []
    for k in range(1, OTHER_ARMS + 1):
        record = dc.replace(built.imperfections, seed=built.imperfections.seed + k)
        arm = realise(record, built.modules, built.geometry)
        errors = [np.linalg.norm(arm.tip(lengths.data[j], built.tool, q_model[j])[0]
                                 - desired.data[j]) for j in keep]
        worst.append(1e3 * float(np.nanmax(errors)))
    return {"min": float(np.min(worst)), "median": float(np.median(worst)),
            "max": float(np.max(worst)), "arms": OTHER_ARMS}


def velocity_metrics(built: TrussarmBuilt, result) -> dict:
    desired, tip = result["desired"], result["tip"]
    error = np.linalg.norm(tip.data - desired.data, axis=1)
    q = result["configuration"].data
    return {
        "trajectory_points": built.trajectory_points,
        "velocity_tracking_error_norm": float(np.sqrt(np.mean(error ** 2))),
        "max_position_error_m": float(np.max(error)),
        "final_position_error_m": float(error[-1]),
        "max_actuator_extension_m": float(np.max(np.abs(_extensions(built, q)))),
    }


#: The velocity study's tip error bound, as a multiple of the arc the held velocity spans
#: (one trajectory interval, 2πr/n_t: the left Riemann sum's first-order error, see
#: :data:`FIRST_ORDER_FRACTION`): the rate resolution itself is exact, and the shipped runs
#: stay within 1.002 of it; 1.25 leaves a quarter for the higher-order terms.
VELOCITY_ARC_FACTOR = 1.25
#: The performance study holds the arm at home: its tip may drift by at most this (m).
HOME_DRIFT_M = 1e-6


def task(scenario, built: TrussarmBuilt, result, metrics) -> str:
    """Whether the study's controller did its job.

    ``tracking``: every path point reachable, every actuator within its stroke and the
    error the layer answers for within its bound: coarse positioning knows only the model
    and solves it at the control points, so the model's tip must pass through every
    control point (its logged sample nearest the control time within half the path one
    log period spans, plus :data:`CONTROL_POINT_LAG_MM` for the servos; between the points
    the path is the actuators' ramps and the built arm's imperfections, outcomes the
    comparisons judge); fine positioning measures the real tip, so its largest error must be within
    :data:`TASK_FACTOR` times the thesis's 0.2 mm (section 6.2). ``velocity``: the tip within
    :data:`VELOCITY_ARC_FACTOR` arcs of one trajectory interval of the circle (the error
    the held velocity makes by itself). ``performance``: the tip held at home (within
    :data:`HOME_DRIFT_M`)."""
    failures = []
    if built.study == "tracking":
        if metrics["unreachable_point"]:
            failures.append(f"control point {metrics['unreachable_point']} unreachable")
        if not metrics["within_limits"]:
            failures.append(f"an actuator extends {metrics['max_actuator_extension_mm']:.4g} mm"
                            f", beyond its ±{STROKE_MM:g} mm stroke")
        if built.fine:
            bound = TASK_FACTOR * THESIS_FINE_ERROR_MM
            if not metrics["max_tracking_error_mm"] <= bound:
                failures.append(f"largest tracking error {metrics['max_tracking_error_mm']:.3g}"
                                f" mm > {bound:g} mm ({TASK_FACTOR:g} × the thesis's "
                                f"{THESIS_FINE_ERROR_MM:g} mm with fine positioning)")
        else:
            c = scenario.controller
            bound = 1e3 * c.path.speed * scenario.simulation.log_period / 2 \
                + CONTROL_POINT_LAG_MM
            miss = metrics["max_model_error_at_control_points_mm"]
            if not miss <= bound:
                failures.append(f"the model's tip misses a control point by {miss:.3g} mm "
                                f"(> {bound:.3g} mm)")
    elif built.study == "velocity":
        v = scenario.controller.velocity
        arc = 2 * np.pi * v.radius / v.points
        bound = VELOCITY_ARC_FACTOR * arc
        if not metrics["max_position_error_m"] <= bound:
            failures.append(f"largest tip error {1e3 * metrics['max_position_error_m']:.3g} mm"
                            f" > {1e3 * bound:.3g} mm ({VELOCITY_ARC_FACTOR:g} × the "
                            f"{1e3 * arc:.3g} mm arc of one of the {v.points} intervals)")
    else:
        tip = result["tip"].data
        drift = float(np.max(np.linalg.norm(tip - tip[0], axis=1)))
        if not drift <= HOME_DRIFT_M:
            failures.append(f"the tip drifts {drift:.3g} m from home (> {HOME_DRIFT_M:g} m)")
    return verdict(failures)


#: Thesis figures the performance study is compared with (Lee 2000, chapter 3 and 5).
THESIS_HOME_STACK_M = 1.9345
THESIS_STACK_PLUS_6CM_M = 1.675
THESIS_STACK_MINUS_6CM_M = 2.109
THESIS_CONTROLLABLE = 0.69
THESIS_REACH_HIERARCHY = 0.92
STACK_TOLERANCE_M = 0.002


def stack_height(extension: float, modules: int = 4, module_geometry=geometry.TRUSSARM_II):
    """Height of ``modules`` straight modules with every actuator at ``extension`` (m):
    the module forward kinematics of equal lengths (l per module, stacked)."""
    lengths = np.full(3, module_geometry.actuator_base + extension)
    q, ok = geometry.module_from_actuators(lengths, module_geometry)
    return float(modules * q[2]) if ok else float("nan")


def compare_optimisers(modules: int, module_geometry, goals: int, seed: int = 0,
                       max_iterations: int = 200) -> dict:
    """Configuration optimisation by Broyden's method (the thesis's) against
    ``scipy.optimize`` (SLSQP) on the same problem: ``goals`` tip positions of random
    configurations (every actuator uniform within its stroke; fixed ``seed``), so each is
    reachable; ``max_iterations`` caps each Broyden run (scipy gets 5× as many). Returns
    the largest cost and configuration differences, both methods' statuses and mean times
    per solve (s)."""
    rng = np.random.default_rng(seed)
    task = chain.Task(modules=modules, tool=(0.0, 0.0, 0.0))
    cost = redundancy.QuadraticCost.home(modules, module_geometry)
    stroke = module_geometry.stroke
    out = {"goals": 0, "max_cost_difference": 0.0, "max_q_difference": 0.0,
           "broyden_ok": 0, "scipy_ok": 0, "broyden_s": 0.0, "scipy_s": 0.0}
    for _ in range(goals):
        lengths = module_geometry.actuator_base + rng.uniform(-stroke, stroke, (modules, 3))
        q, ok = geometry.module_from_actuators(lengths, module_geometry)
        if not np.all(ok):
            continue
        goal, _ = chain.forward_kinematics(q.reshape(-1), tool=(0.0, 0.0, 0.0))
        b = redundancy.solve_configuration(goal, task, cost, method="broyden",
                                           max_iterations=max_iterations)
        c = redundancy.solve_configuration(goal, task, cost, method="scipy",
                                           max_iterations=max_iterations)
        out["goals"] += 1
        out["broyden_ok"] += b.status == "ok"
        out["scipy_ok"] += c.status == "ok"
        out["broyden_s"] += b.seconds
        out["scipy_s"] += c.seconds
        if b.status == c.status == "ok":
            out["max_cost_difference"] = max(out["max_cost_difference"], abs(b.cost - c.cost))
            out["max_q_difference"] = max(out["max_q_difference"],
                                          float(np.max(np.abs(b.q - c.q))))
    for key in ("broyden_s", "scipy_s"):
        out[key] /= max(out["goals"], 1)
    return out


def performance_analysis(config: Trussarm, built: TrussarmBuilt) -> dict:
    """The performance measures of the arm of ``built`` (module docstring), computed once
    and kept on ``built`` (the metrics and the figures both read them)."""
    if built.analysis is not None:
        return built.analysis
    n, g = built.modules, built.geometry
    start = time.perf_counter()
    full = measures.extension_workspace(n, (0.0, 0.0, 0.0), g)
    workspace_s = time.perf_counter() - start
    section = measures.extension_workspace(n, (0.0, 0.0, 0.0), g, 3, "xz")
    w = config.performance.workspace
    reach = measures.section_reach(
        config.performance.section_samples, n, g, search_levels=w.search_levels,
        branching=w.branching, options=w.solver_options(), goals=w.goals,
        sampling=w.sampling, grid_step=w.grid_step, seed=w.seed, limit=w.limit,
        start=w.start, last_levels=w.last_levels, sweep_levels=w.sweep_levels, bins=w.bins,
        with_extension=w.with_extension)
    accurate_model = measures.sweep_workspace(
        n, (0.0, 0.0, 0.0), measures.limited_geometry(g, w.limit), w.accurate_last_levels,
        w.sweep_levels, w.bins, with_extension=True)
    accurate = measures.SectionReach(
        reach.indices, reach.controllable,
        measures.reach_hierarchy_workspace(reach.goals.points, accurate_model, w.search_levels,
                                           w.accurate_branching),
        reach.goals, reach.limit)
    named = measures.postures(g) if n == 4 else ()
    posture_dex = [measures.dexterity(p.q, tool=config.tool, geometry=g) for p in named]
    samples = config.performance.dexterity_samples
    curve = measures.curve_trajectory(samples, n, g)
    line = measures.line_trajectory(samples, n, g)
    pen = chain.Task(modules=n, tool=chain.PEN_TOOL)
    cost = redundancy.QuadraticCost.home(n, g)
    limits = actuator_speed_limits(n, limit_counts_per_second=config.performance.amplifier_limit)
    speeds = {axis: measures.tip_speed(cost.home, np.eye(3)["xyz".index(axis)], pen, cost, g,
                                       speed_limits=limits)
              for axis in "xz"}
    comparison = compare_optimisers(n, g, config.performance.optimisation_goals,
                                    max_iterations=config.performance.optimisation_iterations)
    built.analysis = dict(full=full, workspace_s=workspace_s, section=section, reach=reach,
                          accurate=accurate,
                          optimisers=comparison,
                          postures=named, posture_dexterity=posture_dex,
                          curve=(curve[0], measures.dexterity(curve[1], geometry=g)),
                          line=(line[0], measures.dexterity(line[1], geometry=g)),
                          speeds=speeds)
    return built.analysis


def performance_metrics(config: Trussarm, built: TrussarmBuilt) -> dict:
    """Geometry checks (stack heights), workspace size and time, the controllable and
    reach-hierarchy fractions of the xz-section with their standard errors, dexterity at
    the four postures and the actuator-limited tip speeds (pen tool, at home)."""
    a = performance_analysis(config, built)
    n, g = built.modules, built.geometry
    reach = a["reach"]
    out = {
        "home_stack_m": stack_height(0.0, n, g),
        "stack_plus_6cm_m": stack_height(0.06, n, g),
        "stack_minus_6cm_m": stack_height(-0.06, n, g),
        "workspace_configurations": int(len(a["full"].points)),
        "workspace_seconds": float(a["workspace_s"]),
        "max_reach_m": float(np.max(np.linalg.norm(a["full"].points, axis=1))),
        "section_points": int(len(a["section"].points)),
        "section_samples": int(reach.indices.size),
        "controllable_fraction": float(reach.controllable.fraction),
        "controllable_standard_error": float(reach.controllable.standard_error),
        "reach_hierarchy_fraction": float(reach.hierarchy.fraction),
        "reach_hierarchy_standard_error": float(reach.hierarchy.standard_error),
        "reach_difference": float(reach.difference),
        "reach_difference_error": float(reach.difference_error),
        "reach_hierarchy_accurate_fraction": float(a["accurate"].hierarchy.fraction),
        "reach_accurate_difference": float(a["accurate"].difference),
        "reach_accurate_difference_error": float(a["accurate"].difference_error),
        **dict(zip(("reach_exact_model_gain", "reach_exact_model_gain_error"),
                   map(float, measures.paired_difference(reach.hierarchy,
                                                         a["accurate"].hierarchy)))),
        "section_candidates": int(len(reach.goals.candidates)),
        "actuator_limit_m": float(reach.limit),
        "optimisation": a["optimisers"],
        "tip_speed_x_cm_s": 100 * float(a["speeds"]["x"].speed),
        "tip_speed_z_cm_s": 100 * float(a["speeds"]["z"].speed),
    }
    for posture, d in zip(a["postures"], a["posture_dexterity"]):
        out[f"dexterity_{posture.name.replace(' ', '_')}"] = {
            "manipulability": float(d.manipulability), "condition": float(d.condition),
            "sigma_min": float(d.sigma_min), "joint_range": float(d.joint_range)}
    return out


# --------------------------------------------------------------------------- figures


#: Units of the metrics whose name carries none (:func:`diagrams.experiments.metric_unit`).
#: The chain's configuration ``q = [θ, φ, l]`` per module mixes angles (rad) and lengths
#: (m), so the tip's position Jacobian has columns in m/rad and m/m (1): its
#: manipulability and singular values mix the two; the cost ``Z`` of the optimisation is
#: normalised by each variable's working range (dimensionless).
_MIXED_J = "mixed (J columns in m/rad and 1)"
METRIC_UNITS = {
    "workspace_configurations": "count",
    "workspace_seconds": "s",
    "section_points": "count",
    "section_samples": "count",
    "controllable_standard_error": "1",
    "reach_hierarchy_standard_error": "1",
    "reach_difference": "1",
    "reach_difference_error": "1",
    "reach_accurate_difference": "1",
    "reach_accurate_difference_error": "1",
    "reach_exact_model_gain": "1",
    "reach_exact_model_gain_error": "1",
    "section_candidates": "count",
    "optimisation": "per field",
    "optimisation.goals": "count",
    "optimisation.broyden_ok": "count",
    "optimisation.scipy_ok": "count",
    "optimisation.max_cost_difference": "1",
    "optimisation.max_q_difference": "rad or m",
    "trajectory_points": "count",
    "velocity_tracking_error_norm": "m",
    "within_limits": "true/false",
    "unreachable_point": "index (0: none)",
    "max_tracking_error_other_arms_mm": "per field",
    "max_tracking_error_other_arms_mm.arms": "count",
}
for _k in range(1, 5):
    METRIC_UNITS.update({f"dexterity_posture_{_k}": "per measure",
                         f"dexterity_posture_{_k}.manipulability": _MIXED_J,
                         f"dexterity_posture_{_k}.sigma_min": _MIXED_J,
                         f"dexterity_posture_{_k}.condition": "1",
                         f"dexterity_posture_{_k}.joint_range": "1"})

#: The captions of :func:`figures` and :func:`summary_figures`.
FIGURE_CAPTIONS = {
    "tracking": ("The tip's path in the xz-plane against the desired path (black dotted) "
                 "and the tip of the controller's model (orange dashed), and the tip's "
                 "distance to the desired point from the start of the path."),
    "velocity_tracking": ("Resolved-rate control of the tip along the desired circle (black) "
                          "with n_t trajectory points (dotted: the tip), and the tip's "
                          "distance to the desired point against time."),
    "workspace": ("The xz-section of the reachable workspace (grey dots), and the sampled "
                  "goals of the section: reached by the plain inverse kinematics "
                  "(controllable, blue circles), only by the reach hierarchy (orange "
                  "squares), or by neither (crosses)."),
    "dexterity": ("Dexterity measures of the position Jacobian along the curve (every module "
                  "bent by κ) and the line (every actuator extended by κ), and at the four "
                  "postures with the tip at (0, 0, 1.85) m: manipulability η and σ_min mix "
                  "m/rad and 1 (the configuration holds angles and lengths); the condition "
                  "number and the joint-range availability are dimensionless."),
    "velocity_error_vs_points": ("RMS tip error of resolved-rate control against the number "
                                 "of trajectory points n_t (thesis Fig. 5.42); the dotted "
                                 "line is ∝ 1/n_t through the first point."),
    "runs_trussarm_velocity": ("One panel per velocity-tracking run (n_t trajectory "
                               "points), sharing the log axis: the RMS, largest and final "
                               "tip errors."),
}

#: The experiments whose runs the report draws as one figure of small multiples.
SMALL_MULTIPLES = {"trussarm_velocity": "runs_trussarm_velocity"}


def figures(scenario, built: TrussarmBuilt, result) -> dict:
    if built.study == "tracking":
        return {"tracking": _tracking_figure(scenario, built, result)}
    if built.study == "velocity":
        return {"velocity_tracking": _velocity_figure(scenario, built, result)}
    return measures_figures(scenario, built)


def _tracking_figure(scenario, built, result):
    desired, tip = result["desired"], result["tip"]
    fig, axes = plots.figure(1, 2, width=9.6, height=3.8)
    ax = axes[0, 0]
    ax.plot(1e2 * desired.data[:, 0], 1e2 * desired.data[:, 2], "k:", label="desired")
    ax.plot(1e2 * tip.data[:, 0], 1e2 * tip.data[:, 2],
            label="fine positioning" if built.fine else "coarse only")
    ax.plot(1e2 * result["model_tip"].data[:, 0], 1e2 * result["model_tip"].data[:, 2],
            "--", lw=0.8, label="model's tip")
    ax.set(xlabel="x (cm)", ylabel="z (cm)", title=f"{scenario.name}: xz-plane", aspect="equal")
    ax.legend(fontsize=7)
    on = desired.t >= built.path_start - 1e-9
    err = 1e3 * np.linalg.norm(tip.data - desired.data, axis=1)
    axes[0, 1].plot(desired.t[on], err[on])
    axes[0, 1].set(xlabel="time $t$ (s)", ylabel=r"$\|v - \hat v\|$ (mm)",
                   title="tracking error")
    return fig


def _velocity_figure(scenario, built, result):
    desired, tip = result["desired"], result["tip"]
    fig, axes = plots.figure(1, 2, width=9.6, height=3.8)
    ax = axes[0, 0]
    ax.plot(desired.data[:, 0], desired.data[:, 2], "k-", lw=0.8, label="desired")
    ax.plot(tip.data[:, 0], tip.data[:, 2], ":", label="resolved-rate control")
    ax.set(xlabel="x (m)", ylabel="z (m)", aspect="equal",
           title=f"{scenario.name}: $n_t$ = {built.trajectory_points}")
    plots.legend_beside(fig, ax, fontsize=7)
    axes[0, 1].plot(desired.t, 1e3 * np.linalg.norm(tip.data - desired.data, axis=1))
    axes[0, 1].set(xlabel="time $t$ (s)", ylabel="position error (mm)",
                   title="tip's distance to the desired point")
    return fig


def measures_figures(scenario, built: TrussarmBuilt) -> dict:
    """The xz-section of the reachable workspace with the goals the plain inverse
    kinematics (controllable) and the reach hierarchy reached, and dexterity along the
    curve and line trajectories and at the four postures."""
    a = performance_analysis(scenario.controller, built)
    fig, axes = plots.figure(1, 1, width=5.2, height=5.2, layout="constrained")
    ax = axes[0, 0]
    pts = a["section"].points
    ax.plot(pts[:, 0], pts[:, 2], ".", ms=1.0, color="0.7", label="reachable (9ⁿ section)")
    reach = a["reach"]
    goals = reach.controllable.points
    both = reach.controllable.success & reach.hierarchy.success
    only_h = reach.hierarchy.success & ~reach.controllable.success
    neither = ~reach.hierarchy.success & ~reach.controllable.success
    ax.plot(goals[both, 0], goals[both, 2], "o", ms=3, label="controllable (and hierarchy)")
    ax.plot(goals[only_h, 0], goals[only_h, 2], "s", ms=3, label="reach hierarchy only")
    if np.any(neither):
        ax.plot(goals[neither, 0], goals[neither, 2], "x", ms=4, label="neither")
    ax.set(xlabel="x (m)", ylabel="z (m)", aspect="equal",
           title=f"workspace xz-section: controllable {100 * reach.controllable.fraction:.0f} %,"
                 f" hierarchy {100 * reach.hierarchy.fraction:.0f} %")
    fig.legend(fontsize=7, loc="outside lower center", ncols=2)  # below: not over the goals
    dex, axes = plots.figure(1, 3, width=10.5, height=3.4, layout="constrained")
    for ax, (label, (kappa, d)) in zip(axes[0, :2], (("curve", a["curve"]),
                                                     ("line", a["line"]))):
        ax.plot(1e3 * kappa, d.manipulability, label=r"$\eta$")
        ax.plot(1e3 * kappa, d.condition, label="condition")
        ax.plot(1e3 * kappa, d.sigma_min, label=r"$\sigma_{min}$")
        ax.set(xlabel="actuator setting κ (mm)", title=f"dexterity along the {label}",
               ylabel="η, σ_min (mixed); condition (1)")
        ax.legend(fontsize=7)
    if a["postures"]:
        names = [p.name for p in a["postures"]]
        x = np.arange(len(names))
        for i, (key, label) in enumerate((("manipulability", r"$\eta$"),
                                          ("condition", "condition"),
                                          ("joint_range", "joint range"))):
            values = [float(getattr(d, key)) for d in a["posture_dexterity"]]
            axes[0, 2].bar(x + 0.27 * (i - 1), values, width=0.27, label=label)
        axes[0, 2].set_xticks(x, names, fontsize=7)
        top = max(float(d.manipulability) for d in a["posture_dexterity"])
        axes[0, 2].set(title="four postures", ylim=(0, 1.4 * top),
                       xlabel="posture (tip at (0, 0, 1.85) m)",
                       ylabel="η (mixed); condition, joint range (1)")
        axes[0, 2].legend(fontsize=7)
    return {"workspace": fig, "dexterity": dex}


def summary_figures(runs) -> dict:
    """Figures across runs (the report's section shows them): the velocity-tracking error
    against the number of trajectory points (thesis Figure 5.42), when two or more of those
    runs are present, and their small multiples (:data:`SMALL_MULTIPLES`)."""
    found = [(n, runs.metrics("trussarm_velocity", f"nt{n}")) for n in VELOCITY_POINTS]
    found = [(n, m) for n, m in found if m]
    out = {}
    if found:
        out[SMALL_MULTIPLES["trussarm_velocity"]] = _velocity_panels(found)
    if len(found) < 2:
        return out
    n_t = np.array([n for n, _ in found], float)
    error = np.array([m["velocity_tracking_error_norm"] for _, m in found])
    fig, axes = plots.figure(1, 1, width=5.0, height=3.4)
    ax = axes[0, 0]
    ax.loglog(n_t, 1e3 * error, "o-", label="resolved-rate control")
    ax.loglog(n_t, 1e3 * error[0] * n_t[0] / n_t, "k:", lw=0.8, label=r"$\propto 1/n_t$")
    ax.set(xlabel="trajectory points $n_t$ (count)", ylabel="RMS tip error (mm)",
           title="velocity tracking: error against $n_t$ (thesis Fig. 5.42)")
    ax.legend(fontsize=7)
    out["velocity_error_vs_points"] = fig
    return out


def _velocity_panels(found):
    """Small multiples of the velocity-tracking runs ``found`` (``[(n_t, metrics)]``): one
    panel per run (at most three per row, shared axes), its RMS, largest and final tip
    errors (mm, log scale)."""
    ncols = min(3, len(found))
    nrows = -(-len(found) // ncols)
    fig, axes = plots.figure(nrows, ncols, width=3.2 * ncols, height=2.5 * nrows + 0.5,
                             layout="constrained", sharex=True, sharey=True)
    keys = (("velocity_tracking_error_norm", "RMS"), ("max_position_error_m", "largest"),
            ("final_position_error_m", "final"))
    x = np.arange(len(keys))
    for ax, (n, m) in zip(axes.flat, found):
        values = [1e3 * m[k] if m.get(k) is not None else np.nan for k, _ in keys]
        ax.bar(x, np.maximum(values, 1e-6), color=["C0", "C1", "C2"])  # a missing one: none
        ax.set(yscale="log", title=f"nt{n} ($n_t$ = {n})")
        ax.set_xticks(x, [label for _, label in keys])
    for ax in axes[:, 0]:
        ax.set_ylabel("tip error (mm)")
    for ax in axes[-1]:
        ax.set_xlabel("tip error statistic (mm)")
    plots.drop_empty(axes, len(found))
    fig.suptitle("trussarm_velocity: one panel per run")
    return fig


# ---------------------------------------------------------------------------- claims

#: Lee 2000, section 6.2 (text under Figures 6.3-6.4): the maximum tracking error "is
#: 1.3 mm for coarse control only. When fine control is applied additionally, tracking
#: error is reduced to 0.2 mm".
THESIS_COARSE_ERROR_MM = 1.3
THESIS_FINE_ERROR_MM = 0.2
#: The thesis's fine-positioning improvement, 1.3 mm / 0.2 mm = 6.5×.
FINE_RATIO = THESIS_COARSE_ERROR_MM / THESIS_FINE_ERROR_MM
#: The task of a fine-positioning run (:func:`task`): its largest error within this factor
#: of the thesis's 0.2 mm.
TASK_FACTOR = 2.0
#: The task of a coarse-positioning run allows the servos this lag (mm) at a control point
#: beyond the log's resolution: they follow the ramps with their rate as feed-forward and
#: settle in a few 1/K = 0.02 s; a tenth of a millimetre is an order below the errors the
#: comparisons judge between the points.
CONTROL_POINT_LAG_MM = 0.1
#: Actuator stroke (mm): ±0.0762 m about the base length (thesis chapter 3, the exterior
#: penalty's limit g_j = |k_j| − 0.0762).
STROKE_MM = 76.2
VELOCITY_POINTS = (20, 50, 100, 150, 200, 1000)
#: Velocity tracking (section 5.6): the tip integrates the velocity held between the n_t
#: points, a left Riemann sum, so its error is first order in the step 2π/n_t (for the
#: circle of radius r the RMS error is ≈ √2 π r / n_t): between consecutive runs the error
#: falls by n_t' / n_t. A pair is judged on (error ratio) / (n_t ratio) ≥ this: 0.8 keeps
#: the decrease certain for the closest pair (150 → 200: 0.8 × 4/3 > 1) and leaves 20 % for
#: the higher-order terms (the step is at most 0.31 rad).
FIRST_ORDER_FRACTION = 0.8
#: Section 5.4.2 and Table 5.4: the actuator-limited tip speed "is 20 cm/s in horizontal
#: motion, and 5 cm/s in vertical motion".
THESIS_TIP_SPEED_X_CM_S = 20.0
THESIS_TIP_SPEED_Z_CM_S = 5.0
_LEE = "Lee 2000"


def _tracking_claim(shape: str) -> Claim:
    err = lambda alias: (lambda m: m[alias]["max_tracking_error_mm"])  # noqa: E731
    return Claim(
        key=f"{SOURCE.key}.{shape}.fine_cuts_error", section=SOURCE.key,
        source=f"{_LEE}, section 6.2, {shape} path (Figures 6.3-6.4)",
        statement=("fine positioning from a Cartesian sensor cuts the maximum tracking error "
                   "of coarse positioning at least as much as the thesis's 1.3 mm → 0.2 mm, "
                   "with every actuator within its stroke"),
        runs={"coarse": (f"trussarm_{shape}", "coarse"), "fine": (f"trussarm_{shape}", "fine")},
        conditions=(
            Condition(Quantity("max error coarse / fine", "",
                               lambda m: err("coarse")(m) / max(err("fine")(m), 1e-300)),
                      ">=", FINE_RATIO,
                      document(f"{_LEE}, section 6.2: 1.3 mm coarse, 0.2 mm fine: "
                               f"{FINE_RATIO:g}× (FINE_RATIO)")),
            Condition(Quantity("max error with fine positioning", "mm", err("fine")), "<=",
                      THESIS_FINE_ERROR_MM,
                      document(f"{_LEE}, section 6.2: 0.2 mm with fine control")),
            Condition(Quantity("largest actuator extension, fine", "mm",
                               lambda m: m["fine"]["max_actuator_extension_mm"]),
                      "<=", STROKE_MM, physical("the actuator stroke ±76.2 mm (thesis "
                                                "chapter 3)")),
            Condition(Quantity("largest actuator extension, coarse", "mm",
                               lambda m: m["coarse"]["max_actuator_extension_mm"]),
                      "<=", STROKE_MM, physical("the actuator stroke ±76.2 mm (thesis "
                                                "chapter 3)"))),
        detail=lambda m: (f"RMS error {m['coarse']['rms_tracking_error_mm']:.3g} mm coarse, "
                          f"{m['fine']['rms_tracking_error_mm']:.3g} mm fine; of the coarse "
                          f"error, the model's own tip misses by up to "
                          f"{m['coarse']['max_model_tracking_error_mm']:.3g} mm and the built "
                          f"arm's imperfections move the tip by up to "
                          f"{m['coarse']['max_arm_error_mm']:.3g} mm"),
        falsifiers=(
            Falsifier("the fine layer and its sensor removed from the fine run",
                      {"fine": ("controller.fine.enabled=false",)}),
            Falsifier("the fine layer's step cut to 1 % (fine.gain = 0.01)",
                      {"fine": ("controller.fine.gain=0.01",)})))


def _pair_ratio(a: int, b: int):
    """(error at n_t = a / error at n_t = b) / (b / a): 1 for an error ∝ 1/n_t. The n_t of a
    run is its variant's (nt<a>), the number the claim is about."""
    return lambda m: (m[f"nt{a}"]["velocity_tracking_error_norm"]
                      / max(m[f"nt{b}"]["velocity_tracking_error_norm"], 1e-300)) / (b / a)


_VELOCITY_CLAIM = Claim(
    key=f"{SOURCE.key}.velocity.error_falls_with_nt", section=SOURCE.key,
    source=f"{_LEE}, section 5.6, Figures 5.40-5.42",
    statement=("under resolved-motion-rate control the tip error falls as the number of "
               "trajectory points n_t grows (\"relatively small step in trajectory would "
               "lead to higher accuracy\"), at the first-order rate ∝ 1/n_t"),
    runs={f"nt{n}": ("trussarm_velocity", f"nt{n}") for n in VELOCITY_POINTS},
    conditions=tuple(
        Condition(Quantity(f"(error n_t={a} / n_t={b}) / ({b}/{a})", "", _pair_ratio(a, b)),
                  ">=", FIRST_ORDER_FRACTION,
                  physical("held velocity = left Riemann sum: error ∝ 1/n_t; 0.8 of the "
                           "first-order fall keeps every pair decreasing "
                           "(FIRST_ORDER_FRACTION)"))
        for a, b in zip(VELOCITY_POINTS[:-1], VELOCITY_POINTS[1:])),
    detail=lambda m: ", ".join(
        f"n_t={n}: {1e3 * m[f'nt{n}']['velocity_tracking_error_norm']:.3g} mm"
        for n in VELOCITY_POINTS),
    falsifiers=(
        Falsifier("no refinement: the n_t = 50 run driven by 20 points",
                  {"nt50": ("controller.velocity.points=20",)}),
        Falsifier("no refinement: the n_t = 1000 run driven by 200 points",
                  {"nt1000": ("controller.velocity.points=200",)})))


_STACKS = (("home", "home_stack_m", THESIS_HOME_STACK_M),
           ("+6 cm", "stack_plus_6cm_m", THESIS_STACK_PLUS_6CM_M),
           ("−6 cm", "stack_minus_6cm_m", THESIS_STACK_MINUS_6CM_M))
_ONE_MODULE = ("controller.modules=1", "controller.performance.section_samples=9")
#: Falsifiers of the claims that do not read the section study run a 12-goal section only
#: (the full 120-goal study takes about 2 minutes; the quantity they perturb is unaffected).
_SMALL_SECTION = "controller.performance.section_samples=12"
_PERFORMANCE = {"perf": ("trussarm_performance", "")}


def _tip(axis):
    return lambda m: m["perf"][f"tip_speed_{axis}_cm_s"]


_TIP_TOLERANCE = physical(
    "a factor 2: the thesis's speeds are path figures (a 20 cm horizontal line from "
    "(0, 0, 0) with actuator 3 at 36,432 of 37,440 counts/s; the 43.4 cm vertical stroke "
    "at 1.4 cm/s), ours the instantaneous actuator-limited speed at home")

_PERFORMANCE_CLAIMS = (
    Claim(
        key=f"{SOURCE.key}.performance.stack_heights", section=SOURCE.key,
        source=f"{_LEE}, chapter 3, petal-angle module kinematics; section 5.4.2",
        statement=("four modules stack to 1.9345 m at home, 1.675 m with every actuator at "
                   "+6 cm and 2.109 m at −6 cm"),
        runs=_PERFORMANCE,
        conditions=tuple(
            Condition(Quantity(f"|stack {name} − thesis {thesis} m|", "mm",
                               lambda m, key=key, thesis=thesis:
                               1e3 * abs(m["perf"][key] - thesis)),
                      "<=", 1e3 * STACK_TOLERANCE_M,
                      physical("2 mm: the thesis gives the stacks to the millimetre (1.675, "
                               "2.109 m) and its module constants to 0.1 mm; four modules "
                               "and that rounding allow ≈ 1 mm, twice that is the "
                               "tolerance (STACK_TOLERANCE_M)"))
            for name, key, thesis in _STACKS),
        falsifiers=(Falsifier("one module instead of the Trussarm II's four",
                              {"perf": _ONE_MODULE}),)),
    Claim(
        key=f"{SOURCE.key}.performance.reach_hierarchy", section=SOURCE.key,
        source=f"{_LEE}, sections 5.1.4-5.1.5, xz-section (Figs. 5.17, 5.19)",
        statement=("the reach-hierarchy algorithm as the thesis ran it (one pass, on its "
                   "approximate workspace model) reaches more of the reachable section than "
                   "the plain inverse kinematics within the actuator limits (thesis ≈ 92 % "
                   "vs 69 %: \"23 percent increase\")"),
        runs=_PERFORMANCE,
        conditions=(Condition(
            Quantity("(hierarchy − controllable fraction) / its standard error", "",
                     lambda m: m["perf"]["reach_difference"]
                     / max(m["perf"]["reach_difference_error"], 1e-300)),
            ">", 2.0,
            noise("two standard errors of the paired difference on the sampled goals "
                  "(≈ 95 % one-sided confidence that the hierarchy reaches more)")),),
        detail=lambda m: (f"{100 * m['perf']['reach_hierarchy_fraction']:.0f} % (the "
                          f"thesis's single pass on its approximate model) vs "
                          f"{100 * m['perf']['controllable_fraction']:.0f} % of "
                          f"{m['perf']['section_samples']} goals (thesis "
                          f"{100 * THESIS_REACH_HIERARCHY:.0f} % vs "
                          f"{100 * THESIS_CONTROLLABLE:.0f} %)"),
        falsifiers=(Falsifier("one module: no sub-chain for the hierarchy to adjust, the same "
                              "inverse kinematics as the plain one", {"perf": _ONE_MODULE}),)),
    Claim(
        key=f"{SOURCE.key}.performance.exact_model_reaches_the_rest", section=SOURCE.key,
        source=f"{_LEE}, section 5.1.5: \"The 8 percent ... may be reached if an exact "
               "model of workspace is available\"",
        statement=("with an accurate workspace model the reach hierarchy reaches goals its "
                   "approximate model misses, and more than the plain inverse kinematics"),
        runs=_PERFORMANCE,
        conditions=(
            Condition(
                Quantity("(accurate − approximate-model hierarchy fraction) / its standard "
                         "error", "", lambda m: m["perf"]["reach_exact_model_gain"]
                         / max(m["perf"]["reach_exact_model_gain_error"], 1e-300)),
                ">", 2.0,
                noise("two standard errors of the paired difference on the same goals")),
            Condition(
                Quantity("(accurate-model hierarchy − controllable fraction) / its standard "
                         "error", "", lambda m: m["perf"]["reach_accurate_difference"]
                         / max(m["perf"]["reach_accurate_difference_error"], 1e-300)),
                ">", 2.0,
                noise("two standard errors of the paired difference on the same goals"))),
        detail=lambda m: (f"{100 * m['perf']['reach_hierarchy_accurate_fraction']:.0f} % "
                          f"(accurate model) vs "
                          f"{100 * m['perf']['reach_hierarchy_fraction']:.0f} % (approximate) "
                          f"and {100 * m['perf']['controllable_fraction']:.0f} % (plain) of "
                          f"{m['perf']['section_samples']} goals"),
        falsifiers=(Falsifier("one module: no sub-chain to adjust, so both models solve the "
                              "one module exactly and the plain inverse kinematics does the "
                              "same", {"perf": _ONE_MODULE}),)),
    Claim(
        key=f"{SOURCE.key}.performance.broyden_optimum", section=SOURCE.key,
        source=f"{_LEE}, section 3.2, configuration optimisation",
        statement=("Broyden's method on the normality conditions finds the optimum "
                   "configuration (checked against scipy.optimize SLSQP on the same problem)"),
        runs=_PERFORMANCE,
        conditions=(
            Condition(Quantity("goals Broyden failed", "",
                               lambda m: m["perf"]["optimisation"]["goals"]
                               - m["perf"]["optimisation"]["broyden_ok"], discrete=True),
                      "==", 0, physical("every goal is reachable (drawn from configurations "
                                        "within the strokes)")),
            Condition(Quantity("goals SLSQP failed", "",
                               lambda m: m["perf"]["optimisation"]["goals"]
                               - m["perf"]["optimisation"]["scipy_ok"], discrete=True),
                      "==", 0, physical("every goal is reachable")),
            Condition(Quantity("largest cost difference Broyden − SLSQP", "",
                               lambda m: m["perf"]["optimisation"]["max_cost_difference"]),
                      "<", 1e-6,
                      noise("the solvers' tolerances: Broyden |F| ≤ 1e-10, SLSQP "
                            "stationarity ≤ 1e-6 (redundancy.solve_configuration)"),
                      atol=1e-12)),
        detail=lambda m: (f"{m['perf']['optimisation']['goals']} goals; "
                          f"{1e3 * m['perf']['optimisation']['broyden_s']:.3g} ms vs "
                          f"{1e3 * m['perf']['optimisation']['scipy_s']:.3g} ms a solve"),
        falsifiers=(Falsifier("Broyden's iteration cut to one step",
                              {"perf": ("controller.performance.optimisation_iterations=1",
                                        _SMALL_SECTION)}),)),
    Claim(
        key=f"{SOURCE.key}.performance.tip_speed", section=SOURCE.key,
        source=f"{_LEE}, section 5.4.2 and Table 5.4, actuator-limited tip speed",
        statement=("the tip moves about 20 cm/s horizontally and 5 cm/s vertically, several "
                   "times faster sideways than along the arm"),
        runs=_PERFORMANCE,
        conditions=(
            Condition(Quantity("tip speed along x / thesis 20 cm/s", "",
                               lambda m: _tip("x")(m) / THESIS_TIP_SPEED_X_CM_S),
                      ">=", 0.5, _TIP_TOLERANCE),
            Condition(Quantity("tip speed along x / thesis 20 cm/s", "",
                               lambda m: _tip("x")(m) / THESIS_TIP_SPEED_X_CM_S),
                      "<=", 2.0, _TIP_TOLERANCE),
            Condition(Quantity("tip speed along z / thesis 5 cm/s", "",
                               lambda m: _tip("z")(m) / THESIS_TIP_SPEED_Z_CM_S),
                      ">=", 0.5, _TIP_TOLERANCE),
            Condition(Quantity("tip speed along z / thesis 5 cm/s", "",
                               lambda m: _tip("z")(m) / THESIS_TIP_SPEED_Z_CM_S),
                      "<=", 2.0, _TIP_TOLERANCE),
            Condition(Quantity("(x / z tip speed) / thesis 20/5", "",
                               lambda m: _tip("x")(m) / max(_tip("z")(m), 1e-300)
                               / (THESIS_TIP_SPEED_X_CM_S / THESIS_TIP_SPEED_Z_CM_S)),
                      ">=", 0.5,
                      document(f"{_LEE}, section 5.4.2: 20 vs 5 cm/s, 4×; at least half "
                               "of it (2×) is \"several times faster\""))),
        detail=lambda m: f"{_tip('x')(m):.3g} cm/s along x, {_tip('z')(m):.3g} cm/s along z",
        falsifiers=(Falsifier("the amplifiers' limit cut tenfold (3,744 counts/s)",
                              {"perf": ("controller.performance.amplifier_limit=3744",
                                        _SMALL_SECTION)}),)),
)

#: The four dexterity measures of thesis 5.2 and which way is better: manipulability η and
#: σ_min larger, the condition number and the joint-range availability (Liégeois: the
#: "naturalness" of a posture) smaller.
POSTURE_MEASURES = (("manipulability", "η", max), ("sigma_min", "σ_min", max),
                    ("condition", "condition number", min),
                    ("joint_range", "joint-range availability", min))
#: The posture the thesis names (section 5.2.2: "the second posture is the most natural
#: posture with highest dexterity").
THESIS_BEST_POSTURE = 2


def _posture(m, number: int, measure: str) -> float:
    return m["perf"][f"dexterity_posture_{number}"][measure]


def posture_rank(m, number: int, measure: str) -> int:
    """Rank of posture ``number`` among the four by ``measure`` (:data:`POSTURE_MEASURES`):
    1 + the number of postures strictly better (ties share a rank)."""
    better = dict((key, best) for key, _, best in POSTURE_MEASURES)[measure]
    own = _posture(m, number, measure)
    others = [_posture(m, k, measure) for k in range(1, 5) if k != number]
    if better is max:
        return 1 + sum(o > own for o in others)
    return 1 + sum(o < own for o in others)


def _versus_best(measure: str, best):
    """Posture 2's measure over the best of the other three (≥ 1 for max-is-better,
    ≤ 1 for min-is-better when posture 2 is the best or tied)."""
    def value(m):
        others = [_posture(m, k, measure) for k in range(1, 5) if k != THESIS_BEST_POSTURE]
        return _posture(m, THESIS_BEST_POSTURE, measure) / best(others)
    return value


_POSTURE_CLAIM = Claim(
    key=f"{SOURCE.key}.performance.posture_2_most_dexterous", section=SOURCE.key,
    source=f"{_LEE}, section 5.2.2, Figures 5.22-5.26 (the four postures with the tip at "
           "(0, 0, 1.85) m)",
    statement=("of the four postures that put the tip at (0, 0, 1.85) m, the second is the "
               "most natural (lowest joint-range availability) with the highest dexterity "
               "(largest η and σ_min, smallest condition number)"),
    runs=_PERFORMANCE,
    conditions=tuple(
        Condition(Quantity(f"{label} of posture 2 / {'largest' if best is max else 'smallest'}"
                           " of postures 1, 3, 4", "", _versus_best(key, best)),
                  ">=" if best is max else "<=", 1.0,
                  document(f"{_LEE}, section 5.2.2: posture 2 \"most natural with highest "
                           "dexterity\" (ties with its mirror image, posture 1, count as "
                           "highest)"))
        for key, label, best in POSTURE_MEASURES),
    detail=lambda m: "; ".join(
        f"{label}: " + ", ".join(f"{k}: {_posture(m, k, key):.4g}" for k in range(1, 5))
        for key, label, _ in POSTURE_MEASURES),
    falsifiers=(Falsifier("the postures measured with the thesis's pen as the tool "
                          "(t = (−0.15, 0.28, 0) m), which breaks the mirror symmetry of "
                          "postures 1 and 2", {"perf": ("controller.tool=[-0.15,0.28,0.0]",
                                                        _SMALL_SECTION)}),))

#: The claims of Lee 2000 (:mod:`diagrams.claims`), found by ``experiment``/``variant``:
#: ``trussarm_square``/``trussarm_circle`` (``coarse``, ``fine``), ``trussarm_velocity``
#: (``nt20`` … ``nt1000``) and ``trussarm_performance``. The tracking runs' arm carries
#: imperfections read from the precision of the thesis's stated dimensions
#: (:mod:`systems.trussarm.imperfections`), not sized to its 1.3 mm; the claims compare
#: against the thesis's numbers, so no tuning range is declared.
CLAIMS = (_tracking_claim("square"), _tracking_claim("circle"), _VELOCITY_CLAIM) \
    + _PERFORMANCE_CLAIMS + (_POSTURE_CLAIM,)


#: Agreement asked of a workspace fraction the thesis gives as "approximately" a whole
#: percentage read off its figures (69 %, 92 %): within 10 % of it, ours (a factor of 1.5
#: would call 87 % and 69 % the same).
FRACTION_FACTOR = 1.1
#: The side of the thesis's tracking square (cm) its percentages are of ("a 2 mm
#: discrepancy in x" on the 10 cm square is its 2 %).
SQUARE_SIDE_MM = 100.0

def _percent_row(experiment: str, arm: str, thesis: float, source: str, note: str):
    """The coarse square's largest error as a percentage of its 10 cm side against a
    tracking percentage of the thesis's experiments on the real arm (section 5.5.3)."""
    return Comparison(
        f"{SOURCE.key}.{experiment.removeprefix('trussarm_')}.tracking_percent", SOURCE.key,
        f"{_LEE}, section 5.5.3 ({source} (the real arm)",
        f"largest coarse tracking error over the 10 cm side, square, {arm}", "%", thesis,
        {"run": (experiment, "coarse")},
        lambda m: 100.0 * m["run"]["max_tracking_error_mm"] / SQUARE_SIDE_MM, note=note)


#: The thesis's numbers next to ours (:class:`diagrams.claims.Comparison`).
COMPARISONS = (
    Comparison(
        f"{SOURCE.key}.performance.controllable_fraction", SOURCE.key,
        f"{_LEE}, section 5.1.4 (Fig. 5.18): \"69 percent\"",
        "controllable share of the reachable xz-section (inverse kinematics within the "
        "actuator limits)", "1", THESIS_CONTROLLABLE, _PERFORMANCE,
        lambda m: m["perf"]["controllable_fraction"], factor=FRACTION_FACTOR,
        note=("Ours: the limited inverse kinematics (redundancy.solve_within_limits from "
              "the cost's home, its default tolerances and penalty budget, the full "
              "±0.0762 m stroke) on an even spread (farthest-point) of the 9^4 "
              "extension-method section points, the thesis's reachable xz-section "
              "(controller.performance.workspace sets every choice).  It fails almost "
              "only at the edge of that set, as the thesis says; the share therefore "
              "depends on how the section is weighted.  Measured over the plausible "
              "readings: 73-89 % for 30-240 spread goals (by area; fewer goals, more of "
              "them at the edge), about 98 % for a uniform random subsample (per point), "
              "91-99 % on a grid over the swept interior (which the swept boundary "
              "over-encloses); a 0.06/0.05/0.04 m limit (the experiments' safety margin) "
              "gives about 90/77/51 % of random goals but lowers the hierarchy alike; "
              "cutting the penalty budget to 15/10 stages 63/35 % of 60 spread goals; "
              "starting each solve from the previous goal's solution 93 % of a 0.1 m "
              "grid in raster order (345 goals; 98 % from home) and 48-57 % of 60-120 "
              "spread goals, whose order jumps across the section.  No reading tried "
              "gives 69 % without an arbitrary choice; the shipped one is the one the "
              "text best supports, not a fit.")),
    Comparison(
        f"{SOURCE.key}.performance.reach_hierarchy_fraction", SOURCE.key,
        f"{_LEE}, section 5.1.5 (Fig. 5.19): \"approximately 92 percent\"",
        "share of the reachable xz-section the reach-hierarchy algorithm reaches", "1",
        THESIS_REACH_HIERARCHY, _PERFORMANCE,
        lambda m: m["perf"]["reach_hierarchy_fraction"], factor=FRACTION_FACTOR,
        note=("Ours: the thesis's single pass (one setting per module, branching 1) on its "
              "approximate sweep model (3 extension settings of the last module, no "
              "extension points added), which it blames for its missing 8 %; same goals "
              "as the row above.  It reaches 89-95 % of 30-240 spread goals (91 % at the "
              "shipped 120), 100 % of a uniform random subsample, 63-80 % of a grid over "
              "the swept interior (part of it unreachable) and 43-86 % with a 0.06 m "
              "limit; the accurate model (31 settings, extension points, 4 branches; "
              "metric reach_hierarchy_accurate_fraction, read by the exact-model "
              "claim) reaches every spread goal, the thesis's expectation for an exact "
              "model.")),
    Comparison(
        f"{SOURCE.key}.square.coarse_error", SOURCE.key,
        f"{_LEE}, section 6.2: \"1.3 mm for coarse control only\" (its simulation, with a "
        "linear error model fitted to earlier experiments)",
        "largest tracking error, coarse positioning, square, the built arm", "mm",
        THESIS_COARSE_ERROR_MM, {"run": ("trussarm_square", "coarse")},
        lambda m: m["run"]["max_tracking_error_mm"],
        note=("Ours: the two-module arm with the imperfections read from the precision of "
              "the thesis's dimensions (module constants ±0.05 mm, actuator zeros ±0.5 mm, "
              "encoder counts; systems.trussarm.imperfections), one draw (seed 0), not "
              "sized to this number. The actuator zeros dominate (the dimensions alone "
              "give about a tenth of it). The thesis's fitted model is not in its text, so "
              "its size cannot be checked.")),
    Comparison(
        f"{SOURCE.key}.square.coarse_error_other_arms", SOURCE.key,
        f"{_LEE}, section 6.2: \"1.3 mm for coarse control only\"",
        f"median over {OTHER_ARMS} further built arms (the next seeds, same tolerances) of "
        "the largest coarse tracking error, square", "mm", THESIS_COARSE_ERROR_MM,
        {"run": ("trussarm_square", "coarse")},
        lambda m: m["run"]["max_tracking_error_other_arms_mm"]["median"],
        note=("The row above is one arm; this is the population its tolerances describe "
              "(the run's metric max_tracking_error_other_arms_mm gives min and max too), so "
              "the verdict does not rest on one draw.")),
    Comparison(
        f"{SOURCE.key}.square.model_coarse_error", SOURCE.key,
        f"{_LEE}, section 6.2: \"1.3 mm for coarse control only\"",
        "largest error of the model's own tip, coarse positioning, square (the actuators "
        "ramped between the control points; no imperfection)", "mm", THESIS_COARSE_ERROR_MM,
        {"run": ("trussarm_square", "coarse")},
        lambda m: m["run"]["max_model_tracking_error_mm"],
        note=("The same run's model tip: ramping the actuator lengths linearly between the "
              "8 control points bends the tip's path off the square's sides by itself. "
              "That the thesis's number is close to it suggests its simulation's error was "
              "mostly this, with a small fitted error on top; a suggestion, since the "
              "thesis does not split its 1.3 mm.")),
    *(Comparison(
        f"{SOURCE.key}.{shape}.fine_error", SOURCE.key,
        f"{_LEE}, section 6.2: \"reduced to 0.2 mm\"",
        f"largest tracking error, fine positioning, {shape}", "mm", THESIS_FINE_ERROR_MM,
        {"run": (f"trussarm_{shape}", "fine")},
        lambda m: m["run"]["max_tracking_error_mm"], relation="<=",
        note=("An upper bound in our reading (\"reduced to\"); the fine layer iterates the "
              "sensor correction every 0.1 s while the path moves 1.25 mm, so ours is set "
              "by the correction period, not by the arm's imperfections (the same with "
              "and without them).")) for shape in ("square", "circle")),
    _percent_row("trussarm_square", "two modules", 2.0,
                 "Fig. 5.34): \"a 2 mm discrepancy in x\", the tracking error of 2 % with "
                 "modules 3 and 4 only",
                 "The thesis's percentages are of experiments on the arm (2 % with two "
                 "modules, 2.7 % with all four, up to 11 % on the horizontal xy-plane, its "
                 "pen as the tool); ours is the simulated coarse layer on the built arm with "
                 "the tip as the tool. The real arm also had the backlash and structural "
                 "load the thesis names but does not quantify, which ours leaves out."),
    _percent_row("trussarm_square_four_modules", "four modules (their encoder counts)", 2.7,
                 "Fig. 5.36): \"the tracking error increased from 2% to 2.7%\" with all "
                 "four modules",
                 "The same tolerances on all four modules: the longer chain turns each "
                 "actuator's zero error into a larger tip error, and ramping the actuators "
                 "between control points bends the model's own tip off the vertical sides "
                 "by several mm (the optimal configurations of neighbouring points differ "
                 "more with four modules). With the two-module row this tests the "
                 "tolerance reading twice; see max_tracking_error_other_arms_mm for other "
                 "arms."),
    *(Comparison(
        f"{SOURCE.key}.performance.posture_2_rank_{key}", SOURCE.key,
        f"{_LEE}, section 5.2.2 (Fig. 5.26, lost): posture 2 \"the most natural posture with "
        "highest dexterity\"",
        f"rank of posture 2 among the four by {label} (1 = best; ties share a rank)", "rank",
        1.0, _PERFORMANCE, lambda m, key=key: posture_rank(m, THESIS_BEST_POSTURE, key),
        note=("Ours: the four postures of measures.postures (the thesis's descriptions read "
              "as S-bends for 1 and 2, straight for 3 and 4; its figures are lost) with the "
              "tip as the tool. Postures 1 and 2 are mirror images in the discrete model, so "
              "they tie on every measure; the straight postures are better conditioned and "
              "posture 3, with the smallest actuator changes, the most natural."))
      for key, label in (("manipulability", "η"),
                         ("joint_range", "joint-range availability"))),
)
