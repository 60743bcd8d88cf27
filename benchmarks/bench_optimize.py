"""Synthesis: time to meet a 3-point, 4-band target; optimize's and sweep's evaluations per second; a cluster.

    python benchmarks/bench_optimize.py [--repeat 3] [--designs 100000] [--quick]

The problem: the bundled Horst four-bar with its Horst, main and rocker
pivots moved (each within +-40 mm), four metrics (anti-squat at sag and in
the 30x45 gear, progression, pedal kickback at full travel) on 101 strokes
plus sag, every packaging check.  The target: anti-squat at sag 105-125 %,
anti-squat in 30x45 100-115 %, progression 18-28 %, kickback at most 16 deg.

Printed, for the numpy kernel and (with the ``fast`` extra) numba:

* the floor: a bare ``solve_batch`` of the sweep's designs (the solve alone);
* ``linkage.sweep`` over a full-factorial grid of the three points
  (5 x 5 positions each within +-10 mm, 15 625 designs), evaluations per second;
* ``linkage.optimize`` on the same problem (its own populations, polish
  off), evaluations per second at the default population over 10
  generations and over the default 60 (a search's fixed costs, the drawn
  bike's evaluation and the returned designs' checks, weigh less over a
  whole run), at a large population over 10, and with 8 islands
  (``--islands 8``) over 10, each against the same candidates evaluated as
  one sweep batch (the cost
  of a design depends on how far its checks let it go, so a sweep of other
  designs is not the same work);
* the time to meet the target (polish on and off);
* a 100 000-design sweep on one worker (in-process, and a 1-worker
  ``LocalCluster``) against a 2-worker ``LocalCluster`` (threads, and
  processes), over the optimizer's +-40 mm box (most designs refused by the
  cheap checks: a short job, where dispatch weighs) and over the throughput
  figures' +-10 mm box (most designs solved, a fifth of them feasible).

Each figure is the best of ``--repeat`` runs; each line names the issue's
target (optimize >= 80 % of sweep's evaluations/s, numba >= 3x numpy on
both, a 2-worker cluster >= 1.6x one worker).  The numpy and numba kernels
spread one large solve over the machine's cores (numba below
``evaluators.SERIAL_SAMPLES`` samples runs on one thread); a cluster's
worker solves on its own thread alone, so "one worker" is the same sweep
in this process on one thread (``evaluators.single_threaded``), and the
all-cores figure is printed beside it.  The heap is tuned as the command
line tunes it (``heap.keep_freed_memory``; ``LINKAGE_MALLOC=default`` leaves
glibc's own), and a process worker's as this process's
(``synthesis.cluster.local_cluster``): the figures are the commands'.

The machine these figures come from may be shared: quote them with the floor
measured in the same run and the load average printed with them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time

from linkage import options as _options
from linkage.kinematics import heap

if not _options.wants_default("LINKAGE_MALLOC"):  # the heap as the command line tunes it (LINKAGE_MALLOC=default:
    heap.keep_freed_memory()                        # glibc's own, as the library alone leaves it)

TARGETS = ["anti_squat@sag=105:125", "anti_squat@gear=30x45=100:115", "progression=18:28", "kickback_end=:16"]
MOVES = ["horst_pivot", "main_pivot", "rocker_pivot"]


def _grid(bike, n, span=40.0):
    import numpy as np

    axis = np.linspace(-span, span, n)
    offsets = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2)
    return {m: bike.point(m) + offsets for m in MOVES}


def _kernels():
    out = ["numpy"]
    try:
        import numba  # noqa: F401

        out.append("numba")
    except ImportError:
        pass
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--designs", type=int, default=100_000, help="designs of the cluster sweep")
    ap.add_argument("--quick", action="store_true", help="skip the time-to-target runs")
    ap.add_argument("--part", choices=("all", "throughput", "cluster"), default="all",
                    help="only the evaluations/s figures, or only the cluster's (default: all)")
    ap.add_argument("--kernel", choices=("numpy", "numba"), action="append",
                    help="only this kernel's evaluations/s (repeatable; default: every kernel installed)")
    ap.add_argument("--one-thread", action="store_true",
                    help="evaluations/s with every solve on one thread (then the per-CPU-second figures, which a "
                         "shared machine's load hardly moves, compare like with like)")
    args = ap.parse_args(argv)

    def load() -> str:
        return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())

    print(f"{os.cpu_count()} cores, {load()}")
    import numpy as np

    import linkage
    from linkage import options
    from linkage.curves import state_bodies, state_points
    from linkage.kinematics.solver import solve_batch, stroke_grid
    from linkage.synthesis import make_problem
    from linkage.synthesis.fronts import sweep_designs

    bike = linkage.examples.load("horst")
    metrics = [t.rpartition("=")[0] for t in TARGETS]
    problem = make_problem(bike, MOVES, metrics)
    grid = _grid(bike, 5, span=10.0)
    cands = [grid[m] for m in MOVES]
    mesh = np.meshgrid(*[np.arange(c.shape[0]) for c in cands], indexing="ij")
    xy = np.stack([c[m.ravel()] for c, m in zip(cands, mesh)], axis=1)
    strokes = np.append(stroke_grid(bike, 101), bike.shock.sag_stroke)

    def best(fn):
        fn()  # warm (and compile)
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t)
        return min(times), out

    import importlib

    search_module = importlib.import_module("linkage.synthesis.search")  # the module (the package exports a function)
    from linkage.synthesis.designs import evaluate_population

    def optimize_with_archive(pop, maxiter=10, islands=1):
        """optimize's evaluations/s, and the candidates it evaluated (recorded on the way)."""
        seen = []

        def recording(problem, xy, sizes=None, **kw):
            seen.append((xy, sizes))
            return evaluate_population(problem, xy, sizes, **kw)

        search_module.evaluate_population = recording
        try:
            r = linkage.optimize(bike, moves=MOVES, targets=TARGETS, seed=0, popsize=pop, maxiter=maxiter,
                                 islands=islands, polish=False, progress=False)
        finally:
            search_module.evaluate_population = evaluate_population
        return r, np.concatenate([a for a, _ in seen])

    def timed(fn):
        def run():
            t = time.perf_counter()
            out = fn()
            return time.perf_counter() - t, out
        return run

    cpu: dict = {}  # the fewest CPU seconds (every thread of this process) of each run

    def interleaved(runs: dict) -> dict:
        """Best-of-``--repeat`` seconds (and the output) of each run, the runs taking turns (a shared machine's
        load drifts: each figure sees the same)."""
        for run in runs.values():
            run()  # warm (and compile)
        out = {k: (float("inf"), None) for k in runs}
        for _ in range(args.repeat):
            for k, run in runs.items():
                c = time.process_time()
                t, res = run()
                cpu[k] = min(cpu.get(k, float("inf")), time.process_time() - c)
                if t < out[k][0]:
                    out[k] = (t, res)
        return out

    def optimize_run(pop, maxiter=10, islands=1):
        def run():
            r, archive = optimize_with_archive(pop, maxiter, islands)
            return r.seconds, (r, archive)  # the search's own seconds
        return run

    # (popsize, generations, islands): the default population over 10 and over the default 60 generations, a large
    # population, and 8 islands of the default one (8 searches, one batch of 8 x 256 candidates per generation)
    pops = {"optimize": (24, 10, 1), "optimize, popsize 200": (200, 10, 1), "optimize, 60 generations": (24, 60, 1),
            "optimize, 8 islands": (24, 10, 8)}
    rates: dict = {}
    per_cpu: dict = {}

    def one_thread():
        from linkage.kinematics.evaluators import single_threaded

        return single_threaded()

    for kernel in (args.kernel or _kernels()) if args.part != "cluster" else ():
        with options.using(kernel=kernel), (one_thread() if args.one_thread else contextlib.nullcontext()):
            cpu.clear()
            got = interleaved({"floor": timed(lambda: solve_batch(bike, problem.coords(xy), strokes,
                                                                  points=state_points(bike),
                                                                  bodies=state_bodies(bike))),
                               "sweep": timed(lambda: sweep_designs(problem, cands)),
                               **{label: optimize_run(*run) for label, run in pops.items()}})
            res = got["sweep"][1]
            row = {"floor": xy.shape[0] / got["floor"][0], "sweep": xy.shape[0] / got["sweep"][0]}
            print(f"[{kernel}] floor (bare solve_batch of the {xy.shape[0]} grid designs): {row['floor']:,.0f}/s; "
                  f"sweep {row['sweep']:,.0f}/s ({row['floor'] / row['sweep']:.2f}x the floor's time; "
                  f"{res.feasible.mean():.0%} feasible)")
            for label in pops:
                r, archive = got[label][1]
                same, _ = best(lambda archive=archive: evaluate_population(problem, archive))
                row[label] = r.evaluations / r.seconds
                row[label + " (its designs in one batch)"] = archive.shape[0] / same
                print(f"[{kernel}] {label}: {row[label]:,.0f} evaluations/s ({row[label] / row['sweep']:.0%} of "
                      f"sweep's; target >= 80 %); its {archive.shape[0]} designs "
                      f"evaluated as one sweep batch: {archive.shape[0] / same:,.0f}/s "
                      f"(optimize at {row[label] * same / archive.shape[0]:.0%} of that)")
            rates[kernel] = row
            # per CPU-second: the optimize runs' CPU includes building their problem (a few solves of the bike)
            per_cpu[kernel] = {k: (xy.shape[0] if k in ("floor", "sweep") else got[k][1][0].evaluations) / v
                               for k, v in cpu.items()}
            pc = per_cpu[kernel]
            print(f"[{kernel}] per CPU-second{' (one thread)' if args.one_thread else ''}: floor {pc['floor']:,.0f}, "
                  f"sweep {pc['sweep']:,.0f}, " + ", ".join(f"{k} {pc[k]:,.0f} ({pc[k] / pc['sweep']:.0%} of sweep's)"
                                                          for k in pops))
            print(f"[{kernel}] {load()}")
    if "numba" in rates:
        for key in rates["numpy"]:
            print(f"numba / numpy, {key}: {rates['numba'][key] / rates['numpy'][key]:.2f}x"
                  + (" (target >= 3x)" if key in ("sweep", "optimize") else ""))
        print("numba / numpy per CPU-second: " + ", ".join(f"{k} {per_cpu['numba'][k] / per_cpu['numpy'][k]:.2f}x"
                                                          for k in per_cpu["numpy"]))

    if not args.quick and args.part == "all":
        for polish in (True, False):
            times = []
            for seed in range(args.repeat):
                t0 = time.perf_counter()
                res = linkage.optimize(bike, moves=MOVES, targets=TARGETS, seed=seed, progress=False, polish=polish)
                times.append(time.perf_counter() - t0)
                assert res.best.meets
            print(f"meet the 3-point, 4-band target, polish {'on' if polish else 'off'}: best {min(times):.2f} s, "
                  f"median {sorted(times)[len(times) // 2]:.2f} s over {args.repeat} seeds")

    if args.part == "throughput":
        return 0
    # a cluster: the same sweep of ``--designs`` designs on one worker and on a 2-worker LocalCluster, over the
    # optimizer's +-40 mm box (most designs refused by the cheap checks: a short job) and over the +-10 mm box of
    # the throughput figures (most designs solved and measured)
    n = int(round(args.designs ** (1 / 6)))
    while n ** 6 < args.designs:
        n += 1
    total = n ** 6
    from linkage.kinematics.evaluators import single_threaded

    try:
        from dask.distributed import Client

        from linkage.synthesis.cluster import local_cluster
    except ImportError:
        Client = None
    for span in (40.0, 10.0):
        big = _grid(bike, n, span=span)
        cands = [big[m] for m in MOVES]
        where = f"{total:,} designs within +-{span:g} mm"

        def alone(cands=cands):
            with single_threaded():
                return sweep_designs(problem, cands, workers=1)

        every, res = best(lambda cands=cands: sweep_designs(problem, cands, workers=1))
        one, _ = best(alone)
        print(f"sweep of {where} ({res.feasible.mean():.0%} feasible) in this process: one thread (one worker) "
              f"{one:.2f} s ({total / one:,.0f}/s), every core {every:.2f} s ({total / every:,.0f}/s); {load()}")
        if Client is None:
            print("dask not installed: skipping the local cluster")
            continue
        for processes in (False, True):  # (process workers start with this process's heap: local_cluster)
            kind = "processes" if processes else "threads"
            with contextlib.ExitStack() as stack:  # both clusters up at once, taking turns with one thread's runs
                runs = {"one thread": timed(alone)}
                for workers in (1, 2):
                    cluster = stack.enter_context(local_cluster(workers, processes=processes))
                    client = stack.enter_context(Client(cluster))
                    runs[workers] = timed(lambda client=client, cands=cands: sweep_designs(problem, cands,
                                                                                           client=client))
                took = {k: v[0] for k, v in interleaved(runs).items()}
            print(f"sweep of {where}, 2-worker LocalCluster ({kind}): {took[2]:.2f} s, "
                  f"{took['one thread'] / took[2]:.2f}x one worker in-process ({took['one thread']:.2f} s), "
                  f"{took[1] / took[2]:.2f}x a 1-worker LocalCluster ({took[1]:.2f} s); target >= 1.6x; {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
