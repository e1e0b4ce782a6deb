"""Metrics of :mod:`diagrams.metrics` on small synthetic signals with hand-computed values.

Times are mostly whole numbers or binary fractions, so that window and gap boundaries
are compared exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from diagrams.metrics import (
    boundary_touches,
    count_episodes,
    max_norm,
    mean_over_last,
    residual_speed,
    settling_time,
    split_state,
)
from diagrams.simulation import Signal


def _samples(pattern: str):
    """``t = 0, 1, 2, ...`` and values 0 ("_", below 0.5) or 1 ("-", not below)."""
    values = np.array([0.0 if c == "_" else 1.0 for c in pattern])
    return np.arange(len(values), dtype=float), values


# --------------------------------------------------------------------------
# count_episodes
# --------------------------------------------------------------------------
def test_no_sample_below_threshold_is_zero_episodes():
    t = np.linspace(0.0, 1.0, 11)
    assert count_episodes(t, np.ones(11), threshold=0.5) == 0
    assert count_episodes(t, np.ones(11), threshold=0.5, min_gap_s=10.0) == 0


def test_samples_equal_to_threshold_are_not_below():
    t = np.arange(5, dtype=float)
    assert count_episodes(t, [1.0, 0.5, 0.5, 1.0, 0.5], threshold=0.5) == 0
    assert count_episodes(t, [1.0, 0.5, 0.4999, 1.0, 0.5], threshold=0.5) == 1


def test_one_dip_is_one_episode():
    t = np.linspace(0.0, 1.0, 101)
    values = 1.0 - np.exp(-((t - 0.5) / 0.05) ** 2)  # dips to 0 at t = 0.5
    assert count_episodes(t, values, threshold=0.5) == 1
    assert count_episodes(t, values, threshold=0.5, min_gap_s=0.3) == 1
    t, values = _samples("---___---")
    assert count_episodes(t, values, threshold=0.5) == 1


def test_single_sample_dip_is_one_episode():
    t, values = _samples("----_----")
    assert count_episodes(t, values, threshold=0.5) == 1


@pytest.mark.parametrize("k", [1, 2, 3, 5, 8])
def test_k_separated_dips_of_a_cosine(k):
    """cos(2 pi k t) on [0, 1] has k minima (value -1 at t = (2m + 1) / (2k)); below -0.5
    for a third of each period, above it (the gap between dips) for 2 / (3k) s."""
    t = np.linspace(0.0, 1.0, 2001)
    values = np.cos(2 * np.pi * k * t)
    assert count_episodes(t, values, threshold=-0.5) == k
    gap = 2.0 / (3.0 * k)
    assert count_episodes(t, values, threshold=-0.5, min_gap_s=0.9 * gap) == k
    assert count_episodes(t, values, threshold=-0.5, min_gap_s=1.1 * gap) == 1


def test_chattering_with_short_gaps_is_merged():
    # below at t = 3..4, 6, 8..9: gaps (start - previous end) 2 s and 2 s
    t, values = _samples("---__-_-__---")
    assert count_episodes(t, values, threshold=0.5) == 3
    assert count_episodes(t, values, threshold=0.5, min_gap_s=1.5) == 3
    assert count_episodes(t, values, threshold=0.5, min_gap_s=2.5) == 1


def test_gap_equal_to_min_gap_is_merged():
    t, values = _samples("-_-_-")  # below at t = 1 and t = 3: gap 2 s
    assert count_episodes(t, values, threshold=0.5, min_gap_s=2.0) == 1
    assert count_episodes(t, values, threshold=0.5, min_gap_s=1.999) == 2


def test_chattering_bursts_separated_by_long_gaps_count_separately():
    # two bursts of chattering (gaps 2 s inside a burst), 9 s between the bursts
    t, values = _samples("-_-_-_--------_-_-")
    assert count_episodes(t, values, threshold=0.5) == 5
    assert count_episodes(t, values, threshold=0.5, min_gap_s=2.0) == 2
    assert count_episodes(t, values, threshold=0.5, min_gap_s=8.9) == 2
    assert count_episodes(t, values, threshold=0.5, min_gap_s=9.0) == 1


def test_merging_measures_gap_from_the_end_of_the_previous_episode():
    # long episode t = 1..6, next starts at t = 8: gap 2 s (not 7 s from its start)
    t, values = _samples("-______-_-")
    assert count_episodes(t, values, threshold=0.5, min_gap_s=2.0) == 1
    assert count_episodes(t, values, threshold=0.5, min_gap_s=1.0) == 2


def test_signal_starting_below_threshold():
    t, values = _samples("__---_---")
    assert count_episodes(t, values, threshold=0.5) == 2
    assert count_episodes(t, values, threshold=0.5, min_gap_s=4.0) == 1
    t, values = _samples("_--------")
    assert count_episodes(t, values, threshold=0.5) == 1


def test_signal_ending_below_threshold():
    t, values = _samples("---_---__")
    assert count_episodes(t, values, threshold=0.5) == 2
    assert count_episodes(t, values, threshold=0.5, min_gap_s=4.0) == 1
    t, values = _samples("--------_")
    assert count_episodes(t, values, threshold=0.5) == 1


def test_signal_entirely_below_threshold_is_one_episode():
    t = np.linspace(0.0, 2.0, 9)
    assert count_episodes(t, -np.ones(9), threshold=0.0) == 1
    assert count_episodes(t, -np.ones(9), threshold=0.0, min_gap_s=5.0) == 1


def test_non_uniform_time_steps_gap_is_in_seconds_not_samples():
    # the same sample pattern "-_-_-" twice; only the time between the dips differs
    values = np.array([1.0, 0.0, 1.0, 0.0, 1.0])
    t_far = np.array([0.0, 0.125, 0.25, 1.625, 1.75])    # dips 1.5 s apart
    t_near = np.array([0.0, 1.0, 1.125, 1.25, 3.0])      # dips 0.25 s apart
    assert count_episodes(t_far, values, threshold=0.5, min_gap_s=1.0) == 2
    assert count_episodes(t_near, values, threshold=0.5, min_gap_s=1.0) == 1
    # many samples above the threshold, yet only 0.5 s between the dips
    t = np.array([0.0, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.75, 1.0])
    values = np.array([1.0, 0.0, 1, 1, 1, 1, 1, 0.0, 1.0])
    assert count_episodes(t, values, threshold=0.5, min_gap_s=0.5) == 1
    assert count_episodes(t, values, threshold=0.5, min_gap_s=0.4) == 2


@pytest.mark.parametrize("k", [2, 4])
def test_k_dips_sampled_at_random_increasing_times(k):
    rng = np.random.default_rng(7 + k)
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, size=3000)]))
    values = np.cos(2 * np.pi * k * t)
    assert np.any(np.diff(t) > 2 * np.median(np.diff(t)))  # really non-uniform
    assert count_episodes(t, values, threshold=-0.5) == k
    assert count_episodes(t, values, threshold=-0.5, min_gap_s=1.1 * 2 / (3 * k)) == 1


# --------------------------------------------------------------------------
# settling_time
# --------------------------------------------------------------------------
def test_settling_time_first_time_after_which_error_stays_inside():
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    error = np.array([[3.0, 4.0], [0.6, 0.8], [0.0, 0.5], [0.0, 0.1], [0.0, 0.0]])
    # norms 5, 1, 0.5, 0.1, 0: the last sample at or above the tolerance decides
    assert settling_time(t, error, tolerance=1.0) == 1.0
    assert settling_time(t, error, tolerance=0.5) == 1.5
    assert settling_time(t, error, tolerance=0.7) == 1.0
    assert settling_time(t, error, tolerance=5.5) == 0.0  # always inside: t[0]
    assert settling_time(t, error, tolerance=1e-12) == 2.0  # only the final 0 is inside


def test_settling_time_infinite_if_last_sample_outside_and_re_entry_counts():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    error = np.array([[2.0], [0.1], [0.1], [2.0]])
    assert settling_time(t, error, tolerance=1.0) == np.inf
    error = np.array([[2.0], [0.1], [2.0], [0.1]])  # leaves again at t = 2
    assert settling_time(t, error, tolerance=1.0) == 3.0
    assert settling_time(t + 10.0, np.zeros((4, 3)), tolerance=1.0) == 10.0


# --------------------------------------------------------------------------
# residual_speed, max_norm
# --------------------------------------------------------------------------
def test_residual_speed_largest_norm_over_the_last_window():
    t = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    v = np.array([[10.0, 0.0], [0.0, 4.0], [3.0, 4.0], [1.0, 0.0], [0.0, 0.0]])
    assert residual_speed(t, v, window_s=0.5) == 5.0   # t >= 0.5 (boundary included)
    assert residual_speed(t, v, window_s=0.25) == 1.0  # t >= 0.75
    assert residual_speed(t, v, window_s=0.0) == 0.0   # only the last sample
    assert residual_speed(t, v, window_s=0.75) == 5.0
    assert residual_speed(t, v) == 5.0                  # default window 0.5 s
    assert residual_speed(t, v, window_s=2.0) == 10.0
    # the mean over the same window: samples at t >= 0.5 have norms 5, 1, 0
    assert residual_speed(t, v, 0.5, "mean") == pytest.approx(2.0)
    with pytest.raises(ValueError, match="statistic"):
        residual_speed(t, v, 0.5, "median")


def test_max_norm_of_rows():
    data = np.array([[1.0, 0.0, 0.0], [0.0, -3.0, 4.0], [2.0, 2.0, 1.0]])
    assert max_norm(data) == 5.0
    assert max_norm(np.array([[-2.0], [1.5]])) == 2.0
    assert max_norm(np.zeros((0, 3))) == 0.0
    assert max_norm([]) == 0.0


# --------------------------------------------------------------------------
# split_state, mean_over_last
# --------------------------------------------------------------------------
def test_split_state_q_then_v():
    t = np.array([0.0, 0.1, 0.2])
    data = np.arange(15, dtype=float).reshape(3, 5)  # nq = 2, nv = 3
    tt, q, v = split_state(Signal(t, data), nq=2)
    np.testing.assert_array_equal(tt, t)
    np.testing.assert_array_equal(q, [[0, 1], [5, 6], [10, 11]])
    np.testing.assert_array_equal(v, [[2, 3, 4], [7, 8, 9], [12, 13, 14]])


def test_mean_over_last_window():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    values = np.array([[100.0, -100.0], [1.0, 2.0], [2.0, 4.0], [3.0, 6.0], [4.0, 8.0]])
    np.testing.assert_array_equal(mean_over_last(t, values, window_s=2.0), [3.0, 6.0])
    np.testing.assert_array_equal(mean_over_last(t, values, window_s=3.0), [2.5, 5.0])
    np.testing.assert_array_equal(mean_over_last(t, values, window_s=0.0), [4.0, 8.0])
    np.testing.assert_array_equal(mean_over_last(t, values, window_s=10.0), [22.0, -16.0])


# --------------------------------------------------------------------------
# boundary_touches: local minima of sigma_min below the threshold (Wu & Lin spec)

THRESHOLD = 0.02


def _dips(centres, depths, width=0.05, t=None):
    """A smooth sigma_min trace: 0.1 minus Gaussian dips of the given depths."""
    t = np.linspace(0.0, 4.0, 4001) if t is None else t
    x = np.full_like(t, 0.1)
    for c, d in zip(centres, depths):
        x -= d * np.exp(-0.5 * ((t - c) / width) ** 2)
    return t, x


def test_each_dip_below_the_threshold_is_one_touch():
    _, x = _dips([0.5, 1.5, 2.5], [0.095, 0.09, 0.099])
    assert boundary_touches(x, THRESHOLD) == 3


def test_dips_that_stay_above_the_threshold_are_not_touches():
    _, x = _dips([0.5, 1.5, 2.5], [0.095, 0.05, 0.07])   # minima 0.005, 0.05, 0.03
    assert boundary_touches(x, THRESHOLD) == 1


def test_touches_closer_than_any_merging_window_still_count_separately():
    # two dips 45 ms apart whose sigma_min climbs back to 0.04 between them: two touches
    # (the case a 50 ms merging window hid)
    t = np.linspace(0.0, 1.0, 10001)
    _, x = _dips([0.4, 0.445], [0.098, 0.098], width=0.008, t=t)
    assert np.interp(0.4225, t, x) > 0.035
    assert boundary_touches(x, THRESHOLD) == 2


def test_ripple_on_one_dip_counts_once():
    t, x = _dips([2.0], [0.099], width=0.3)
    x = x + 1e-4 * np.sin(2 * np.pi * 40 * t)  # ripple far smaller than the threshold
    assert boundary_touches(x, THRESHOLD) == 1


def test_sliding_along_the_boundary_to_the_end_is_one_touch():
    t = np.linspace(0.0, 3.0, 3001)
    x = np.maximum(0.1 - 0.1 * t, 0.001)   # falls below the threshold and stays there
    assert boundary_touches(x, THRESHOLD) == 1
    assert boundary_touches(np.full(10, 0.001), THRESHOLD) == 1
    assert boundary_touches(np.full(10, 0.5), THRESHOLD) == 0
    assert boundary_touches([], THRESHOLD) == 0

