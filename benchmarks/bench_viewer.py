"""Server-side latency of a drag in ``linkage view``: gizmo update -> scene and plots updated.

Runs the real viser server (no browser) on a free port and times the body of
a transform control's callback (:meth:`ViewerApp.drag`), which re-solves the
bike with :func:`linkage.analyze` and pushes every scene handle, the four
uPlot plots and the read-out.  Target: under 30 ms for a four-bar at 201 steps.

    python benchmarks/bench_viewer.py [--example horst] [--steps 201] [--repeat 60]
"""

from __future__ import annotations

import argparse
import statistics
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--example", default="horst")
    parser.add_argument("--point", default="horst_pivot")
    parser.add_argument("--steps", type=int, default=201)
    parser.add_argument("--repeat", type=int, default=60)
    args = parser.parse_args(argv)

    from linkage import examples
    from linkage.viewer.app import ViewerApp
    from linkage.viewer.scene import SCALE

    bike = examples.load(args.example)
    app = ViewerApp(bike, port=0, steps=args.steps)
    try:
        x0, y0 = bike.point(args.point)
        app.drag(args.point, (x0 * SCALE, y0 * SCALE, 0.0), "start")
        total, solve_ms, push_ms = [], [], []
        for k in range(args.repeat):
            dx = 3.0 * ((k % 10) - 5)  # wiggle by up to 15 mm
            pos = ((x0 + dx) * SCALE, (y0 + 0.5 * dx) * SCALE, 0.0)
            t0 = time.perf_counter()
            error = app.drag(args.point, pos, "update")
            t1 = time.perf_counter()
            if error:
                raise SystemExit(f"bench_viewer: the drag was refused: {error}")
            total.append(1e3 * (t1 - t0))
            # the same update split into its two halves
            t2 = time.perf_counter()
            app.state.move_point(args.point, ((x0 + dx), (y0 + 0.5 * dx)), shown=True)
            t3 = time.perf_counter()
            app.push(dragging=args.point)
            t4 = time.perf_counter()
            solve_ms.append(1e3 * (t3 - t2))
            push_ms.append(1e3 * (t4 - t3))
        app.drag(args.point, (x0 * SCALE, y0 * SCALE, 0.0), "end")
    finally:
        app.stop()

    def fmt(v):
        v = sorted(v)
        p95 = v[int(0.95 * (len(v) - 1))]
        return f"median {statistics.median(v):6.2f} ms   p95 {p95:6.2f} ms   max {v[-1]:6.2f} ms"

    print(f"linkage view drag latency: {bike.name}, point {args.point}, {args.steps} steps, {args.repeat} updates")
    print(f"  drag update -> scene + plots   {fmt(total)}")
    print(f"    re-solve (analyze + pose)    {fmt(solve_ms)}")
    print(f"    push to handles              {fmt(push_ms)}")
    ok = statistics.median(total) < 30.0
    print(f"  target < 30 ms (median): {'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
