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

import weakref
from dataclasses import dataclass

import numpy as np

from ..errors import AssemblyError, GeometryError
from ..plausibility import check_motion
from .assembly import CHECK_STEPS, grid_strokes
from .evaluators import Evaluator, Solved, evaluator, map_chunks
from .kernel import TOGGLE_TOLERANCE, backend, evaluate
from .rotation import SCAN_SAMPLES, Eyes, raise_rotation, rotation_angles, shock_length
from .solution import BatchSolution, Solution
from .topology import Dyad, Plan, plan_for
from .validity import check_strokes, drawn_at_toggle, outputs_finite, rates_finite, shock_rule

__all__ = ["Solution", "BatchSolution", "solve", "solve_batch", "stroke_grid", "check_strokes", "TOGGLE_TOLERANCE",
           "CHECK_STEPS"]


def stroke_grid(bike, steps: int) -> np.ndarray:
    """``steps`` shock strokes uniformly from 0 to the full stroke (mm), shape (steps,)."""
    if int(steps) != steps or steps < 2:
        raise GeometryError(f"steps must be an integer of at least 2, not {steps}")
    return np.linspace(0.0, bike.shock.stroke, int(steps))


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
        *_, sub = evaluate(plan, ref, e2e, xs)
        found = _first_bad(sub, xs)
        if found is None:  # pragma: no cover - the bad sample is re-evaluated bit for bit
            break
        j, step, rel = found
        lo, hi = xs[max(j - 1, 0)], xs[j]
    a, b = step.bodies
    what = "cannot assemble" if not rel >= 0 else "pass a toggle (dead-centre) position"
    raise AssemblyError(f"{where}bodies {a!r} and {b!r} {what} at stroke {hi:.2f} mm",
                        bodies=step.bodies, stroke=float(hi))


def solve(bike, stroke=None, *, steps: int = 201, kernel: str | None = None) -> Solution:
    """Solve ``bike`` at shock strokes ``stroke`` (mm).

    Assembly is checked by the one rule of :func:`check_strokes` (shock-driven
    plans) or on the driver-angle scan of :func:`solve_batch` (rotation-driven
    plans), exactly as :func:`solve_batch` checks each of its geometries.

    Parameters
    ----------
    bike : Bike
    stroke : array_like, shape (N,), optional
        Shock strokes in [0, stroke]; default ``steps`` uniform samples.
    steps : int
        Number of samples when ``stroke`` is not given.
    kernel : {"numpy", "numba"}, optional
        The solver kernel (default: the current setting, see
        :func:`linkage.options.using`); both give the same numbers.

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
    kernel = backend(kernel)
    prep = _prepared(bike)
    plan, ref = prep.plan, prep.ref
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    if s.ndim != 1 or not np.all(np.isfinite(s)):
        raise GeometryError(f"{where}stroke samples must be a finite 1-d array")
    full = bike.shock.stroke
    if np.any(s < -1e-9) or np.any(s > full + 1e-9):
        raise GeometryError(f"{where}stroke samples must lie in 0..{full:g} mm")
    e2e = bike.shock.eye_to_eye
    n, m = ref.shape[0], len(plan.body_names)
    # the requested strokes and the uniform grid (the axle's motion is checked
    # on it); _solve_many adds the validity rule's own strokes
    grid = grid_strokes(full, s)
    q = s if grid.size == 0 else np.union1d(grid, np.append(s, np.clip(prep.drawn_stroke, 0.0, full)))
    out = _solve_many(plan, ref[None], np.array([e2e]), q, full, points=tuple(range(n)), bodies=tuple(range(m)),
                      chunk=1 << 15, kernel=kernel)
    if not out.valid[0]:
        if plan.shock_driven:
            # locate and name the failure on the union of the checked strokes
            rule = check_strokes(plan, ref[None], e2e, full, q)[0]
            qf = np.union1d(grid, np.concatenate([s, [np.clip(prep.drawn_stroke, 0.0, full)], rule]))
            *_, checks = evaluate(plan, ref, e2e, qf)
            _first_failure(plan, ref, e2e, checks, qf, where=where)
            raise AssemblyError(f"{where}the mechanism does not assemble as drawn")  # pragma: no cover
        raise_rotation(plan, (out.failure or [None])[0], full, where)
    axle = bike.index(bike.wheels.rear_axle)
    points, velocities, omega = out.points[0], out.velocities[0], out.omega[0]
    check_motion(bike, q, points[:, axle, 1], velocities[:, axle, 1], axle_x=points[:, axle, 0])
    if q is not s:
        pick = np.searchsorted(q, s)
        points, velocities, omega = points[pick], velocities[pick], omega[pick]
    return Solution(s, points, velocities, omega, bike.point_names, plan.body_names)


@dataclass(frozen=True)
class _Prepared:
    plan: Plan
    ref: np.ndarray
    drawn_stroke: float


#: Solver data derived from each live bike (bikes are immutable values that compare by identity).
_PREPARED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _prepared(bike) -> _Prepared:
    """Plan, drawn coordinates and drawn stroke of ``bike``, checked once and kept by the solver."""
    try:
        return _PREPARED[bike]
    except (KeyError, TypeError):
        pass
    plan = plan_for(bike)
    ref = np.array(bike.coords, dtype=float)
    ref.setflags(write=False)
    _check_drawn(plan, ref, f"{bike.source}: " if bike.source else "")
    drawn_s = bike.shock.eye_to_eye - float(np.hypot(*(ref[plan.eyes[0]] - ref[plan.eyes[1]])))
    prep = _Prepared(plan, ref, drawn_s)
    try:
        _PREPARED[bike] = prep
    except TypeError:  # pragma: no cover - not weak-referenceable
        pass
    return prep


def _check_drawn(plan, ref, where):
    for step in plan.steps:
        if isinstance(step, Dyad) and drawn_at_toggle(Plan((step,), True, plan.body_names, plan.eyes), ref[None])[0]:
            a, b = step.bodies
            raise AssemblyError(f"{where}bodies {a!r} and {b!r} are drawn at a toggle "
                                "(dead-centre) position: the assembly branch is ambiguous",
                                bodies=step.bodies)


def _solve_many(plan, ref, e2e, s, full, *, points, bodies, ic=False, axle=None, velocities=True,
                chunk=1 << 16, checked=None, kernel="numpy") -> Solved:
    """Solve G geometries ``ref`` at strokes ``s``, each checked by the one validity rule; invalid ones hold NaN.

    ``checked`` (M,) are further strokes at which each geometry is checked as
    if they had been requested with ``s``, without being returned.  The
    driver (shock- or rotation-driven) decides the driver values and the
    evaluator of ``kernel`` evaluates the program there.
    """
    checked = np.empty(0) if checked is None else checked
    ev = evaluator(kernel, plan, ref, e2e, s.size, points=points, velocities=tuple(points) if velocities else (),
                   bodies=bodies, ic=(axle[0], axle[1]) if ic else (), chunk=chunk)
    valid = np.all(np.isfinite(ref), axis=(1, 2))
    if plan.shock_driven:
        valid &= _shock_driven(plan, ref, e2e, s, full, checked, ev)
        failure = None
    else:
        ok, failure = _rotation_driven(plan, ref, e2e, s, full, checked, ev, chunk)
        valid &= ok
    valid &= ev.out.ok.all(axis=1)
    if not plan.shock_driven:
        valid &= outputs_finite(ev.out.V, ev.out.W)
    return ev.out.result(valid, failure)


def _shock_driven(plan, ref, e2e, s, full, checked, ev: Evaluator) -> np.ndarray:
    """Shock-driven: the pass at the requested strokes, then the rule's own strokes; (G,) verdicts besides the pass."""
    rule = shock_rule(plan, ref, e2e, full, s, checked)
    ev.solve_pass(s[None, :], check=rule.in_pass)
    ok = rule.drawn.copy()
    if rule.extra:
        ok &= ev.checks(rule.extra)
    return ok


def _rotation_driven(plan, ref, e2e, s, full, checked, ev: Evaluator, chunk: int):
    """Rotation-driven: each stroke's driver angle (scan and Newton), then the pass there.

    Returns the (G,) verdicts besides the pass's own and, per geometry, why
    the angles failed (for :func:`~linkage.kinematics.rotation.raise_rotation`).
    """
    G, N = ref.shape[0], s.size
    union = np.concatenate([s, checked]) if checked.size else s
    t, dsdq = np.zeros((G, union.size)), np.zeros((G, union.size))
    ok = np.zeros(G, dtype=bool)
    failure: list = [None] * G
    rrows = max(1, chunk // (SCAN_SAMPLES + union.size))  # blocks of geometries sized to stay in cache

    def angles(g0):
        g = slice(g0, min(G, g0 + rrows))
        if ev.merges_newton:
            t[g], dsdq[g], ok[g], failure[g] = _angles_and_pass(plan, ref, e2e, g, union, N, full, ev)
        else:
            t[g], dsdq[g], ok[g], failure[g] = rotation_angles(plan, ref[g], e2e[g], union, full, compiled=True)

    if ev.merges_newton:  # numpy's scan is many small steps that contend for the GIL: one thread is faster
        for g0 in range(0, G, rrows):
            angles(g0)
    else:  # the compiled scan releases the GIL: blocks on every core
        map_chunks(angles, range(0, G, rrows))
    if checked.size:
        # the checked columns: d stroke / d angle must not vanish there (as the
        # outputs' velocities, divided by it, must stay finite where they are returned)
        ok &= rates_finite(dsdq[:, N:])
    if not ev.merges_newton:
        ev.solve_pass(t[:, :N], check=True)
        ev.out.rescale(dsdq[:, :N], slice(None), slice(None))
        if checked.size:  # the dyads' checks at the checked columns' angles
            ok &= ev.checks([np.ascontiguousarray(t[:, N:])])
    return ok, failure


def _angles_and_pass(plan, ref, e2e, g: slice, union, N: int, full: float, ev):
    """The driver angles of geometries ``g``, the Newton iteration's last evaluation being the pass (numpy).

    The pass's program also places the shock eyes with their velocities, so
    each Newton step evaluates the outputs too; the checked columns (beyond
    the first N) are evaluated for the shock eyes and the dyads' checks only.
    """
    seen: list = []
    eyes = Eyes(plan, ref[g], e2e[g])
    ok = ev.out.ok

    def final(tq):
        """Stroke and its rate at angles ``tq``, by the main program (which fills the outputs)."""
        ok[g, 0] = True  # the outputs' own checks: at the angles the iteration ends on
        blk = ev.block(g, slice(None), tq[:, :N], check=True)
        length, dlen = shock_length(blk.px, blk.py, blk.vx, blk.vy, plan.eyes)
        seen[:] = [tq]
        stroke = np.broadcast_to(e2e[g, None] - length, (tq.shape[0], N))
        rate = np.broadcast_to(-dlen, stroke.shape)
        if union.size == N:
            return stroke, rate
        sc, rc, blame = eyes(np.arange(tq.shape[0]), tq[:, N:])
        ok[g, 0] &= np.all(blame < 0, axis=1)
        return np.concatenate([stroke, sc], axis=1), np.concatenate([rate, rc], axis=1)

    t, dsdq, good, failure = rotation_angles(plan, ref[g], e2e[g], union, full, final=final, ev=eyes)
    if not (seen and np.array_equal(seen[0], t)):  # the iteration ended on its first evaluation
        final(t)
    ev.out.rescale(dsdq[:, :N], g, slice(None))
    return t, dsdq, good, failure


def solve_batch(bike, coords, stroke=None, *, steps: int = 201, eye_to_eye=None, points=None,
                bodies=None, instant_centre: bool = False, chunk: int = 1 << 16, checked=None,
                kernel: str | None = None) -> BatchSolution:
    """Solve G geometries of one topology at once.

    Each geometry is checked by the same rule as :func:`solve` (see
    :func:`check_strokes`; rotation-driven plans on the driver-angle scan), so
    a geometry is valid here exactly when :func:`solve` accepts it, with the
    same numbers.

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
        Return only these points (default: all); the plan is pruned to what
        they need, which saves time and memory on large batches.
    bodies : sequence of str, optional
        Return the angular velocities of only these bodies (default: all).
    instant_centre : bool
        Also compute ``ic``, the instant centre of the axle-carrying body, in
        the same pass (NaN where it is at infinity).
    chunk : int
        Samples evaluated at once (geometries x strokes), sized to stay in cache.
    checked : array_like, shape (M,), optional
        Further strokes (mm) at which every geometry is checked exactly as if
        they were requested too, without being solved for output: the result
        is that of solving ``stroke`` and ``checked`` together and keeping
        ``stroke``'s samples, at less cost (a shock-driven plan whose rule is
        exact checks every stroke in [0, full stroke] anyway).
    kernel : {"numpy", "numba"}, optional
        The solver kernel (default: the current setting, see
        :func:`linkage.options.using`).

    Returns
    -------
    BatchSolution
        ``points``/``velocities`` have shape (G, N, k, 2) for the k requested
        points, ``omega`` (G, N, b) for the b requested bodies.  Geometries
        that do not assemble, or reach a toggle, hold NaN and are False in
        ``valid``.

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
    kernel = backend(kernel)
    plan = plan_for(bike)
    ref = np.asarray(coords, dtype=float)
    if ref.ndim != 3 or ref.shape[1:] != bike.coords.shape:
        raise GeometryError(f"coords must have shape (G, {bike.coords.shape[0]}, 2), not {ref.shape}")
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    if s.ndim != 1 or s.size == 0 or not np.all(np.isfinite(s)):
        raise GeometryError(f"stroke samples must be a finite, non-empty 1-d array, not shape {s.shape}")
    if checked is not None:
        checked = np.atleast_1d(np.asarray(checked, dtype=float))
        if checked.ndim != 1 or not np.all(np.isfinite(checked)):
            raise GeometryError(f"checked strokes must be a finite 1-d array, not shape {checked.shape}")
    e2e = bike.shock.eye_to_eye if eye_to_eye is None else np.asarray(eye_to_eye, dtype=float)
    e2e = np.ascontiguousarray(np.broadcast_to(np.asarray(e2e, dtype=float), ref.shape[:1]))
    names = tuple(bike.point_names) if points is None else tuple(points)
    bnames = tuple(plan.body_names) if bodies is None else tuple(bodies)
    keep = tuple(bike.index(name) for name in names)
    bkeep = tuple(plan.body_names.index(bike.body(b).name) for b in bnames)
    axle = (bike.index(bike.wheels.rear_axle), plan.body_names.index(bike.axle_body.name))
    out = _solve_many(plan, ref, e2e, s, bike.shock.stroke, points=keep, bodies=bkeep, ic=instant_centre,
                      axle=axle, chunk=int(chunk), checked=checked, kernel=kernel)
    return BatchSolution(s, out.points, out.velocities, out.omega, names, bnames, out.valid, out.ic)
