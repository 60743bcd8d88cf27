"""Time 10 s of nonlinear ride simulation at 1 kHz output (target: under 1 s).

    python benchmarks/bench_ride.py [--repeat 5]

The one-off costs (building the model from generated code, kinematic analysis) are
timed separately; the figure that counts is the best of ``--repeat`` runs of
the nonlinear simulation itself (leverage-curve wheel rate, end stops, tyre
lift-off) over a sine and an ISO 8608 class C road.
"""

from __future__ import annotations

import argparse
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--bike", default="horst", help="bundled example (default horst)")
    args = ap.parse_args(argv)

    import linkage
    from linkage.ride import from_bike, road_input, simulate
    from linkage.ride.roads import ISO8608Road, SineRoad

    t0 = time.perf_counter()
    setup = from_bike(linkage.examples.load(args.bike), rider_mass=75)
    t1 = time.perf_counter()
    model = setup.model
    t2 = time.perf_counter()
    print(f"analysis + sizing        {t1 - t0:8.3f} s (once)")
    print(f"model build (generated code) {t2 - t1:8.3f} s (once per process)")
    worst = 0.0
    for road in (SineRoad(25, 500), ISO8608Road("C", seed=1)):
        ri = road_input(road, speed=5.0, wheelbase=setup.geometry.wheelbase, duration=10.0, fs=1000.0)
        best = float("inf")
        for _ in range(args.repeat):
            t = time.perf_counter()
            simulate(model, ri, suspension=setup.suspension, static=setup.static_loads())
            best = min(best, time.perf_counter() - t)
        worst = max(worst, best)
        print(f"10 s nonlinear at 1 kHz  {best:8.3f} s  ({road.describe()}, best of {args.repeat})")
    print(f"result: {worst:.3f} s {'<' if worst < 1.0 else '>='} 1 s target")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
