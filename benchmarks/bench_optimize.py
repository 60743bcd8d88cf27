"""Synthesis: time to meet a 3-point, 4-band target on a four-bar, and evaluations per second.

    python benchmarks/bench_optimize.py [--repeat 3]

The target: the bundled Horst four-bar with its Horst, main and rocker pivots
moved (each within +-40 mm) until anti-squat at sag is 105-125 %, anti-squat
in the 30x45 gear 100-115 %, progression 18-28 % and pedal kickback at full
travel at most 16 deg.  Evaluations per second are measured on one batch of
20 000 candidate designs (each solved over 101 strokes plus sag, every
packaging check, every metric) on 1 and 2 worker threads, and on a local dask
cluster of 2 workers when dask is installed.
"""

from __future__ import annotations

import argparse
import time

TARGETS = ["anti_squat@sag=105:125", "anti_squat@gear=30x45=100:115", "progression=18:28", "kickback_end=:16"]
MOVES = ["horst_pivot", "main_pivot", "rocker_pivot"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    import numpy as np

    import linkage
    from linkage.synthesis import make_problem
    from linkage.synthesis.designs import evaluate_population

    bike = linkage.examples.load("horst")
    times = []
    for seed in range(args.repeat):
        t0 = time.perf_counter()
        res = linkage.optimize(bike, moves=MOVES, targets=TARGETS, seed=seed, progress=False)
        times.append(time.perf_counter() - t0)
        assert res.best.meets
    median = sorted(times)[len(times) // 2]
    print(f"meet a 3-point, 4-band target (Horst): best {min(times):.2f} s, median {median:.2f} s "
          f"over {args.repeat} seeds ({res.evaluations} evaluations in the last)")

    problem = make_problem(bike, MOVES, [t.rpartition("=")[0] for t in TARGETS])
    rng = np.random.default_rng(0)
    base = np.array([bike.point(n) for n in MOVES])
    xy = base + rng.uniform(-40, 40, size=(20_000, len(MOVES), 2))
    for workers in (1, 2):
        evaluate_population(problem, xy[:500], workers=workers)  # warm
        t0 = time.perf_counter()
        evaluate_population(problem, xy, workers=workers)
        dt = time.perf_counter() - t0
        print(f"evaluations per second, {workers} worker thread(s): {xy.shape[0] / dt:,.0f}")
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        print("dask not installed: skipping the local cluster")
        return 0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        evaluate_population(problem, xy[:500], client=client)
        t0 = time.perf_counter()
        evaluate_population(problem, xy, client=client)
        dt = time.perf_counter() - t0
        print(f"evaluations per second, dask LocalCluster (2 workers): {xy.shape[0] / dt:,.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
