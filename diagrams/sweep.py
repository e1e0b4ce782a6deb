"""Parameter sweeps: one scenario run over the cartesian product of parameter values.

``python -m diagrams sweep SCENARIO --param NAME=VALUES ... [--jobs N] [--scheduler ADDRESS]
[--out FILE] [--map PNG]`` (:func:`sweep`, :func:`stability_map`).

**Names.** ``NAME`` is a dotted path into the scenario, as the YAML file spells it:
``controller.sigma_0``, ``controller.reference.payload_step.mass_kg``, ``command.position``,
``duration``; ``[i]`` picks one value of a list (``initial.q[1]``), the list being the
file's (or the field's default when the file leaves it out). The path is checked against
the scenario schema of the file's controller family before anything runs. Several
``--param`` make the cartesian product, the first one varying slowest; a parameter with a
single value is a fixed edit of every variant. Parameters are applied in the order given;
two swept parameters may not overlap (``initial.q`` and ``initial.q[1]``), a fixed one may
come first and a swept one edit part of it.

**Values.** A comma-separated list of YAML values (``0.01,0.02,0.05``, ``drrac,darac``,
``true,false``); commas inside brackets or quotes do not separate, so lists are written
as they are in YAML: ``command.position=[-0.05,0.05,0.8],[-0.1,0.1,0.8]`` (a ``;`` also
separates, for those who prefer it). Numbers follow YAML 1.2 (``1e-3`` is a number, not a
string) and booleans are ``true``/``false`` only. Two range forms expand in place, to
values rounded to 12 significant digits: ``linspace(a,b,n)`` (``n`` evenly spaced values
from ``a`` to ``b`` inclusive) and ``geomspace(a,b,n)`` (``n`` values in geometric
progression, e.g. damping thresholds); ``0,linspace(0.01,0.05,5)`` mixes both.

**Validation.** Each variant is made by editing the file's YAML data (tags kept) and
reading the edited text with :func:`diagrams.scenario.parse_scenario`, so it goes through
exactly the checks a file does (the unedited data is read back first and must give the
file's own scenario). A ``NAME`` the schema does not have, a malformed ``VALUES``, or a
value that no variant can use (every variant holding it is rejected, e.g. a string for a
number, a negative gain) is bad input: a :class:`ScenarioError` naming the parameter,
before anything runs (exit 2 on the command line). A variant rejected only in combination
with the others' values (a duration over a budget that another parameter raises), or by
checks that need the robot model (a joint vector of the wrong length), is a row with the
status ``invalid: <field>: <detail>``; a run that raises is ``failed: <message>``, one
that diverges or stops keeps the simulator's status (``diverged: ...``, ``bound: ...``).

**Rows.** One row per variant: ``index`` (the variant's place in the product), one column
per parameter (its value as written: numbers in Python's shortest form, lists as JSON),
``status``, ``duration_s`` (simulated) and the family's metrics flattened to scalars
(``name[i]`` for list items, ``name.key`` for mapping entries; lists longer than
:data:`MAX_FLAT_ITEMS` stay one JSON text cell), metric columns sorted by name. Rows hold
no wall-clock time, so the file depends only on the scenario and the parameters:
whichever executor ran it, in whatever order rows were finished, interrupted or not, the
same sweep writes the same bytes.

**File and resume.** CSV (``.csv``), or Parquet (``.parquet``) when ``pyarrow`` is
installed. After each finished row the whole file is rewritten under a temporary name
and renamed into place (:mod:`diagrams.files`), rows sorted by ``index``: a kill leaves
the previous complete file, never a half row. Run again with the same arguments, a sweep
reads the file and skips every variant whose row is there with the same ``index`` and the
same parameter values (delete a row to have it run again); a row that contradicts the
sweep (another sweep's file) is bad input rather than silently mixed in. Beside the rows,
``<file>.meta.json`` (written once, before the first row) binds them to the scenario: its
name, the SHA-256 of its YAML file's text and the project's version; a file to resume
whose record is missing or names another scenario, other YAML text or another version is
bad input too (a sweep of another scenario with the same parameter values is never taken
for this one). The file's folder must be writable, checked before anything runs.

**Executors.** A local process pool (``concurrent.futures.ProcessPoolExecutor``, spawned
processes as Drake is not fork-safe, ``--jobs`` workers, default the cores available;
``jobs=0`` runs in this process, one after the other), or a Dask distributed cluster with
``--scheduler ADDRESS`` (``dask.distributed.Client(address)``; its workers must have this
project installed). Both run the same plain function of strings,
:func:`run_variant`, and only the parent writes the file. Pool workers die with the
sweep's process (:func:`diagrams.workers.worker_pool`): a sweep killed with ``SIGKILL``
leaves no worker running. Dask is imported only when a
scheduler is given, so plain installs never need it (``pip install
'manipulator-diagrams[sweep]'`` adds it).
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import csv
import dataclasses as dc
import hashlib
import importlib.metadata
import importlib.util
import io
import itertools
import json
import math
import multiprocessing
import os
import re
import signal
import time
import tomllib
import typing
import uuid
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import yaml

from diagrams import plots
from diagrams.analysis import linearize, lyapunov
from diagrams.errors import ScenarioError, excerpt, one_line
from diagrams.execution import execute
from diagrams.experiments import family, register_module
from diagrams.files import check_output_file, remove_stale, write_bytes, write_figure, write_json
from diagrams.scenario import load_scenario, parse_scenario, scenario_schema, shipped_scenarios
from diagrams.workers import worker_pool

#: Most variants one sweep may have (each is read and checked before anything runs).
MAX_VARIANTS = 10_000
#: A list metric with more items than this is one JSON cell, not one column per item.
MAX_FLAT_ITEMS = 16
#: A stability map looks for the region's boundary up to this many times the largest
#: ``V`` of its grid's initial states.
_EXPLORE = 4.0
#: The columns every row has, before the parameters (``index``) and after them.
FIXED_COLUMNS = ("index", "status", "duration_s")
#: The file formats, by suffix.
FORMATS = (".csv", ".parquet")

# ----------------------------------------------------------------------------- YAML data


class _Tagged(dict):
    """A YAML mapping with a tag (``!JointPd {...}``): a dict that remembers its tag."""

    tag = ""


def _core_resolvers(base) -> dict:
    """``base``'s implicit resolvers with YAML 1.2 core booleans (``true``/``false`` only)
    and floats (``1e-3`` is a number), as Drake's reader has them."""
    drop = ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:float")
    return {k: [(t, r) for t, r in v if t not in drop]
            for k, v in base.yaml_implicit_resolvers.items()}


class _Loader(yaml.SafeLoader):
    """PyYAML's safe reader with YAML 1.2 core scalars, and tags on mappings kept."""


_Loader.yaml_implicit_resolvers = _core_resolvers(yaml.SafeLoader)
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool",
                              re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


def _tagged(loader, suffix, node):
    if not isinstance(node, yaml.MappingNode):
        raise yaml.constructor.ConstructorError(None, None, f"tag !{suffix} on a non-mapping",
                                                node.start_mark)
    out = _Tagged(loader.construct_mapping(node, deep=True))
    out.tag = "!" + suffix
    return out


_Loader.add_multi_constructor("!", _tagged)


class _Dumper(yaml.SafeDumper):
    """Writes what :class:`_Loader` read, tags included."""


_Dumper.add_representer(_Tagged, lambda d, data: d.represent_mapping(data.tag, dict(data)))


def _load_yaml(text: str):
    return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)


def _dump_yaml(data) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=None,
                     allow_unicode=True)


# ----------------------------------------------------------------------------- parameters


@dc.dataclass
class Param:
    """One ``--param NAME=VALUES``: the path ``segments`` (field names and list indices)
    and the parsed ``values``."""

    name: str
    segments: List[Union[str, int]]
    values: List[object]

    @property
    def swept(self) -> bool:
        return len(self.values) > 1


_SEGMENT = re.compile(r"([A-Za-z][A-Za-z0-9_]*)((?:\[\d+\])*)")
_RANGE = re.compile(r"\s*(linspace|geomspace)\s*\((.*)\)\s*", re.DOTALL)


def _segments(name: str) -> List[Union[str, int]]:
    out: List[Union[str, int]] = []
    for part in name.split("."):
        match = _SEGMENT.fullmatch(part)
        if match is None:
            raise ScenarioError(f"--param {name}", "expected a dotted path of field names, "
                                "each optionally followed by [index], e.g. "
                                "controller.sigma_0 or initial.q[1]")
        out.append(match.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return out


def _split(text: str) -> List[str]:
    """``text`` split at the commas and semicolons outside brackets, braces, parentheses
    and quotes."""
    items, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch in ",;" and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    if depth != 0 or quote:
        raise ValueError("unbalanced brackets or quotes")
    return [item.strip() for item in items]


def _nice(x: float) -> float:
    return float(f"{x:.12g}")


def _range(kind: str, inner: str) -> List[float]:
    args = [_load_yaml(a) for a in _split(inner)]
    if len(args) != 3 or not all(isinstance(a, (int, float)) and not isinstance(a, bool)
                                 for a in args):
        raise ValueError(f"{kind}(a,b,n) takes three numbers")
    a, b, n = args
    if isinstance(n, float) or not 1 <= n <= MAX_VARIANTS:
        raise ValueError(f"{kind}(a,b,n): n must be a whole number from 1 to {MAX_VARIANTS}")
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{kind}(a,b,n): a and b must be finite")
    if kind == "geomspace":
        if a == 0 or b == 0 or (a > 0) != (b > 0):
            raise ValueError("geomspace(a,b,n): a and b must be non-zero with the same sign")
        return [_nice(x) for x in np.geomspace(a, b, n)]
    return [_nice(x) for x in np.linspace(a, b, n)]


def parse_param(text: str) -> Param:
    """``NAME=VALUES`` as a :class:`Param` (see the module docstring for the syntax)."""
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ScenarioError(f"--param {excerpt(text)}", "expected NAME=VALUES, e.g. "
                            "controller.sigma_0=0.01,0.02 or duration=linspace(1,2,3)")
    segments = _segments(name)
    out: List[object] = []
    try:
        for item in _split(values):
            if not item:
                raise ValueError("an empty value (two separators in a row, or none given)")
            match = _RANGE.fullmatch(item)
            if match:
                out.extend(_range(match.group(1), match.group(2)))
                continue
            value = _load_yaml(item)
            if isinstance(value, dict):
                raise ValueError(f"{item!r} is a mapping; sweep one of its fields instead")
            out.append(value)
    except (ValueError, yaml.YAMLError) as exc:
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ScenarioError(f"--param {name}", f"cannot read the values {excerpt(values)}: "
                                               f"{detail}") from None
    return Param(name=name, segments=segments, values=out)


def value_text(value) -> str:
    """A parameter value as a row holds it: numbers in Python's shortest round-trip form,
    booleans ``true``/``false``, lists and mappings as JSON, ``null`` for none."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return str(value)


def _path_text(segments) -> str:
    out = ""
    for s in segments:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out


def _unwrap(schema, node):
    """``schema`` without ``Optional``; a union of configs resolved by ``node``'s tag (an
    untagged mapping takes the first, as the scenario reader does)."""
    while typing.get_origin(schema) is Union:
        options = [a for a in typing.get_args(schema) if a is not type(None)]
        if len(options) == 1:
            schema = options[0]
            continue
        tag = getattr(node, "tag", "")
        chosen = [o for o in options if "!" + getattr(o, "__name__", "") == tag]
        schema = chosen[0] if chosen else options[0]
    return schema


def _default(cls, field: str):
    f = {f.name: f for f in dc.fields(cls)}[field]
    if f.default_factory is not dc.MISSING:
        value = f.default_factory()
    else:
        value = f.default
    if dc.is_dataclass(value):
        return {}
    return copy.deepcopy(value) if isinstance(value, (list, dict)) else value


def _assign(data: dict, param: Param, value, schema=None) -> None:
    """Set ``param``'s field in the raw scenario ``data`` to ``value``, creating the
    mappings on the way (and a list left out of the file from its default); a path the
    schema does not have is a :class:`ScenarioError` naming the parameter."""
    where = f"--param {param.name}"
    schema = schema or scenario_schema()
    node, parent, key = data, None, None
    for depth, seg in enumerate(param.segments):
        done = _path_text(param.segments[:depth]) or "the scenario"
        schema = _unwrap(schema, node)
        if isinstance(seg, int):
            if typing.get_origin(schema) not in (list, List):
                raise ScenarioError(where, f"{done} is not a list; [{seg}] picks a list item")
            if not isinstance(node, list):
                raise ScenarioError(where, f"{done} is not a list in this scenario")
            if seg >= len(node):
                raise ScenarioError(where, f"{done} has {len(node)} values in this scenario; "
                                           f"index {seg} is past its end")
            schema = typing.get_args(schema)[0]
            parent, key = node, seg
            node = node[seg]
            continue
        if dc.is_dataclass(schema):
            names = sorted(f.name for f in dc.fields(schema) if not f.metadata.get("internal"))
            if seg not in names:
                raise ScenarioError(where, f"{excerpt(seg)} is no field of {done}; expected "
                                           f"one of {names}")
            hints = typing.get_type_hints(schema)
            owner = schema
            schema = hints[seg]
        elif typing.get_origin(schema) in (dict, Dict):
            owner = None
            schema = typing.get_args(schema)[1]
        else:
            raise ScenarioError(where, f"{done} is a single value; it has no field "
                                       f"{excerpt(seg)}")
        if not isinstance(node, dict):
            raise ScenarioError(where, f"{done} is not a mapping in this scenario")
        if seg not in node or node[seg] is None:
            node[seg] = _default(owner, seg) if owner is not None else {}
            if owner is not None and node[seg] is None and depth + 1 < len(param.segments):
                node[seg] = {}
        parent, key = node, seg
        node = node[seg]
    schema = _unwrap(schema, node)
    if dc.is_dataclass(schema) or typing.get_origin(schema) in (dict, Dict):
        raise ScenarioError(where, f"{param.name} is a group of fields; sweep one of them "
                                   f"(e.g. {param.name}.<field>)")
    parent[key] = copy.deepcopy(value)


def _related(field: str, name: str) -> bool:
    a, b = re.sub(r"\[.*?\]", "", field), re.sub(r"\[.*?\]", "", name)
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


# ----------------------------------------------------------------------------- the plan


@dc.dataclass
class Variant:
    """One point of the product: its ``index``, parameter ``values``, the edited YAML
    ``text``, and ``error`` (the ``ScenarioError`` message) when that text is rejected."""

    index: int
    values: Tuple[object, ...]
    text: str
    error: str = ""


@dc.dataclass
class Plan:
    """What a sweep runs: the scenario's ``name`` and folder, the parameters, every
    variant, and the base data (the file with the fixed parameters applied)."""

    source: str
    name: str
    base_dir: str
    params: List[Param]
    variants: List[Variant]
    base: dict
    #: the SHA-256 of the scenario file's text (what a rows file is bound to)
    sha256: str = ""

    @property
    def columns(self) -> List[str]:
        return [p.name for p in self.params]

    def key(self, variant: Variant) -> Dict[str, str]:
        return {p.name: value_text(v) for p, v in zip(self.params, variant.values)}


def _source_path(source: str) -> Path:
    shipped = shipped_scenarios()
    return shipped[source] if source in shipped else Path(source)


def plan_sweep(source: str, params: Sequence[Union[str, Param]]) -> Plan:
    """Every variant of ``source`` (a shipped name or a YAML path) over ``params``
    (``"NAME=VALUES"`` strings or :class:`Param`), each read and checked as a file is.

    Raises :class:`ScenarioError` naming the parameter for a bad name, bad values, or a
    value no variant can use; also for a scenario that is itself invalid."""
    params = [p if isinstance(p, Param) else parse_param(p) for p in params]
    if not params:
        raise ScenarioError("--param", "give at least one NAME=VALUES")
    names = [p.name for p in params]
    for i, p in enumerate(params):
        if p.name in names[:i]:
            raise ScenarioError(f"--param {p.name}", "given twice; list its values once")
        for q in params[:i]:
            k = min(len(p.segments), len(q.segments))
            if p.segments[:k] != q.segments[:k]:
                continue
            if q.swept:
                raise ScenarioError(f"--param {p.name}", f"overlaps the swept {q.name} "
                                                         "given before it")
            if p.swept and len(p.segments) < len(q.segments):
                raise ScenarioError(f"--param {p.name}", f"would overwrite {q.name}, "
                                                         "given before it")
    count = math.prod(len(p.values) for p in params)
    if count > MAX_VARIANTS:
        raise ScenarioError("--param", f"{count} variants; at most {MAX_VARIANTS} in one sweep")
    base_scenario = load_scenario(source)  # an invalid file is bad input, as for 'run'
    path = _source_path(source)
    text = path.read_text(encoding="utf-8")
    name, base_dir = path.stem, str(path.parent.resolve())
    data = _load_yaml(text)
    if parse_scenario(_dump_yaml(data), name=name, base_dir=base_dir) != base_scenario:
        raise ScenarioError("scenario", "its YAML does not read back the same through the "
                                        "sweep's editor; please report this file")
    schema = scenario_schema()
    base = copy.deepcopy(data)
    for p in params:  # fixed edits first, so a swept [i] indexes the list they set
        if not p.swept:
            _assign(base, p, p.values[0], schema)
    variants = []
    for index, values in enumerate(itertools.product(*(p.values for p in params))):
        edited = copy.deepcopy(base)
        for p, v in zip(params, values):
            if p.swept:
                _assign(edited, p, v, schema)
        vtext = _dump_yaml(edited)
        error = ""
        try:
            parse_scenario(vtext, name=name, base_dir=base_dir)
        except ScenarioError as exc:
            error = str(exc).splitlines()[0]
        variants.append(Variant(index, tuple(values), vtext, error))
    _refuse_unusable(params, variants)
    return Plan(source=source, name=name, base_dir=base_dir, params=params,
                variants=variants, base=base,
                sha256=hashlib.sha256(text.encode("utf-8")).hexdigest())


def _refuse_unusable(params: List[Param], variants: List[Variant]) -> None:
    """A value every variant holding it rejects is bad input (no variant could use it),
    blamed on the parameter the error names when several are candidates."""
    candidates = []
    for i, p in enumerate(params):
        for value in p.values:
            holding = [v for v in variants if v.values[i] == value
                       and type(v.values[i]) is type(value)]
            if holding and all(v.error for v in holding):
                candidates.append((p, value, holding[0].error))
    if not candidates:
        return
    related = [c for c in candidates if _related(c[2].partition(":")[0], c[0].name)]
    p, value, error = (related or candidates)[0]
    text = value_text(value)
    text = text if len(text) <= 60 else text[:57] + "..."
    raise ScenarioError(f"--param {p.name}={text}",
                        error if related else f"no variant with this value is valid: {error}")


# ----------------------------------------------------------------------------- one run


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}", v, out)
    elif isinstance(value, (list, tuple)):
        if len(value) > MAX_FLAT_ITEMS:
            out[prefix] = json.dumps(_plain(value))
        else:
            for i, v in enumerate(value):
                _flatten(f"{prefix}[{i}]", v, out)
    else:
        out[prefix] = _plain(value)


def _plain(value):
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return value if value is None or isinstance(value, str) else str(value)


def flatten_metrics(metrics: dict) -> dict:
    """``metrics`` as scalar columns (see the module docstring); a metric whose name is a
    fixed column is prefixed ``metric.``."""
    out: dict = {}
    for key, value in metrics.items():
        name = f"metric.{key}" if key in FIXED_COLUMNS else str(key)
        _flatten(name, value, out)
    return out


def run_variant(index: int, text: str, name: str, base_dir: str,
                family_modules: tuple = (), analysis: Optional[dict] = None) -> dict:
    """Run one variant (its YAML ``text``) and return its row without the parameters:
    ``index``, ``status``, ``duration_s`` and the flattened metrics; with ``analysis``
    (:meth:`Region.analysis`) also the stability-map columns (:func:`lyapunov_columns`).

    A plain function of strings, so a process pool or a Dask worker can run it; any
    exception is the row's status (``invalid: ...`` for a scenario error, ``failed: ...``
    otherwise), never an exception of the sweep."""
    row: dict = {"index": index}
    try:
        for module in family_modules:
            register_module(module)
        scenario = parse_scenario(text, name=name, base_dir=base_dir)
        _, result, metrics = execute(scenario)
        row["status"] = result.status
        row["duration_s"] = float(result.end_time_s)
        row.update(flatten_metrics(metrics))
        if analysis is not None:
            row.update(lyapunov_columns(result, analysis))
    except ScenarioError as exc:
        row["status"] = f"invalid: {one_line(exc)}"
    except Exception as exc:  # noqa: BLE001 (every failure of one variant is its row)
        row["status"] = f"failed: {one_line(exc)}"
    return row


# ----------------------------------------------------------------------------- the file


def _cell(value) -> str:
    """A file cell: empty for none, otherwise as :func:`value_text` writes it."""
    return "" if value is None else value_text(value)


def _columns(params: Sequence[str], rows: Sequence[dict], known=()) -> List[str]:
    first = [FIXED_COLUMNS[0], *params, *FIXED_COLUMNS[1:]]
    rest = set(known)
    for row in rows:
        rest.update(row)
    return first + sorted(rest - set(first))


def project_version() -> str:
    """This project's version (its installed metadata, else ``pyproject.toml``)."""
    try:
        return importlib.metadata.version("manipulator-diagrams")
    except importlib.metadata.PackageNotFoundError:
        pass
    try:
        pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
        return str(tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]["version"])
    except (OSError, KeyError, ValueError):
        return "unknown"


def meta_path(path) -> Path:
    """The record beside a rows file that binds it to its scenario (``<file>.meta.json``)."""
    path = Path(path)
    return path.with_name(path.name + ".meta.json")


def sweep_meta(plan: Plan) -> dict:
    """What a rows file of ``plan`` is bound to: the scenario's name, the SHA-256 of its
    file's text and the project's version."""
    return {"what": "the scenario a manipulator-diagrams sweep's rows come from",
            "scenario": plan.name, "scenario_sha256": plan.sha256,
            "project_version": project_version()}


class ResultFile:
    """The sweep's rows on disk: CSV, or Parquet with ``pyarrow`` (see the module
    docstring). Every :meth:`write` replaces the whole file atomically; :meth:`bind`
    checks (or writes) the record of the scenario they come from."""

    def __init__(self, path, params: Sequence[str]):
        self.path = Path(path)
        self.params = list(params)
        self.format = self.path.suffix.lower()
        if self.format not in FORMATS:
            raise ScenarioError("--out", f"expected a file ending in {' or '.join(FORMATS)}, "
                                         f"got {excerpt(str(self.path))}")
        if self.format == ".parquet":
            if importlib.util.find_spec("pyarrow") is None:  # optional: only for .parquet
                raise ScenarioError("--out", "writing .parquet needs pyarrow (pip install "
                                             "'manipulator-diagrams[sweep]'); or use .csv")
        self.known: List[str] = []

    def bind(self, meta: dict) -> None:
        """Refuse (:class:`ScenarioError` naming the file) a rows file whose record
        (:func:`meta_path`) is missing or another scenario's, other YAML text's or another
        version's; write the record when there is none for a new file (or it differs and
        there are no rows)."""
        record = meta_path(self.path)
        shown = repr(str(self.path))
        found = None
        try:
            found = json.loads(record.read_text(encoding="utf-8"))
        except FileNotFoundError:
            pass
        except (OSError, ValueError):
            found = "unreadable"
        if os.path.lexists(self.path):
            if found is None:
                raise ScenarioError("--out", f"{shown} has no {record.name} to say which "
                                             "scenario's sweep wrote it; choose another "
                                             "--out, or remove it")
            if not isinstance(found, dict):
                raise ScenarioError("--out", f"{str(record)!r} cannot be read; "
                                             "choose another --out, or remove both files")
            for key, what in (("scenario", "another scenario"),
                              ("scenario_sha256", "another text of the scenario file"),
                              ("project_version", "another version of this project")):
                if found.get(key) != meta[key]:
                    raise ScenarioError("--out", f"{shown} holds the rows of a sweep of "
                                                 f"{what} ({key} {excerpt(found.get(key))}, "
                                                 f"this sweep {excerpt(meta[key])}); choose "
                                                 "another --out, or remove it")
            return
        if found != meta:
            write_json(record, meta)

    def read(self) -> List[dict]:
        """The rows already in the file (none when there is no file)."""
        if not self.path.exists():
            return []
        try:
            if self.format == ".csv":
                with open(self.path, newline="", encoding="utf-8") as f:
                    reader = csv.DictReader(f)
                    self.known = list(reader.fieldnames or [])
                    rows = [{k: v for k, v in row.items() if v not in ("", None)}
                            for row in reader]
            else:
                import pyarrow.parquet as pq

                table = pq.read_table(self.path)
                self.known = list(table.column_names)
                rows = [{k: v for k, v in row.items() if v is not None}
                        for row in table.to_pylist()]
        except Exception as exc:  # noqa: BLE001 (any unreadable file is bad input)
            raise ScenarioError("--out", f"cannot read {excerpt(str(self.path))} to resume: "
                                         f"{one_line(exc)}") from None
        if rows and "index" not in self.known:
            raise ScenarioError("--out", f"{excerpt(str(self.path))} has no 'index' column: "
                                         "not a sweep's file; choose another --out")
        return rows

    def write(self, rows: Sequence[dict]) -> None:
        rows = sorted(rows, key=lambda r: int(r["index"]))
        columns = _columns(self.params, rows, self.known)
        if self.format == ".csv":
            buffer = io.StringIO()
            writer = csv.writer(buffer, lineterminator="\n")
            writer.writerow(columns)
            for row in rows:
                writer.writerow([_cell(row.get(c)) for c in columns])
            data = buffer.getvalue().encode("utf-8")
        else:
            data = _parquet_bytes(columns, rows)
        write_bytes(self.path, data, sync=True)


def _parquet_bytes(columns: Sequence[str], rows: Sequence[dict]) -> bytes:
    """The rows as Parquet: a column of numbers (or booleans) when all its values are,
    else of text (:func:`_cell`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {}
    for c in columns:
        values = [row.get(c) for row in rows]
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, bool) for v in present):
            arrays[c] = pa.array(values, type=pa.bool_())
        elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            arrays[c] = pa.array(values, type=pa.int64())
        elif present and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                             for v in present):
            arrays[c] = pa.array([None if v is None else float(v) for v in values],
                                 type=pa.float64())
        else:
            arrays[c] = pa.array([None if v is None else _cell(v) for v in values],
                                 type=pa.string())
    sink = io.BytesIO()
    pq.write_table(pa.table(arrays), sink)
    return sink.getvalue()


def _same(cell, expected: str) -> bool:
    text = value_text(cell) if not isinstance(cell, str) else cell
    if text == expected:
        return True
    try:
        return float(text) == float(expected)
    except ValueError:
        return False


def _finished(plan: Plan, rows: List[dict], path) -> Dict[int, dict]:
    """The file's rows by index, each checked to be this sweep's (same index and values)."""
    done: Dict[int, dict] = {}
    for row in rows:
        try:
            index = int(row["index"])
        except (KeyError, TypeError, ValueError):
            raise ScenarioError("--out", f"{excerpt(str(path))} has a row without a valid "
                                         "index; not a sweep's file") from None
        if not 0 <= index < len(plan.variants):
            raise ScenarioError("--out", f"{excerpt(str(path))} has row {index}, but this "
                                         f"sweep has {len(plan.variants)} variants: another "
                                         "sweep's file (choose another --out, or remove it)")
        for name, expected in plan.key(plan.variants[index]).items():
            if name not in row or not _same(row[name], expected):
                raise ScenarioError("--out", f"{excerpt(str(path))} row {index} has {name}="
                                             f"{excerpt(row.get(name))}, this sweep "
                                             f"{excerpt(expected)}: another sweep's file "
                                             "(choose another --out, or remove it)")
        done.setdefault(index, row)
    return done


# ----------------------------------------------------------------------------- executors

Task = Tuple[int, tuple]  # (index, arguments of run_variant)


def _run_inline(tasks: List[Task]):
    for index, args in tasks:
        yield index, run_variant(*args)


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the parent, which stops them and keeps its file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


#: Runs a pool worker makes before it is replaced by a fresh process. In this Drake
#: (1.51) a Python ``LeafSystem`` that went into a built diagram is never freed, so every
#: run leaves its diagram behind (about 1 MB for a PUMA loop, more for large diagrams);
#: replacing the worker bounds that growth at the cost of one start-up (imports, about
#: 1 s) per this many runs. In-process sweeps (``jobs=0``) keep all of it.
RUNS_PER_WORKER = 100


def _run_pool(tasks: List[Task], jobs: int):
    """``tasks`` on ``jobs`` spawned worker processes, results as they land, each worker
    replaced after :data:`RUNS_PER_WORKER` runs. A worker
    that dies (a native crash) breaks the pool: the tasks it took down are run again one
    by one, each in a pool of its own, so only the one that crashes is a failed row."""
    others = set(multiprocessing.active_children())
    pool = worker_pool(jobs, initializer=_ignore_sigint,  # spawned: Drake is not fork-safe
                       max_tasks_per_child=RUNS_PER_WORKER)
    futures = {pool.submit(run_variant, *args): (index, args) for index, args in tasks}
    broken = []
    try:
        for future in cf.as_completed(futures):
            index, args = futures[future]
            try:
                row = future.result()
            except BrokenProcessPool:
                if len(tasks) > 1:
                    broken.append((index, args))
                    continue
                row = {"index": index, "status": "failed: its worker process died"}
            except Exception as exc:  # noqa: BLE001 (a worker that failed)
                row = {"index": index, "status": f"failed: worker: {one_line(exc)}"}
            yield index, row
    except BaseException:  # interrupted (or the consumer stopped): stop the workers now
        pool.shutdown(wait=False, cancel_futures=True)
        for child in set(multiprocessing.active_children()) - others:  # the pool's only
            child.terminate()
        raise
    pool.shutdown(wait=True)
    for task in sorted(broken):
        yield from _run_pool([task], 1)


def dask_client(address: str):
    """A client of the Dask scheduler at ``address`` (connected before anything runs, so
    a missing Dask or an unreachable scheduler is bad input, with nothing written)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ScenarioError("--scheduler", "needs dask.distributed (pip install "
                                           "'manipulator-diagrams[sweep]')") from None
    try:
        return Client(address, timeout=30, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScenarioError("--scheduler", f"cannot connect to {excerpt(address)}: "
                                           f"{one_line(exc)}") from None


def run_on_cluster(function, tasks, client, kind: str = "task"):
    """``function(*args)`` for each ``(index, args)`` of ``tasks`` on the Dask cluster of
    ``client``, ``(index, result)`` as they land; a task whose worker failed or died gives
    its one-line message (a ``str``) as the result. When interrupted, what has not run is
    cancelled. The sweep, ``reproduce`` and the claims' probes all run through this."""
    from dask.distributed import as_completed

    token = uuid.uuid4().hex[:12]
    futures = {client.submit(function, *args, key=f"diagrams-{kind}-{token}-{index}",
                             pure=False): index for index, args in tasks}
    try:
        for future in as_completed(list(futures), loop=client.loop):
            index = futures[future]
            try:
                result = future.result()
            except Exception as exc:  # noqa: BLE001 (a worker that died or failed)
                result = one_line(exc)
            yield index, result
    except BaseException:
        client.cancel(list(futures))
        raise


def _run_dask(tasks: List[Task], client):
    """The sweep's ``tasks`` on the Dask cluster of ``client`` (:func:`run_on_cluster`)."""
    for index, row in run_on_cluster(run_variant, tasks, client, "sweep"):
        if isinstance(row, str):
            row = {"index": index, "status": f"failed: worker: {row}"}
        yield index, row


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# ----------------------------------------------------------------------------- the sweep


@dc.dataclass
class SweepResult:
    """A finished sweep: every row (sorted by index), the indices run or recorded this
    time (``ran``; invalid variants are recorded without a run) and those found in the
    file (``skipped``), the file, and the wall time. Rows run now hold typed values; rows
    read back from a CSV file hold its text (``"0.1"``, ``"true"``), as written."""

    plan: Plan
    rows: List[dict]
    ran: List[int]
    skipped: List[int]
    path: Optional[Path]
    wall_time_s: float

    @property
    def failed(self) -> List[int]:
        return [int(r["index"]) for r in self.rows if r.get("status") != "ok"]


def sweep(source: str, params: Sequence[Union[str, Param]], out=None, *,
          jobs: Optional[int] = None, scheduler: Optional[str] = None,
          family_modules: tuple = (), progress: Optional[Callable] = None,
          analysis: Optional[dict] = None, plan: Optional[Plan] = None) -> SweepResult:
    """Run ``source`` over the product of ``params``; rows to the file ``out`` (resumed
    when it holds some already) and returned.

    ``jobs``: worker processes (default :func:`default_jobs`; 0 = in this process);
    ``scheduler``: a Dask scheduler address (then ``jobs`` is not used). ``progress``:
    called as ``progress(done, total, index, row)`` after each row. ``analysis``: extra
    columns for a stability map (:func:`stability_map`). An interruption
    (``KeyboardInterrupt``) stops the workers and leaves the rows finished so far.
    """
    start = time.perf_counter()
    for module in family_modules:
        try:
            register_module(module)
        except ValueError as exc:
            raise ScenarioError("--family", str(exc)) from None
    if jobs is not None and jobs < 0:
        raise ScenarioError("--jobs", f"expected a whole number >= 0, got {jobs}")
    if out is not None:
        check_output_file(out, "--out")
    plan = plan or plan_sweep(source, params)
    store = ResultFile(out, plan.columns) if out is not None else None
    client = dask_client(scheduler) if scheduler else None
    try:
        return _sweep(plan, store, jobs, client, tuple(family_modules), progress, analysis,
                      start)
    finally:
        if client is not None:
            client.close()


def _sweep(plan: Plan, store: Optional[ResultFile], jobs, client, family_modules,
           progress, analysis, start) -> SweepResult:
    if store is not None:
        remove_stale(store.path.parent)
        store.bind(sweep_meta(plan))
    done = _finished(plan, store.read(), store.path) if store is not None else {}
    for index, row in done.items():
        if analysis is not None and row.get("status") == "ok" and "map.V0" not in row:
            raise ScenarioError("--out", f"{excerpt(str(store.path))} row {index} has no map "
                                         "columns: written by a sweep without --map; choose "
                                         "another --out")
    rows: Dict[int, dict] = dict(done)
    skipped = sorted(done)
    ran: List[int] = []
    total = len(plan.variants)

    def finished(index: int, row: dict) -> None:
        full = {"index": index, **dict(zip(plan.columns, plan.variants[index].values))}
        full.update({k: v for k, v in row.items() if k != "index"})
        rows[index] = full
        ran.append(index)
        if store is not None:
            store.write(list(rows.values()))
        if progress is not None:
            progress(len(rows), total, index, full)

    todo: List[Task] = []
    for v in plan.variants:
        if v.index in done:
            continue
        if v.error:
            finished(v.index, {"status": f"invalid: {v.error}"})
        else:
            todo.append((v.index, (v.index, v.text, plan.name, plan.base_dir,
                                   tuple(family_modules), analysis)))
    if todo:
        if client is not None:
            results = _run_dask(todo, client)
        elif jobs == 0:
            results = _run_inline(todo)
        else:
            results = _run_pool(todo, min(jobs or default_jobs(), len(todo)))
        for index, row in results:
            finished(index, row)
    if store is not None and not store.path.exists():
        store.write([])  # a sweep with nothing to run still leaves its (empty) file
    return SweepResult(plan=plan, rows=[rows[i] for i in sorted(rows)], ran=sorted(ran),
                       skipped=skipped, path=store.path if store else None,
                       wall_time_s=time.perf_counter() - start)


# ----------------------------------------------------------------------------- stability map


@dc.dataclass
class Region:
    """The linearised estimate of the region of attraction, ``{x : V(x) ≤ c}``.

    ``x_eq``: the equilibrium (the loop's continuous state); ``P``: the Lyapunov matrix
    of the linearisation ``A`` about it (``AᵀP + PA = −I``), ``V(x) = (x − x_eq)ᵀ P
    (x − x_eq)``; ``c``: the largest level found with ``V̇ < 0`` on every sampled state
    of ``0 < V ≤ c`` (``bounded``: no sample up to the largest level explored, ``c``,
    had ``V̇ ≥ 0``: the estimate is at least that large); ``samples``: how many states were
    evaluated. ``axes``: the two swept parameters, ``base``: their values in the base
    scenario, ``x_base`` the base initial state and ``J`` (n × 2) the change of the
    initial state per unit of each parameter.
    """

    x_eq: np.ndarray
    P: np.ndarray
    c: float
    bounded: bool
    samples: int
    axes: Tuple[str, str]
    base: Tuple[float, float]
    x_base: np.ndarray
    J: np.ndarray
    logger: str = "state"
    tolerance: float = 1e-3
    rise_tolerance: float = 1e-3

    def V(self, x) -> np.ndarray:
        d = np.atleast_2d(np.asarray(x, float)) - self.x_eq
        return np.einsum("ki,ij,kj->k", d, self.P, d)

    def V_at(self, a, b) -> np.ndarray:
        """``V`` of the initial state at parameter values ``(a, b)`` (arrays alike)."""
        a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
        delta = np.stack([a.ravel() - self.base[0], b.ravel() - self.base[1]], axis=1)
        return self.V(self.x_base + delta @ self.J.T).reshape(a.shape)

    def slice_minimum(self) -> Tuple[float, float]:
        """The parameter values where ``V`` is smallest on the map's plane (the
        equilibrium, when the plane passes through it)."""
        d0 = self.x_base - self.x_eq
        M = self.J.T @ self.P @ self.J
        delta = -np.linalg.solve(M, self.J.T @ self.P @ d0)
        return float(self.base[0] + delta[0]), float(self.base[1] + delta[1])

    def analysis(self) -> dict:
        """What :func:`run_variant` needs to compute a run's map columns."""
        return {"P": self.P.tolist(), "x_eq": self.x_eq.tolist(), "c": self.c,
                "logger": self.logger, "tolerance": self.tolerance,
                "rise_tolerance": self.rise_tolerance}


def lyapunov_columns(result, analysis: dict) -> dict:
    """A run's stability-map columns: ``map.V0``, ``map.V_end`` (``V`` at the first and
    last logged state), ``map.V_rise`` (the largest rise of ``V`` above its running
    minimum, relative to ``V0``), ``map.V_decreasing`` (that rise is at most the
    analysis's ``rise_tolerance``: ``V`` fell along the run up to sampling noise),
    ``map.converged`` (the run ended ``ok`` within ``tolerance`` of the equilibrium in
    every state coordinate: rad, m, rad/s, m/s), ``map.inside`` (``V0 ≤ c``)."""
    P, x_eq = np.asarray(analysis["P"]), np.asarray(analysis["x_eq"])
    states = np.asarray(result[analysis["logger"]].data, float)
    d = states - x_eq
    V = np.einsum("ki,ij,kj->k", d, P, d)
    V0 = float(V[0])
    rise = float(np.max(V - np.minimum.accumulate(V)))
    relative = rise / V0 if V0 > 0 else (0.0 if rise == 0 else math.inf)
    return {"map.V0": V0, "map.V_end": float(V[-1]), "map.V_rise": relative,
            "map.V_decreasing": bool(relative <= analysis["rise_tolerance"]),
            "map.converged": bool(result.ok and np.max(np.abs(d[-1])) <= analysis["tolerance"]),
            "map.inside": bool(V0 <= analysis["c"])}


def _continuous(plan: Plan):
    """The base scenario with a sampled controller made continuous (``controller.period``
    0), so its loop can be linearised; the period field is left alone if there is none."""
    data = copy.deepcopy(plan.base)
    controller = data.get("controller")
    if isinstance(controller, dict) and controller.get("period"):
        controller["period"] = 0.0
    return parse_scenario(_dump_yaml(data), name=plan.name, base_dir=plan.base_dir)


def _x0_of(plan: Plan, edits: Sequence[Tuple[Param, object]]) -> np.ndarray:
    data = copy.deepcopy(plan.base)
    for p, v in edits:
        _assign(data, p, v)
    scenario = parse_scenario(_dump_yaml(data), name=plan.name, base_dir=plan.base_dir)
    return np.asarray(family(scenario).build(scenario).x0, float)


def _value_at(data, segments):
    """The value at ``segments`` in raw scenario ``data``, or ``None``."""
    node = data
    for seg in segments:
        if isinstance(seg, int) and isinstance(node, list) and seg < len(node):
            node = node[seg]
        elif isinstance(seg, str) and isinstance(node, dict) and seg in node:
            node = node[seg]
        else:
            return None
    return node


def estimate_region(plan: Plan, directions: int = 256, radii: int = 48, seed: int = 0,
                    tolerance: float = 1e-3, rise_tolerance: float = 1e-3) -> Region:
    """The linearised region-of-attraction estimate for a map over ``plan``'s two swept
    initial-state parameters (see :func:`stability_map` for what it is)."""
    axes = [p for p in plan.params if p.swept]
    if len(axes) != 2 or not all(p.segments[0] == "initial" for p in axes):
        raise ScenarioError("--map", "needs exactly two swept parameters of the initial "
                                     "state (e.g. initial.q[1] and initial.q[2]); got "
                                     f"{[p.name for p in axes] or 'none'}")
    for p in axes:
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p.values):
            raise ScenarioError(f"--param {p.name}", "a map axis takes numbers")
    base_values = []
    for p in axes:
        node = _value_at(plan.base, p.segments)
        if not isinstance(node, (int, float)) or isinstance(node, bool):
            raise ScenarioError(f"--param {p.name}", "a map axis needs a number in the base "
                                                     "scenario (set the whole list first, e.g. "
                                                     "initial.q=[...])")
        base_values.append(float(node))
    try:
        x_base = _x0_of(plan, [])
        J = np.stack([_x0_of(plan, [(p, b + 1.0)]) - x_base
                      for p, b in zip(axes, base_values)], axis=1)
    except ScenarioError as exc:
        raise ScenarioError("--map", f"the base scenario does not build: {exc}") from None
    for p, column in zip(axes, J.T):
        if not np.any(column):
            raise ScenarioError(f"--param {p.name}", "does not change the initial state")

    scenario = _continuous(plan)
    built, result, _ = execute(scenario)
    diagram = built.diagram
    context = built.context()
    n = context.num_continuous_states()
    if context.num_discrete_state_groups() and context.get_discrete_state_vector().size():
        raise ScenarioError("--map", "the loop keeps sampled blocks with controller.period = "
                                     "0; a map needs a loop that can be linearised")
    if n != x_base.size or "state" not in result.signals or \
            result["state"].data.shape[1] != n:
        raise ScenarioError("--map", "needs a loop whose continuous state is the plant's "
                                     "[q; v] (logged as 'state')")
    derivatives = diagram.AllocateTimeDerivatives()

    def f(x):
        context.SetContinuousState(x)
        diagram.CalcTimeDerivatives(context, derivatives)
        return derivatives.CopyToVector()

    x_eq = np.asarray(result["state"].final(), float)  # then Newton on f(x) = 0
    try:
        for _ in range(3):
            context.SetContinuousState(x_eq)
            x_eq = x_eq - np.linalg.solve(
                linearize(diagram, context, equilibrium="ignore").A, f(x_eq))
    except np.linalg.LinAlgError:
        raise ScenarioError("--map", "the linearisation at the base run's end is singular; "
                                     "a map needs an isolated equilibrium") from None
    residual = float(np.max(np.abs(f(x_eq))))
    if not (result.ok and residual < 1e-6):
        raise ScenarioError("--map", f"the base run does not end at an equilibrium "
                                     f"(|f(x)| = {residual:.3g}); a map needs one")
    context.SetContinuousState(x_eq)
    lin = linearize(diagram, context)
    try:
        P = lyapunov(lin.A).P
    except ValueError as exc:
        raise ScenarioError("--map", f"the linearisation is not stable: {exc}") from None

    def Vdot(x):
        return 2.0 * (x - x_eq) @ P @ f(x)

    values = np.array([[a, b] for a in axes[0].values for b in axes[1].values], float)
    corners = x_base + (values - base_values) @ J.T
    top = _EXPLORE * float(np.max(np.einsum("ki,ij,kj->k", corners - x_eq, P, corners - x_eq)))
    if not top > 0:
        raise ScenarioError("--map", "every point of the grid is the equilibrium")
    rng = np.random.default_rng(seed)
    plane = [np.cos(t) * J[:, 0] / np.linalg.norm(J[:, 0])
             + np.sin(t) * J[:, 1] / np.linalg.norm(J[:, 1])
             for t in np.linspace(0, 2 * np.pi, 72, endpoint=False)]
    rays = plane + list(rng.standard_normal((directions, n)))
    radius = np.geomspace(1e-3, 1.0, radii) * math.sqrt(top)
    c, samples = top, 0
    for d in rays:
        d = d / math.sqrt(d @ P @ d)  # V(x_eq + r d) = r^2
        for k, r in enumerate(radius):
            if r * r >= c:
                break
            samples += 1
            if Vdot(x_eq + r * d) >= 0:
                lo, hi = (radius[k - 1] if k else 0.0), r
                for _ in range(8):  # the crossing, to 0.4 % of the step
                    mid = 0.5 * (lo + hi)
                    samples += 1
                    lo, hi = (lo, mid) if Vdot(x_eq + mid * d) >= 0 else (mid, hi)
                c = min(c, lo * lo)
                break
    return Region(x_eq=x_eq, P=P, c=float(c), bounded=bool(c >= top), samples=samples,
                  axes=(axes[0].name, axes[1].name), base=tuple(base_values), x_base=x_base,
                  J=J, tolerance=tolerance, rise_tolerance=rise_tolerance)


@dc.dataclass
class StabilityMap:
    """A stability map: the sweep (rows with the ``map.*`` columns), the region
    estimate, and the picture written."""

    result: SweepResult
    region: Region
    picture: Optional[Path]

    def counts(self) -> Dict[str, int]:
        rows = self.result.rows
        ran = [r for r in rows if "map.converged" in r]
        inside = [r for r in ran if _true(r["map.inside"])]
        return {"runs": len(rows), "converged": sum(_true(r["map.converged"]) for r in ran),
                "decreasing": sum(_true(r["map.V_decreasing"]) for r in ran),
                "inside": len(inside),
                "inside_converged": sum(_true(r["map.converged"]) and
                                        _true(r["map.V_decreasing"]) for r in inside)}


def _true(value) -> bool:
    return value is True or value == "true"


def stability_map(source: str, params: Sequence[Union[str, Param]], out=None,
                  picture=None, **kwargs) -> StabilityMap:
    """A sweep over a grid of initial states, each run checked for convergence and
    Lyapunov decrease, drawn over the linearised estimate of the region of attraction.

    ``params`` must sweep exactly two initial-state values (``initial.q[i]`` or
    ``initial.v[i]``; other parameters are fixed edits, e.g. ``initial.q=[...]`` to put
    the other joints at the target). What is computed and drawn:

    * the equilibrium ``x_eq``: where the base scenario's loop, made continuous
      (``controller.period = 0``), comes to rest (its run's last state, refined by Newton
      steps on the loop's own time derivatives);
    * ``V(x) = (x − x_eq)ᵀ P (x − x_eq)`` with ``AᵀP + PA = −I`` for the linearisation
      ``A`` of that same diagram (:func:`diagrams.analysis.linearize`, :func:`lyapunov`);
    * ``c``: along rays from ``x_eq`` (72 in the plane of the map, 256 random ones in the
      whole state space, seeded), the first state where the nonlinear loop's
      ``V̇ = 2 (x − x_eq)ᵀ P f(x) ≥ 0``, refined by bisection; ``c`` is the smallest ``V``
      there (or the largest level explored, 4× the map's largest ``V``, when no sample
      had ``V̇ ≥ 0``). ``{V ≤ c}`` is the linearised estimate of the region of attraction:
      inside it ``V̇ < 0`` on every sampled state, a sampled (not a certified) estimate,
      and of the continuous loop, while the runs are the scenario's own (sampled) ones;
    * the runs: each variant of the sweep, simulated as the scenario says, with the
      ``map.*`` columns of :func:`lyapunov_columns`;
    * the picture (PNG, written atomically): the grid of initial values of the two
      parameters, each marked by what its run did (converged with ``V`` decreasing,
      converged only, not converged, or invalid/failed), over the slice of ``{V ≤ c}``
      through the plane of the map (the other coordinates at their base values), the
      filled region, with its boundary ``V = c``.

    ``kwargs`` go to :func:`sweep` (``jobs``, ``scheduler``, ``progress``, ...).
    """
    if out is not None:
        check_output_file(out, "--out")
    if picture is not None:
        check_output_file(picture, "--map")
    plan = plan_sweep(source, params)
    region = estimate_region(plan)
    result = sweep(source, params, out, plan=plan, analysis=region.analysis(), **kwargs)
    made = StabilityMap(result=result, region=region,
                        picture=Path(picture) if picture is not None else None)
    if picture is not None:
        write_figure(picture, draw_map(made))
    return made


def axis_unit(made: StabilityMap, k: int) -> str:
    """The unit of map axis ``k`` as the scenario writes it: ``initial.q[i]`` in the
    scenario's ``initial.unit`` (deg or rad) for a revolute joint, m for a prismatic one
    (which ``unit: deg`` leaves unconverted: its column of ``J``, the initial state's change
    per unit of the parameter, is 1, not π/180); ``initial.v[i]`` the same per second (the
    reader converts every velocity with ``unit: deg``)."""
    region = made.region
    segments = _segments(region.axes[k])
    initial = made.result.plan.base.get("initial") or {}
    unit = initial.get("unit", "deg") if isinstance(initial, dict) else "deg"
    step = float(np.max(np.abs(region.J[:, k])))
    per_second = len(segments) > 1 and segments[1] == "v"
    if unit == "deg" and np.isclose(step, np.pi / 180.0):
        base = "deg"
    elif unit == "deg":
        base = "m"
    else:
        base = "rad or m"
    return f"{base}/s" if per_second else base


def draw_map(made: StabilityMap):
    """The stability map's figure (see :func:`stability_map`)."""
    region, rows = made.region, made.result.rows
    name_a, name_b = region.axes
    a_values = sorted({float(r[name_a]) for r in rows})
    b_values = sorted({float(r[name_b]) for r in rows})
    pad_a = 0.1 * ((a_values[-1] - a_values[0]) or 1.0)
    pad_b = 0.1 * ((b_values[-1] - b_values[0]) or 1.0)
    A, B = np.meshgrid(np.linspace(a_values[0] - pad_a, a_values[-1] + pad_a, 241),
                       np.linspace(b_values[0] - pad_b, b_values[-1] + pad_b, 241))
    V = region.V_at(A, B)
    fig, axes = plots.figure(width=8.4, height=5.2, layout="constrained")
    ax = axes[0, 0]
    ax.contourf(A, B, V, levels=[0.0, region.c], colors=["#cfe8cf"])
    ax.contour(A, B, V, levels=[region.c], colors=["#2e7d32"], linewidths=1.2)
    kinds = {"converged, V decreasing": ("o", "#2e7d32", True),
             "converged, V rose": ("o", "#f9a825", False),
             "not converged": ("x", "#c62828", True),
             "invalid or failed": ("s", "#9e9e9e", True)}
    points = {k: [] for k in kinds}
    for r in rows:
        a, b = float(r[name_a]), float(r[name_b])
        if "map.converged" not in r:
            points["invalid or failed"].append((a, b))
        elif not _true(r["map.converged"]):
            points["not converged"].append((a, b))
        elif _true(r["map.V_decreasing"]):
            points["converged, V decreasing"].append((a, b))
        else:
            points["converged, V rose"].append((a, b))
    for label, xy in points.items():
        if not xy:
            continue
        marker, colour, filled = kinds[label]
        xy = np.asarray(xy)
        ax.scatter(xy[:, 0], xy[:, 1], marker=marker, s=28, label=f"{label} ({len(xy)})",
                   facecolors=colour if filled else "none", edgecolors=colour)
    ax.fill([], [], color="#cfe8cf", ec="#2e7d32",
            label=f"estimate V ≤ c = {region.c:.3g}" + (" (no bound found)"
                                                        if region.bounded else ""))
    a_min, b_min = region.slice_minimum()
    ax.plot([a_min], [b_min], "+", color="black", ms=10, label="V's minimum on this slice")
    ax.set_xlabel(f"{name_a} ({axis_unit(made, 0)})")
    ax.set_ylabel(f"{name_b} ({axis_unit(made, 1)})")
    ax.set_title(f"{made.result.plan.name}: runs over the linearised region-of-attraction "
                 "estimate", fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7)
    return fig


__all__ = ["Param", "Plan", "Variant", "Region", "ResultFile", "StabilityMap", "SweepResult",
           "axis_unit", "dask_client", "draw_map", "estimate_region", "flatten_metrics",
           "lyapunov_columns", "parse_param", "plan_sweep", "run_variant", "stability_map",
           "sweep", "value_text"]


def value_in(source: str, name: str):
    """The value the scenario ``source`` (a shipped name or a YAML path) writes at
    ``name`` (a sweep ``NAME``: ``controller.sigma_0``, ``initial.q[1]``), or ``None``
    when the file does not write it."""
    text = _source_path(source).read_text(encoding="utf-8")
    return _value_at(_load_yaml(text), _segments(name))
