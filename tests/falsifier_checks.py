"""Every claim can fail, and every condition of it is tested on its own: the checks that
``tests/test_falsifiers_<family>.py`` run on one family's claims each.

One run of :func:`diagrams.falsify.collect` per family (every scenario a claim needs, as
shipped, reusing the shipped runs earlier tests of the session made, and every falsifier's
probe of the claims that hold as shipped) feeds two kinds of test:

* **falsifiers flip**: each falsifier (a perturbation that removes the physics the claim is
  about) makes a claim that holds as shipped come out ``does not hold``, with the perturbed
  runs still ``ok``;
* **each condition alone**: from the shipped metrics, one metric entry the condition reads
  is moved until that condition fails *just past* its threshold while the claim's other
  conditions still hold; the claim must then be ``does not hold``; and the same condition
  loosened by a little more than that distance must hold on those metrics, so a threshold
  loosened, an operator turned round or a condition dropped fails this test.
  A claim that does not hold as shipped is first repaired the same way (each failing
  condition moved just inside its threshold), so its conditions are tested too.
"""

from __future__ import annotations

import copy
import dataclasses as dc
import math
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import pytest
from conftest import shipped_runs_so_far

from diagrams import experiments
from diagrams.claims import Claim, ProbeResult, declared, evaluate, judge, judge_condition
from diagrams.falsify import collect
from diagrams.scenario import shipped_scenarios

def section_claims(section: str) -> List[Claim]:
    """The declared claims of one family (by its ``SOURCE.key``)."""
    return [c for c in declared(experiments.families()) if c.section == section]


def collect_section(section: str, jobs: int = 1):
    """``(claims, runs, results, rows)`` of one family's claims (see the module docstring)."""
    known = {str(Path(shipped_scenarios()[name]).resolve()): ProbeResult(result.status, metrics)
             for name, (_, result, metrics) in shipped_runs_so_far().items()}
    claims, runs, results = collect(jobs=jobs, holding_only=True, known=known,
                                    sections=[section])
    rows = {r["key"]: r for r in evaluate(claims, runs, results)}
    return claims, runs, results, rows


def _metrics(claim: Claim, runs) -> Dict[str, Optional[dict]]:
    return {a: copy.deepcopy(runs.metrics(*r)) for a, r in claim.runs.items()}


def check_every_falsifier_flips_its_claim(collected, claim):
    _, _, _, rows = collected
    row = rows[claim.key]
    assert row["verdict"] != "not tested", f"{claim.key}: {row['measured']}"
    if row["verdict"] == "does not hold":
        pytest.skip(f"{claim.key} does not hold as shipped: {row['measured']}")
    for f in row["falsifiers"]:
        assert not f["status"], f"{claim.key}: the perturbed run failed: {f['status']}"
        assert f["verdict"] == "does not hold", (claim.key, f["why"], f.get("measured"))
        assert f["flipped"] is True


# ----------------------------------------------------------------------------- one condition


class _Recorder(dict):
    """A metrics dict that records the keys read."""

    def __init__(self, data, seen, alias):
        super().__init__(data)
        self._seen, self._alias = seen, alias

    def __getitem__(self, key):
        self._seen.append((self._alias, key))
        return super().__getitem__(key)

    def get(self, key, default=None):
        if key in self:
            self._seen.append((self._alias, key))
        return super().get(key, default)


def _read_keys(condition, metrics) -> List[Tuple[str, str]]:
    seen: List[Tuple[str, str]] = []
    wrapped = {a: _Recorder(m, seen, a) if m is not None else None for a, m in metrics.items()}
    condition.quantity.of(wrapped)
    return list(dict.fromkeys(seen))


def _leaves(value, path=()):
    """Paths to the numeric leaves of a metric value (a number, a list, a table)."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            yield from _leaves(v, path + (i,))
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, path + (k,))


def _get(value, path):
    for p in path:
        value = value[p]
    return value


def _set(metrics, alias, key, path, x):
    out = copy.deepcopy(metrics)
    if not path:
        out[alias][key] = x
    else:
        node = out[alias][key]
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = x
    return out


def _results(claim, metrics):
    out = []
    for c in claim.conditions:
        try:
            out.append(judge_condition(c, float(c.quantity.of(metrics))))
        except (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError):
            return None
    return out


def _window(result) -> float:
    c = result.condition
    if c.quantity.discrete:
        return 1.0
    return max(0.05 * abs(c.threshold), 2 * result.band, 1e-12)


def _near(claim, metrics, index, want_holds, frozen=frozenset(), others_free=False):
    """Metrics where condition ``index`` just fails (``want_holds`` False: by at most its
    window) or clearly holds (True), found by moving one numeric leaf the condition reads
    (not one of ``frozen`` ``(alias, key)``), by bisection between its value and a value
    past the threshold; every other condition keeps its verdict unless ``others_free``."""
    keep = [r.holds for r in _results(claim, metrics)]
    condition = claim.conditions[index]

    def good(rs):
        if rs is None:
            return False
        if not others_free and any(rs[j].holds != keep[j] for j in range(len(rs))
                                   if j != index):
            return False
        r = rs[index]
        if want_holds:
            return r.holds and not r.fragile
        return (not r.holds) and math.isfinite(r.margin) and -r.margin <= _window(r)

    for alias, key in _read_keys(condition, metrics):
        if (alias, key) in frozen:
            continue
        for path in list(_leaves(metrics[alias][key])):
            leaf = _get(metrics[alias][key], path)
            x0 = float(leaf)
            as_int = isinstance(leaf, int) or hasattr(leaf, "dtype") and leaf.dtype.kind in "iu"
            candidates = [x0 * f for f in (2, 4, 10, 1e2, 1e3, 1e6, 0.5, 0.1, 1e-2, 1e-3,
                                           1e-6, 0.0, -1.0, -10.0)]
            candidates += [x0 + d for d in (1, -1, 10, -10, 1e3, -1e3)]

            def at(x):
                return _set(metrics, alias, key, path, int(round(x)) if as_int else x)

            for x1 in candidates:
                rs = _results(claim, at(x1))
                if rs is None or rs[index].holds != want_holds:
                    continue
                lo, hi = x0, x1   # lo: the condition as at x0, hi: as wanted
                for _ in range(100):
                    if good(_results(claim, at(hi))):
                        return at(hi)
                    if as_int and abs(hi - lo) <= 1:
                        break
                    mid = round((lo + hi) / 2) if as_int else (lo + hi) / 2
                    rs = _results(claim, at(mid))
                    if rs is None:
                        break
                    if rs[index].holds == want_holds:
                        hi = mid
                    else:
                        lo = mid
    return None


def _numeric_leaves(claim, metrics):
    """``(alias, key, path)`` of every numeric leaf any condition of ``claim`` reads."""
    out = []
    for c in claim.conditions:
        for alias, key in _read_keys(c, metrics):
            for path in _leaves(metrics[alias][key]):
                if (alias, key, path) not in out:
                    out.append((alias, key, path))
    return out


def _violate(claim, metrics, index) -> Optional[dict]:
    """Metrics where condition ``index`` alone fails just past its threshold: one leaf it
    reads moved; when that also breaks another condition (they share a quantity's
    physics, e.g. coarse/fine and coarse/thesis), that one is repaired by moving a leaf
    condition ``index`` does not read; failing that, a second leaf any condition reads is
    set over a grid first (the two-leaf case: a ratio below its threshold while each of
    its terms stays inside its own bounds)."""
    found = _near(claim, metrics, index, want_holds=False)
    if found is not None:
        return found
    for alias, key, path in _numeric_leaves(claim, metrics):
        x0 = float(_get(metrics[alias][key], path))
        for factor in (0.5, 2.0, 0.25, 4.0, 0.1, 10.0, 0.7, 1.4, 0.35, 2.8, 0.05, 20.0):
            moved = _set(metrics, alias, key, path, x0 * factor)
            rs = _results(claim, moved)
            if rs is None or not all(r.holds for j, r in enumerate(rs) if j != index):
                continue
            frozen = frozenset({(alias, key)}) if rs[index].holds else frozenset()
            found = _near(claim, moved, index, want_holds=False, frozen=frozen)
            if found is not None:
                return found
    frozen = frozenset(_read_keys(claim.conditions[index], metrics))
    moved = _near(claim, metrics, index, want_holds=False, others_free=True)
    if moved is None:
        return None
    for j, r in enumerate(_results(claim, moved)):
        if j != index and not r.holds:
            moved = _near(claim, moved, j, want_holds=True, frozen=frozen)
            if moved is None:
                return None
    rs = _results(claim, moved)
    ok = all(r.holds for j, r in enumerate(rs) if j != index) and not rs[index].holds
    return moved if ok else None


def _loosened(condition, distance):
    """``condition`` loosened by ``distance`` in its quantity's unit (``==`` becomes a
    one-sided comparison)."""
    if condition.op == "==":
        return None
    step = distance if condition.op in ("<", "<=") else -distance
    return dc.replace(condition, threshold=condition.threshold + step)


def check_each_condition_alone_can_make_its_claim_fail(collected, claim):
    _, runs, _, rows = collected
    metrics = _metrics(claim, runs)
    assert all(m is not None for m in metrics.values()), rows[claim.key]["measured"]
    # a claim that does not hold as shipped: first moved just inside every threshold
    results = _results(claim, metrics)
    for i, r in enumerate(results):
        if not r.holds or r.fragile:
            repaired = _near(claim, metrics, i, want_holds=True)
            assert repaired is not None, f"{claim.key}: condition {i} cannot be repaired alone"
            metrics = repaired
    assert judge(claim, metrics).verdict == "holds", claim.key
    for i, condition in enumerate(claim.conditions):
        violated = _violate(claim, metrics, i)
        assert violated is not None, (
            f"{claim.key}: no single metric moves '{condition.text}' just past its threshold "
            "while the other conditions hold")
        assert judge(claim, violated).verdict == "does not hold", (claim.key, condition.text)
        r = _results(claim, violated)[i]
        loose = _loosened(condition, 2 * abs(r.margin) + 0.5 * _window(r))
        if loose is not None:
            assert judge_condition(loose, r.value).holds, (claim.key, condition.text)
        # dropping the condition lets the violation through
        if len(claim.conditions) > 1:
            dropped = dc.replace(claim, conditions=claim.conditions[:i] + claim.conditions[i + 1:])
            assert judge(dropped, violated).verdict in ("holds", "fragile"), claim.key


def family_tests(section: str):
    """The fixture and the two tests of one family's falsifier module:
    ``collected, test_every_falsifier_flips_its_claim,
    test_each_condition_alone_can_make_its_claim_fail = family_tests(SECTION)``."""
    claims = section_claims(section)

    @pytest.fixture(scope="module")
    def collected():
        return collect_section(section)

    @pytest.mark.parametrize("claim", claims, ids=lambda c: c.key)
    def test_every_falsifier_flips_its_claim(collected, claim):
        check_every_falsifier_flips_its_claim(collected, claim)

    @pytest.mark.parametrize("claim", claims, ids=lambda c: c.key)
    def test_each_condition_alone_can_make_its_claim_fail(collected, claim):
        check_each_condition_alone_can_make_its_claim_fail(collected, claim)

    return (collected, test_every_falsifier_flips_its_claim,
            test_each_condition_alone_can_make_its_claim_fail)
