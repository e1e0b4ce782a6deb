"""The Sciavicco & Siciliano claims' own measures: the activation/release record of the
constraints (:func:`constraint_events`, :func:`release_summary`) against independent
computations on synthetic flags and on shortened runs, and the release-ordering claim
on the joint-limit-only run's metrics."""

import dataclasses as dc
import itertools

import numpy as np
import pytest

import systems.redundant_clik.blocks as block

from diagrams.claims import Runs, evaluate, judge
from diagrams.errors import ScenarioError
from diagrams.experiments import redundant_clik as fam
from diagrams.runner import RunOutcome, execute
from diagrams.scenario import load_scenario, parse_scenario, scenarios_dir
from systems.redundant_clik.constraints import Activation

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


# ------------------------------------------------------------------------ release margin


class _PaperRule:
    """The paper's activation rule written out on its own (activate at e > 0, release at
    e < 0, releases first, activations in priority order while fewer than max_active are
    active), in place of the block's manager."""

    def __init__(self, constraints, max_active, priority=None, release_margins=None):
        self.names = tuple(c.name for c in constraints)
        self.max_active = max_active
        order = list(priority or []) + [n for n in self.names if n not in (priority or [])]
        self._order = [self.names.index(n) for n in order]

    def names_of(self, active):
        return tuple(n for n, a in zip(self.names, active) if a)

    def step(self, active, errors, quantities=None):
        violated = () if quantities is None else tuple(
            n for n, s in zip(self.names, quantities) if s <= 0)
        flags = [bool(a) and not e < 0 for a, e in zip(active, errors)]
        saturated = []
        for i in self._order:
            if not flags[i] and errors[i] > 0:
                if sum(flags) < self.max_active:
                    flags[i] = True
                else:
                    saturated.append(self.names[i])
        return Activation(tuple(flags), tuple(saturated), violated)


def _logs(result):
    return {name: (s.t.copy(), s.data.copy()) for name, s in result.signals.items()}


def test_a_zero_release_margin_logs_bit_for_bit_what_the_paper_rule_logs(monkeypatch):
    """Run 4 (T = 1 ms, α = 1000) to 2.4 s, through the obstacle constraint's first
    switching: written with ``release_margin: 0`` it logs, bit for bit, what the block
    logs with the paper's rule written out independently as its manager."""
    text = (scenarios_dir() / "planar_4link_clik_both_T1ms.yaml").read_text()
    head, _, _ = text.rpartition("\nduration: ")
    zero = head.replace("gain: 1.0, enabled: true}", "gain: 1.0, enabled: true, "
                        "release_margin: 0}")
    assert zero.count("release_margin: 0}") == 2
    _, result, m = execute(parse_scenario(f"{zero}\nduration: 2.4\n", "zero_margin"))
    assert result.status == "ok" and m["obstacle_release_margin_m"] == 0.0
    assert m["constraint_events"]["obstacle_link4"]["switches"] > 10   # it switches
    monkeypatch.setattr(block, "ConstraintManager", _PaperRule)
    _, paper, _ = execute(parse_scenario(f"{head}\nduration: 2.4\n", "paper_rule"))
    ours, theirs = _logs(result), _logs(paper)
    assert ours.keys() == theirs.keys()
    for name in ours:
        for a, b in zip(ours[name], theirs[name]):
            assert a.shape == b.shape and np.array_equal(a, b), name


def _margin_run(alpha):
    scenario = load_scenario("planar_4link_clik_both_release_margin")  # 4 s, about 1 s
    scenario.controller = dc.replace(scenario.controller, alpha=alpha)
    return execute(scenario)


def _independent_step_gain(built, q, active, alpha, T):
    """λ_max(T α J_e J_eᵀ) (unit gains) with J_e from central differences: the tip's xy
    on the model plant, the distance for the obstacle row (linear form: j = ∂s/∂q), and
    the margin for the joint limit."""
    plant, frame = built.plant, built.plant.GetFrameByName(built.end_effector)
    ctx = plant.CreateDefaultContext()

    def tip(x):
        plant.SetPositions(ctx, x)
        return frame.CalcPoseInWorld(ctx).translation()[:2]

    def diff(f, h=1e-6):
        return np.column_stack([(np.atleast_1d(f(q + h * e)) - np.atleast_1d(f(q - h * e)))
                                / (2 * h) for e in np.eye(q.size)])

    rows = [diff(tip)]
    for c, a in zip(built.constraints, active):
        if a > 0.5:
            rows.append(diff(lambda x, c=c: c.evaluate(x).quantity))
    J_e = np.vstack(rows)
    return T * alpha * np.max(np.linalg.eigvalsh(J_e @ J_e.T))


def test_a_release_margin_does_not_stop_the_switching_at_alpha_T_1():
    """Run 4 at the paper's T = 1 ms, α = 1000 with a 3 mm release margin on the obstacle
    constraint (25× the tip's motion in one sample, v_max T): the block releases it only
    at errors below −3 mm and holds it inside the band, yet it still switches at the
    sampling rate, because with its row active the step gain (largest eigenvalue of
    T α J_e J_eᵀ, checked against central differences) is above 2: the active loop
    flips. The link stays clear of contact and the tracking error bounded. With α = 500
    (αT = 0.5) and the same margin the gain is below 2 and it is activated once."""
    r = 0.003
    assert r > 20 * fam.V_MAX_M_S * T
    built, result, m = _margin_run(1000.0)
    assert result.status == "ok" and m["obstacle_release_margin_m"] == r
    flag = result["active"].data[:, 0] > 0.5
    error = result["constraint_error"].data[:, 0]
    released = np.nonzero(flag[:-1] & ~flag[1:])[0] + 1
    held = flag[:-1] & flag[1:] & (error[1:] < 0) & (error[1:] >= -r)
    assert released.size > 10 and np.all(error[released] < -r)
    assert np.count_nonzero(held) > 10          # samples the paper's rule would release
    ev = m["constraint_events"]["obstacle_link4"]
    assert ev["switch_fraction"] >= fam.CHATTER_FRACTION
    k = int(np.argmax(flag))
    active = result["active"].data[k]
    q = result["q"].data[k]
    gain = _independent_step_gain(built, q, active, 1000.0, T)
    assert m["step_gain_at_activation"] == pytest.approx(gain, rel=1e-5)
    assert gain > 2.0
    task_gain = _independent_step_gain(built, q, np.zeros_like(active), 1000.0, T)
    assert m["task_step_gain_at_activation"] == pytest.approx(task_gain, rel=1e-5)
    assert task_gain < 2.0
    assert m["min_obstacle_distance_m"] > fam.CONTACT_M
    assert m["max_tracking_error_m"] < fam.line_to_obstacle_m()
    _, result, m = _margin_run(500.0)
    assert result.status == "ok"
    assert m["constraint_events"]["obstacle_link4"]["switches"] <= 2
    assert m["step_gain_at_activation"] < 2.0
    assert m["step_gain_at_activation"] == pytest.approx(0.5 * gain, rel=0.05)


def test_the_release_margin_is_validated_with_its_field():
    text = (scenarios_dir() / "planar_4link_clik_both_release_margin.yaml").read_text()
    assert "release_margin: 0.003" in text and "BEYOND THE PAPER" in text
    for bad in ("-0.001", ".nan"):
        with pytest.raises(ScenarioError) as err:
            parse_scenario(text.replace("release_margin: 0.003", f"release_margin: {bad}"),
                           "bad.yaml")
        assert err.value.field == "controller.constraints[0].release_margin"


# ----------------------------------------------------------------------- the period table


def _synthetic(T_ms, alpha, switches, fraction, error_m, released=2.4):
    return {"period_s": 1e-3 * T_ms, "alpha_per_s": alpha, "alpha_T": 1e-3 * T_ms * alpha,
            "min_obstacle_distance_m": 0.02, "final_obstacle_distance_m": 0.03,
            "max_tracking_error_m": error_m, "max_q3_deg": -82.0, "final_q3_deg": -85.0,
            "constraint_events": {
                "obstacle_link4": {"switches": switches, "switch_fraction": fraction},
                "joint_limit_q3": {"switches": 3, "last_released_s": released}}}


def test_the_period_table_names_each_regime_from_its_numbers():
    # the bound of 'task loop unstable': the distance from c to the tip's line, computed
    # here from the shipped scenario's numbers by a projection
    s = load_scenario("planar_4link_clik_both_T1ms")
    c = np.array(s.controller.obstacles[0].position[:2])
    p0, p1 = np.array([0.5598, -0.15]), np.array(s.command.position[:2])
    foot = p0 + np.dot(c - p0, p1 - p0) / np.dot(p1 - p0, p1 - p0) * (p1 - p0)
    bound = float(np.linalg.norm(c - foot))
    assert fam.line_to_obstacle_m() == pytest.approx(bound, rel=1e-12)
    cases = {"T0p25ms_aT1": (_synthetic(0.25, 4000, 6000, 0.95, 0.009), 1),
             "T0p5ms_a1000": (_synthetic(0.5, 1000, 1, 0.0, 0.006), 2),
             "T0p25ms_a1000": (_synthetic(0.25, 1000, 2, 1e-4, 0.006, None), 2),
             "T2ms_a1000": (_synthetic(2.0, 1000, 298, 0.23, bound * 1.001), 0),
             "T2ms_aT1": (_synthetic(2.0, 500, 900, 0.5, bound * 0.999), 1),
             "T0p5ms_aT1": (_synthetic(0.5, 2000, 3, 0.49, 0.01), 3)}
    outcomes = [RunOutcome(v, fam.SOURCE.key, "ok", 4.0, 0.0, m, [],
                           experiment="planar_4link_clik_sampling", variant=v)
                for v, (m, _) in cases.items()]
    table = fam.summary_tables(Runs(outcomes))["sampling_periods"]
    order = [v for v in dict.fromkeys(v for v, _, _ in fam.SAMPLING_RUNS) if v in cases]
    assert table.column("run") == order
    regimes = dict(zip(table.column("run"), table.column("regime")))
    assert regimes == {v: fam.REGIMES[i] for v, (_, i) in cases.items()}
    rows = dict(zip(table.column("run"), table.rows))
    assert dict(zip([c.name for c in table.columns], rows["T2ms_aT1"]))["αT"] == 1.0
    assert table.column("q3 release")[order.index("T0p25ms_a1000")] is None
    assert table.column("T")[order.index("T0p25ms_aT1")] == pytest.approx(0.25)
    units = {c.name: c.unit for c in table.columns}
    assert units["T"] == "ms" and units["closest link-4 distance"] == "mm"
    assert fam.summary_tables(Runs([])) == {}
