"""Benchmark: positions, IC and leverage ratio for 10^6 four-bar configurations.

Compares the symbolic kernels (:func:`linkage.symbolic.four_bar_batch`) with
the generic dyad solver (:func:`linkage.kinematics.solver.solve_batch`, whose result
also holds every velocity; IC and leverage ratio are then derived from it)
on the same batch: G geometries (the bundled Horst four-bar with every point
jittered by 2 mm) x N stroke steps, G x N = 10^6.  Prints the best of
``--repeat`` warm runs (wall clock and process CPU time).

    python benchmarks/bench_symbolic.py [--geometries 1000] [--steps 1000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def best(fn, repeat):
    """Best wall and CPU time (s) of ``repeat`` calls after one warm-up call."""
    fn()
    walls, cpus = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return min(walls), min(cpus)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--geometries", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)

    from linkage import examples
    from linkage.kinematics.instant_centre import instant_centre
    from linkage.kinematics.solver import solve_batch
    from linkage.symbolic import four_bar_batch

    bike = examples.load("horst")
    rng = np.random.default_rng(0)
    G, N = args.geometries, args.steps
    coords = bike.coords[None] + rng.normal(0.0, 2.0, (G, *bike.coords.shape))
    s = np.linspace(0.0, bike.shock.stroke, N)
    e1, e2 = (bike.index(e) for e in bike.shock.eyes)
    e2e = np.hypot(*(coords[:, e1] - coords[:, e2]).T)  # each geometry drawn at top-out
    axle = bike.wheels.rear_axle
    body = bike.axle_body.name

    def symbolic():
        return four_bar_batch(bike, coords, s, eye_to_eye=e2e)

    def generic():
        sol = solve_batch(bike, coords, s, eye_to_eye=e2e)
        ic = instant_centre(sol[axle], sol.velocity(axle), sol.body_omega(body))
        return sol, ic, sol.velocity(axle)[..., 1]

    res = symbolic()
    sol, ic, lr = generic()
    both = res.valid & sol.valid
    agree = np.nanmax(np.abs(res.leverage_ratio[both] / lr[both] - 1.0))
    print(f"batch: {G} geometries x {N} stroke steps = {G * N:,} configurations "
          f"({int(res.valid.sum())} valid symbolic, {int(sol.valid.sum())} generic), {os.cpu_count()} cores, "
          f"load average "
          f"{os.getloadavg()[0]:.2f}")
    print(f"max relative leverage-ratio difference symbolic vs generic: {agree:.2e}")
    w, c = best(symbolic, args.repeat)
    print(f"symbolic four_bar_batch (positions, IC, LR): {w * 1e3:8.1f} ms wall, {c * 1e3:8.1f} ms CPU "
          f"(target < 100 ms wall)")
    w2, c2 = best(generic, args.repeat)
    print(f"generic solve_batch + IC + LR:               {w2 * 1e3:8.1f} ms wall, {c2 * 1e3:8.1f} ms CPU")
    print(f"speed-up (wall): {w2 / w:.1f}x")


if __name__ == "__main__":
    main()
