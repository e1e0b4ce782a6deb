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
import functools
import typing
from importlib import resources
from pathlib import Path
from typing import Dict, List, Optional, Tuple, Union

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load, yaml_load_typed

from diagrams import experiments
from diagrams.errors import ScenarioError
from diagrams.robots import ROBOTS, RobotSource
from diagrams.simulation import INTEGRATORS


@dc.dataclass
class RobotConfig:
    """Robot: ``name`` (a known robot) or ``file`` (URDF/SDFormat path, relative to the
    YAML file), the ``end_effector`` frame (default: the named robot's), the frame welded
    to the world for a floating base, extra ``package://`` folders, reflected rotor inertia
    (``null`` = the robot's default) and the gravity vector (m/s²)."""

    name: str = ""
    file: str = ""
    end_effector: str = ""
    weld_frame: str = ""
    packages: Dict[str, str] = dc.field(default_factory=dict)
    reflected_inertia: Optional[bool] = None
    gravity: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, -9.81])

    def source(self) -> RobotSource:
        return RobotSource(name=self.name, file=self.file, weld_frame=self.weld_frame,
                           packages=dict(self.packages),
                           reflected_inertia=self.reflected_inertia)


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
class SimulationConfig:
    """Integrator (Drake scheme name), its accuracy and maximum step (s), the logging
    period (s, 0 = every step) and the state bound that stops a diverging run."""

    integrator: str = "runge_kutta3"
    accuracy: float = 1e-6
    max_step: float = 0.01
    log_period: float = 0.003
    state_bound: float = 1e6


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


def scenario_schema() -> type:
    """The YAML schema: :class:`Scenario` with ``controller`` typed as the union of the
    registered families' configs (rebuilt when a family is registered)."""
    return _schema(experiments.controller_configs())


@functools.lru_cache(maxsize=8)
def _schema(configs: tuple) -> type:
    controller = Union[configs] if len(configs) > 1 else configs[0]
    return dc.make_dataclass(
        "Scenario", [("controller", controller, dc.field(default_factory=configs[0]))],
        bases=(Scenario,))


def scenarios_dir() -> Path:
    """Folder of the shipped scenarios."""
    return Path(str(resources.files("diagrams.scenarios")))


def shipped_scenarios(folder: Optional[Path] = None) -> Dict[str, Path]:
    """Shipped scenario names → YAML paths (sorted by name)."""
    folder = Path(folder) if folder else scenarios_dir()
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


def _locate(data, schema, path: str, tagged: bool = False) -> Optional[Tuple[str, str]]:
    """Walk raw YAML ``data`` against dataclass ``schema``; the first problem as
    ``(field path, detail)``, or ``None``."""
    if dc.is_dataclass(schema):
        if not isinstance(data, dict):
            return (path or "scenario", f"expected a mapping, got {type(data).__name__}")
        if "_tag" in data and not tagged:
            return (path or "scenario", f"takes no tag, got {_excerpt(data['_tag'])}")
        hints = typing.get_type_hints(schema)
        names = {f.name for f in dc.fields(schema) if not f.metadata.get("internal")}
        for key, value in data.items():
            if key == "_tag":
                continue
            where = f"{path}.{key}" if path else str(key)
            if key not in names:
                return (where, f"unknown field; expected one of {sorted(names)}")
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
            return (path, f"expected a list, got {_excerpt(data)}")
        for i, item in enumerate(data):
            found = _locate(item, args[0], f"{path}[{i}]")
            if found:
                return found
        return None
    if origin in (dict, Dict):
        if not isinstance(data, dict):
            return (path, f"expected a mapping, got {_excerpt(data)}")
        for key, value in data.items():
            if not isinstance(key, str):
                return (path, f"expected names as keys, got {_excerpt(key)}")
            found = _locate(value, args[1], f"{path}[{key!r}]")
            if found:
                return found
        return None
    if schema is float:
        if isinstance(data, bool) or not isinstance(data, (int, float)):
            try:
                float(data)
            except (TypeError, ValueError, OverflowError):
                return (path, f"expected a number, got {_excerpt(data)}")
        elif isinstance(data, int) and abs(data) > 1e300:
            return (path, f"expected a number of sensible size, got {_excerpt(data)}")
    elif schema is int:
        if isinstance(data, bool) or not isinstance(data, int):
            return (path, f"expected an integer, got {_excerpt(data)}")
        if abs(data) > 2 ** 62:
            return (path, f"expected an integer of sensible size, got {_excerpt(data)}")
    elif schema is bool:
        if not isinstance(data, bool):
            return (path, f"expected true or false, got {_excerpt(data)}")
    elif schema is str:
        if not isinstance(data, str):
            return (path, f"expected a string, got {_excerpt(data)}")
    return None


#: Limits of one scenario file, checked before Drake parses it: size in bytes, nodes after
#: alias expansion (an alias bomb), nesting depth, and the length of a value quoted in a
#: message.
MAX_BYTES = 1_000_000
MAX_NODES = 100_000
MAX_DEPTH = 50
EXCERPT_CHARS = 60


def _excerpt(value) -> str:
    """A short quotation of ``value`` for a one-line message."""
    text = repr(value)
    return text if len(text) <= EXCERPT_CHARS else text[:EXCERPT_CHARS - 3] + "..."


def _check_structure(text: str) -> None:
    """Refuse what the typed reading would silently accept or choke on: files too large,
    too deep or expanding to too many nodes through aliases, duplicate keys, keys that are
    not strings, and keys starting with ``_`` (Drake's reader drops those)."""
    if len(text.encode("utf-8", errors="replace")) > MAX_BYTES:
        raise ScenarioError("scenario", f"the file is larger than {MAX_BYTES} bytes")
    try:
        depth = 0  # the event stream first: PyYAML's composer recurses once per level
        for event in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise ScenarioError("scenario", f"nested deeper than {MAX_DEPTH} levels")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ScenarioError("scenario", f"malformed YAML: {first[:200]}") from None
    if root is None:
        raise ScenarioError("scenario", "the file is empty; expected a mapping of fields "
                                        "(name, robot, controller, ...)")
    count = 0
    stack = [(root, "", 0)]
    while stack:
        node, path, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise ScenarioError(path or "scenario", f"expands to more than {MAX_NODES} values "
                                                    "(aliases?)")
        if depth > MAX_DEPTH:
            raise ScenarioError(path or "scenario", f"nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key, value in node.value:
                if not isinstance(key, yaml.ScalarNode) or key.tag != "tag:yaml.org,2002:str":
                    raise ScenarioError(path or "scenario",
                                        f"keys must be field names, got {_excerpt(key.value)}")
                where = f"{path}.{key.value}" if path else key.value
                if key.value in seen:
                    raise ScenarioError(where, "duplicate key")
                if key.value.startswith("_"):
                    raise ScenarioError(where, "unknown field (names starting with '_' are "
                                               "not fields)")
                seen.add(key.value)
                stack.append((value, where, depth + 1))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((item, f"{path}[{i}]", depth + 1) for i, item in enumerate(node.value))


def parse_scenario(text: str, name: str = "", base_dir: str = "") -> Scenario:
    """Parse YAML ``text`` into a validated :class:`Scenario`."""
    _check_structure(text)
    try:
        raw = yaml_load(data=text)
    except Exception as exc:  # malformed YAML
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ScenarioError(f"{name or 'scenario'}: malformed YAML: {first}") from None
    if raw is None:
        raw = {}
    schema = scenario_schema()
    problem = _locate(raw, schema, "")
    if problem:
        raise ScenarioError(*problem)
    try:
        scenario = yaml_load_typed(schema=schema, data=text)
    except (RuntimeError, ValueError, TypeError, OverflowError) as exc:
        raise ScenarioError(_drake_message(str(exc))[:300]) from None
    if not scenario.name:
        scenario.name = name
    scenario.base_dir = base_dir
    validate(scenario)
    return scenario


def _drake_message(message: str) -> str:
    line = message.strip().splitlines()[0] if message.strip() else "invalid scenario"
    if "type tag" in line and "controller" in line:
        return ("controller: unknown controller tag; expected one of "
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
            f"scenario: {name_or_path!r} is neither a shipped scenario nor a file; "
            f"shipped: {sorted(shipped)}"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("scenario", f"cannot read {path}: {exc}") from None
    return parse_scenario(text, name=path.stem, base_dir=str(path.parent.resolve()))


def validate(s: Scenario) -> None:
    """Checks that need no robot model: names, signs, units, shapes of 3-vectors."""
    if not s.name or not s.name.replace("_", "").replace("-", "").isalnum():
        raise ScenarioError("name", f"expected letters, digits, '_' or '-', got {s.name!r}")
    for field in ("experiment", "variant"):
        value = getattr(s, field)
        if value and not value.replace("_", "").replace("-", "").isalnum():
            raise ScenarioError(field, f"expected letters, digits, '_' or '-', got {value!r}")
    if not (np.isfinite(s.duration) and s.duration > 0):
        raise ScenarioError("duration", f"expected a time > 0 s, got {s.duration!r}")
    if bool(s.robot.name) == bool(s.robot.file):
        raise ScenarioError("robot", "give exactly one of 'name' or 'file'")
    if s.robot.name and s.robot.name not in ROBOTS:
        raise ScenarioError("robot.name",
                            f"unknown robot {s.robot.name!r}; known: {sorted(ROBOTS)}")
    if s.robot.file:
        path = Path(s.robot.file)
        if not path.is_absolute() and s.base_dir:
            path = Path(s.base_dir) / path
        if not path.is_file():
            raise ScenarioError("robot.file", f"no such file {str(path)!r}")
        s.robot.file = str(path.resolve())
    if len(s.robot.gravity) != 3:
        raise ScenarioError("robot.gravity", "expected 3 values (m/s^2)")
    for field, unit in (("initial.unit", s.initial.unit), ("command.unit", s.command.unit)):
        if unit not in ("deg", "rad"):
            raise ScenarioError(field, f"expected 'deg' or 'rad', got {unit!r}")
    if s.command.position and len(s.command.position) != 3:
        raise ScenarioError("command.position",
                            f"expected 3 values (m), got {len(s.command.position)}")
    if s.command.rpy and len(s.command.rpy) != 3:
        raise ScenarioError("command.rpy", "expected 3 angles (deg)")
    sim = s.simulation
    for field in ("accuracy", "max_step", "state_bound"):
        if not getattr(sim, field) > 0:
            raise ScenarioError(f"simulation.{field}", "expected a value > 0")
    if sim.log_period < 0:
        raise ScenarioError("simulation.log_period", "expected a period >= 0 s")
    if sim.integrator not in INTEGRATORS:
        raise ScenarioError("simulation.integrator",
                            f"expected one of {list(INTEGRATORS)}, got {sim.integrator!r}")
    s.controller.validate()


__all__ = ["Scenario", "RobotConfig", "InitialState", "Command", "SimulationConfig",
           "ScenarioError", "load_scenario", "parse_scenario", "shipped_scenarios",
           "scenario_schema"]
