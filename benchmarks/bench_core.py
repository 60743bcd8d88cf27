"""Core benchmarks: run with ``python benchmarks/bench_core.py``.

Prints, on this machine:
1. all curves of a four-bar at 1001 stroke steps, warm, in process (target < 2 ms);
2. positions, IC and leverage ratio for a batch of 10^6 four-bar
   configurations (1000 geometries x 1000 stroke steps; target < 0.1 s);
3. a cold ``linkage analyze`` process on the bundled bike (target < 1.0 s).
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

import linkage
from linkage.kinematics.instant_centre import instant_centre


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), float(np.median(times))


def main() -> None:
    bike = linkage.examples.load("horst")
    linkage.analyze(bike, steps=1001)
    best, med = best_of(lambda: linkage.analyze(bike, steps=1001), 200)
    print(f"all curves, four-bar, 1001 steps (warm):      best {best * 1e3:7.2f} ms   median {med * 1e3:7.2f} ms"
          "   (target < 2 ms)")

    rng = np.random.default_rng(1)
    G, N = 1000, 1000
    coords = bike.coords[None] + rng.normal(0.0, 1.0, (G,) + bike.coords.shape)
    s = np.linspace(0.0, bike.shock.stroke, N)
    axle = 0  # the only point returned
    body = bike.point_names and bike.axle_body.name

    def batch():
        sol = linkage.solve_batch(bike, coords, s, points=[bike.wheels.rear_axle])
        v = sol.velocities[..., axle, :]
        ic = instant_centre(sol.points[..., axle, :], v, sol.body_omega(body))
        lr = v[..., 1]
        return sol, ic, lr

    batch()
    best, med = best_of(batch, 5)
    print(f"positions + IC + LR, 10^6 four-bar configs:   best {best * 1e3:7.1f} ms   median {med * 1e3:7.1f} ms"
          "   (target < 100 ms)")

    cold = []
    for _ in range(5):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "linkage", "analyze"], check=True, stdout=subprocess.DEVNULL)
        cold.append(time.perf_counter() - t)
    print(f"cold `linkage analyze` process:               best {min(cold):7.3f} s    median {np.median(cold):7.3f} s"
          "    (target < 1.0 s)")


if __name__ == "__main__":
    main()
