"""Compiled checks of candidate designs (numba, the ``fast`` extra), used when the kernel is numba.

Each reproduces the numpy code it replaces (:func:`linkage.synthesis.packaging.too_close`
on a plain drivetrain, the tyre keep-out of :mod:`linkage.synthesis.designs`,
:func:`linkage.plausibility.path_reductions`, and the curves of
:func:`linkage.curves.rear_curves` the batch metrics read on a plain chain)
operation for operation, in the same floating-point order, so the verdicts
and numbers are the same (a least distance is the root of the least squared
distance: ``sqrt`` is monotonic and correctly rounded); a
candidate's loop stops at its first failure (a verdict is a yes or no).  The
checks of a large batch run in parallel over its candidates, above the
solver's :data:`~linkage.kinematics.evaluators.SERIAL_SAMPLES`.
"""

from __future__ import annotations

import types

import numpy as np

from .._jit import numba
from ..curves import gear_radii
from ..kinematics import evaluators

__all__ = ["too_close_plain", "too_close_in", "tyre_hits", "path_reductions", "state_curves", "CURVES"]


def _too_close_py(pts, axs, fixed, rows, cols, fcols, axle_col, N, ring_limit, chain_limit, r_ring, cogs, check_chain,
                  ring_first, ring_bad, chain_bad):
    # candidate j is row rows[j]; its checked point k is column cols[k] of pts (a path), then column fcols[k - P] of
    # fixed (a point fixed to the frame: the same at every sample); its axle column axle_col of axs
    G, P, F = rows.shape[0], cols.shape[0], fcols.shape[0]
    for j in numba.prange(G):  # each candidate on its own: parallel over candidates, or serial
        g = rows[j]
        for k in range(F):  # a frame point's distance to the chainring's centre is one number
            x = fixed[g, fcols[k], 0]
            y = fixed[g, fcols[k], 1]
            d = x * x + y * y
            if d == d and np.sqrt(d) < ring_limit[P + k]:
                ring_bad[j] = True
                break
        for k in range(P if not ring_bad[j] else 0):  # the ring: each path's closest sample (no verdict at a NaN)
            col = cols[k]
            m = np.inf  # the least squared distance: its root is the least distance (sqrt is monotonic and
            nan = False  # correctly rounded), one root for the whole path
            for n in range(N):
                x = pts[g, n, col, 0]
                y = pts[g, n, col, 1]
                d = x * x + y * y
                if d != d:
                    nan = True
                    break
                if d < m:
                    m = d
            if not nan and np.sqrt(m) < ring_limit[k]:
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
                for k in range(P + F):
                    if k < P:
                        x = pts[g, n, cols[k], 0]
                        y = pts[g, n, cols[k], 1]
                    else:
                        x = fixed[g, fcols[k - P], 0]
                        y = fixed[g, fcols[k - P], 1]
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
                 check_chain: bool, *, ring_first: bool = False, fixed=None, fixed_cols=()):
    """:func:`too_close_plain` read in place from solved points: nothing is gathered.

    Candidate ``j`` is row ``rows[j]`` of ``points`` (G, >= N, n, 2) and
    ``axles``; its checked points are the columns ``cols`` of ``points``,
    then the columns ``fixed_cols`` of ``fixed`` (G, m, 2), points fixed to
    the frame (the same at every sample); ``ring_limit`` and ``chain_limit``
    follow that order.  Its rear axle is column ``axle_col`` of ``axles``;
    the first ``N`` stroke samples are checked.  Returns two boolean arrays
    of shape (len(rows),).
    """
    G = len(rows)
    ring_bad = np.zeros(G, dtype=bool)
    chain_bad = np.zeros(G, dtype=bool)
    # parallel where the solve of the batch is (evaluators.SERIAL_SAMPLES), whichever candidates are left to check
    parallel = evaluators.kernel_threads() > 1 and points.shape[0] * N >= evaluators.SERIAL_SAMPLES
    run = _too_close_parallel if parallel else _too_close
    fixed = np.empty((1, 0, 2)) if fixed is None else fixed
    run(points, axles, fixed, np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64),
        np.asarray(fixed_cols, dtype=np.int64), int(axle_col), int(N), np.ascontiguousarray(ring_limit, dtype=float),
        np.ascontiguousarray(chain_limit, dtype=float), float(r_ring), np.asarray(cogs, dtype=float),
        bool(check_chain), bool(ring_first), ring_bad, chain_bad)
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
            # the distances' least squares (one root each at the end: sqrt is monotonic and correctly rounded, so
            # the root of the least square is the least of the roots)
            d = xv * xv + yv * yv
            bb = nan if (d != d or bb != bb) else (d if d < bb else bb)
            if pivot:
                dx = xv - px[g]
                dy = yv - py[g]
                d = dx * dx + dy * dy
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
                d = dx * dx + dy * dy
                st = nan if (d != d or st != st) else (d if d < st else st)
        out[g, 0] = peak
        out[g, 1] = low
        out[g, 2] = mass
        out[g, 3] = high
        out[g, 4] = fwd
        out[g, 5] = np.sqrt(bb) - r
        out[g, 6] = np.sqrt(piv) - r
        out[g, 7] = np.sqrt(st) - r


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


#: The curves :func:`state_curves` composes, in its output's row order.
CURVES = ("wheel_travel", "leverage_ratio", "axle_x", "axle_y", "ic_x", "ic_y", "chain_growth", "pedal_kickback",
          "anti_squat", "anti_rise", "frame_pitch")
_DEG = 180.0 / np.pi  # np.degrees' factor


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _chain_line(px, py, r_ring, r_cog):
    # linkage.curves._chain_line with invalid="nan", then linkage.chain.chain_line: normal, gamma, span
    if not np.sqrt(px * px + py * py) > np.abs(r_ring - r_cog):  # no chain line
        px, py = np.nan, np.nan
    dx, dy = -px, -py
    dist = np.sqrt(dx * dx + dy * dy)
    ca = (r_cog - r_ring) / dist
    sa = np.sqrt(1.0 - ca * ca)
    ux, uy = dx / dist, dy / dist
    nx = ca * ux - sa * uy
    ny = ca * uy + sa * ux
    return nx, ny, np.arctan2(-nx, ny), dist * sa


def _curves_py(axle, vel, top, wa, wo, front, rings, cogs, rr, fr, mx, my, pitch, ratio, out):
    # each sample m of the flattened batch, each gear k: linkage.curves.rear_curves on a plain chain (invalid="nan"),
    # operation for operation; the ground and everything not of the gear once per sample
    K = rings.shape[0]
    nan = np.nan
    for m in numba.prange(axle.shape[0]):
        a_x, a_y, v_x, v_y = axle[m, 0], axle[m, 1], vel[m, 0], vel[m, 1]
        x0, y0, f_x, f_y = top[m, 0], top[m, 1], front[m, 0], front[m, 1]
        # ground (linkage.ground.ground)
        if pitch:
            dx, dy = f_x - a_x, f_y - a_y
            dist = np.sqrt(dx * dx + dy * dy)
            angle = np.arctan2(dy, dx) + np.arccos((fr - rr) / dist)
            nx, ny = np.cos(angle), np.sin(angle)
            rcx, rcy = a_x - rr * nx, a_y - rr * ny
            fcx, fcy = f_x - fr * nx, f_y - fr * ny
            tx, ty = ny, -nx
        else:
            nx, ny, tx, ty = 0.0, 1.0, 1.0, 0.0
            rcx, rcy = a_x - 0.0, a_y - rr
            fcx, fcy = f_x, rcy
        wb = (fcx - rcx) * tx + (fcy - rcy) * ty
        h = (mx - rcx) * nx + (my - rcy) * ny
        speed = np.sqrt(v_x * v_x + v_y * v_y)
        finite = np.abs(wa[m]) * 1e7 > speed
        icx = a_x + (-v_y) / wa[m]
        icy = a_y + v_x / wa[m]
        # anti-rise (linkage.anti_squat.anti_rise)
        cx = v_x + wo[m] * (-(rcy - a_y))
        cy = v_y + wo[m] * (rcx - a_x)
        rise_c = -(tx * cx + ty * cy)
        rise_e = h / wb * (nx * cx + ny * cy)
        rise = 100.0 * rise_c / rise_e if np.abs(rise_e) > 1e-12 else nan
        frame = -(np.arctan2(ty, tx) * _DEG) + 0.0
        for k in range(K):
            r_ring, r_cog = rings[k], cogs[k]
            o = out[k]
            o[0, m] = a_y - y0
            o[1, m] = v_y
            o[2, m] = a_x
            o[3, m] = a_y
            o[4, m] = icx if finite else nan
            o[5, m] = icy if finite else nan
            # the chain line at this sample and at top-out (linkage.chain.chain_line)
            cnx, cny, gamma, span = _chain_line(a_x, a_y, r_ring, r_cog)
            _, _, gamma0, span0 = _chain_line(x0, y0, r_ring, r_cog)
            d = gamma - gamma0
            growth = (span - span0) + (r_ring - r_cog) * np.arctan2(np.sin(d), np.cos(d))
            kick = (growth + r_cog * (x0 - a_x) / rr) / r_ring * _DEG
            o[6, m] = growth
            o[7, m] = ratio * kick + 0.0 if ratio == ratio else kick
            # anti-squat (linkage.anti_squat.anti_squat): the chain's direction is its normal turned clockwise
            f = r_cog / rr
            extend = -((cny * v_x + (-cnx) * v_y) + f * (tx * v_x + ty * v_y))
            compress = f * h / wb * (nx * v_x + ny * v_y)
            o[8, m] = 100.0 * extend / compress if np.abs(compress) > 1e-12 else nan
            o[9, m] = rise
            o[10, m] = frame


_curves = numba.njit(cache=True, nogil=True, error_model="numpy")(_named(_curves_py, "_curves"))
_curves_parallel = numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")(
    _named(_curves_py, "_curves_parallel"))


def state_curves(bike, state, gears, *, attitude: str, front, parallel: bool | None = None) -> dict:
    """:func:`linkage.curves.rear_curves` of a plain chain (``invalid="nan"``, no geometry curves), compiled.

    Parameters
    ----------
    bike : Bike
        No idlers, no output sprocket (:attr:`~linkage.parts.Drivetrain.routed` false).
    state : RearState
        Batch shape ``B``.
    gears : sequence of (int, int)
        The gears (chainring, cog teeth).
    attitude : {"level", "pitch"}
    front : ndarray, shape B + (2,)
        The front axle the ground stands on (the drawn one level; at the fork's compression in the pitch attitude).
    parallel : bool, optional
        Over the machine's cores (default: with as many samples as the
        solver's :data:`~linkage.kinematics.evaluators.SERIAL_SAMPLES`); the
        same numbers either way.

    Returns
    -------
    dict of (int, int) -> dict of str -> ndarray, shape B
        Each gear's curves (:data:`CURVES` and ``shock_stroke``).
    """
    shape = state.axle.shape[:-1]
    M = int(np.prod(shape))

    def flat(a, tail=()):
        return np.ascontiguousarray(np.broadcast_to(a, shape + tail).reshape((M,) + tail), dtype=float)

    radii = [gear_radii(bike, g) for g in gears]
    rings = np.array([float(r) for r, _ in radii])
    cogs = np.array([float(c) for _, c in radii])
    d = bike.drivetrain
    ratio = float(d.gearbox_ratio()) if d.gearbox_ratios else np.nan  # NaN: no gearbox
    w = bike.wheels
    out = np.empty((len(gears), len(CURVES), M))
    if parallel is None:
        parallel = M >= evaluators.SERIAL_SAMPLES
    run = _curves_parallel if parallel and evaluators.kernel_threads() > 1 else _curves
    run(flat(state.axle, (2,)), flat(state.axle_velocity, (2,)), flat(state.axle_topout, (2,)), flat(state.axle_omega),
        flat(state.brake_omega), flat(front, (2,)), rings, cogs, float(w.rear_radius), float(w.front_radius),
        float(bike.mass_centre[0]), float(bike.mass_centre[1]), attitude == "pitch", ratio, out)
    stroke = np.broadcast_to(state.stroke, shape).copy()
    return {tuple(g): {"shock_stroke": stroke, **{name: out[j, i].reshape(shape) for i, name in enumerate(CURVES)}}
            for j, g in enumerate(gears)}
