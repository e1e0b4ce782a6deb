"""Numerical noise of the metrics the report's claims are judged on.

    python bench/bench_claim_noise.py [--only PREFIX] [--metrics NAME,...]
                                      [--accuracy 1e-9] [--max-step 1e-3]

Runs each shipped scenario (those whose name starts with ``--only``) twice: as shipped
(its file's integrator, accuracy and max step) and with the integration tightened
(``--accuracy``, ``--max-step``), and prints, per scenario, the
largest relative change of its scalar metrics, ``|a − b| / max(|b|, floor)`` with the
floor 1e-9 so that metrics that are exactly zero to rounding (a residual speed of 1e-14)
do not dominate, and which metric it is.  The last line is the largest over all scenarios:
the number :data:`diagrams.experiments.common.NUMERICAL_NOISE_REL` must stay above (1e-4;
on the Wu & Lin runs' claim metrics it is below 7e-5).  Each
scenario is also run a second time as shipped to confirm runs are repeatable (run-to-run
noise zero).  ``--metrics`` restricts the comparison to the named metrics (list entries
count by their name without the index); without it every scalar metric counts, including
some no claim uses and that are sensitive by nature (the smallest σ_min of a run that
fluctuates through the singularity moves by about 6e-3).

Claim metrics of Wu & Lin: ``boundary_touches, end_position_error_m,
end_boundary_error_m, residual_joint_speed, q4_q6_counter_rotation``.

Not part of the test suite (a test checks example 2 of Wu & Lin against the bound).
"""

import argparse
import math
import time

from diagrams.runner import execute
from diagrams.scenario import load_scenario, shipped_scenarios

FLOOR = 1e-9


def _scalars(metrics):
    out = {}
    for key, value in metrics.items():
        if isinstance(value, bool):
            continue
        if isinstance(value, (int, float)):
            out[key] = float(value)
        elif isinstance(value, list) and value and all(isinstance(v, (int, float))
                                                      for v in value):
            out.update({f"{key}[{i}]": float(v) for i, v in enumerate(value)})
    return out


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--only", default="")
    parser.add_argument("--accuracy", type=float, default=1e-9)
    parser.add_argument("--max-step", type=float, default=1e-3)
    parser.add_argument("--metrics", default="", help="comma-separated metric names")
    args = parser.parse_args(argv)
    wanted = {m.strip() for m in args.metrics.split(",") if m.strip()}
    worst = (0.0, "", "")
    for name in sorted(shipped_scenarios()):
        if not name.startswith(args.only):
            continue
        start = time.perf_counter()
        _, _, a = execute(load_scenario(name))
        _, _, again = execute(load_scenario(name))
        tight = load_scenario(name)
        tight.simulation.accuracy = args.accuracy
        tight.simulation.max_step = min(args.max_step, tight.simulation.max_step)
        _, _, b = execute(tight)
        sa, sb, sr = _scalars(a), _scalars(b), _scalars(again)
        repeatable = all(sr.get(k) == v or (math.isnan(v) and math.isnan(sr.get(k, 0.0)))
                         for k, v in sa.items())
        changes = {k: abs(sa[k] - sb[k]) / max(abs(sb[k]), FLOOR)
                   for k in sa if k in sb and math.isfinite(sa[k]) and math.isfinite(sb[k])
                   and (not wanted or k.split("[")[0] in wanted)}
        key = max(changes, key=changes.get) if changes else ""
        rel = changes.get(key, 0.0)
        print(f"{name:40s} largest relative change {rel:9.2e} ({key}); repeatable: "
              f"{repeatable}; {time.perf_counter() - start:.1f} s")
        if rel > worst[0]:
            worst = (rel, name, key)
    print(f"largest: {worst[0]:.2e} ({worst[1]}: {worst[2]})")


if __name__ == "__main__":
    main()
