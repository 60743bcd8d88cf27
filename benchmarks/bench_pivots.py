"""Benchmarks of the pivot maps (run: python benchmarks/bench_pivots.py).

* a 200 x 200 torque map of the Horst example at sag (target: under 0.1 s warm);
* a 100 x 100 sensitivity map of its Horst pivot (+-40 mm), every candidate
  re-solved over 101 stroke steps (target: under 2 s).

Prints the best of a few warm runs, and where the time goes in the
sensitivity map (solve_batch versus the metrics).
"""

from __future__ import annotations

import time

import numpy as np

from linkage import examples
from linkage.pivots.maps import sensitivity_map, torque_map
from linkage.pivots.regions import make_grid


def best_of(fn, repeat):
    fn()  # warm
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    bike = examples.load("horst")
    grid = make_grid(-200, 300, -100, 400, 200, 200)
    t, res = best_of(lambda: torque_map(bike, grid), 10)
    print(f"torque map 200 x 200 (horst, sag):              {t * 1000:7.1f} ms   (target < 100 ms)")

    p = bike.point("horst_pivot")
    sgrid = make_grid(p[0] - 40, p[0] + 40, p[1] - 40, p[1] + 40, 100, 100)
    t, smap = best_of(lambda: sensitivity_map(bike, "horst_pivot", sgrid, "anti_squat", steps=101,
                                              progress=False), 3)
    print(f"sensitivity map 100 x 100 horst_pivot, 101 steps: {t * 1000:7.1f} ms   (target < 2000 ms; "
          f"{smap.failed} masked)")

    # where the time goes: solve_batch alone on the same candidates
    from linkage.kinematics.solver import solve_batch, stroke_grid

    coords = np.broadcast_to(bike.coords, (sgrid.points.reshape(-1, 2).shape[0],) + bike.coords.shape).copy()
    coords[:, bike.index("horst_pivot")] = sgrid.points.reshape(-1, 2)
    strokes = np.append(stroke_grid(bike, 101), bike.shock.sag_stroke)
    from linkage.pivots.maps import CHUNK as chunk

    t, _ = best_of(lambda: [solve_batch(bike, coords[a:a + chunk], strokes, points=("rear_axle",))
                            for a in range(0, len(coords), chunk)], 3)
    print(f"  of which solve_batch (chunks of {chunk}):         {t * 1000:7.1f} ms")


if __name__ == "__main__":
    main()
