"""Metrics computed from a simulation :class:`~diagrams.simulation.Result`.

Small functions of logged arrays, shared by every experiment family.
"""

from __future__ import annotations

import re
from typing import Optional

import numpy as np

from diagrams.simulation import Signal

#: Unit suffixes of metric names (``max_joint_speed_rad_s``: rad/s), longest first.
UNIT_SUFFIXES = (
    ("_rad_s2", "rad/s²"), ("_deg_s", "deg/s"), ("_rad_s", "rad/s"), ("_m_s", "m/s"),
    ("_mm_s", "mm/s"), ("_nm", "N·m"), ("_deg", "deg"), ("_rad", "rad"), ("_mm", "mm"),
    ("_m", "m"), ("_ms", "ms"), ("_us", "µs"), ("_s", "s"), ("_hz", "Hz"), ("_kg", "kg"),
    ("_v", "V"), ("_a", "A"), ("_w", "W"), ("_j", "J"), ("_percent", "%"), ("_pct", "%"),
    ("_count", "count"), ("_ratio", "1"), ("_fraction", "1"),
)

_TABLE_COLUMN = re.compile(r"^[^.]+\.")


def unit_from_name(name: str) -> Optional[str]:
    """The unit a metric's name ends with (case-insensitive; for a table's column
    ``"<metric>.<column>"``, the column's name), or ``None``."""
    last = _TABLE_COLUMN.sub("", name).lower()
    for suffix, unit in UNIT_SUFFIXES:
        if last.endswith(suffix):
            return unit
    return None


def split_state(state: Signal, nq: int):
    """``(t, q, v)`` from a logged plant state ``[q; v]``."""
    return state.t, state.data[:, :nq], state.data[:, nq:]


def residual_speed(t, v, window_s: float = 0.5, statistic: str = "max") -> float:
    """``‖v‖`` over the last ``window_s`` seconds: its largest value (``statistic="max"``)
    or its mean over the samples (``"mean"``)."""
    keep = t >= t[-1] - window_s
    norms = np.linalg.norm(v[keep], axis=1)
    if statistic == "mean":
        return float(np.mean(norms))
    if statistic != "max":
        raise ValueError(f"statistic: expected 'max' or 'mean', got {statistic!r}")
    return float(np.max(norms))


def max_norm(data) -> float:
    """Largest ``‖row‖`` of a logged signal."""
    return float(np.max(np.linalg.norm(np.atleast_2d(data), axis=1))) if len(data) else 0.0


def max_abs(data) -> float:
    return float(np.max(np.abs(data))) if np.size(data) else 0.0


def settling_time(t, error, tolerance: float) -> float:
    """First time after which ``‖error‖`` stays below ``tolerance`` (inf if never)."""
    norms = np.linalg.norm(np.atleast_2d(error), axis=1)
    outside = np.nonzero(norms >= tolerance)[0]
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return float("inf")
    return float(t[outside[-1] + 1])


def count_episodes(t, values, threshold: float, min_gap_s: float = 0.0) -> int:
    """Number of separate episodes with ``values < threshold``.

    Episodes closer than ``min_gap_s`` are merged (chattering on the threshold counts once).
    """
    below = np.asarray(values) < threshold
    if not below.any():
        return 0
    starts = np.nonzero(below & ~np.concatenate([[False], below[:-1]]))[0]
    ends = np.nonzero(below & ~np.concatenate([below[1:], [False]]))[0]
    count, last_end = 0, -np.inf
    for s, e in zip(starts, ends):
        if t[s] - last_end > min_gap_s or count == 0:
            count += 1
        last_end = t[e]
    return count


def boundary_touches(values, threshold: float, prominence: float = 0.1) -> int:
    """Number of local minima of ``values`` (e.g. ``σ_min(t)``) below ``threshold``: the
    count of boundary touches the Wu & Lin spec defines.

    A minimum counts when the signal rises on both sides of it by at least
    ``prominence × threshold`` before going lower again (``scipy.signal.find_peaks``
    prominence on ``−values``), so numerical ripple on a dip counts once; a flat bottom
    counts once. The ends count as rising to ``threshold``: a touch that lasts to the end
    of the run (sliding along the boundary and stopping there) or begins at its start is a
    touch.
    """
    x = np.asarray(values, float).reshape(-1)
    if x.size == 0 or not np.any(x < threshold):
        return 0
    padded = np.concatenate([[threshold], x, [threshold]])
    from scipy.signal import find_peaks  # imported here: scipy.signal costs ~0.8 s to import

    peaks, _ = find_peaks(-padded, height=-threshold, prominence=prominence * threshold)
    return int(len(peaks))


def mean_over_last(t, values, window_s: float) -> np.ndarray:
    keep = t >= t[-1] - window_s
    return np.mean(np.atleast_2d(values)[keep], axis=0)
