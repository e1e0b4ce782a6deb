"""Scenarios: one experiment as a typed dataclass that is also its YAML schema.

A scenario names the robot (a known name or any URDF/SDFormat path, and the end-effector
frame), the controller and its parameters (a YAML-tagged choice among the registered
experiment families' configs, e.g. ``!JointPd``: :mod:`diagrams.experiments`), the
initial state, the command and the duration, and, for the report, the ``experiment`` it
belongs to and its ``variant`` (runs of one experiment are shown side by side, and a
family's claims find their runs by these two names). Shipped scenarios live in
``diagrams/scenarios/*.yaml``; a user's own YAML file loads the same way
(:func:`load_scenario`). Loading uses Drake's ``pydrake.common.yaml.yaml_load_typed``;
any problem (unknown key, wrong type, bad value) raises :class:`ScenarioError` with a
one-line message naming the field.
"""


import dataclasses as dc
import difflib
import functools
import math
import re
import typing
from importlib import resources
from pathlib import Path
from typing import Dict, List, Optional, Tuple, Union

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlant

from diagrams import experiments
from diagrams.errors import ScenarioError, excerpt, fields_of
from diagrams.files import check_name
from diagrams.robots import DISCRETE_APPROXIMATIONS, ROBOTS, RobotSource
from diagrams.simulation import INTEGRATORS, leaf_systems
from systems.common.validation import ParameterError


#: What ``robot.joint_limits`` may say about joint positions (initial or commanded) outside
#: the model's limits: refuse the scenario, or run it with a warning.
JOINT_LIMIT_POLICIES = ("error", "warn")


@dc.dataclass
class RobotConfig:
    """Robot: ``name`` (a known robot) or ``file`` (URDF/SDFormat path, relative to the
    YAML file), the ``end_effector`` frame (default: the named robot's), the frame welded
    to the world for a floating base, extra ``package://`` folders (relative to the YAML
    file), reflected rotor inertia (``null`` = the robot's default), the gravity vector
    (m/s²) and ``joint_limits``: ``error`` (default) refuses initial or commanded joint
    positions outside the model's limits, ``warn`` runs them with a warning.
    ``allow_outside_paths: true`` lets the model name files outside its folder, its
    packages and the mesh cache (:class:`diagrams.robots.RobotSource`: any file the user
    can read may then end up in a shared report).
    A file inside an installed package: ``file: package://example-robot-data/robots/...``,
    or ``package: example-robot-data`` with ``file`` the path in its folder (a package of
    the loader's package map: the project's, ``example-robot-data``, ``packages``;
    :attr:`diagrams.robots.RobotSource.package`); the loaded scenario holds the file's
    resolved path (``package`` then empty)."""

    name: str = ""
    file: str = ""
    package: str = ""
    end_effector: str = ""
    weld_frame: str = ""
    packages: Dict[str, str] = dc.field(default_factory=dict)
    reflected_inertia: Optional[bool] = None
    gravity: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, -9.81])
    joint_limits: str = "error"
    allow_outside_paths: bool = False
    #: name of the scenario, named by the model's warnings; set by the loader, never
    #: from the file (not compared: two scenarios on one robot have equal robot configs)
    scenario: str = dc.field(default="", compare=False, metadata={"internal": True})

    def source(self) -> RobotSource:
        return RobotSource(name=self.name, file=self.file, weld_frame=self.weld_frame,
                           packages=dict(self.packages),
                           reflected_inertia=self.reflected_inertia,
                           allow_outside_paths=self.allow_outside_paths,
                           package=self.package, scenario=self.scenario)


@dc.dataclass
class InitialState:
    """Initial joint positions ``q`` and velocities ``v`` (``unit`` applies to revolute
    joints: ``deg`` or ``rad``); empty ``q`` means a named ``configuration`` or zeros.
    ``convention``: the name of one of the robot's other joint conventions (e.g. a
    paper's, :class:`diagrams.robots.JointConvention`) in which ``q`` and ``v`` are given;
    empty = the model's own angles."""

    q: List[float] = dc.field(default_factory=list)
    v: List[float] = dc.field(default_factory=list)
    configuration: str = ""
    unit: str = "deg"
    convention: str = ""


@dc.dataclass
class Command:
    """The command: a joint target ``q`` (``unit`` as in :class:`InitialState`) or a named
    ``configuration``, and/or a task-space target ``position`` (m) with an optional
    orientation ``rpy`` (roll-pitch-yaw, degrees; empty = identity) of the end-effector frame."""

    q: List[float] = dc.field(default_factory=list)
    configuration: str = ""
    position: List[float] = dc.field(default_factory=list)
    rpy: List[float] = dc.field(default_factory=list)
    unit: str = "deg"


@dc.dataclass
class Budget:
    """The size a run may have, checked before it starts (raise these for a longer run).

    ``max_duration_s``: simulated seconds. ``max_steps``: simulator steps; a run needs at
    least ``duration / period`` of them for the smallest period in it (``max_step``,
    ``log_period``, every periodic block: controller samples, refresh rates, delays), and
    a run that takes more anyway (a stiff integration) stops there with a ``budget:``
    status. ``max_wall_s``: wall-clock seconds of the simulation, checked at every step: the
    run stops with a ``budget: wall clock`` status as soon as, from 10 s of wall time on,
    its pace so far would make it take longer (:func:`diagrams.simulation.wall_clock_budget`):
    a run stuck at t ≈ 0 stops after 10 s. The default, 300 s, is 25 times the slowest
    shipped simulation (about 12 s: ``puma_ik_near_wrist``, ``xarm7_drrac_pose`` on a
    shared 2-core machine). The family's measures after the simulation are not counted
    (the Trussarm's performance study spends about 45 s there, held by its counts' caps)."""

    max_duration_s: float = 120.0
    max_steps: float = 1e6
    max_wall_s: float = 300.0


@dc.dataclass
class SimulationConfig:
    """Integrator (Drake scheme name), its accuracy and maximum step (s), the logging
    period (s, 0 = every step), the state bound that stops a diverging run, the run's
    :class:`Budget` and the simulated plant's kind.

    ``plant_time_step``: 0 (the default) simulates the robot as a continuous
    ``MultibodyPlant``, integrated by ``integrator``; a step > 0 (s) makes it a discrete
    plant that Drake's solver ``plant_approximation`` (``tamsi``, default, or ``sap``,
    ``similar``, ``lagged``: :data:`diagrams.robots.DISCRETE_APPROXIMATIONS`) advances
    every ``plant_time_step``, with the joints' viscous damping taken implicitly (a stiff
    damping no longer limits the step) and the joint position limits kept. The discrete
    plant steps before the blocks sampled at the same instant update, so a controller of
    period T samples the arm at ``kT + plant_time_step``, one plant step after it would on
    the continuous plant (:func:`diagrams.robots.add_robot_plant`). With every block
    sampled, the diagram has no
    continuous state and ``integrator``, ``accuracy`` and ``max_step`` do nothing. Only
    families whose module sets ``DISCRETE_PLANT = True`` build one (joint PD, resolved
    acceleration); the analysis of :mod:`diagrams.analysis` refuses a discrete plant."""

    integrator: str = "runge_kutta3"
    accuracy: float = 1e-6
    max_step: float = 0.01
    log_period: float = 0.003
    state_bound: float = 1e6
    budget: Budget = dc.field(default_factory=Budget)
    plant_time_step: float = 0.0
    plant_approximation: str = "tamsi"


@dc.dataclass
class Scenario:
    """One experiment run.

    ``controller`` is the config of one registered family (its YAML tag picks it; default:
    the first family's defaults). ``experiment`` and ``variant`` are free names: runs with
    the same ``experiment`` are variants of one experiment (e.g. ``wu_lin_ex1`` with
    variants ``darac`` and ``drrac``), shown side by side in the report and found by the
    family's claims. The document a scenario reproduces is its family's ``SOURCE``.
    """

    name: str = ""
    description: str = ""
    experiment: str = ""
    variant: str = ""
    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    controller: object = None
    initial: InitialState = dc.field(default_factory=InitialState)
    command: Command = dc.field(default_factory=Command)
    duration: float = 1.0
    simulation: SimulationConfig = dc.field(default_factory=SimulationConfig)
    #: ``false``: the scenario shows, on purpose, a controller that cannot do its job (a
    #: target out of reach, a sampling that makes the loop unstable); a task not achieved
    #: is then reported as ``missed as intended: …`` and does not set exit status 3
    task_expected: bool = True
    #: ``false``: the scenario shows, on purpose, a loop that is unstable (a model beyond
    #: its controller's design, e.g. motor inductance with a delay): a run that leaves its
    #: state bound or turns non-finite keeps that status, its task reads ``unstable as
    #: intended: …`` and it does not set exit status 1; a run that stays bounded is a task
    #: ``not achieved`` (the instability the file promises did not happen)
    stable_expected: bool = True
    #: folder the scenario was loaded from (relative robot files resolve against it); set
    #: by the loader, never from the file
    base_dir: str = dc.field(default="", metadata={"internal": True})

    def __post_init__(self):
        if self.controller is None:
            self.controller = experiments.controller_configs()[0]()

    @property
    def source(self) -> str:
        """Section key of the document this scenario reproduces (its family's)."""
        return experiments.family(self).SOURCE.key


def _listing(names, limit: int = 240) -> str:
    """``names`` joined by commas, cut after ``limit`` characters (``… and N more``)."""
    out = []
    for i, name in enumerate(names):
        if len(", ".join(out + [name])) > limit:
            return ", ".join(out) + f", … and {len(names) - i} more"
        out.append(name)
    return ", ".join(out)


def excerpt_path(where: str, limit: int = 100) -> str:
    """A field path shortened to ``limit`` characters (a key of a user's file can be long)."""
    return where if len(where) <= limit else where[:limit - 1] + "…"


def scenario_schema() -> type:
    """The YAML schema: :class:`Scenario` with ``controller`` typed as the union of the
    registered families' configs (rebuilt when a family is registered)."""
    return _schema(experiments.controller_configs())


@functools.lru_cache(maxsize=8)
def _schema(configs: tuple) -> type:
    configs = tuple(_loadable(c) for c in configs)
    controller = Union[configs] if len(configs) > 1 else configs[0]
    return dc.make_dataclass(
        "Scenario", [("controller", controller, dc.field(default_factory=configs[0]))],
        bases=(Scenario,))


#: The mutable twin Drake's YAML reader fills for each frozen record → the record.
_RECORDS: Dict[type, type] = {}


@functools.lru_cache(maxsize=None)
def _loadable(config: type) -> type:
    """What ``yaml_load_typed`` fills for the controller config ``config``: the config
    itself, or, for a frozen dataclass (a block's parameter record, which checks its
    fields once, on construction, and cannot be filled field by field), a mutable twin
    with the same name (the YAML tag), fields, types and defaults, turned into the record
    by :func:`_records` once read. A field whose type is a frozen record (or an
    ``Optional`` or ``List`` of one) gets the twin of that record, recursively."""
    if not (dc.is_dataclass(config) and config.__dataclass_params__.frozen):
        return config
    hints = typing.get_type_hints(config)
    fields = []
    for f in dc.fields(config):
        factory = f.default_factory
        if isinstance(factory, type):  # a nested record's default: its twin's
            factory = _loadable(factory)
        default = ({"default_factory": factory}
                   if factory is not dc.MISSING else {"default": f.default})
        fields.append((f.name, _loadable_type(hints[f.name]),
                       dc.field(metadata=f.metadata, **default)))
    twin = dc.make_dataclass(config.__name__, fields)
    twin.__doc__ = config.__doc__
    _RECORDS[twin] = config
    return twin


def _loadable_type(hint):
    """``hint`` with a frozen record in it (itself, ``Optional[...]``, ``List[...]``)
    replaced by its twin (:func:`_loadable`)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Union:
        return Union[tuple(_loadable_type(a) for a in args)]
    if origin in (list, List):
        return List[_loadable_type(args[0])]
    return _loadable(hint) if isinstance(hint, type) else hint


def _records(value):
    """``value`` with every twin of :func:`_loadable` made into its record (whose
    ``__post_init__`` checks it), nested ones first; a nested record's
    :class:`~systems.common.validation.ParameterError` names its field under the field
    that holds it (``reference.payload_step.mass_kg``)."""
    if isinstance(value, list):
        return [_nested(f"[{i}]", item) for i, item in enumerate(value)]
    record = _RECORDS.get(type(value))
    if record is None:
        return value
    return record(**{f.name: _nested(f.name, getattr(value, f.name))
                     for f in dc.fields(value)})


def _nested(name: str, value):
    try:
        return _records(value)
    except ParameterError as exc:
        joint = "" if exc.parameter.startswith("[") else "."
        raise ParameterError(f"{name}{joint}{exc.parameter}", exc.detail) from None


def scenarios_dir() -> Path:
    """Folder of the shipped scenarios."""
    return Path(str(resources.files("diagrams.scenarios")))


def shipped_scenarios(folder: Optional[Path] = None) -> Dict[str, Path]:
    """Shipped scenario names → YAML paths (sorted by name)."""
    folder = Path(folder) if folder else scenarios_dir()
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def _locate(data, schema, path: str, tagged: bool = False) -> Optional[tuple]:
    """Walk raw YAML ``data`` against dataclass ``schema``; the first problem as
    ``(field path, detail)`` (``(field path, detail, True)`` when the key itself is wrong:
    an unknown field), or ``None``."""
    if dc.is_dataclass(schema):
        if not isinstance(data, dict):
            return (path or "scenario", f"expected a mapping, got {type(data).__name__}")
        if "_tag" in data and not tagged:
            return (path or "scenario", f"takes no tag, got {excerpt(data['_tag'])}")
        hints = typing.get_type_hints(schema)
        names = {f.name for f in dc.fields(schema) if not f.metadata.get("internal")}
        for key, value in data.items():
            if key == "_tag":
                continue
            where = f"{path}.{key}" if path else str(key)
            if key not in names:
                near = difflib.get_close_matches(str(key), sorted(names), n=1)
                return (excerpt_path(where), "unknown field"
                        + (f" (did you mean {near[0]!r}?)" if near else "")
                        + f"; expected one of: {_listing(sorted(names))}", True)
            found = _locate(value, hints[key], where)
            if found:
                return found
        return None
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin is Union:
        if data is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        if len(options) == 1:
            return _locate(data, options[0], path)
        tag = data.get("_tag", "") if isinstance(data, dict) else ""
        chosen = [o for o in options if "!" + getattr(o, "__name__", "") == tag]
        if not chosen and dc.is_dataclass(options[0]):
            names = ", ".join("!" + o.__name__ for o in options)
            if tag:
                return (path, f"unknown tag {tag!r}; expected one of {names}")
            chosen = [options[0]]  # untagged: the first option is the default
        return _locate(data, chosen[0], path, tagged=True) if chosen else None
    if origin in (list, List):
        if not isinstance(data, list):
            return (path, f"expected a list, got {excerpt(data)}")
        if len(data) > MAX_ITEMS:
            return (path, f"expected at most {MAX_ITEMS} values, got {len(data)}")
        for i, item in enumerate(data):
            found = _locate(item, args[0], f"{path}[{i}]")
            if found:
                return found
        return None
    if origin in (dict, Dict):
        if not isinstance(data, dict):
            return (path, f"expected a mapping, got {excerpt(data)}")
        if len(data) > MAX_ITEMS:
            return (path, f"expected at most {MAX_ITEMS} entries, got {len(data)}")
        for key, value in data.items():
            if not isinstance(key, str):
                return (path, f"expected names as keys, got {excerpt(key)}")
            found = _locate(value, args[1], f"{path}[{key!r}]")
            if found:
                return found
        return None
    if schema is float:
        if isinstance(data, int) and not isinstance(data, bool) and abs(data) > MAX_MAGNITUDE:
            return (path, f"expected a number of sensible size (|x| <= {MAX_MAGNITUDE:g}), "
                          f"got {excerpt(data)}")
        try:
            if isinstance(data, bool):
                raise TypeError
            value = float(data)
        except (TypeError, ValueError, OverflowError):
            return (path, f"expected a number, got {excerpt(data)}")
        if not math.isfinite(value):
            return (path, f"expected a finite number, got {excerpt(data)}")
        if abs(value) > MAX_MAGNITUDE:
            return (path, f"expected a number of sensible size (|x| <= {MAX_MAGNITUDE:g}), "
                          f"got {excerpt(data)}")
    elif schema is int:
        if isinstance(data, bool) or not isinstance(data, int):
            return (path, f"expected an integer, got {excerpt(data)}")
        if abs(data) > 2 ** 62:
            return (path, f"expected an integer of sensible size, got {excerpt(data)}")
    elif schema is bool:
        if not isinstance(data, bool):
            return (path, f"expected true or false, got {excerpt(data)}")
    elif schema is str:
        if not isinstance(data, str):
            return (path, f"expected a string, got {excerpt(data)}")
    return None


#: Limits of one scenario file, checked before Drake parses it: size in bytes, nodes after
#: alias expansion (an alias bomb), nesting depth (a value quoted in a message is cut to
#: :data:`diagrams.errors.EXCERPT_CHARS`).
MAX_BYTES = 1_000_000
MAX_NODES = 100_000
MAX_DEPTH = 50
#: Limits of every value, checked against the schema: the magnitude of a number (a larger
#: one is no physical quantity and overflows the arithmetic), the length of a list or map.
MAX_MAGNITUDE = 1e15
MAX_ITEMS = 1000
#: PyYAML's reader for the structural checks: libyaml's when PyYAML has it (25 times faster).
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


#: Where a field is written in a file: ``(line, column)``, both counted from 1.
Position = Tuple[int, int]


def _position(mark) -> Position:
    return (mark.line + 1, mark.column + 1)


def _at(error: ScenarioError, position: Optional[Position]) -> ScenarioError:
    """``error`` with where it is in the file (``error.line``, ``error.column``; ``None``
    when not known): :func:`parse_scenario` adds the file's name to its message."""
    error.line, error.column = position if position else (None, None)
    return error


def _syntax_error(exc: "yaml.MarkedYAMLError") -> ScenarioError:
    """The one-line :class:`ScenarioError` of PyYAML's ``exc``, at its problem's mark; the
    construct the problem is in (an unclosed bracket) is named with its own line and
    column."""
    problem = " ".join(str(getattr(exc, "problem", "") or "").split()) or \
        (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    context, where = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    mark = getattr(exc, "problem_mark", None) or where
    if context:
        context = " ".join(str(context).split())
        problem += (f" ({context} at line {where.line + 1}, column {where.column + 1})"
                    if where is not None and where is not mark else f" ({context})")
    return _at(ScenarioError("scenario", f"malformed YAML: {problem[:200]}"),
               _position(mark) if mark is not None else None)


def _check_structure(text: str, loader=_LOADER) -> Dict[str, Tuple[Position, Position]]:
    """Refuse what the typed reading would silently accept or choke on: files too large,
    too deep or expanding to too many nodes through aliases, duplicate keys, keys that are
    not strings, and keys starting with ``_`` (Drake's reader drops those). A file libyaml
    rejects is read again by PyYAML's own reader, whose messages (and depth limit) are
    the ones given. Each error carries where it is (:func:`_at`).

    Returns where every field is written: its path (``robot.name``, ``initial.q[2]``; a
    map entry also as ``robot.packages['a']``) → ``(position of its key, position of its
    value)`` (a list item's key position is its value's)."""
    if len(text.encode("utf-8", errors="replace")) > MAX_BYTES:
        raise ScenarioError("scenario", f"the file is larger than {MAX_BYTES} bytes")
    try:
        depth = 0  # the event stream first: PyYAML's composer recurses once per level
        for event in yaml.parse(text, Loader=loader):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise ScenarioError("scenario", f"nested deeper than {MAX_DEPTH} levels")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        root = yaml.compose(text, Loader=loader)
    except yaml.YAMLError as exc:
        if loader is not yaml.SafeLoader:
            return _check_structure(text, yaml.SafeLoader)
        raise _syntax_error(exc) from None
    if root is None:
        raise ScenarioError("scenario", "the file is empty; expected a mapping of fields "
                                        "(name, robot, controller, ...)")
    positions: Dict[str, Tuple[Position, Position]] = {}
    count = 0
    stack = [(root, "", 0)]
    while stack:
        node, path, depth = stack.pop()
        count += 1
        if count > MAX_NODES:  # limits of the whole file: where they are hit is a detail
            raise ScenarioError("scenario", f"expands to more than {MAX_NODES} values "
                                            f"(aliases?) at {excerpt(path)}")
        if depth > MAX_DEPTH:
            raise _at(ScenarioError("scenario", f"nested deeper than {MAX_DEPTH} levels at "
                                                f"{excerpt(path)}"),
                      _position(node.start_mark))
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key, value in node.value:
                if not isinstance(key, yaml.ScalarNode) or key.tag != "tag:yaml.org,2002:str":
                    raise _at(ScenarioError(path or "scenario", "keys must be field names, "
                                                                f"got {excerpt(key.value)}"),
                              _position(key.start_mark))
                where = f"{path}.{key.value}" if path else key.value
                if key.value in seen:
                    raise _at(ScenarioError(where, "duplicate key"), _position(key.start_mark))
                if key.value.startswith("_"):
                    raise _at(ScenarioError(where, "unknown field (names starting with '_' "
                                                   "are not fields)"),
                              _position(key.start_mark))
                seen.add(key.value)
                at = (_position(key.start_mark), _position(value.start_mark))
                positions.setdefault(where, at)
                if path:
                    positions.setdefault(f"{path}[{key.value!r}]", at)
                stack.append((value, where, depth + 1))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                positions.setdefault(f"{path}[{i}]", (_position(item.start_mark),) * 2)
                stack.append((item, f"{path}[{i}]", depth + 1))
    return positions


def _parent(field: str) -> str:
    """The path holding ``field`` (``controller.gains[0]`` → ``controller.gains`` →
    ``controller``), ``""`` at the top."""
    match = re.match(r"^(.+?)(\.[^.\[\]]+|\[[^\]]*\])$", field)
    return match.group(1) if match else ""


def _where(positions, field: str, at_key: bool = False) -> Optional[Position]:
    """Where ``field`` is written (its key when ``at_key``, else its value); a field the
    file leaves out (a default) is placed at the nearest field holding it that is written;
    ``None`` for a whole-file problem."""
    exact = True
    while field:
        if field in positions:
            key, value = positions[field]
            return key if at_key or not exact else value
        field, exact = _parent(field), False
    return None


def parse_scenario(text: str, name: str = "", base_dir: str = "", path: str = "") -> Scenario:
    """Parse YAML ``text`` into a validated :class:`Scenario`.

    A :class:`ScenarioError` carries where the problem is written, when that is known:
    ``path`` (the file ``text`` was read from, as given; ``""`` for text), ``line`` and
    ``column`` (from 1; ``None`` when not known): a YAML syntax error at the parser's
    mark, an unknown field at its key, any other field at its value (a field left out,
    e.g. a default refused, at the nearest written field holding it). Its message stays
    ``<field>: <detail>``; :func:`written_at` gives ``<path>:<line>:<column>``, which the
    command line puts first.
    """
    positions: Dict[str, Tuple[Position, Position]] = {}
    try:
        positions = _check_structure(text)
        return _parse(text, name, base_dir, positions)
    except ScenarioError as exc:
        if getattr(exc, "line", None) is None:
            _at(exc, _where(positions, exc.field, getattr(exc, "at_key", False)))
        exc.path = path
        raise


def written_at(error: BaseException) -> str:
    """Where the :class:`ScenarioError` ``error`` of :func:`parse_scenario` is written:
    ``<path>:<line>:<column>`` (``line:<line>:<column>`` for text read from no file),
    ``""`` when not known (the whole file, a field the file does not hold, or any other
    error)."""
    line = getattr(error, "line", None)
    if line is None:
        return ""
    return f"{getattr(error, 'path', '') or 'line'}:{line}:{error.column}"


def _parse(text: str, name: str, base_dir: str, positions) -> Scenario:
    try:
        raw = yaml_load(data=text)
    except Exception as exc:  # malformed YAML
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ScenarioError("scenario", f"malformed YAML: {first[:200]}") from None
    if raw is None:
        raw = {}
    schema = scenario_schema()
    problem = _locate(raw, schema, "")
    if problem:
        error = ScenarioError(*problem[:2])
        error.at_key = len(problem) > 2 and problem[2]
        raise error
    try:
        scenario = yaml_load_typed(schema=schema, data=text)
    except (RuntimeError, ValueError, TypeError, OverflowError) as exc:
        raise ScenarioError("controller" if "controller" in str(exc) else "scenario",
                            _drake_message(str(exc))[:300]) from None
    with fields_of("controller"):  # a record's ParameterError names its controller field
        scenario.controller = _records(scenario.controller)
    if not scenario.name:
        scenario.name = name
    scenario.base_dir = base_dir
    scenario.robot.scenario = scenario.name
    validate(scenario)
    return scenario


def _drake_message(message: str) -> str:
    line = message.strip().splitlines()[0] if message.strip() else "invalid scenario"
    if "type tag" in line and "controller" in line:
        return ("unknown controller tag; expected one of "
                + ", ".join("!" + c.__name__ for c in experiments.controller_configs()))
    return line


def load_scenario(name_or_path: str) -> Scenario:
    """Load a shipped scenario by name, or a YAML file by path."""
    path = Path(name_or_path)
    shipped = shipped_scenarios()
    if name_or_path in shipped:
        path = shipped[name_or_path]
    elif not path.is_file():
        raise ScenarioError(
            "scenario", f"{excerpt(name_or_path)} is neither a shipped scenario nor a file "
            "(python -m diagrams list shows the shipped ones)"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("scenario", f"cannot read {excerpt(str(path))}: "
                                        f"{str(exc).splitlines()[0][:200]}") from None
    return parse_scenario(text, name=path.stem, base_dir=str(path.parent.resolve()),
                          path=str(path))


def _resolve(path: str, base_dir: str) -> Path:
    """``path`` (``~`` expanded), relative to the scenario's folder when it is relative."""
    resolved = Path(path).expanduser()
    if not resolved.is_absolute() and base_dir:
        resolved = Path(base_dir) / resolved
    return resolved


def _steps(duration: float, period: float) -> float:
    return duration / period if period > 0 else 0.0


def validate(s: Scenario) -> None:
    """Checks that need no robot model: names, signs, ranges, units, shapes of 3-vectors,
    the run's :class:`Budget` (the field types and the finiteness of every number are
    checked against the schema when the file is read)."""
    check_name(s.name, "name")
    for field in ("experiment", "variant"):
        if getattr(s, field):
            check_name(getattr(s, field), field)
    sim, budget = s.simulation, s.simulation.budget
    if not budget.max_duration_s > 0:
        raise ScenarioError("simulation.budget.max_duration_s", "expected a time > 0 s")
    if not budget.max_steps >= 1:
        raise ScenarioError("simulation.budget.max_steps", "expected a number of steps >= 1")
    if not budget.max_wall_s > 0:
        raise ScenarioError("simulation.budget.max_wall_s", "expected a time > 0 s")
    if not (np.isfinite(s.duration) and s.duration > 0):
        raise ScenarioError("duration", f"expected a time > 0 s, got {s.duration!r}")
    if s.duration > budget.max_duration_s:
        raise ScenarioError("duration", f"{s.duration:g} s is over the budget of "
                                        f"{budget.max_duration_s:g} s (raise "
                                        "simulation.budget.max_duration_s to run it)")
    if s.robot.package and not s.robot.file:
        raise ScenarioError("robot.package", "names the package robot.file is in; give "
                                             "robot.file (its path in the package)")
    if not experiments.uses_robot(s):
        if s.robot.name or s.robot.file:
            raise ScenarioError("robot", "this experiment family builds its own arm "
                                         f"({type(s.controller).__name__}); leave 'robot' out")
    elif bool(s.robot.name) == bool(s.robot.file):
        raise ScenarioError("robot", "give exactly one of 'name' or 'file'")
    if s.robot.name and s.robot.name not in ROBOTS:
        raise ScenarioError("robot.name",
                            f"unknown robot {excerpt(s.robot.name)}; known: {sorted(ROBOTS)}")
    in_package = bool(s.robot.package) or s.robot.file.startswith("package://")
    if s.robot.file and not in_package:
        path = _resolve(s.robot.file, s.base_dir)
        if not path.is_file():
            raise ScenarioError("robot.file", f"no such file {excerpt(str(path))}")
        s.robot.file = str(path.resolve())
    for package, folder in s.robot.packages.items():
        where = f"robot.packages[{package!r}]"
        if not package or "/" in package:
            raise ScenarioError(where, "expected a package name (no '/')")
        path = _resolve(folder, s.base_dir)
        if not path.is_dir():
            raise ScenarioError(where, f"no such folder {excerpt(str(path))}")
        s.robot.packages[package] = str(path.resolve())
    if s.robot.file and in_package:  # through the loader's package map (robot.packages too)
        s.robot.file = str(s.robot.source().resolve()[0])
        s.robot.package = ""
    if len(s.robot.gravity) != 3:
        raise ScenarioError("robot.gravity", "expected 3 values (m/s^2)")
    if max(abs(g) for g in s.robot.gravity) > 1000:
        raise ScenarioError("robot.gravity", f"expected |g| <= 1000 m/s^2, got {s.robot.gravity}")
    if s.robot.joint_limits not in JOINT_LIMIT_POLICIES:
        raise ScenarioError("robot.joint_limits", f"expected one of {list(JOINT_LIMIT_POLICIES)}"
                                                  f", got {excerpt(s.robot.joint_limits)}")
    for field, unit in (("initial.unit", s.initial.unit), ("command.unit", s.command.unit)):
        if unit not in ("deg", "rad"):
            raise ScenarioError(field, f"expected 'deg' or 'rad', got {excerpt(unit)}")
    if s.command.position and len(s.command.position) != 3:
        raise ScenarioError("command.position",
                            f"expected 3 values (m), got {len(s.command.position)}")
    if s.command.rpy and len(s.command.rpy) != 3:
        raise ScenarioError("command.rpy", "expected 3 angles (deg)")
    for field in ("max_step", "state_bound"):
        if not getattr(sim, field) > 0:
            raise ScenarioError(f"simulation.{field}", "expected a value > 0")
    if not 1e-14 <= sim.accuracy <= 1:
        raise ScenarioError("simulation.accuracy", f"expected a value in [1e-14, 1], got "
                                                   f"{sim.accuracy:g}")
    if sim.log_period < 0:
        raise ScenarioError("simulation.log_period", "expected a period >= 0 s")
    for field in ("max_step", "log_period"):
        steps = _steps(s.duration, getattr(sim, field))
        if steps > budget.max_steps:
            raise ScenarioError(f"simulation.{field}", over_budget(getattr(sim, field), steps,
                                                                   s.duration, budget))
    if sim.integrator not in INTEGRATORS:
        raise ScenarioError("simulation.integrator",
                            f"expected one of {list(INTEGRATORS)}, got {excerpt(sim.integrator)}")
    check_plant(s)
    with fields_of("controller"):  # a kernel's ParameterError names its controller field
        s.controller.validate()


def check_plant(s: Scenario) -> None:
    """``simulation.plant_time_step`` and ``simulation.plant_approximation``: a step of 0
    (continuous) or a step > 0 s shorter than the run, within the budget of steps, for a
    family that builds a discrete plant (``DISCRETE_PLANT``); a known discrete solver."""
    sim = s.simulation
    step = sim.plant_time_step
    if not step >= 0:
        raise ScenarioError("simulation.plant_time_step",
                            f"expected a step >= 0 s (0 = continuous plant), got {step:g}")
    if sim.plant_approximation not in DISCRETE_APPROXIMATIONS:
        raise ScenarioError("simulation.plant_approximation",
                            f"expected one of {list(DISCRETE_APPROXIMATIONS)}, got "
                            f"{excerpt(sim.plant_approximation)}")
    if step == 0:
        return
    if not step < s.duration:
        raise ScenarioError("simulation.plant_time_step",
                            f"expected a step shorter than the {s.duration:g} s run, got "
                            f"{step:g} s")
    if not experiments.discrete_plant(s):
        raise ScenarioError("simulation.plant_time_step",
                            f"the {type(s.controller).__name__} family simulates no discrete "
                            "plant (its module does not set DISCRETE_PLANT); leave "
                            "plant_time_step at 0 (continuous)")
    steps = _steps(s.duration, step)
    if steps > s.simulation.budget.max_steps:
        raise ScenarioError("simulation.plant_time_step",
                            over_budget(step, steps, s.duration, s.simulation.budget))


def over_budget(period: float, steps: float, duration: float, budget: Budget) -> str:
    """The detail of a period that makes a run longer than its budget of steps."""
    return (f"a period of {period:.3g} s makes {steps:.3g} steps in {duration:g} s, over the "
            f"budget of {budget.max_steps:.3g} (raise simulation.budget.max_steps to run it)")


def check_run_size(scenario: Scenario, diagram) -> None:
    """Refuse, before it starts, a run of ``diagram`` whose periodic blocks (controller
    samples, refresh rates, delays: Drake's periodic discrete updates of every block,
    whatever its family; a discrete plant's step) need more steps than
    ``simulation.budget.max_steps``.

    The :class:`ScenarioError` names the scenario field whose value is the smallest
    period (or its rate in Hz): ``simulation.plant_time_step`` for a discrete plant's
    step, else a controller field, else ``controller``.
    """
    periods = [a.period_sec() for a in (system.GetUniquePeriodicDiscreteUpdateAttribute()
                                         for system in leaf_systems(diagram))
               if a is not None and a.period_sec() > 0]
    # a discrete MultibodyPlant steps by an unrestricted update (its sampled output ports
    # are abstract state), which the attribute above does not report
    periods += [system.time_step() for system in leaf_systems(diagram)
                if isinstance(system, MultibodyPlant) and system.time_step() > 0]
    if not periods:
        return
    period = min(periods)
    steps = _steps(scenario.duration, period)
    budget = scenario.simulation.budget
    if steps > budget.max_steps:
        step = scenario.simulation.plant_time_step
        field = ("simulation.plant_time_step" if step > 0 and math.isclose(step, period,
                                                                         rel_tol=1e-9)
                 else _field_of_period(scenario.controller, period, "controller"))
        raise ScenarioError(field, over_budget(period, steps, scenario.duration, budget))


#: Controller fields that are times or rates (``period``, ``fine_period``,
#: ``refresh_rate_hz``, ``measurement_delay_s``, …): the candidates for a block's period.
_TIME_FIELD = re.compile(r"period|delay|rate|_s$|_hz$")


def slow_sampling(scenario: Scenario, diagram) -> Optional[str]:
    """Why a block of ``diagram`` samples too seldom for the run, else ``None``: a
    periodic update whose period is the value of a time field of the scenario's controller
    (or a rate's inverse: the controller's sample period, a refresh rate, a delay;
    :data:`_TIME_FIELD`) and is not shorter than the run, so that the block samples once
    (at t = 0) and holds that output to the end. Periods that no such field gives (a
    block's internal "never" period) are not the scenario's choice and are not judged."""
    worst = None
    for system in leaf_systems(diagram):
        attribute = system.GetUniquePeriodicDiscreteUpdateAttribute()
        if attribute is None or not attribute.period_sec() > 0:
            continue
        period = attribute.period_sec()
        if period < scenario.duration:
            continue
        field = next((where for where, x in _numbers(scenario.controller, "controller")
                      if _TIME_FIELD.search(where.rsplit(".", 1)[-1]) and x > 0
                      and (math.isclose(x, period, rel_tol=1e-9)
                           or math.isclose(1.0 / x, period, rel_tol=1e-9))), None)
        if field and (worst is None or period > worst[0]):
            worst = (period, field, system.get_name())
    if worst is None:
        return None
    period, field, name = worst
    return (f"{field}: block {name} samples every {period:.3g} s, not shorter than the "
            f"{scenario.duration:g} s run (it samples once and holds)")


def _numbers(value, path: str):
    """``(path, number)`` of every number in a config (dataclasses and lists)."""
    if dc.is_dataclass(value):
        for field in dc.fields(value):
            yield from _numbers(getattr(value, field.name), f"{path}.{field.name}")
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            yield from _numbers(item, f"{path}[{i}]")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield path, float(value)


def _field_of_period(config, period: float, path: str) -> str:
    """The path of the number in ``config`` that is ``period`` (s) or its rate (Hz), else
    ``path``."""
    for where, x in _numbers(config, path):
        if x > 0 and (math.isclose(x, period, rel_tol=1e-9)
                      or math.isclose(1.0 / x, period, rel_tol=1e-9)):
            return where
    return path


__all__ = ["Scenario", "RobotConfig", "InitialState", "Command", "SimulationConfig", "Budget",
           "ScenarioError", "check_plant", "check_run_size", "slow_sampling", "load_scenario",
           "parse_scenario",
           "written_at",
           "shipped_scenarios", "scenario_schema"]
