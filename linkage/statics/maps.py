"""The main-pivot load of candidate single pivots: a map over pivot locations.

A candidate single pivot at ``P`` (a frame point) carries a swingarm that
holds the rear axle, the idlers and the brake caliper of the bike's
axle-carrying body, in their state at a stroke (default sag), and
compresses a shock along the bike's shock line at that state, its moving eye
fixed to the swingarm.  The swingarm's equilibrium under the load case's
forces gives the shock force ``S`` (moment balance about ``P``) and the
main-pivot force ``-(sum F + S u)`` on the swingarm, in closed form for any
number of candidates at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import jsonio
from ..errors import UsageError
from ..fileio import json_safe
from ..kinematics.solver import solve
from ..vector2d import cross
from .api import case_options
from .cases import case_loads
from .solver import structure

__all__ = ["PivotLoadMap", "pivot_load_map", "swingarm_loads", "map_table", "map_csv", "map_json"]


@dataclass(frozen=True)
class PivotLoadMap:
    """Main-pivot load of candidate single pivots.

    Attributes
    ----------
    pivots : ndarray, shape (..., 2)
        Candidate pivots (mm).
    force : ndarray, shape (..., 2)
        Force on the swingarm by the main pivot (N, frame coordinates).
    magnitude : ndarray, shape (...)
        ``|force|`` (N).
    shock : ndarray, shape (...)
        Shock force (N, positive in compression); NaN where the shock line passes through ``P``.
    stroke : float
        Stroke of the state (mm).
    """

    pivots: np.ndarray
    force: np.ndarray
    magnitude: np.ndarray
    shock: np.ndarray
    stroke: float


@dataclass(frozen=True)
class _SwingarmLoads:
    """The state's loads on a candidate swingarm: sum of forces, their moment about the origin, the shock line."""

    total: np.ndarray     # (2,) N
    moment: float         # N*mm about the origin, counter-clockwise (couples included)
    eye: np.ndarray       # (2,) the moving eye
    unit: np.ndarray      # (2,) direction of the shock's force on the moving eye (compression)
    stroke: float


def swingarm_loads(bike, *, stroke=None, case="pedal", **options) -> _SwingarmLoads:
    """The loads of a case at one stroke (default sag) on a swingarm carrying the axle body's loads."""
    full = bike.shock.stroke
    s = bike.shock.sag_stroke if stroke is None else stroke
    try:
        s = float(s)
    except (TypeError, ValueError):
        raise UsageError(f"stroke must be a number of mm, not {stroke!r}") from None
    if not (0.0 <= s <= full):
        raise UsageError(f"stroke {s:g} mm is outside the shock's stroke 0..{full:g} mm")
    opts = case_options(bike, case, **options)
    sol = solve(bike, [0.0, s, bike.shock.sag_stroke])
    st = structure(bike)
    ext, _ = case_loads(bike, sol, st, opts, sag_index=2)
    arm = set(bike.axle_body.points)
    bodies = {st.body_index(bike.axle_body.name), st.body_index(bike.brake_link)}
    total, moment = np.zeros(2), 0.0
    for p, f in ext.at_points.items():
        if st.point_names[p] in arm and p not in st.eyes:
            fk, q = np.broadcast_to(f, (3, 2))[1], sol.points[1, p]
            total, moment = total + fk, moment + float(cross(q, fk))
    for b, where, f in ext.on_bodies:
        if b in bodies:
            fk, q = np.broadcast_to(f, (3, 2))[1], np.broadcast_to(where, (3, 2))[1]
            total, moment = total + fk, moment + float(cross(q, fk))
    for b, c in ext.couples:
        if b in bodies:
            moment += float(np.broadcast_to(c, (3,))[1])
    e0, e1 = bike.shock.eyes
    on_frame = set(bike.frame.points)
    moving, other = (e1, e0) if e0 in on_frame or (e1 in arm and e0 not in arm) else (e0, e1)
    eye, fixed = sol[moving][1], sol[other][1]
    d = eye - fixed
    return _SwingarmLoads(total, moment, eye, d / np.hypot(*d), s)


def pivot_load_map(bike, P, *, stroke=None, case="pedal", state: _SwingarmLoads | None = None,
                   **options) -> PivotLoadMap:
    """Main-pivot load of a single pivot at each candidate ``P`` (..., 2) under a load case.

    Parameters
    ----------
    bike : Bike
    P : array_like, shape (..., 2)
        Candidate pivot locations (mm).
    stroke : float, optional
        Shock stroke (mm) of the state; default sag.
    case : str
        A load case of :func:`linkage.loads` (default ``pedal``); ``options`` are its options.
    state : optional
        Precomputed :func:`swingarm_loads` (then ``stroke``, ``case`` and ``options`` are ignored).

    Returns
    -------
    PivotLoadMap

    Examples
    --------
    >>> import numpy as np, linkage
    >>> from linkage.statics import pivot_load_map
    >>> bike = linkage.examples.load("single_pivot")
    >>> m = pivot_load_map(bike, [bike.point("main_pivot")], case="static")
    >>> r = linkage.loads(bike, case="static")
    >>> bool(np.allclose(m.magnitude[0], r.joint("main_pivot").magnitude[r.sag_index, 1]))
    True
    """
    P = np.asarray(P, dtype=float)
    if P.ndim < 1 or P.shape[-1] != 2 or not np.all(np.isfinite(P)):
        raise UsageError(f"candidate pivots must be finite, of shape (..., 2), not {P.shape}")
    sl = state if state is not None else swingarm_loads(bike, stroke=stroke, case=case, **options)
    F, u = sl.total, sl.unit
    m_ext = sl.moment - (P[..., 0] * F[1] - P[..., 1] * F[0])  # about P
    arm = (sl.eye[0] - P[..., 0]) * u[1] - (sl.eye[1] - P[..., 1]) * u[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        S = np.where(arm != 0.0, -m_ext / arm, np.nan)
    force = -(F + S[..., None] * u)
    return PivotLoadMap(P, force, np.hypot(force[..., 0], force[..., 1]), S, sl.stroke)


def map_table(m: PivotLoadMap, bike_name: str, case: str) -> str:
    """A short text summary of a map: its size, stroke, and the least-loaded candidate."""
    mag = np.where(np.isfinite(m.magnitude), m.magnitude, np.inf)
    k = np.unravel_index(int(np.argmin(mag)), mag.shape)
    best = m.pivots[k]
    lines = [f"{bike_name}: main-pivot load of single pivots, {case} case at stroke {m.stroke:.2f} mm, "
             f"{m.magnitude.size} candidates",
             f"least loaded: ({best[0]:.1f}, {best[1]:.1f}) mm, {m.magnitude[k]:.0f} N "
             f"(shock {m.shock[k]:.0f} N)",
             f"largest finite load: {np.nanmax(m.magnitude):.0f} N"]
    return "\n".join(lines) + "\n"


def map_csv(m: PivotLoadMap) -> str:
    """One row per candidate: x, y (mm), the pivot force on the swingarm (N), its magnitude and the shock force."""
    rows = ["x,y,fx,fy,magnitude,shock"]
    P, F = m.pivots.reshape(-1, 2), m.force.reshape(-1, 2)
    for (x, y), (fx, fy), mag, s in zip(P, F, m.magnitude.ravel(), m.shock.ravel()):
        rows.append(f"{x:.6g},{y:.6g},{fx:.6g},{fy:.6g},{mag:.6g},{s:.6g}")
    return "\n".join(rows) + "\n"


def map_json(m: PivotLoadMap, bike_name: str, case: str) -> str:
    """The map as JSON: the case, the stroke and the grids (rows along y)."""
    return jsonio.dumps(json_safe({"bike": bike_name, "case": case, "stroke": m.stroke,
                                   "x": m.pivots[..., 0].tolist(), "y": m.pivots[..., 1].tolist(),
                                   "fx": m.force[..., 0].tolist(), "fy": m.force[..., 1].tolist(),
                                   "magnitude": m.magnitude.tolist(), "shock": m.shock.tolist()}))
