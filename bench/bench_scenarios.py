"""Wall time of each shipped scenario (build + simulate + metrics), best of N runs.

    python bench/bench_scenarios.py [--only PATTERN] [--repeat 3]

Not part of the test suite: a slow machine must never fail CI. Prints one line per scenario
and the total, and the real-time factor (simulated seconds per wall second).
"""

import argparse
import time

from diagrams.runner import execute
from diagrams.scenario import load_scenario, shipped_scenarios


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--only", default="")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    total = 0.0
    for name in shipped_scenarios():
        if args.only not in name:
            continue
        scenario = load_scenario(name)
        best = float("inf")
        for _ in range(args.repeat):
            start = time.perf_counter()
            _, result, _ = execute(scenario)
            best = min(best, time.perf_counter() - start)
        total += best
        print(f"{name:32s} {best:7.3f} s  ({scenario.duration / best:6.1f}x real time)  "
              f"{result.status}")
    print(f"{'total':32s} {total:7.3f} s")


if __name__ == "__main__":
    main()
