"""Wall time of Trussarm's reachable workspace by the extension method: vectorised vs loop.

    python bench/bench_trussarm_workspace.py [--repeat 5] [--subset 2000] [--seed 0]

The vectorised sweep (:func:`systems.trussarm.measures.extension_workspace`: 27 module
settings, one module forward kinematics, the 3¹² = 531,441 tip positions composed by
broadcasting) is timed as the median of ``--repeat`` runs after one warm-up.  The
per-configuration loop (:func:`systems.trussarm.measures.workspace_loop`: module forward
kinematics and chain forward kinematics for each configuration) is timed on a random
subset of ``--subset`` configurations and extrapolated linearly to all 531,441 (it would
take many minutes in full); the subset's points are checked against the vectorised ones.
Not part of the test suite: a slow machine must never fail CI.
"""

import argparse
import statistics
import time

import numpy as np

from systems.trussarm.measures import extension_workspace, workspace_loop


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--subset", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    extension_workspace()                       # warm-up (and the cached module settings)
    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        workspace = extension_workspace()
        times.append(time.perf_counter() - start)
    vectorised = statistics.median(times)
    total = len(workspace.points)

    rng = np.random.default_rng(args.seed)
    subset = rng.choice(total, size=min(args.subset, total), replace=False)
    start = time.perf_counter()
    points = workspace_loop(indices=subset)
    loop_subset = time.perf_counter() - start
    loop = loop_subset * total / len(subset)
    error = float(np.max(np.abs(points - workspace.points[subset])))

    print(f"{'vectorised, 3^12 configurations':40s} {vectorised:9.3f} s  "
          f"(median of {args.repeat}, after a warm-up; {total:,} points)")
    print(f"{'loop, ' + format(len(subset), ',') + ' configurations':40s} "
          f"{loop_subset:9.3f} s  ({1e6 * loop_subset / len(subset):.0f} us per configuration)")
    print(f"{'loop, extrapolated to 3^12':40s} {loop:9.1f} s  (linear extrapolation)")
    print(f"{'ratio loop / vectorised':40s} {loop / vectorised:9.0f} x")
    print(f"{'max |loop - vectorised| on the subset':40s} {error:9.2e} m")
    return dict(vectorised=vectorised, loop_subset=loop_subset, loop=loop,
                ratio=loop / vectorised, error=error, subset=len(subset))


if __name__ == "__main__":
    main()
