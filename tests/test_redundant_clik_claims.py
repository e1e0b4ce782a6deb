"""The Sciavicco & Siciliano claims' own measures: the activation/release record of the
constraints (:func:`constraint_events`, :func:`release_summary`) against independent
computations on synthetic flags and on shortened runs, and the release-ordering claim
on the joint-limit-only run's metrics."""

import itertools

import numpy as np
import pytest

from diagrams.claims import Runs, evaluate, judge
from diagrams.experiments import redundant_clik as fam
from diagrams.runner import RunOutcome, execute
from diagrams.scenario import parse_scenario, scenarios_dir

T = 0.001


def _claim(key):
    return next(c for c in fam.CLAIMS if c.key == key)


RELEASE = _claim("sciavicco87.run4.release_follows_obstacle")


def _shortened(name, duration):
    text = (scenarios_dir() / f"{name}.yaml").read_text()
    assert "\nduration: " in text
    head, _, _ = text.rpartition("\nduration: ")
    return parse_scenario(f"{head}\nduration: {duration}\n", name)


# ----------------------------------------------------------------------------- synthetic


def _flags(*pattern):
    """A 0/1 column from runs of (value, samples)."""
    return np.concatenate([np.full(n, v, float) for v, n in pattern])


def test_events_of_synthetic_flags_match_a_hand_count():
    # obstacle: off 10, then on/off at every sample for 20 samples, then on to the end;
    # joint: off 5, on 15, off 3, on 2, off to the end (released for good at sample 25)
    chatter = np.tile([1.0, 0.0], 10)
    obstacle = np.concatenate([np.zeros(10), chatter, np.ones(30)])
    joint = _flags((0, 5), (1, 15), (0, 3), (1, 2), (0, 35))
    n = obstacle.size
    t = T * np.arange(n)
    quantity = np.column_stack([np.zeros(n), np.linspace(0.0, 0.06, n)])
    ev = fam.constraint_events(t, np.column_stack([obstacle, joint]), ["o", "j"], T,
                               quantity, [0.0, 0.01])
    o, j = ev["o"], ev["j"]
    # independent: run-length groups of the flag
    groups = [(k, len(list(g))) for k, g in itertools.groupby(obstacle)]
    # by hand: on at sample 10, 19 changes inside the alternation, on again at sample 30
    assert o["switches"] == len(groups) - 1 == 1 + 19 + 1
    assert o["episodes"] == 1                     # gaps of one sample: one episode
    assert o["first_activated_s"] == pytest.approx(10 * T)
    assert o["last_released_s"] is None and o["active_at_end"]
    assert o["switch_fraction"] == pytest.approx(21 / (n - 10))
    assert o["excess_after_release"] is None
    assert j["switches"] == 4 and j["episodes"] == 2
    assert j["first_activated_s"] == pytest.approx(5 * T)
    assert j["last_released_s"] == pytest.approx(25 * T)
    # the largest quantity − threshold from the release sample on: the last sample's
    assert j["excess_after_release"] == pytest.approx(0.06 - 0.01)


def test_release_summary_orders_the_release_after_the_activation():
    t = T * np.arange(60)
    obstacle = _flags((0, 30), (1, 30))
    joint = _flags((0, 5), (1, 35), (0, 20))        # released at sample 40, after 30
    q = np.column_stack([np.zeros(60), np.deg2rad(np.r_[np.full(40, 2.0), np.full(20, 3.5)])])
    ev = fam.constraint_events(t, np.column_stack([obstacle, joint]), ["o", "j"], T, q,
                               [0.03, np.deg2rad(2.0)])
    s = fam.release_summary(ev, "o", "j", float(t[-1]))
    assert s["obstacle_activation_s"] == pytest.approx(30 * T)
    assert s["joint_limit_release_s"] == pytest.approx(40 * T)
    assert s["joint_limit_release_excess_deg"] == pytest.approx(1.5)
    # no obstacle constraint: its activation is the run's end, after any release
    alone = fam.release_summary({"j": ev["j"]}, None, "j", float(t[-1]))
    assert alone["obstacle_activation_s"] == pytest.approx(t[-1])
    assert alone["joint_limit_release_s"] - alone["obstacle_activation_s"] < 0
    # never released: the end time, no excess
    held = fam.constraint_events(t, np.column_stack([obstacle, np.ones(60)]), ["o", "j"], T,
                                 q, [0.03, np.deg2rad(2.0)])
    s = fam.release_summary(held, "o", "j", float(t[-1]))
    assert s["joint_limit_release_s"] == pytest.approx(t[-1])
    assert s["joint_limit_release_excess_deg"] == 0.0


def test_the_release_claim_on_synthetic_metrics():
    both = {"joint_limit_release_s": 2.5, "obstacle_activation_s": 2.2,
            "joint_limit_release_excess_deg": 3.0, "final_q3_deg": -85.0}
    lim = {"joint_limit_release_s": 3.4, "obstacle_activation_s": 5.0,
           "joint_limit_release_excess_deg": 1e-12, "final_q3_deg": -82.0}
    assert judge(RELEASE, {"both": both, "lim": lim}).verdict == "holds"
    # the joint-limit-only run in place of run 4: its release precedes no activation
    j = judge(RELEASE, {"both": lim, "lim": lim})
    assert j.verdict == "does not hold"
    assert [r.holds for r in j.conditions] == [False, False, True]


# ----------------------------------------------------------------------------- runs


@pytest.fixture(scope="module")
def short_runs():
    """Run 4 to 3 s (past the joint limit's release at about 2.5 s) and run 3 to 4 s
    (past its release once q3 has settled on −82°, about 3.4 s)."""
    out = {}
    for variant, duration in (("both", 3.0), ("joint_limit", 4.0)):
        _, result, metrics = execute(_shortened(f"planar_4link_clik_{variant}", duration))
        assert result.status == "ok", result.status
        out[variant] = (result, metrics)
    return out


def _first_on(flag, t):
    for k in range(flag.size):
        if flag[k]:
            return t[k]
    return None


def _last_off(flag, t):
    """The sample after the last 1 of a flag that ends at 0 (an independent loop)."""
    k = flag.size - 1
    if flag[k]:
        return None
    while k >= 0 and not flag[k]:
        k -= 1
    return None if k < 0 else t[k + 1]


def test_release_ordering_metric_matches_the_logged_flags(short_runs):
    result, m = short_runs["both"]
    t = result["active"].t
    flags = result["active"].data > 0.5          # columns: obstacle_link4, joint_limit_q3
    t_on = _first_on(flags[:, 0], t)
    t_off = _last_off(flags[:, 1], t)
    assert t_on is not None and t_off is not None
    assert m["obstacle_activation_s"] == pytest.approx(t_on)
    assert m["joint_limit_release_s"] == pytest.approx(t_off)
    # the excess from the logged joint margin (rad) after the release
    k = int(np.argmin(np.abs(t - t_off)))
    margin = result["constraint_quantity"].data[k:, 1]
    assert m["joint_limit_release_excess_deg"] == pytest.approx(
        np.rad2deg(margin.max()) - 2.0, abs=1e-9)


def test_the_release_condition_fails_on_the_joint_limit_only_run(short_runs):
    """Run 3 releases its constraint too (the manager's rule, once q3 sits on −82°), but
    no obstacle constraint was activated before it and q3 does not move off its
    threshold: the claim's run-4 conditions fail on run 3's metrics."""
    _, lim = short_runs["joint_limit"]
    assert lim["constraint_events"]["joint_limit_q3"]["last_released_s"] is not None
    _, both = short_runs["both"]
    verdict = judge(RELEASE, {"both": lim, "lim": lim})
    assert verdict.verdict == "does not hold"
    assert not verdict.conditions[0].holds and not verdict.conditions[1].holds
    assert judge(RELEASE, {"both": both, "lim": lim}).verdict in ("holds", "fragile")


def test_switch_count_matches_an_independent_count_of_the_logged_flags():
    """At αT = 1 (T = 0.5 ms, α = 2000) the obstacle constraint's flag changes at the
    sampling rate; the metrics' count and fraction against a count of the logged flags."""
    scenario = _shortened("planar_4link_clik_both_T0p5ms_aT1", 2.6)
    _, result, m = execute(scenario)
    assert result.status == "ok"
    flag = result["active"].data[:, 0] > 0.5
    changes = sum(1 for a, b in zip(flag[:-1], flag[1:]) if a != b)
    first = next(k for k, f in enumerate(flag) if f)
    ev = m["constraint_events"]["obstacle_link4"]
    assert ev["switches"] == changes > 0
    assert ev["switch_fraction"] == pytest.approx(changes / (flag.size - first))
    assert m["alpha_T"] == pytest.approx(1.0) and m["period_s"] == 0.0005


def test_sampling_table_and_figure_from_synthetic_runs():
    outcomes = []
    for variant, T_ms, series in fam.SAMPLING_RUNS:
        if variant == "T1ms" and series == "a1000":
            continue                                   # one run, in both series
        m = {"min_obstacle_distance_m": 0.02, "final_obstacle_distance_m": 0.03,
             "max_tracking_error_m": 1e-3 * T_ms, "max_q3_deg": -82.0,
             "final_q3_deg": -85.0,
             "constraint_events": {"obstacle_link4": {"switches": int(100 * T_ms)}}}
        outcomes.append(RunOutcome(variant, fam.SOURCE.key, "ok", 4.0, 0.0, m, [],
                                   experiment="planar_4link_clik_sampling", variant=variant))
    table = fam.sampling_table(Runs(outcomes))
    assert [T for T, _ in table["aT1"]] == [0.25, 0.5, 1.0, 2.0]
    assert [T for T, _ in table["a1000"]] == [0.25, 0.5, 1.0, 2.0]
    figs = fam.summary_figures(Runs(outcomes))
    assert set(figs) == {"sampling", "runs_planar_4link_clik_sampling"}
    assert fam.summary_figures(Runs([])) == {}


def test_every_claim_is_not_tested_without_its_runs():
    rows = evaluate(fam.CLAIMS, Runs([]))
    assert rows and all(r["verdict"] == "not tested" for r in rows)
    assert all(r["key"].startswith("sciavicco87.") for r in rows)
