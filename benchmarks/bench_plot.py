"""CPU time of a cold ``linkage plot`` of two bikes (target under 1.5 s).

    python benchmarks/bench_plot.py [--repeat 5] [--gears all] [--pycache]

Each run is a fresh process (``python -m linkage plot horst single_pivot -o
chart.png``, nothing imported before it), so the figure includes importing
linkage and matplotlib, the analyses, building and drawing the figure and
writing the PNG.  The CPU time is the child's user + system time
(``resource``), which a busy machine inflates less than wall time; the best of
``--repeat`` runs is the figure that counts, the median shows the spread.
Other work on the machine still inflates CPU time (shared caches and cores):
the load average is printed before and after.

Python compiles linkage's modules in every run when bytecode is not written
(``PYTHONDONTWRITEBYTECODE``, as on the development machine); ``--pycache``
gives the children a private bytecode cache, filled by one uncounted run, as
an installed package has.  A phase breakdown of one in-process run of the
command's own path (no pyplot) follows.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIKES = [str(ROOT / "linkage" / "examples" / f"{n}.toml") for n in ("horst", "single_pivot")]
TARGET = 1.5  # s of CPU, best of the runs


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def cold_runs(repeat: int, extra: list[str], env: dict) -> list[float]:
    """CPU seconds of ``repeat`` cold ``linkage plot`` processes."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        png = str(Path(tmp) / "chart.png")
        for _ in range(repeat):
            before = _child_cpu()
            subprocess.run([sys.executable, "-m", "linkage", "plot", *BIKES, "-o", png, *extra], check=True,
                           env=env, stdout=subprocess.DEVNULL, cwd=ROOT)
            out.append(_child_cpu() - before)
    return out


_PHASES = """
import resource, sys
def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF); return r.ru_utime + r.ru_stime
t0 = t = cpu()
import linkage
from linkage.analysis import analyze
from linkage.examples import load
print(f"  import linkage       {cpu() - t:6.3f} s"); t = cpu()
a = [analyze(load(n)) for n in ("horst", "single_pivot")]
print(f"  two analyses         {cpu() - t:6.3f} s"); t = cpu()
import matplotlib.figure, matplotlib.backends.backend_agg
print(f"  import matplotlib    {cpu() - t:6.3f} s  (matplotlib.figure and backend_agg, no pyplot)"); t = cpu()
from matplotlib.backends.backend_agg import RendererAgg
import linkage.plot
from linkage.plot import plot_analyses, save_figure
spent = {"text": 0.0, "png": 0.0}
def timed(f, key):  # a probe of this measuring process only
    def g(*args, **kwargs):
        s = cpu()
        try:
            return f(*args, **kwargs)
        finally:
            spent[key] += cpu() - s
    return g
RendererAgg.draw_text = timed(RendererAgg.draw_text, "text")
RendererAgg.get_text_width_height_descent = timed(RendererAgg.get_text_width_height_descent, "text")
import PIL.Image
PIL.Image.Image.save = timed(PIL.Image.Image.save, "png")
axes = plot_analyses(a, gears=GEARS, pyplot=False)
print(f"  build the figure     {cpu() - t:6.3f} s"); t = cpu()
save_figure(axes, sys.argv[1])
print(f"  draw and write PNG   {cpu() - t:6.3f} s  (of which drawing and measuring text {spent['text']:.3f} s, "
      f"encoding the PNG {spent['png']:.3f} s)")
print(f"  total                {cpu():6.3f} s  (interpreter start-up included)")
"""


def phases(extra: list[str], env: dict) -> None:
    """One in-process run, timed by phase (CPU seconds; imports are cold only in a fresh process)."""
    gears = extra[1] if extra[:1] == ["--gears"] else None
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-c", _PHASES.replace("GEARS", repr(gears)), str(Path(tmp) / "c.png")],
                       check=True, env=env, cwd=ROOT)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--gears", default=None, help="also overlay these gears (e.g. all)")
    ap.add_argument("--pycache", action="store_true",
                    help="children use a private bytecode cache (filled by one uncounted run), as installed")
    args = ap.parse_args(argv)
    extra = ["--gears", args.gears] if args.gears else []
    env = {**os.environ, "MPLBACKEND": "Agg"}
    with tempfile.TemporaryDirectory() as cache:
        if args.pycache:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = cache
            cold_runs(1, extra, env)
            bytecode = "bytecode cached (--pycache)"
        elif env.get("PYTHONDONTWRITEBYTECODE"):
            bytecode = "PYTHONDONTWRITEBYTECODE is set: linkage's modules are compiled in every run"
        else:
            bytecode = "bytecode as Python writes it (__pycache__)"
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {bytecode}")
        t = time.perf_counter()
        cpu = sorted(cold_runs(args.repeat, extra, env))
        wall = (time.perf_counter() - t) / args.repeat
        verdict = "meets" if cpu[0] < TARGET else "MISSES"
        print(f"cold linkage plot of two bikes{' --gears ' + args.gears if args.gears else ''}: "
              f"best {cpu[0]:.3f} s CPU, median {cpu[len(cpu) // 2]:.3f} s over {args.repeat} runs "
              f"({verdict} the target < {TARGET} s); mean wall {wall:.2f} s; load average now "
              f"{os.getloadavg()[0]:.1f}")
        print("one run by phase (CPU):")
        phases(extra, env)
    return 0


if __name__ == "__main__":
    sys.exit(main())
