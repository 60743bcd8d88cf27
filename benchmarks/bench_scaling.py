"""Scaling to 10^6 samples: per-sample cost and peak memory of analyze, torque maps and sensitivity maps.

    python benchmarks/bench_scaling.py [--max 1000000]

Each size runs in a fresh process (so that peak RSS is that run's own); the
table gives the best time per sample of a few runs, its ratio to the 10^4 run (target <= 1.3),
the peak RSS above the process's baseline (numpy and linkage imported, the
bike loaded), and that peak over the size of the result's own arrays (target
<= 1.5).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

CASES = ("analyze", "torque_map", "sensitivity_map")


def _nbytes(obj, seen=None) -> int:
    """Bytes of every distinct numpy array reachable from ``obj`` (the result's own size)."""
    import numpy as np

    seen = set() if seen is None else seen
    if isinstance(obj, np.ndarray):
        base = obj
        while isinstance(base.base, np.ndarray):
            base = base.base
        if id(base) in seen:
            return 0
        seen.add(id(base))
        return base.nbytes
    if isinstance(obj, dict):
        return sum(_nbytes(v, seen) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(_nbytes(v, seen) for v in obj)
    if hasattr(obj, "__dataclass_fields__"):
        return sum(_nbytes(getattr(obj, f), seen) for f in obj.__dataclass_fields__)
    return 0


def child(case: str, size: int, repeat: int) -> None:
    import numpy as np

    import linkage
    from linkage.pivots import sensitivity_map, torque_map
    from linkage.pivots.regions import make_grid

    name = "stephenson_six_bar" if case == "sensitivity_rotation" else "horst"
    bike = linkage.examples.load(name)
    linkage.analyze(bike, steps=101)  # warm: imports, plan, caches
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    def once():
        if case == "analyze":
            return linkage.analyze(bike, steps=size), size
        if case == "torque_map":
            side = int(round(size ** 0.5))
            return torque_map(bike, make_grid(-600, 200, -200, 600, side, side)), side * side
        # sensitivity maps: candidates x 102 strokes (101 checked steps and the state)
        side = int(round((size / 102) ** 0.5))
        point = "rocker_pivot" if name == "horst" else "main_pivot"
        x, y = bike.point(point)
        res = sensitivity_map(bike, point, make_grid(x - 20, x + 20, y - 20, y + 20, side, side), steps=101,
                              progress=False)
        return res, side * side * 102

    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        res, count = once()
        best = min(best, time.perf_counter() - t)
        if _ < repeat - 1:
            del res
    size = count
    dt = best
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - base
    print(json.dumps({"case": case, "size": size, "seconds": dt, "peak": peak, "result": _nbytes(res)}))
    del np


def run(case: str, size: int) -> dict:
    repeat = 5  # best of 5 at every size
    out = subprocess.run([sys.executable, __file__, "--child", case, str(size), str(repeat)], check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max", type=int, default=1_000_000)
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child[0], int(args.child[1]), int(args.child[2]))
        return 0
    sizes = [s for s in (10_000, 100_000, 1_000_000) if s <= args.max]
    print(f"{'case':<22}{'samples':>10}{'time (s)':>10}{'us/sample':>11}{'vs 10^4':>9}{'peak MB':>9}"
          f"{'result MB':>11}{'peak/result':>13}")
    for case in CASES + ("sensitivity_rotation",):
        first = None
        for size in sizes:
            r = run(case, size)
            per = r["seconds"] / r["size"] * 1e6
            first = first or per
            ratio = r["peak"] / max(r["result"], 1)
            print(f"{case:<22}{r['size']:>10}{r['seconds']:>10.3f}{per:>11.3f}{per / first:>9.2f}"
                  f"{r['peak'] / 1e6:>9.1f}{r['result'] / 1e6:>11.1f}{ratio:>13.2f}")
    print("targets: time per sample at 10^6 within 1.3x of 10^4; peak within 1.5x of the result's size")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
