"""The seam between a scenario and a diagram: a family is one module, registered once.

A toy family is written here as one module (a first-order joint-velocity servo law on the
planar two-link arm), registered through ``python -m diagrams --family MODULE``, and run
with its own YAML tag: it must appear in ``list``, in the run's files and in the report
with its claim row, without any other file of the project changed.
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest

from diagrams import experiments
from diagrams.errors import ScenarioError, from_parameter
from diagrams.scenario import parse_scenario, scenario_schema

TOY_FAMILY = textwrap.dedent('''
    """Toy family: joint damping only, tau = -b v (the arm falls and settles)."""
    import dataclasses as dc

    import numpy as np
    from pydrake.systems.framework import LeafSystem

    from diagrams import plots
    from diagrams.builders import add_constant, begin_loop, close_loop
    from diagrams.errors import ScenarioError
    from diagrams.claims import Claim, Condition, Falsifier, Quantity, physical
    from diagrams.experiments.common import SourceDocument, initial_state

    SOURCE = SourceDocument("toy_document", "A toy document", "Nobody, Toys, 2026.")


    @dc.dataclass
    class ToyDamper:
        b: float = 5.0

        def validate(self):
            if not self.b > 0:
                raise ScenarioError("controller.b", f"expected a damping > 0, got {self.b!r}")


    CONFIG = ToyDamper


    class Damper(LeafSystem):
        def __init__(self, n, b):
            super().__init__()
            self.DeclareVectorInputPort("estimated_state", 2 * n)
            self.DeclareVectorInputPort("unused", 1)
            self._n, self._b = n, b
            self.DeclareVectorOutputPort("generalized_force", n, self._calc)

        def _calc(self, context, output):
            x = self.get_input_port(0).Eval(context)
            output.SetFromVector(-self._b * x[self._n:])


    def build(scenario, meshcat=None):
        start = begin_loop(scenario.robot.source(), gravity=scenario.robot.gravity,
                           with_model=False)
        n = start.plant.num_velocities()
        x0 = initial_state(scenario, start.plant, start.robot)
        controller = start.builder.AddSystem(Damper(n, scenario.controller.b))
        desired = add_constant(start.builder, [0.0], "unused")
        return close_loop(start, controller, desired, "unused", x0[:n], x0[n:],
                          log_period=scenario.simulation.log_period, meshcat=meshcat)


    def metrics(scenario, built, result):
        v = result["state"].data[:, built.plant.num_positions():]
        return {"final_speed": float(np.linalg.norm(v[-1]))}


    def figures(scenario, built, result):
        fig, axes = plots.figure()
        axes[0, 0].plot(result["state"].t, result["state"].data[:, 0])
        return {"q1": fig}


    CLAIMS = (Claim(
        key="toy.settles", section=SOURCE.key, source="Toy, eq. 1",
        statement="a damped arm comes to rest",
        runs={"run": ("toy_experiment", "settle")},
        conditions=(Condition(Quantity("final speed", "rad/s",
                                       lambda m: m["run"]["final_speed"]), "<", 0.1,
                              physical("0.1 rad/s: at rest for a toy")),),
        falsifiers=(Falsifier("the damping nearly removed", {"run": ("controller.b=0.001",)}),)),)
''')

TOY_SCENARIO = """
name: toy_run
description: toy family on the planar two-link arm
experiment: toy_experiment
variant: settle
robot: {name: planar_2link}
controller: !ToyDamper {b: 4.0}
initial: {q: [30, 10], v: [120, -60]}
duration: 3.0
"""


@pytest.fixture
def toy(tmp_path):
    (tmp_path / "toy_family.py").write_text(TOY_FAMILY)
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    (scenarios / "toy_run.yaml").write_text(TOY_SCENARIO)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path)] + sys.path))
    return tmp_path, scenarios, env


def _cli(args, env, cwd):
    return subprocess.run([sys.executable, "-m", "diagrams", "--family", "toy_family", *args],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=300)


def test_a_family_in_one_module_runs_lists_and_reports(toy):
    tmp_path, scenarios, env = toy
    listed = _cli(["list", "--scenarios", str(scenarios)], env, tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert "toy_run" in listed.stdout and "toy family on the planar" in listed.stdout

    run = _cli(["run", str(scenarios / "toy_run.yaml"), "--out", str(tmp_path / "run")],
               env, tmp_path)
    assert run.returncode == 0, run.stderr
    record = json.loads((tmp_path / "run" / "toy_run" / "metrics.json").read_text())
    assert record["status"] == "ok" and record["experiment"] == "toy_experiment"
    # the damper really brings the arm to rest (physics, not just "it ran")
    assert record["final_speed"] < 0.1
    assert (tmp_path / "run" / "toy_run" / "q1.png").is_file()

    rep = _cli(["reproduce", "--scenarios", str(scenarios), "--out", str(tmp_path / "rep")],
               env, tmp_path)
    assert rep.returncode == 0, rep.stderr
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert [c["claim"] for c in summary["claims"]] == ["a damped arm comes to rest"]
    row = summary["claims"][0]
    assert row["holds"] is True and row["verdict"] == "holds"
    # the family's own falsifier ran on its own scenario file, and flipped the claim
    [falsifier] = row["falsifiers"]
    assert falsifier["verdict"] == "does not hold" and falsifier["flipped"] is True
    assert "A toy document" in (tmp_path / "rep" / "index.html").read_text()
    page = (tmp_path / "rep" / "report.toy_document.html").read_text()
    assert "A toy document" in page and "Nobody, Toys, 2026." in page
    assert "a damped arm comes to rest" in page


def test_an_unregistered_tag_is_a_field_error_and_the_toy_tag_a_config_error(toy):
    tmp_path, scenarios, env = toy
    without = subprocess.run([sys.executable, "-m", "diagrams", "run",
                              str(scenarios / "toy_run.yaml"), "--out", str(tmp_path / "o")],
                             capture_output=True, text=True, env=env, timeout=300)
    assert without.returncode == 2
    assert "controller: unknown tag '!ToyDamper'" in without.stderr
    bad = scenarios / "bad.yaml"
    bad.write_text(TOY_SCENARIO.replace("b: 4.0", "b: -1"))
    refused = _cli(["run", str(bad), "--out", str(tmp_path / "o")], env, tmp_path)
    assert refused.returncode == 2
    assert refused.stderr.strip() == f"error: {bad}:7:28: controller.b: expected a damping > 0, got -1.0"


def test_schema_controller_union_is_derived_from_the_registry():
    import typing

    hint = {f.name: f.type for f in __import__("dataclasses").fields(scenario_schema())}
    tags = {t.__name__ for t in typing.get_args(hint["controller"])}
    assert tags == {m.CONFIG.__name__ for m in experiments.families()}
    assert set(experiments.sources()) == {m.SOURCE.key for m in experiments.families()}


def test_register_refuses_incomplete_or_clashing_modules():
    import types

    incomplete = types.ModuleType("incomplete")
    with pytest.raises(ValueError, match=r"missing \['CONFIG'"):
        experiments.register(incomplete)
    clash = types.ModuleType("clash")
    for name in ("SOURCE", "build", "metrics", "figures"):
        setattr(clash, name, getattr(experiments.families()[0], name))
    clash.CONFIG = experiments.families()[0].CONFIG
    with pytest.raises(ValueError, match="already used"):
        experiments.register(clash)


def test_internal_fields_cannot_be_set_from_a_file():
    text = TOY_SCENARIO.replace("!ToyDamper {b: 4.0}", "!JointPd {}").replace(
        "duration: 3.0", "duration: 3.0\nbase_dir: /elsewhere")
    with pytest.raises(ScenarioError, match="base_dir: unknown field") as info:
        parse_scenario(text, "x")
    assert info.value.field == "base_dir"


def test_parameter_errors_map_to_scenario_fields_as_data():
    from systems.common.validation import ParameterError

    exc = from_parameter(ParameterError("orientation", "expected one of [...]"), "controller",
                         {"orientation": "orientation_error"})
    assert exc.field == "controller.orientation_error"
    assert str(exc) == "controller.orientation_error: expected one of [...]"
    plain = from_parameter(ValueError("something odd\nsecond line"), "controller")
    assert plain.field == "controller" and str(plain) == "controller: something odd"
