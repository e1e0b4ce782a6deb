"""Property test of bad input (issue 9): mutated copies of the shipped scenarios are either
refused with a one-line message naming a field of the schema, or run to a status; nothing
else (no other exception, no hang).

Every shipped scenario that loads as shipped is a seed (whatever families are registered).
A case mutates a parsed copy (types, huge, NaN and infinite values, unknown, missing and
renamed keys, another family's tag, shared values written as aliases, nesting, list
lengths) and/or its text (duplicate keys, tags, alias bombs, encodings, stray bytes). Every
case is loaded from a file as the command line would; a case that loads is built and its
size checked against its budget; a sampled subset is simulated (duration forced to at most
0.02 s). Hypothesis runs derandomized (a fixed seed): 2,060 cases.
"""

import copy
import dataclasses as dc
import math
import re
import signal
import time
import typing
from typing import Dict, List, Union

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from diagrams import experiments
from diagrams.errors import ScenarioError
from diagrams.execution import execute
from diagrams.scenario import check_run_size, load_scenario, scenario_schema, shipped_scenarios

SETTINGS = dict(derandomize=True, deadline=None, database=None, print_blob=False,
                suppress_health_check=list(HealthCheck))
#: Wall-clock bound of one case (load and build; a simulated case).
LOAD_S, RUN_S = 5.0, 20.0
#: Simulated time of the cases that run.
RUN_DURATION_S = 0.02


class Tagged:
    """A YAML mapping with a tag (``!JointPd {...}``), kept through a load and a dump."""

    def __init__(self, tag, value):
        self.tag, self.value = tag, value


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    pass


class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    pass


_Loader.add_multi_constructor("!", lambda loader, suffix, node: Tagged(
    "!" + suffix, loader.construct_mapping(node, deep=True)))
_Dumper.add_representer(Tagged, lambda dumper, data: dumper.represent_mapping(
    data.tag, data.value))


def _seeds() -> Dict[str, str]:
    out = {}
    for name, path in shipped_scenarios().items():
        try:
            load_scenario(str(path))
        except ScenarioError:
            continue  # e.g. a family not registered here: not a seed
        out[name] = path.read_text(encoding="utf-8")
    return out


SEEDS = _seeds()
TAGS = ["!" + c.__name__ for c in experiments.controller_configs()] + ["!Nope", "!!map"]
SPECIAL = [float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 10 ** 400, 1e-300, 0,
           -1, -0.5, 2 ** 63, True, False, None, "", "x" * 300, "\u00fc\u540d", [], {},
           [1, 2, 3], {"a": 1}, [[1.0]], "1e3", 3.5, 1e12, [0.0] * 1500, "nan", ".inf"]
VALUES = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10 ** 20, max_value=10 ** 20),
    st.text(max_size=12),
    st.lists(st.floats(min_value=-1e3, max_value=1e3), max_size=8),
)


def _slots(tree):
    """Every ``(container, key)`` of a parsed tree (tagged mappings seen through)."""
    found, stack = [], [tree]
    while stack:
        node = stack.pop()
        node = node.value if isinstance(node, Tagged) else node
        if isinstance(node, dict):
            items = list(node.items())
        elif isinstance(node, list):
            items = list(enumerate(node))
        else:
            continue
        for key, value in items:
            found.append((node, key))
            stack.append(value)
    return found


def _mappings(tree):
    return [tree] + [c[k].value if isinstance(c[k], Tagged) else c[k] for c, k in _slots(tree)
                     if isinstance(c[k], (dict, Tagged))]


def _nested(depth):
    value = [1.0]
    for _ in range(depth):
        value = [value]
    return value


def mutate_tree(draw, tree) -> None:
    kind = draw(st.sampled_from(["value", "value", "value", "unknown_key", "delete_key",
                                 "rename_key", "tag", "alias", "nest", "deep", "length"]))
    slots = _slots(tree)
    container, key = draw(st.sampled_from(slots))
    if kind == "value":  # a copy: the sampled lists are shared, never to be mutated
        container[key] = copy.deepcopy(draw(VALUES))
    elif kind == "unknown_key":
        mapping = draw(st.sampled_from(_mappings(tree)))
        mapping[draw(st.sampled_from(["speed", "_hidden", "base_dir", "Duration", "K_Q",
                                      "x" * 80]))] = copy.deepcopy(draw(VALUES))
    elif kind == "delete_key":
        mapping = draw(st.sampled_from(_mappings(tree)))
        if mapping:
            del mapping[draw(st.sampled_from(sorted(mapping, key=str)))]
    elif kind == "rename_key":
        mapping = draw(st.sampled_from(_mappings(tree)))
        if mapping:
            old = draw(st.sampled_from(sorted(mapping, key=str)))
            mapping[str(old) + draw(st.sampled_from(["_", "s", "2"]))] = mapping.pop(old)
    elif kind == "tag":
        tagged = [c[k] for c, k in slots if isinstance(c[k], Tagged)]
        if tagged:
            draw(st.sampled_from(tagged)).tag = draw(st.sampled_from(TAGS))
        else:
            container[key] = Tagged(draw(st.sampled_from(TAGS)), {})
    elif kind == "alias":  # a shared object is written once with an anchor, then as *alias
        other_container, other_key = draw(st.sampled_from(slots))
        shared = other_container[other_key]
        if not any(c is container for c, _ in _slots({"v": shared})) and shared is not container:
            container[key] = shared  # (never an ancestor: no cycle)
    elif kind == "nest":
        container[key] = draw(st.sampled_from([[container[key]], {"value": container[key]}]))
    elif kind == "deep":
        container[key] = _nested(draw(st.sampled_from([3, 20, 60])))
    else:
        lists = [c[k] for c, k in slots if isinstance(c[k], list)]
        if lists:
            target = draw(st.sampled_from(lists))
            size = draw(st.sampled_from([0, 1, 2, 3, 7, 40, 1200]))
            items = (target * size)[:size] if target else [0.0] * size
            target[:] = items


def mutate_text(draw, text: str, force: bool = False) -> bytes:
    kinds = ["duplicate", "tag", "bomb", "utf16", "bom", "latin1", "nul", "control",
             "truncate", "indent"]
    kind = draw(st.sampled_from(kinds if force else ["none"] * 4 + kinds))
    lines = text.splitlines(keepends=True)
    if kind == "duplicate":
        keys = [line for line in lines if re.match(r"^\w+:", line)]
        if keys:
            text += draw(st.sampled_from(keys)).rstrip("\n") + "\n"
    elif kind == "tag":
        spots = [m.end() for m in re.finditer(r": ", text)]
        if spots:
            at = draw(st.sampled_from(spots))
            tag = draw(st.sampled_from(["!Foo ", "!!str ", "!!int ", "!!float ", "!!binary ",
                                        "!!python/object:os.system ", "!!set ", TAGS[0] + " "]))
            text = text[:at] + tag + text[at:]
    elif kind == "bomb":
        bomb = ["b0: &b0 [x, x, x, x, x, x, x, x, x, x]"]
        bomb += [f"b{i}: &b{i} [" + ", ".join([f"*b{i - 1}"] * 10) + "]" for i in range(1, 7)]
        text = "\n".join(bomb) + "\n" + text
    elif kind == "utf16":
        return text.encode("utf-16")
    elif kind == "bom":
        return b"\xef\xbb\xbf" + text.encode("utf-8")
    elif kind == "latin1":
        return text.replace("description: ", "description: caf\u00e9 ").encode("latin-1",
                                                                                errors="replace")
    elif kind == "nul":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + "\x00" + text[at:]
    elif kind == "control":
        at = draw(st.integers(0, len(text)))
        stray = draw(st.sampled_from(["\x1b", "\x7f", "\t", "\r", "\u2028"]))
        text = text[:at] + stray + text[at:]
    elif kind == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    elif kind == "indent":
        if lines:
            i = draw(st.integers(0, len(lines) - 1))
            lines[i] = "   " + lines[i]
            text = "".join(lines)
    return text.encode("utf-8")


@st.composite
def cases(draw, run=False, force_text=False):
    """``(seed name, file bytes)``: 1-2 mutations of the tree (0-2 for a run; 0-1 with
    ``force_text``), then maybe a mutation of the text (always with ``force_text``; never
    for a run)."""
    name = draw(st.sampled_from(sorted(SEEDS)))
    tree = yaml.load(SEEDS[name], Loader=_Loader)
    for _ in range(draw(st.integers(0 if run or force_text else 1, 1 if force_text else 2))):
        mutate_tree(draw, tree)
    duration = tree.get("duration") if isinstance(tree, dict) else None
    if run and isinstance(duration, (int, float)) and not isinstance(duration, bool) \
            and math.isfinite(duration) and duration > RUN_DURATION_S:
        tree["duration"] = RUN_DURATION_S
    text = yaml.dump(tree, Dumper=_Dumper, allow_unicode=True, width=10 ** 6)
    if run and "duration" not in text:
        text += f"duration: {RUN_DURATION_S}\n"
    return name, text.encode("utf-8") if run else mutate_text(draw, text, force=force_text)


# ----------------------------------------------------------------- what an error must name


_TOKEN = re.compile(r"\.?([A-Za-z_]\w*)|\[(-?\d+)\]|\[('(?:[^'\\]|\\.)*'|\"[^\"]*\")\]")


def _unwrap(t):
    while typing.get_origin(t) is Union:
        options = [a for a in typing.get_args(t) if a is not type(None)]
        if len(options) != 1:
            return options
        t = options[0]
    return [t]


def names_a_schema_field(field: str) -> bool:
    """Whether ``field`` (``controller.strategies[0].kind``, ``robot.packages['a']``) is a
    path of the scenario schema (``scenario`` is the whole file)."""
    if field == "scenario":
        return True
    current = [scenario_schema()]
    pos = 0
    while pos < len(field):
        m = _TOKEN.match(field, pos)
        if m is None:
            return False
        pos = m.end()
        nxt = []
        for t in (u for c in current for u in _unwrap(c)):
            origin, args = typing.get_origin(t), typing.get_args(t)
            if m.group(1) and dc.is_dataclass(t):
                hints = typing.get_type_hints(t)
                if m.group(1) in hints and not any(
                        f.name == m.group(1) and f.metadata.get("internal") for f in dc.fields(t)):
                    nxt.append(hints[m.group(1)])
            elif m.group(2) and origin in (list, List):
                nxt.append(args[0])
            elif m.group(3) and origin in (dict, Dict):
                nxt.append(args[1])
        if not nxt:
            return False
        current = nxt
    return True


def _parent(field: str) -> str:
    tokens = [m.group(0) for m in _TOKEN.finditer(field)]
    return "".join(tokens[:-1]).lstrip(".") or "scenario"


def _refusal_is_good(error: ScenarioError, text) -> None:
    """One line of at most 400 characters naming a field of the schema (an unknown key
    is named as it is, in a mapping of the schema)."""
    message = str(error)
    assert "\n" not in message and len(message) <= 400, (message[:500], text[:300])
    field = error.field
    if error.detail.startswith(("unknown field", "duplicate key")):
        field = _parent(field)
    assert error.field and names_a_schema_field(field), (message, text[:300])


def _overtime(signum, frame):
    raise TimeoutError("a case took longer than its bound")


def _check(case, tmp_path, run: bool) -> None:
    name, data = case
    path = tmp_path / f"{name}.yaml"
    path.write_bytes(data)
    # the bound is on this process's CPU time (the suite shares its cores with other
    # processes); a hang is caught on the wall clock, at a wider margin
    start = time.process_time()
    bound = RUN_S if run else LOAD_S
    previous = signal.signal(signal.SIGALRM, _overtime)  # a hang fails, naming the case
    signal.setitimer(signal.ITIMER_REAL, 6 * bound)
    try:
        scenario = load_scenario(str(path))
        if run:
            built, result, _ = execute(scenario)
            assert isinstance(result.status, str) and result.status, result.status
            assert result.status == "ok" or result.status.split(":")[0] in (
                "diverged", "bound", "failed", "budget", "outside envelope"), result.status
        else:
            built = experiments.family(scenario).build(scenario)
            check_run_size(scenario, built.diagram)
    except ScenarioError as error:
        _refusal_is_good(error, data)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    elapsed = time.process_time() - start
    assert elapsed < bound, (name, elapsed, data[:300])


def test_the_seeds_are_the_loadable_shipped_scenarios():
    assert len(SEEDS) >= 30 and "puma_pd_gravity" in SEEDS
    assert names_a_schema_field("controller.strategies[0].kind")
    assert names_a_schema_field("robot.packages['a']")
    assert not names_a_schema_field("controller.X_1") and not names_a_schema_field("t_step")
    assert _parent("controller.strategies[0].kind") == "controller.strategies[0]"
    assert _parent("speed") == "scenario"


@settings(max_examples=1500, **SETTINGS)
@given(case=cases())
def test_mutated_scenarios_are_refused_naming_a_field_or_build(case, tmp_path_factory):
    _check(case, tmp_path_factory.getbasetemp(), run=False)


@settings(max_examples=500, **SETTINGS)
@given(case=cases(force_text=True))
def test_mutated_texts_are_refused_naming_a_field_or_build(case, tmp_path_factory):
    _check(case, tmp_path_factory.getbasetemp(), run=False)


@settings(max_examples=60, **SETTINGS)
@given(case=cases(run=True))
def test_mutated_scenarios_that_load_run_to_a_status(case, tmp_path_factory):
    _check(case, tmp_path_factory.getbasetemp(), run=True)
