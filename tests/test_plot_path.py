"""What ``linkage plot`` does on its way to the file: the tyre envelope's fast form against brute force, the
ticks it makes, the command's imports (matplotlib's figure and Agg canvas, never pyplot) and its exit.
"""

from __future__ import annotations

import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from linkage import examples
from linkage.plot import ticks_in_view, tyre_envelope


def _brute_envelope(centres, radius, n=241):
    """Each circle's points, NaN where a point is strictly inside another circle (distances one by one)."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    out = []
    for i, c in enumerate(centres):
        for k in range(n):
            p = (c[0] + radius * np.cos(t[k]), c[1] + radius * np.sin(t[k]))
            hidden = any((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 < (radius * (1.0 - 1e-9)) ** 2
                         for j, q in enumerate(centres) if j != i)
            out.append((np.nan, np.nan) if hidden else p)
        out.append((np.nan, np.nan))
    return np.array(out)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 12), st.floats(5.0, 400.0), st.floats(0.5, 300.0), st.integers(0, 2**32 - 1))
def test_envelope_against_brute_force(count, radius, spread, seed):
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(count, 2)) * spread + rng.uniform(-1500.0, 1500.0, 2)
    fast, slow = tyre_envelope(centres, radius), _brute_envelope(centres, radius)
    np.testing.assert_array_equal(np.isnan(fast), np.isnan(slow))
    np.testing.assert_allclose(fast[~np.isnan(fast)], slow[~np.isnan(slow)], rtol=0, atol=1e-9)


def test_envelope_of_an_axle_path_keeps_the_outer_arcs():
    """Tyres along a line: the first and last tyres' outer halves stay, every point kept is on no other tyre."""
    centres = np.column_stack([np.linspace(0.0, 100.0, 11), np.zeros(11)])
    env = tyre_envelope(centres, 50.0)
    kept = env[np.all(np.isfinite(env), axis=1)]
    d = np.hypot(kept[:, None, 0] - centres[None, :, 0], kept[:, None, 1] - centres[None, :, 1])
    assert np.all(d.min(axis=1) > 50.0 * (1 - 1e-6))  # on or outside every tyre
    assert np.any(np.isclose(kept, [-50.0, 0.0]).all(axis=1)) and np.any(np.isclose(kept, [150.0, 0.0]).all(axis=1))


def _drawn_ticks(lo, hi, nbins, in_view):
    """(locations, labels, offset text) of the ticks drawn on both axes of a small panel showing lo..hi."""
    fig = Figure(figsize=(3.0, 2.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot([lo, hi], [hi, lo])
    params = {} if nbins is None else {"nbins": nbins}
    if in_view:
        ticks_in_view(ax, **params)
    elif params:
        ax.locator_params(**params)
    fig.canvas.draw()
    out = []
    for axis in (ax.xaxis, ax.yaxis):
        lo, hi = sorted(axis.get_view_interval())
        tol = 1e-10 * (hi - lo)
        drawn = [t for t in axis.get_major_ticks() if lo - tol <= t.get_loc() <= hi + tol]
        out.append(([float(t.get_loc()) for t in drawn], [t.label1.get_text() for t in drawn],
                    axis.get_offset_text().get_text()))
    return out


@settings(max_examples=60, deadline=None)
@given(st.floats(-1e4, 1e4), st.floats(-3.0, 4.0), st.sampled_from([None, 4, 5]))
def testticks_in_view_are_the_default_ticks_drawn(lo, log_span, nbins):
    """The same ticks, labels and offset as matplotlib's default locator, for spans from 1e-3 to 1e4."""
    hi = lo + 10.0**log_span
    assert _drawn_ticks(lo, hi, nbins, True) == _drawn_ticks(lo, hi, nbins, False)


def test_ticks_beyond_the_view_are_not_made():
    fig = Figure(figsize=(3.0, 2.4))
    FigureCanvasAgg(fig)
    a, b = fig.add_subplot(121), fig.add_subplot(122)
    for ax in (a, b):
        ax.plot([0.0, 170.0], [2.3, 3.0])
    a.locator_params(nbins=4)
    assert ticks_in_view(b, nbins=4) is b
    fig.canvas.draw()
    for axis_a, axis_b in ((a.xaxis, b.xaxis), (a.yaxis, b.yaxis)):
        lo, hi = axis_b.get_view_interval()
        assert all(lo <= t.get_loc() <= hi for t in axis_b.get_major_ticks())
        assert len(axis_b.get_major_ticks()) < len(axis_a.get_major_ticks())


def test_the_command_draws_without_pyplot(tmp_path):
    out = tmp_path / "sheet.png"
    code = ("import sys; from linkage.cli import main; "
            f"status = main(['plot', {str(examples.path('horst'))!r}, {str(examples.path('single_pivot'))!r}, "
            f"'-o', {str(out)!r}]); "
            "print(status, 'matplotlib.pyplot' in sys.modules, 'matplotlib.figure' in sys.modules)")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert res.stdout.split()[-3:] == ["0", "False", "True"], res.stdout + res.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _console(args, tmp_path):
    """Run ``python -m linkage ARGS``; an exit handler reports whether the garbage collector was frozen."""
    code = ("import atexit, gc, runpy, sys; "
            "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0)); "
            f"sys.argv = ['linkage', *{args!r}]; runpy.run_module('linkage', run_name='__main__')")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                          env={**os.environ, "MPLBACKEND": "Agg"})


def test_the_program_exits_after_a_plot_with_the_collector_frozen(tmp_path):
    out = tmp_path / "sheet.png"
    res = _console(["plot", str(examples.path("single_pivot")), "--steps", "21", "-o", str(out)], tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == [f"wrote {out}", "frozen True"]  # its output, then the exit handlers
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_other_commands_and_errors_exit_as_before(tmp_path):
    res = _console(["analyze", str(examples.path("single_pivot")), "--steps", "11", "--format", "json"], tmp_path)
    assert res.returncode == 0 and res.stdout.splitlines()[-1] == "frozen False", res.stderr
    res = _console(["plot", str(tmp_path / "missing.toml"), "-o", str(tmp_path / "x.png")], tmp_path)
    assert res.returncode == 2 and res.stderr.startswith("linkage: error: ") and len(res.stderr.splitlines()) == 1
    assert not (tmp_path / "x.png").exists()
