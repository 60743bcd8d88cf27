"""Solving the mechanism over the shock stroke.

:func:`solve` places every point of a bike at each requested shock stroke,
with exact velocities ``d(point)/ds`` and body angular velocities
``d(angle)/ds`` from velocity analysis of the same dyads, all vectorised over
the stroke and, with :func:`solve_batch`, over a batch of geometries that
share one topology.

Branches: each dyad keeps the side of its base line it was drawn on, so the
solution is continuous with the drawn configuration.  A stroke where a dyad
cannot close (its circles do not meet) or reaches a toggle (they only touch)
is an :class:`~linkage.errors.AssemblyError` naming the bodies and the stroke.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import AssemblyError, GeometryError
from ..sanity import check_motion
from .topology import Dyad, Plan, Rotate, plan_for

__all__ = ["Solution", "BatchSolution", "solve", "solve_batch", "stroke_grid", "TOGGLE_TOLERANCE"]

#: A dyad whose half-chord is below this fraction of its shorter side is at a toggle.
TOGGLE_TOLERANCE = 1e-6
#: Stroke samples used to check assembly between the requested samples.
CHECK_STEPS = 1001


@dataclass(frozen=True)
class Solution:
    """Positions and velocities of every point over the stroke.

    Attributes
    ----------
    stroke : ndarray, shape (N,)
        Shock stroke ``s`` (mm) of each sample.
    points : ndarray, shape (N, n, 2)
        Point positions (mm), in ``point_names`` order.
    velocities : ndarray, shape (N, n, 2)
        ``d(point)/ds`` (mm/mm), exact.
    omega : ndarray, shape (N, m)
        ``d(body angle)/ds`` (rad/mm), counter-clockwise positive, for the
        ``m`` bodies in ``body_names`` order (frame first, always 0).
    point_names : tuple of str, length n
    body_names : tuple of str, length m
    """

    stroke: np.ndarray
    points: np.ndarray
    velocities: np.ndarray
    omega: np.ndarray
    point_names: tuple[str, ...]
    body_names: tuple[str, ...]

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(points shape {self.points.shape}, "
                f"stroke {float(np.min(self.stroke)):g}..{float(np.max(self.stroke)):g} mm)")

    def __getitem__(self, name: str) -> np.ndarray:
        """Positions of point ``name``, shape (N, 2)."""
        return self.points[..., self.point_names.index(name), :]

    def velocity(self, name: str) -> np.ndarray:
        """``d(point)/ds`` of point ``name``, shape (N, 2)."""
        return self.velocities[..., self.point_names.index(name), :]

    def body_omega(self, name: str) -> np.ndarray:
        """``d(angle)/ds`` of body ``name`` (rad/mm), shape (N,)."""
        return self.omega[..., self.body_names.index(name)]


@dataclass(frozen=True)
class BatchSolution(Solution):
    """A :class:`Solution` for G geometries at once.

    ``points`` and ``velocities`` have shape (G, N, n, 2), ``omega`` (G, N, m).

    Attributes
    ----------
    valid : ndarray of bool, shape (G,)
        Geometries that assemble without a toggle over the whole stroke; the
        others hold NaN and are counted by the caller, never silently used.
    """

    valid: np.ndarray = None  # type: ignore[assignment]  # always given by solve_batch


def stroke_grid(bike, steps: int) -> np.ndarray:
    """``steps`` shock strokes uniformly from 0 to the full stroke (mm), shape (steps,)."""
    if int(steps) != steps or steps < 2:
        raise GeometryError(f"steps must be an integer of at least 2, not {steps}")
    return np.linspace(0.0, bike.shock.stroke, int(steps))


# ---------------------------------------------------------------------------
# The numeric kernel: evaluate a plan for driver values q.

def _evaluate(plan: Plan, ref: np.ndarray, e2e, q: np.ndarray):
    """Evaluate ``plan`` (NaN, without warnings, where a dyad cannot close); see :func:`_evaluate_raw`."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return _evaluate_raw(plan, ref, e2e, q)


def _evaluate_raw(plan: Plan, ref: np.ndarray, e2e, q: np.ndarray):
    """Evaluate ``plan`` at driver values ``q``.

    Parameters
    ----------
    ref : ndarray, shape (..., n, 2)
        Drawn coordinates (one set per geometry).
    e2e : float or ndarray, shape (...)
        Eye-to-eye length at top-out.
    q : ndarray, shape (..., N)
        Driver values: shock stroke (mm) for a shock-driven plan, else the
        driver body's rotation from its drawn angle (rad).

    Returns
    -------
    px, py, vx, vy : list of ndarray, each (..., N), per point; v = d/dq
    omega : list of ndarray (..., N) per body; d(angle)/dq
    checks : list of (ndarray (..., N) relative half-chord squared, Dyad)
    """
    n = ref.shape[-2]
    px: list[Any] = [None] * n
    py: list[Any] = [None] * n
    vx: list[Any] = [None] * n  # None: a fixed (frame) point, zero velocity
    vy: list[Any] = [None] * n
    zeros = np.zeros(np.broadcast_shapes(q.shape, ref.shape[:-2] + (1,)))
    omega = [zeros] * len(plan.body_names)
    rx = [ref[..., i, 0][..., None] for i in range(n)]  # (..., 1) each
    ry = [ref[..., i, 1][..., None] for i in range(n)]
    for p in _frame_points(plan, n):  # fixed points stay (..., 1) and broadcast
        px[p] = rx[p]
        py[p] = ry[p]
    checks = []
    e2e = np.asarray(e2e, dtype=float)[..., None]
    for step in plan.steps:
        if isinstance(step, Rotate):
            c, s = np.cos(q), np.sin(q)
            p0 = step.pivot
            for t in step.targets:
                dx = rx[t] - rx[p0]
                dy = ry[t] - ry[p0]
                ex = c * dx - s * dy
                ey = s * dx + c * dy
                px[t] = px[p0] + ex
                py[t] = py[p0] + ey
                vx[t] = -ey
                vy[t] = ex
            omega[step.body] = zeros + 1.0
        elif isinstance(step, Dyad):
            j, a, c_ = step.joint, step.a, step.c
            if step.a_shock:
                ra, dra = e2e - q, -1.0
            else:
                ra, dra = np.hypot(rx[j] - rx[a], ry[j] - ry[a]), 0.0
            if step.c_shock:
                rc, drc = e2e - q, -1.0
            else:
                rc, drc = np.hypot(rx[j] - rx[c_], ry[j] - ry[c_]), 0.0
            # branch: the side of a->c the joint was drawn on
            sign = np.sign((rx[c_] - rx[a]) * (ry[j] - ry[a]) - (ry[c_] - ry[a]) * (rx[j] - rx[a]))
            dx = px[c_] - px[a]
            dy = py[c_] - py[a]
            dd = dx * dx + dy * dy
            inv = 1.0 / np.sqrt(dd)
            ra2 = ra * ra
            along = (ra2 - rc * rc + dd) * (0.5 * inv)
            h2 = ra2 - along * along
            sh = sign * np.sqrt(np.maximum(h2, 0.0))
            ux = dx * inv
            uy = dy * inv
            jx = px[a] + along * ux - sh * uy
            jy = py[a] + along * uy + sh * ux
            px[j], py[j] = jx, jy
            # velocity: (J-A).(J'-A') = ra ra', (J-C).(J'-C') = rc rc'
            u1x, u1y = jx - px[a], jy - py[a]
            u2x, u2y = jx - px[c_], jy - py[c_]
            b1 = ra * dra if step.a_shock else 0.0
            b2 = rc * drc if step.c_shock else 0.0
            if vx[a] is not None:
                b1 = b1 + u1x * vx[a] + u1y * vy[a]
            if vx[c_] is not None:
                b2 = b2 + u2x * vx[c_] + u2y * vy[c_]
            det = u1x * u2y - u1y * u2x
            vx[j] = (b1 * u2y - b2 * u1y) / det
            vy[j] = (u1x * b2 - u2x * b1) / det
            rmin = np.minimum(ra, rc)
            checks.append((h2 / (rmin * rmin), step, np.abs(sign) > 0))
        else:  # Rigid
            a, b = step.a, step.b
            d0x = rx[b] - rx[a]
            d0y = ry[b] - ry[a]
            dx = px[b] - px[a]
            dy = py[b] - py[a]
            il2 = 1.0 / (d0x * d0x + d0y * d0y)  # |b - a| is rigid: drawn length
            if step.targets:
                cos = (d0x * dx + d0y * dy) * il2
                sin = (d0x * dy - d0y * dx) * il2
            dvx = vx[b] if vx[a] is None else (-vx[a] if vx[b] is None else vx[b] - vx[a])
            dvy = vy[b] if vy[a] is None else (-vy[a] if vy[b] is None else vy[b] - vy[a])
            w = (dx * dvy - dy * dvx) * il2
            omega[step.body] = w
            for t in step.targets:
                ox = rx[t] - rx[a]
                oy = ry[t] - ry[a]
                ex = cos * ox - sin * oy
                ey = sin * ox + cos * oy
                px[t] = px[a] + ex
                py[t] = py[a] + ey
                vx[t] = -w * ey if vx[a] is None else vx[a] - w * ey
                vy[t] = w * ex if vy[a] is None else vy[a] + w * ex
    vx = [zeros if v is None else v for v in vx]
    vy = [zeros if v is None else v for v in vy]
    return px, py, vx, vy, omega, checks


def _frame_points(plan: Plan, n):
    # Points the plan never computes are the frame's.
    computed = set()
    for step in plan.steps:
        if isinstance(step, Dyad):
            computed.add(step.joint)
        else:
            computed.update(step.targets)
    return [p for p in range(n) if p not in computed]


def _shock_length(px, py, vx, vy, eyes):
    e1, e2 = eyes
    dx = px[e1] - px[e2]
    dy = py[e1] - py[e2]
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where a dyad does not close: masked by callers
        length = np.sqrt(dx * dx + dy * dy)
        dlen = (dx * (vx[e1] - vx[e2]) + dy * (vy[e1] - vy[e2])) / length
    return length, dlen


def _stack(px, py):
    shape = np.broadcast_shapes(*(a.shape for a in px))
    out = np.empty(shape + (len(px), 2))
    for i, (x, y) in enumerate(zip(px, py)):
        out[..., i, 0] = x
        out[..., i, 1] = y
    return out


def _first_bad(checks, s):
    """Index of the first sample where a dyad fails or toggles, the step, and its value there."""
    worst = None
    for rel, step, _ in checks:
        rel = np.broadcast_to(rel, s.shape)
        bad = ~(rel > TOGGLE_TOLERANCE ** 2)
        if np.any(bad):
            k = int(np.argmax(bad))
            if worst is None or k < worst[0]:
                worst = (k, step, rel[k])
    return worst


def _first_failure(plan, ref, e2e, checks, s, *, where=""):
    """Raise AssemblyError at the first stroke where a dyad fails or toggles.

    The failing stroke is refined between the last good and the first bad
    sample (three rounds of 32 samples, about 1e-5 of the sample spacing).
    """
    worst = _first_bad(checks, s)
    if worst is None:
        return
    k, step, rel = worst
    lo, hi = (s[k - 1], s[k]) if k > 0 else (s[k], s[k])
    for _ in range(3 if hi > lo else 0):
        xs = np.linspace(lo, hi, 32)
        *_, sub = _evaluate(plan, ref, e2e, xs)
        found = _first_bad(sub, xs)
        if found is None:  # pragma: no cover - the bad sample is re-evaluated bit for bit
            break
        j, step, rel = found
        lo, hi = xs[max(j - 1, 0)], xs[j]
    a, b = step.bodies
    what = "cannot assemble" if not rel >= 0 else "pass a toggle (dead-centre) position"
    raise AssemblyError(f"{where}bodies {a!r} and {b!r} {what} at stroke {hi:.2f} mm",
                        bodies=step.bodies, stroke=float(hi))


def solve(bike, stroke=None, *, steps: int = 201) -> Solution:
    """Solve ``bike`` at shock strokes ``stroke`` (mm).

    Parameters
    ----------
    bike : Bike
    stroke : array_like, shape (N,), optional
        Shock strokes in [0, stroke]; default ``steps`` uniform samples.
    steps : int
        Number of samples when ``stroke`` is not given.

    Returns
    -------
    Solution

    Raises
    ------
    AssemblyError
        If the mechanism cannot assemble or passes a toggle between the drawn
        configuration and any stroke in [0, full stroke].

    Examples
    --------
    >>> import linkage
    >>> bike = linkage.examples.load("horst")
    >>> sol = linkage.solve(bike, [0.0, bike.shock.stroke])
    >>> sol.points.shape  # (strokes, points, xy)
    (2, 11, 2)
    >>> sol[bike.wheels.rear_axle].round(1).tolist()  # the axle at top-out and at full stroke (mm)
    [[-435.0, 30.0], [-426.6, 176.1]]
    """
    where = f"{bike.source}: " if bike.source else ""
    plan, ref, drawn_s = _prepared(bike)
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    if s.ndim != 1 or not np.all(np.isfinite(s)):
        raise GeometryError(f"{where}stroke samples must be a finite 1-d array")
    full = bike.shock.stroke
    if np.any(s < -1e-9) or np.any(s > full + 1e-9):
        raise GeometryError(f"{where}stroke samples must lie in 0..{full:g} mm")
    e2e = bike.shock.eye_to_eye
    # Assembly is checked on a grid at least CHECK_STEPS fine over [0, full]
    # and at the drawn stroke; sparse requests are evaluated on the union.
    ordered = np.sort(s)
    dense = (s.size >= CHECK_STEPS and ordered[0] <= 0.0 and ordered[-1] >= full
             and np.max(np.diff(ordered)) <= full / (CHECK_STEPS - 1) * (1 + 1e-9))
    q = s if dense else np.union1d(np.linspace(0.0, full, CHECK_STEPS), np.append(s, np.clip(drawn_s, 0.0, full)))
    if plan.shock_driven:
        px, py, vx, vy, omega, checks = _evaluate(plan, ref, e2e, q)
        _first_failure(plan, ref, e2e, checks, q, where=where)
    else:
        px, py, vx, vy, omega = _solve_rotation(plan, ref, e2e, q, full, where)
    axle = bike.index(bike.wheels.rear_axle)
    check_motion(bike, q, np.broadcast_to(py[axle], q.shape), np.broadcast_to(vy[axle], q.shape))
    if not dense:
        pick = np.searchsorted(q, s)
        px, py, vx, vy, omega = ([np.broadcast_to(a, q.shape)[..., pick] for a in arrs]
                                 for arrs in (px, py, vx, vy, omega))
    return Solution(s, _stack(px, py), _stack(vx, vy), np.stack(omega, axis=-1),
                    bike.point_names, plan.body_names)


def _prepared(bike):
    """Plan, drawn coordinates and drawn stroke of ``bike``, checked once and kept on the bike."""
    cached = bike.__dict__.get("_solver_cache")
    if cached is None:
        plan = plan_for(bike)
        ref = np.asarray(bike.coords, dtype=float)
        _check_drawn(plan, ref, f"{bike.source}: " if bike.source else "")
        drawn_s = bike.shock.eye_to_eye - float(np.hypot(*(ref[plan.eyes[0]] - ref[plan.eyes[1]])))
        cached = (plan, ref, drawn_s)
        bike.__dict__["_solver_cache"] = cached  # a frozen value: derived data may be memoised
    return cached


def _check_drawn(plan, ref, where):
    for step in plan.steps:
        if isinstance(step, Dyad):
            (ax, ay), (cx, cy), (jx, jy) = ref[step.a], ref[step.c], ref[step.joint]
            side = (cx - ax) * (jy - ay) - (cy - ay) * (jx - ax)
            scale = np.hypot(cx - ax, cy - ay) * np.hypot(jx - ax, jy - ay)
            if abs(side) <= TOGGLE_TOLERANCE * scale:
                a, b = step.bodies
                raise AssemblyError(f"{where}bodies {a!r} and {b!r} are drawn at a toggle "
                                    "(dead-centre) position: the assembly branch is ambiguous",
                                    bodies=step.bodies)


#: Driver-angle scan of rotation-driven plans: +-108 degrees in 0.1 degree steps.
_SCAN = np.linspace(-0.6 * np.pi, 0.6 * np.pi, 2161)


def _rotation_batch(plan, ref, e2e, s, full):
    """Stroke -> driver angle for G geometries at once (rotation-driven plans).

    Each geometry's angle scan is cut to the segment around the drawn angle
    (0) where the mechanism assembles and the stroke changes monotonically;
    the requested strokes are bracketed on it and refined by Newton
    iteration on the exact derivative of the shock length.

    Parameters
    ----------
    ref : ndarray, shape (G, n, 2)
    e2e : ndarray, shape (G,)
    s : ndarray, shape (N,)

    Returns
    -------
    px, py, vx, vy, omega : lists of ndarray (G, N), velocities per unit stroke
    valid : ndarray of bool, shape (G,)
    failure : list of (str, float, tuple) or None, per geometry
        Why and at what stroke a geometry failed: ``("assemble" | "toggle" |
        "reach", stroke, bodies)``.
    """
    G = ref.shape[0]
    T = _SCAN.size
    driver = plan.body_names[plan.steps[0].body]
    px, py, vx, vy, omega, checks = _evaluate(plan, ref, e2e, np.broadcast_to(_SCAN, (G, T)))
    length, dlen = _shock_length(px, py, vx, vy, plan.eyes)
    ok = np.ones((G, T), dtype=bool)
    blame = np.full((G, T), -1)
    for k, (rel, _, _) in enumerate(checks):
        bad = ~(np.broadcast_to(rel, (G, T)) > TOGGLE_TOLERANCE ** 2)
        blame[bad & ok] = k
        ok &= ~bad
    sc = np.broadcast_to(e2e[:, None] - length, (G, T))
    i0 = T // 2  # the scan is symmetric: _SCAN[i0] == 0, the drawn angle
    rising = -dlen[:, i0] >= 0.0  # ds/dtheta at the drawn angle
    # normalise each row so that the stroke rises with the index around i0
    order = np.where(rising[:, None], np.arange(T)[None, :], np.arange(T)[::-1][None, :])
    rows = np.arange(G)[:, None]
    sc_n, ok_n, blame_n = sc[rows, order], ok[rows, order], blame[rows, order]
    theta_n = _SCAN[order]
    idx = np.arange(T)[None, :]
    step_up = np.diff(sc_n, axis=1) > 0.0  # (G, T-1): sc[k+1] > sc[k]
    # upwards from i0: first index that fails, and first that reaches the full stroke
    bad_hi = np.where((idx > i0) & (~ok_n | ~np.pad(step_up, ((0, 0), (1, 0)), constant_values=True)),
                      idx, T).min(axis=1)
    reach_hi = np.where((idx >= i0) & (sc_n >= full), idx, T).min(axis=1)
    bad_lo = np.where((idx < i0) & (~ok_n | ~np.pad(step_up, ((0, 0), (0, 1)), constant_values=True)),
                      idx, -1).max(axis=1)
    reach_lo = np.where((idx <= i0) & (sc_n <= 0.0), idx, -1).max(axis=1)
    hi_ok = (reach_hi < bad_hi) & (reach_hi < T)
    lo_ok = (reach_lo > bad_lo) & (reach_lo >= 0)
    # A side whose scan fails between two samples is refined to its true limit
    # (where the closure stops or the stroke turns back) by bisection.
    limits = _refine_limits(plan, ref, e2e, theta_n, ok_n[:, i0] & ~hi_ok & (bad_hi < T), bad_hi, -1,
                            ok_n, blame_n, checks)
    limits_lo = _refine_limits(plan, ref, e2e, theta_n, ok_n[:, i0] & ~lo_ok & (bad_lo >= 0), bad_lo, +1,
                               ok_n, blame_n, checks)
    ext_hi = {g: lim for g, lim in limits.items() if lim[1] >= full}
    ext_lo = {g: lim for g, lim in limits_lo.items() if lim[1] <= 0.0}
    hi_ok |= np.isin(np.arange(G), list(ext_hi))
    lo_ok |= np.isin(np.arange(G), list(ext_lo))
    valid = ok_n[:, i0] & hi_ok & lo_ok
    failure = [None] * G
    for g in np.flatnonzero(~valid):
        if not ok_n[g, i0]:
            failure[g] = ("assemble", float("nan"), (driver, "shock"))
            continue
        if not hi_ok[g]:
            k, last, refined = int(bad_hi[g]), int(min(bad_hi[g], T) - 1), limits.get(g)
        else:
            k, last, refined = int(bad_lo[g]), int(bad_lo[g]) + 1, limits_lo.get(g)
        if refined is not None:
            failure[g] = (refined[2], float(refined[1]), refined[3] or (driver, "shock"))
        elif 0 <= k < T and not ok_n[g, k]:
            step = checks[blame_n[g, k]][1]
            failure[g] = ("assemble", float(sc_n[g, last]), step.bodies)
        elif 0 <= k < T:
            failure[g] = ("toggle", float(sc_n[g, last]), (driver, "shock"))
        else:
            failure[g] = ("reach", float(sc_n[g, last]), (driver, "shock"))
    N = s.size
    t = np.zeros((G, N))
    t_lo = np.zeros((G, 1))
    t_hi = np.zeros((G, 1))
    up = np.ones((G, 1))
    for g in np.flatnonzero(valid):
        a, b = int(reach_lo[g]), int(reach_hi[g])
        seg_s, seg_t = sc_n[g], theta_n[g]
        if g in ext_lo:
            a = int(bad_lo[g]) + 1
        if g in ext_hi:
            b = int(bad_hi[g]) - 1
        seg_s, seg_t = seg_s[a:b + 1], seg_t[a:b + 1]
        if g in ext_lo:
            seg_s, seg_t = np.r_[ext_lo[g][1], seg_s], np.r_[ext_lo[g][0], seg_t]
        if g in ext_hi:
            seg_s, seg_t = np.r_[seg_s, ext_hi[g][1]], np.r_[seg_t, ext_hi[g][0]]
        t[g] = np.interp(s, seg_s, seg_t)
        t_lo[g], t_hi[g] = sorted((seg_t[0], seg_t[-1]))
        up[g] = 1.0 if (seg_s[-1] - seg_s[0]) * (seg_t[-1] - seg_t[0]) > 0 else -1.0
    # Newton, safeguarded by a bracket per sample (bisection where a step leaves
    # it: near a refined limit the stroke has a square-root edge in the angle)
    b_lo = np.broadcast_to(t_lo, t.shape).copy()
    b_hi = np.broadcast_to(t_hi, t.shape).copy()
    for _ in range(200):
        px, py, vx, vy, omega, checks = _evaluate(plan, ref, e2e, t)
        length, dlen = _shock_length(px, py, vx, vy, plan.eyes)
        resid = (e2e[:, None] - length) - s[None, :]
        # converged, or the bracket is down to the angle's rounding (at a square-root edge)
        done = (np.abs(resid) < 1e-11 * max(1.0, full)) | (b_hi - b_lo <= 4e-16 * (1.0 + np.abs(t)))
        if not np.any(valid) or np.all(done[valid]):
            break
        high = resid * up > 0.0  # the angle is past the wanted stroke
        b_hi = np.where(high, t, b_hi)
        b_lo = np.where(high, b_lo, t)
        with np.errstate(invalid="ignore", divide="ignore"):
            step = t - resid / (-dlen)
        inside = (step > b_lo) & (step < b_hi)
        t = np.where(valid[:, None], np.where(inside, step, 0.5 * (b_lo + b_hi)), 0.0)
    else:  # pragma: no cover - a bracketed iteration on a monotone segment converges
        raise GeometryError("stroke iteration did not converge")
    with np.errstate(invalid="ignore", divide="ignore"):
        dsdq = -dlen
        vx = [v / dsdq for v in vx]
        vy = [v / dsdq for v in vy]
        omega = [w / dsdq for w in omega]
    return px, py, vx, vy, omega, valid, failure


def _refine_limits(plan, ref, e2e, theta_n, todo, bad, toward_good, ok_n, blame_n, checks, rounds=50):
    """True stroke limits of rotation-driven geometries whose angle scan fails between two samples.

    For each geometry ``g`` in ``todo`` the last good scan sample is
    ``bad[g] + toward_good`` and the first bad one ``bad[g]``; the driver angle
    between them is bisected on the exact closure (every dyad closes with its
    half-chord above the toggle tolerance, and the stroke still runs the
    scan's way), ``rounds`` times: about 1e-18 rad from a 0.1 degree bracket.

    Returns
    -------
    dict
        ``g -> (angle, stroke, "assemble" | "toggle", bodies or None)`` at
        the refined limit.
    """
    gs = np.flatnonzero(todo)
    if gs.size == 0:
        return {}
    k = bad[gs]
    good_t = theta_n[gs, k + toward_good]
    bad_t = theta_n[gs, k]
    way = np.sign(bad_t - good_t) * (1.0 if toward_good < 0 else -1.0)  # sign of ds/dtheta on the good side
    sub_ref, sub_e2e = ref[gs], e2e[gs]

    def state(th):
        px, py, vx, vy, _, chk = _evaluate(plan, sub_ref, sub_e2e, th[:, None])
        length, dlen = _shock_length(px, py, vx, vy, plan.eyes)
        closes = np.ones(gs.size, dtype=bool)
        blame = np.full(gs.size, -1)
        for j, (rel, _, _) in enumerate(chk):
            fail = ~(np.broadcast_to(rel, (gs.size, 1))[:, 0] > TOGGLE_TOLERANCE ** 2)
            blame[fail & closes] = j
            closes &= ~fail
        runs = (-np.broadcast_to(dlen, (gs.size, 1))[:, 0]) * way > 0.0
        stroke = sub_e2e - np.broadcast_to(length, (gs.size, 1))[:, 0]
        return closes & runs, closes, blame, stroke

    for _ in range(rounds):
        mid = 0.5 * (good_t + bad_t)
        good, *_ = state(mid)
        good_t = np.where(good, mid, good_t)
        bad_t = np.where(good, bad_t, mid)
    _, _, _, stroke = state(good_t)
    _, closes, blame, _ = state(bad_t)
    out = {}
    for i, g in enumerate(gs):
        if closes[i]:
            out[int(g)] = (float(good_t[i]), float(stroke[i]), "toggle", None)
        else:
            out[int(g)] = (float(good_t[i]), float(stroke[i]), "assemble", checks[blame[i]][1].bodies)
    return out


def _solve_rotation(plan, ref, e2e, s, full, where):
    """Rotation-driven solve of one geometry; raises AssemblyError on failure."""
    px, py, vx, vy, omega, valid, failure = _rotation_batch(plan, ref[None], np.array([e2e]), s, full)
    if not valid[0]:
        what, sk, bodies = failure[0]
        driver = plan.body_names[plan.steps[0].body]
        if what == "assemble" and not np.isfinite(sk):
            msg = f"{where}the mechanism does not assemble as drawn"
        elif what == "assemble":
            msg = f"{where}bodies {bodies[0]!r} and {bodies[1]!r} cannot assemble beyond stroke {sk:.3f} mm"
        elif what == "toggle":
            msg = f"{where}the shock passes a toggle (dead-centre) position of {driver!r} at stroke {sk:.3f} mm"
        else:
            msg = f"{where}the shock cannot reach stroke 0..{full:g} mm by turning {driver!r}"
        raise AssemblyError(msg, bodies=bodies, stroke=None if not np.isfinite(sk) else sk)
    pick = (lambda arrs: [np.broadcast_to(a, (1, s.size))[0] for a in arrs])
    return pick(px), pick(py), pick(vx), pick(vy), pick(omega)


def _threads() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _map_chunks(work, starts) -> None:
    """Run ``work`` over chunk starts, on the machine's cores (numpy releases the GIL)."""
    starts = list(starts)
    threads = min(_threads(), len(starts), 8)
    if threads <= 1:
        for g0 in starts:
            work(g0)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(work, starts))


def solve_batch(bike, coords, stroke=None, *, steps: int = 201, eye_to_eye=None, points=None,
                chunk: int = 1 << 15) -> BatchSolution:
    """Solve G geometries of one topology at once (shock-driven plans vectorised).

    Parameters
    ----------
    bike : Bike
        Supplies the topology, shock stroke and (by default) eye-to-eye length.
    coords : array_like, shape (G, n, 2)
        Drawn coordinates of each geometry, in ``bike.point_names`` order.
    stroke : array_like, shape (N,), optional
        Shock strokes (mm); default ``steps`` uniform samples.
    eye_to_eye : float or array_like, shape (G,), optional
        Top-out eye-to-eye lengths; default: the bike's.
    points : sequence of str, optional
        Return only these points (default: all); saves memory on large batches.
    chunk : int
        Samples evaluated at once (geometries x strokes), sized to stay in cache.

    Returns
    -------
    BatchSolution
        ``points``/``velocities`` have shape (G, N, k, 2) for the k requested
        points.  Geometries that do not assemble, or reach a toggle, at any of
        the requested strokes hold NaN and are False in ``valid``.

    Examples
    --------
    >>> import numpy as np, linkage
    >>> bike = linkage.examples.load("horst")
    >>> coords = np.repeat(bike.coords[None], 3, axis=0)
    >>> coords[1, bike.index("horst_pivot")] += (5.0, 0.0)
    >>> coords[2, bike.index("rocker_stay")] += (400.0, 0.0)  # cannot assemble
    >>> batch = linkage.solve_batch(bike, coords, [0.0, 20.0])
    >>> batch.valid.tolist()
    [True, True, False]
    >>> batch.points.shape  # (geometries, strokes, points, xy)
    (3, 2, 11, 2)
    """
    plan = plan_for(bike)
    ref = np.asarray(coords, dtype=float)
    if ref.ndim != 3 or ref.shape[1:] != bike.coords.shape:
        raise GeometryError(f"coords must have shape (G, {bike.coords.shape[0]}, 2), not {ref.shape}")
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    e2e = bike.shock.eye_to_eye if eye_to_eye is None else np.asarray(eye_to_eye, dtype=float)
    e2e = np.broadcast_to(np.asarray(e2e, dtype=float), ref.shape[:1])
    names = tuple(bike.point_names) if points is None else tuple(points)
    keep = [bike.index(name) for name in names]
    G, N, m = ref.shape[0], s.size, len(plan.body_names)
    out_p = np.empty((G, N, len(keep), 2))
    out_v = np.empty((G, N, len(keep), 2))
    out_w = np.empty((G, N, m))
    valid = np.all(np.isfinite(ref), axis=(1, 2))
    if plan.shock_driven:
        drawn_len = np.hypot(*(ref[:, plan.eyes[0]] - ref[:, plan.eyes[1]]).T)
        valid &= (e2e - drawn_len >= -1e-9) & (e2e - drawn_len <= bike.shock.stroke + 1e-9)
        rows = max(1, chunk // max(N, 1))
    else:
        rows = max(1, chunk // max(_SCAN.size, N))

    def work(g0):
        g = slice(g0, min(G, g0 + rows))
        if plan.shock_driven:
            px, py, vx, vy, omega, checks = _evaluate(plan, ref[g], e2e[g], np.broadcast_to(s, (g.stop - g0, N)))
            for rel, _, drawn_ok in checks:
                valid[g] &= np.all(rel > TOGGLE_TOLERANCE ** 2, axis=-1) & np.all(drawn_ok, axis=-1)
        else:
            px, py, vx, vy, omega, ok, _ = _rotation_batch(plan, ref[g], e2e[g], s, bike.shock.stroke)
            valid[g] &= ok
        for k, i in enumerate(keep):
            out_p[g, :, k, 0], out_p[g, :, k, 1] = px[i], py[i]
            out_v[g, :, k, 0], out_v[g, :, k, 1] = vx[i], vy[i]
        for b in range(m):
            out_w[g, :, b] = omega[b]

    _map_chunks(work, range(0, G, rows))
    valid &= np.all(np.isfinite(out_p), axis=(1, 2, 3)) & np.all(np.isfinite(out_v), axis=(1, 2, 3))
    out_p[~valid] = np.nan
    out_v[~valid] = np.nan
    out_w[~valid] = np.nan
    return BatchSolution(s, out_p, out_v, out_w, names, plan.body_names, valid)
