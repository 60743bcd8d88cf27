"""Compiled checks of candidate designs (numba, the ``fast`` extra), used when the kernel is numba.

Each reproduces the numpy code it replaces (:func:`linkage.synthesis.packaging.too_close`
on a plain drivetrain, the tyre keep-out of :mod:`linkage.synthesis.designs`,
:func:`linkage.plausibility.path_reductions`) operation for operation, in the
same floating-point order, so the verdicts and numbers are the same; a
candidate's loop stops at its first failure (a verdict is a yes or no).  The
checks of a large batch run in parallel over its candidates, above the
solver's :data:`~linkage.kinematics.evaluators.SERIAL_SAMPLES`.
"""

from __future__ import annotations

import types

import numpy as np

from .._jit import numba
from ..kinematics import evaluators

__all__ = ["too_close_plain", "too_close_in", "tyre_hits", "path_reductions"]


def _too_close_py(pts, axs, rows, cols, axle_col, N, ring_limit, chain_limit, r_ring, cogs, check_chain,
                  ring_first, ring_bad, chain_bad):
    # candidate j is row rows[j]; its checked point k is column cols[k] of pts, its axle column axle_col of axs
    G, P = rows.shape[0], cols.shape[0]
    for j in numba.prange(G):  # each candidate on its own: parallel over candidates, or serial
        g = rows[j]
        for k in range(P):  # the ring: the closest sample of each point (no verdict where a sample is NaN)
            col = cols[k]
            m = np.inf
            nan = False
            for n in range(N):
                x = pts[g, n, col, 0]
                y = pts[g, n, col, 1]
                d = np.sqrt(x * x + y * y)
                if d != d:
                    nan = True
                    break
                if d < m:
                    m = d
            if not nan and m < ring_limit[k]:
                ring_bad[j] = True
                break
        bad = False
        for n in range(N if check_chain and not (ring_first and ring_bad[j]) else 0):
            # (the numpy test goes cog by cog; any order gives the same verdict)
            ax = -axs[g, n, axle_col, 0]
            ay = -axs[g, n, axle_col, 1]
            dist = np.sqrt(ax * ax + ay * ay)
            ux = ax / dist
            uy = ay / dist
            for c in range(cogs.shape[0]):
                r_cog = cogs[c]
                ca = (r_cog - r_ring) / dist
                sa = np.sqrt(1.0 - ca * ca)
                nx = ca * ux - sa * uy
                ny = ca * uy + sa * ux
                for k in range(P):
                    x = pts[g, n, cols[k], 0]
                    y = pts[g, n, cols[k], 1]
                    side = nx * x
                    side += ny * y
                    side -= r_ring
                    if np.abs(side) >= chain_limit[k]:
                        continue
                    # near the run's line (or NaN): measured to the span itself
                    sx = r_ring * nx
                    sy = r_ring * ny
                    ex = -ax + r_cog * nx
                    ey = -ay + r_cog * ny
                    wx = ex - sx
                    wy = ey - sy
                    vx = x - sx
                    vy = y - sy
                    t = (vx * wx + vy * wy) / (wx * wx + wy * wy)
                    if t < 0.0:
                        t = 0.0
                    elif t > 1.0:
                        t = 1.0
                    dx = vx - t * wx
                    dy = vy - t * wy
                    if not (np.sqrt(dx * dx + dy * dy) >= chain_limit[k]):
                        bad = True
                        break
                if bad:
                    break
            if bad:
                break
        chain_bad[j] = bad


def _named(fn, name: str):
    """``fn`` under another name: numba's on-disk cache tells compiled functions apart by name, not by options."""
    out = types.FunctionType(fn.__code__, fn.__globals__, name, fn.__defaults__, fn.__closure__)
    out.__qualname__ = name
    return out


_too_close = numba.njit(cache=True, nogil=True, error_model="numpy")(_named(_too_close_py, "_too_close"))  # serial
_too_close_parallel = numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")(
    _named(_too_close_py, "_too_close_parallel"))


def too_close_plain(paths, axle, ring_limit, chain_limit, r_ring: float, cogs, check_chain: bool, *,
                    ring_first: bool = False):
    """:func:`~linkage.synthesis.packaging.too_close` on a plain drivetrain.

    ``paths`` (G, N, P, 2) are the checked points, ``axle`` (G, N, 2) the rear axle (read in place, any strides);
    with ``ring_first`` the chain run of a candidate that fails the chainring is not looked at (False).
    """
    paths = np.asarray(paths, dtype=float)
    G, N, P = paths.shape[:3]
    return too_close_in(paths, np.asarray(axle, dtype=float)[:, :, None, :], np.arange(G), np.arange(P), 0, N,
                        ring_limit, chain_limit, r_ring, cogs, check_chain, ring_first=ring_first)


def too_close_in(points, axles, rows, cols, axle_col: int, N: int, ring_limit, chain_limit, r_ring: float, cogs,
                 check_chain: bool, *, ring_first: bool = False):
    """:func:`too_close_plain` read in place from solved points: nothing is gathered.

    Candidate ``j`` is row ``rows[j]`` of ``points`` (G, >= N, n, 2) and
    ``axles``; its checked points are the columns ``cols`` of ``points``,
    its rear axle column ``axle_col`` of ``axles``; the first ``N`` stroke
    samples are checked.  Returns two boolean arrays of shape (len(rows),).
    """
    G = len(rows)
    ring_bad = np.zeros(G, dtype=bool)
    chain_bad = np.zeros(G, dtype=bool)
    # parallel over the candidates of a large batch, as the solver's kernel (evaluators.SERIAL_SAMPLES)
    parallel = evaluators.kernel_threads() > 1 and G * N >= evaluators.SERIAL_SAMPLES
    run = _too_close_parallel if parallel else _too_close
    run(points, axles, np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64), int(axle_col), int(N),
        np.ascontiguousarray(ring_limit, dtype=float), np.ascontiguousarray(chain_limit, dtype=float), float(r_ring),
        np.asarray(cogs, dtype=float), bool(check_chain), bool(ring_first), ring_bad, chain_bad)
    return ring_bad, chain_bad


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _tyre(ax_, ay_, fx, fy, reach2, hit):
    G, N = ax_.shape
    for g in range(G):
        for j in range(fx.shape[1]):
            for n in range(N):
                dx = ax_[g, n] - fx[g, j]
                dy = ay_[g, n] - fy[g, j]
                if dx * dx + dy * dy < reach2:
                    hit[g] = True
                    break
            if hit[g]:
                break


def tyre_hits(axle, points, reach: float) -> np.ndarray:
    """Which of G axle paths (G, N, 2) come within ``reach`` of any of their frame points (G, F, 2), (G,) bool."""
    hit = np.zeros(axle.shape[0], dtype=bool)
    _tyre(np.ascontiguousarray(axle[..., 0]), np.ascontiguousarray(axle[..., 1]),
          np.ascontiguousarray(points[..., 0]), np.ascontiguousarray(points[..., 1]), float(reach) * float(reach),
          hit)
    return hit


def _reduce_py(x, y, lr, r, mass_y, px, py, sx, sy, out):
    # each row: the reductions of linkage.plausibility.path_reductions, operation for operation; a NaN sample makes
    # the row's reduction NaN (as numpy's max and min do).  Columns: leverage_peak, leverage_min, mass_height_travel,
    # leverage_max, axle_forward, tyre_to_bb, tyre_to_main_pivot, tyre_to_seat_tube.
    G, N = x.shape
    nan = np.nan
    pivot = px.shape[0] > 0
    seat = sx.shape[0] > 0
    for g in numba.prange(G):
        peak, low, high, mass, fwd, bb, piv, st = -np.inf, np.inf, -np.inf, np.inf, -np.inf, np.inf, np.inf, np.inf
        x0 = x[g, 0]
        if seat:
            length = np.sqrt(sx[g] * sx[g] + sy[g] * sy[g])
            ux = sx[g] / length
            uy = sy[g] / length
            half = 0.5 * length
        for n in range(N):
            v = lr[g, n]
            a = np.abs(v)
            peak = nan if (a != a or peak != peak) else (a if a > peak else peak)
            low = nan if (v != v or low != low) else (v if v < low else low)
            high = nan if (v != v or high != high) else (v if v > high else high)
            xv = x[g, n]
            yv = y[g, n]
            m = mass_y - (yv - r)
            mass = nan if (m != m or mass != mass) else (m if m < mass else mass)
            f = xv - x0
            fwd = nan if (f != f or fwd != fwd) else (f if f > fwd else fwd)
            d = np.sqrt(xv * xv + yv * yv)
            bb = nan if (d != d or bb != bb) else (d if d < bb else bb)
            if pivot:
                dx = xv - px[g]
                dy = yv - py[g]
                d = np.sqrt(dx * dx + dy * dy)
                piv = nan if (d != d or piv != piv) else (d if d < piv else piv)
            if seat:
                t = xv * ux + yv * uy
                if t == t:  # np.clip: NaN stays NaN
                    if t < half:
                        t = half
                    elif t > length:
                        t = length
                dx = xv - t * ux
                dy = yv - t * uy
                d = np.sqrt(dx * dx + dy * dy)
                st = nan if (d != d or st != st) else (d if d < st else st)
        out[g, 0] = peak
        out[g, 1] = low
        out[g, 2] = mass
        out[g, 3] = high
        out[g, 4] = fwd
        out[g, 5] = bb - r
        out[g, 6] = piv - r
        out[g, 7] = st - r


_reduce = numba.njit(cache=True, nogil=True, error_model="numpy")(_named(_reduce_py, "_reduce"))
_reduce_parallel = numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")(
    _named(_reduce_py, "_reduce_parallel"))

#: The keys of :func:`path_reductions`, in its output's column order.
_REDUCED = ("leverage_peak", "leverage_min", "mass_height_travel", "leverage_max", "axle_forward", "tyre_to_bb",
            "tyre_to_main_pivot", "tyre_to_seat_tube")


def path_reductions(x, y, lr, r: float, mass_y: float, pivot=None, saddle=None) -> dict:
    """:func:`linkage.plausibility.path_reductions` compiled: the same numbers, in one pass over each path."""
    x, y, lr = (np.asarray(a, dtype=float) for a in (x, y, lr))
    G, N = x.shape
    none = np.empty(0)
    px, py = (none, none) if pivot is None else (np.ascontiguousarray(pivot[:, 0]), np.ascontiguousarray(pivot[:, 1]))
    sx, sy = (none, none) if saddle is None else (np.ascontiguousarray(saddle[:, 0]),
                                                  np.ascontiguousarray(saddle[:, 1]))
    out = np.empty((G, len(_REDUCED)))
    run = _reduce_parallel if evaluators.kernel_threads() > 1 and G * N >= evaluators.SERIAL_SAMPLES else _reduce
    run(x, y, lr, float(r), float(mass_y), px, py, sx, sy, out)
    keep = [k for k in _REDUCED if (k != "tyre_to_main_pivot" or pivot is not None)
            and (k != "tyre_to_seat_tube" or saddle is not None)]
    return {k: out[:, _REDUCED.index(k)] for k in keep}
