"""The claims evaluator (:mod:`diagrams.claims`) on synthetic runs, and the declarations of
every family checked as data (no simulation): each claim has a falsifier, each threshold a
basis, each run and each edit exists in the shipped scenarios."""

import dataclasses as dc
import math

import pytest

from diagrams import claims as cl
from diagrams import experiments, sweep
from diagrams.claims import (Claim, Condition, Falsifier, Probe, ProbeResult, Quantity, Runs,
                             Tuning, evaluate, judge, judge_condition, physical)
from diagrams.falsify import resolve_edits
from diagrams.scenario import load_scenario, parse_scenario, shipped_scenarios


class _Outcome:
    def __init__(self, experiment, variant, metrics, path="", status="ok"):
        self.experiment, self.variant, self.metrics = experiment, variant, metrics
        self.status, self.scenario_path = status, path


def _q(alias="a", key="x", unit="m", discrete=False):
    return Quantity(f"{key} of {alias}", unit, lambda m: m[alias][key], discrete=discrete)


def _claim(*conditions, runs=None, falsifiers=None, tuning=()):
    return Claim(key="t.claim", section="toy", source="Toy, eq. 1", statement="toy claim",
                 runs=runs or {"a": ("exp", "a")}, conditions=conditions,
                 falsifiers=falsifiers or (Falsifier("x zeroed", {"a": ("duration=1",)}),),
                 tuning=tuning)


BASIS = physical("a tolerance")


@pytest.mark.parametrize("op,value,threshold,holds", [
    ("<", 0.5, 1.0, True), ("<", 1.0, 1.0, False), ("<=", 1.0, 1.0, True),
    (">", 2.0, 1.0, True), (">", 1.0, 1.0, False), (">=", 1.0, 1.0, True),
    ("<", 2.0, 1.0, False), (">", 0.5, 1.0, False), ("<", math.nan, 1.0, False),
])
def test_each_comparison_means_what_it_says(op, value, threshold, holds):
    r = judge_condition(Condition(_q(), op, threshold, BASIS), value)
    assert r.holds is holds
    expected_margin = threshold - value if op in ("<", "<=") else value - threshold
    if math.isfinite(value):
        assert r.margin == pytest.approx(expected_margin)


def test_counts_are_exact_and_never_fragile_by_fraction():
    c = Condition(_q(discrete=True), "==", 1, BASIS)
    assert judge_condition(c, 1).holds and not judge_condition(c, 1).fragile
    assert not judge_condition(c, 2).holds and not judge_condition(c, 0).holds
    ge = Condition(_q(discrete=True), ">=", 2, BASIS)
    assert judge_condition(ge, 2).holds and not judge_condition(ge, 2).fragile
    assert not judge_condition(ge, 1).holds
    with pytest.raises(ValueError, match="discrete"):
        Condition(_q(), "==", 1.0, BASIS)


def test_fragile_inside_the_noise_band_or_below_a_fraction_of_the_threshold():
    c = Condition(_q(), ">", 1.0, BASIS)
    # inside the noise band: NOISE_FACTOR x NUMERICAL_NOISE_REL of the value
    band = cl.NOISE_FACTOR * cl.NUMERICAL_NOISE_REL * 1.0
    inside = judge_condition(c, 1.0 + band / 2)
    assert inside.holds and inside.fragile
    small = judge_condition(c, 1.0 + 0.5 * cl.FRAGILE_FRACTION)
    assert small.holds and small.fragile
    clear = judge_condition(c, 1.0 + 2 * cl.FRAGILE_FRACTION)
    assert clear.holds and not clear.fragile
    # a threshold of 0: only the noise band (plus atol) decides
    z = Condition(_q(), "<", 0.0, BASIS, atol=1e-6)
    assert judge_condition(z, -1e-3).holds and not judge_condition(z, -1e-3).fragile
    assert judge_condition(z, -1e-6).fragile


def test_every_condition_must_hold_and_a_missing_run_is_named():
    claim = _claim(Condition(_q("a", "x"), "<", 1.0, BASIS),
                   Condition(_q("b", "y"), ">", 5.0, BASIS),
                   runs={"a": ("exp", "a"), "b": ("exp", "b")})
    good = {"a": {"x": 0.1}, "b": {"y": 10.0}}
    assert judge(claim, good).verdict == "holds"
    # violating either condition alone is enough (an `any` in place of `all` fails here)
    assert judge(claim, {"a": {"x": 2.0}, "b": {"y": 10.0}}).verdict == "does not hold"
    assert judge(claim, {"a": {"x": 0.1}, "b": {"y": 1.0}}).verdict == "does not hold"
    untested = judge(claim, {"a": {"x": 0.1}, "b": None})
    assert untested.verdict == "not tested" and untested.missing == ["exp/b"]
    row = evaluate([claim], Runs([_Outcome("exp", "a", {"x": 0.1})]))[0]
    assert row["verdict"] == "not tested" and "exp/b" in row["measured"]
    assert row["holds"] is None
    # a metric the run lacks: not tested, saying which quantity
    lacking = judge(claim, {"a": {"x": 0.1}, "b": {"z": 1}})
    assert lacking.verdict == "not tested" and "y of b" in lacking.error


def test_failed_runs_are_not_runs():
    claim = _claim(Condition(_q(), "<", 1.0, BASIS))
    rows = evaluate([claim], Runs([_Outcome("exp", "a", {"x": 0.1}, status="diverged: t=1")]))
    assert rows[0]["verdict"] == "not tested"


def test_a_falsifier_is_judged_on_its_probes_and_flips_only_to_does_not_hold():
    claim = _claim(Condition(_q(), "<", 1.0, BASIS),
                   falsifiers=(Falsifier("x made large", {"a": ("controller.k=0",)}),))
    runs = Runs([_Outcome("exp", "a", {"x": 0.1}, path="a.yaml")])
    probe = Probe("a.yaml", ("controller.k=0",))
    assert cl.plan_probes([claim], runs) == [probe]
    flipped = evaluate([claim], runs, {probe: ProbeResult("ok", {"x": 3.0})})[0]
    assert flipped["falsifiers"][0]["flipped"] is True
    assert flipped["falsifiers"][0]["verdict"] == "does not hold"
    kept = evaluate([claim], runs, {probe: ProbeResult("ok", {"x": 0.5})})[0]
    assert kept["falsifiers"][0]["flipped"] is False
    # a perturbed run that fails is not a flip: the claim is then not tested
    broken = evaluate([claim], runs, {probe: ProbeResult("diverged: t = 0.1", {})})[0]
    assert broken["falsifiers"][0]["verdict"] == "not tested"
    assert broken["falsifiers"][0]["flipped"] is False
    assert "diverged" in broken["falsifiers"][0]["status"]
    notrun = evaluate([claim], runs)[0]
    assert notrun["falsifiers"][0]["verdict"] == "not run"
    assert notrun["falsifiers"][0]["flipped"] is None


def test_a_claim_that_holds_only_at_the_shipped_tuning_is_fragile():
    claim = _claim(Condition(_q(), "<", 1.0, BASIS),
                   tuning=(Tuning("controller.k", ("a",), factors=(0.3, 3.0)),))
    runs = Runs([_Outcome("exp", "a", {"x": 0.1}, path="a.yaml")])
    low, high = (Probe("a.yaml", (f"controller.k*={f!r}",)) for f in (0.3, 3.0))
    assert set(cl.plan_probes([claim], runs, falsifiers=False)) == {low, high}
    both = {low: ProbeResult("ok", {"x": 0.2}), high: ProbeResult("ok", {"x": 0.3})}
    row = evaluate([claim], runs, both)[0]
    assert row["verdict"] == "holds" and row["tuning"][0]["holds_over"].startswith("2 of 2")
    one = {low: ProbeResult("ok", {"x": 0.2}), high: ProbeResult("ok", {"x": 5.0})}
    row = evaluate([claim], runs, one)[0]
    assert row["verdict"] == "fragile"
    assert any("×3" in why for why in row["fragile_because"])


def test_declarations_are_checked_when_made():
    with pytest.raises(ValueError, match="no falsifier"):
        Claim("k", "s", "src", "st", {"a": ("e", "v")}, (Condition(_q(), "<", 1, BASIS),), ())
    with pytest.raises(ValueError, match="unknown runs"):
        _claim(Condition(_q(), "<", 1.0, BASIS),
               falsifiers=(Falsifier("x", {"zz": ("duration=1",)}),))
    with pytest.raises(ValueError, match="Basis.kind"):
        cl.Basis("because", "x")
    with pytest.raises(ValueError, match="op"):
        Condition(_q(), "=<", 1.0, BASIS)
    claim = _claim(Condition(_q(), "<", 1.0, BASIS))
    with pytest.raises(ValueError, match="twice"):
        evaluate([claim, claim], Runs([]))


def test_a_factor_edit_multiplies_the_files_own_value(tmp_path):
    path = shipped_scenarios()["wu_lin_ex1_drrac"]
    assert sweep.value_in(str(path), "controller.K_P") == 64
    assert resolve_edits(str(path), ["controller.K_P*=0.5", "duration=1"]) == [
        "controller.K_P=32.0", "duration=1"]
    with pytest.raises(Exception, match="controller.nothing"):
        resolve_edits(str(path), ["controller.nothing*=2"])


# ----------------------------------------------------------------------------- declarations

CLAIMS = cl.declared(experiments.families())
SHIPPED = {}
for _stem, _path in shipped_scenarios().items():
    _s = load_scenario(str(_path))
    SHIPPED.setdefault((_s.experiment, _s.variant), str(_path))


def test_every_family_with_a_document_declares_claims_with_unique_keys():
    keys = [c.key for c in CLAIMS]
    assert len(keys) == len(set(keys))
    sections = {c.section for c in CLAIMS}
    for module in experiments.families():
        if module.SOURCE.key != "foundation":  # the toolkit's own PD loop: no document
            assert module.SOURCE.key in sections, module.__name__
        assert not hasattr(module, "claims"), f"{module.__name__}: claims() is gone, use CLAIMS"


@pytest.mark.parametrize("claim", CLAIMS, ids=lambda c: c.key)
def test_each_declared_claim_names_shipped_runs_and_valid_edits(claim):
    for alias, run in claim.runs.items():
        assert run in SHIPPED, f"{claim.key}: run {alias} = {run} is not a shipped scenario"
    for condition in claim.conditions:
        assert condition.basis.text.strip()
    assert claim.falsifiers
    for f in claim.falsifiers:
        for alias, edits in f.edits.items():
            path = SHIPPED[claim.runs[alias]]
            plan = sweep.plan_sweep(path, resolve_edits(path, edits))
            assert not plan.variants[0].error, (claim.key, edits, plan.variants[0].error)
            edited = parse_scenario(plan.variants[0].text, name=plan.name,
                                    base_dir=plan.base_dir)
            assert edited != load_scenario(path), f"{claim.key}: {edits} changes nothing"
    for t in claim.tuning:
        for alias in t.runs:
            path = SHIPPED[claim.runs[alias]]
            if not t.values:
                assert sweep.value_in(path, t.param) is not None, (claim.key, t.param)


def test_a_loosened_declaration_is_judged_by_its_new_threshold():
    claim = _claim(Condition(_q(), "<", 1.0, BASIS))
    looser = dc.replace(claim, conditions=tuple(
        dc.replace(c, threshold=c.threshold * 10) for c in claim.conditions))
    assert looser.key == claim.key and looser.conditions != claim.conditions
    assert judge(claim, {"a": {"x": 5.0}}).verdict == "does not hold"
    assert judge(looser, {"a": {"x": 5.0}}).verdict == "holds"
