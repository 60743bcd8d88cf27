"""What ``linkage plot`` does on its way to the file: the tyre envelope's fast form against brute force, and
the command's imports (matplotlib's figure and Agg canvas, never pyplot).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from linkage import examples
from linkage.plot import tyre_envelope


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
