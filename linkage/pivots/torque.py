"""Pivot placement: the torque of the rider's pedalling forces about candidate pivots.

:func:`pivot_torque` applies the pivot-placement rule of section 5 of Bereket
Tesfaye and Gudeta Berhanu, "Design of a bicycle rear suspension system",
engineering design report (undated); docs/definitions.md, "Pivot torque and
pivot maps", defines every number.  With the bike's drivetrain and rear wheel in their state
at shock stroke ``s`` (default: sag) and a crank torque ``tau`` (N·m):

* chain tension ``T = i tau / r_front`` (``i`` the gearbox ratio, 1 without
  a gearbox; ``r_front`` the chainring's or output sprocket's pitch radius)
  acts on the cog at its tangent point, along the last span of the chain
  (from the cog's tangent point towards the previous sprocket's); with
  idlers, every idler the axle-carrying body carries also takes the
  resultant ``T (u_out - u_in)`` of its two spans at its centre (a free
  idler carries no torque), and every other idler is fixed to the frame;
* traction ``F = T r_cog / R_rear`` acts forwards along the ground at the
  rear contact patch;
* load transfer ``dN = F h_cg / wb`` acts upwards along the ground normal at
  the rear contact patch.

Sign convention.  ``M(P)`` (N·m) is the net moment of these three forces
about a candidate pivot ``P``, positive when it would *compress* a swingarm
pivoted at ``P`` that carries the axle.  For a pivot ahead of the axle (every
practical pivot) compressing is clockwise in the drive-side view (x forward,
y up), so ``M(P) = -(z-moment about P)``.  Written this way ``M`` is exactly
affine in ``P`` (``M = c + g . P``), and ``M = 0`` on one straight line: the
line of action of the resultant of the three forces.  Because the rear wheel
is in torque balance (``F R_rear = T r_cog``), that line passes through the
rear axle (unless an idler on the axle-carrying body adds its force).  Every
pivot on it gives 100 % anti-squat; pivots ahead of the axle with ``M > 0``
give less than 100 % (pedalling squats), ``M < 0`` more.
For a pivot behind the axle the compressing direction is counter-clockwise,
so there the physical sense of the sign flips (``M`` keeps its formula).

For each candidate :func:`pivot_torque` also gives what a hypothetical single
pivot at ``P`` would give -- a swingarm pinned at ``P`` carrying the axle in
its state at stroke ``s``: anti-squat and anti-rise at that state (virtual
work, exactly as :mod:`linkage.anti_squat`, with axle velocity
``z x (axle - P)`` and the brake on the swingarm), and chain growth and pedal
kickback over the bike's wheel travel (the axle on the circle about ``P``
through its state, from the bike's top-out height to its full-stroke height,
as :mod:`linkage.chain` defines them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..curves import CHUNK, RearState, rear_curves, rear_state
from ..errors import UsageError
from ..geometry import fork_compression, fork_mode
from ..ground import Ground
from ..kinematics.solver import solve
from ..options import Attitude
from ..routing import Run
from ..vector2d import cross, perp
from .maps import TORQUE_FIELDS, MapOutputs

__all__ = ["DriveState", "ZeroLine", "PivotTorque", "TorqueMap", "drive_state", "pivot_torque", "torque_map",
           "single_pivot_axle", "state_stroke"]


@dataclass(frozen=True)
class DriveState:
    """The drivetrain, rear wheel and forces at one shock stroke.

    Attributes
    ----------
    stroke : float
        Shock stroke (mm) of the state.
    gear : (int, int)
    crank_torque : float
        ``tau`` (N·m).
    attitude : str
    axle : ndarray, shape (2,)
        Rear axle at the state (mm).
    axle_topout, axle_end : ndarray, shape (2,)
        Rear axle at top-out and at full stroke (mm).
    r_ring, r_cog, rear_radius : float
        Pitch radii and tyre radius (mm).
    cog_point : ndarray, shape (2,)
        Chain tangent point on the cog (mm), where ``T`` acts.
    chain_direction : ndarray, shape (2,)
        Unit vector from the cog's tangent point to the chainring's.
    ground : Ground
        Ground line, contact patches, wheelbase and mass-centre height.
    chain_tension, traction, load_transfer : float
        ``T``, ``F``, ``dN`` (N).
    resultant : ndarray, shape (2,)
        Sum of the forces (N).
    idlers : ndarray, shape (m, 2)
        Idler centres at the state (mm), in run order (empty without idlers).
    swingarm_idlers : ndarray of bool, shape (m,)
        Idlers whose point the axle-carrying body lists (they move with a
        candidate swingarm; the others are fixed to the frame).
    idler_forces : ndarray, shape (m, 2)
        Resultant chain force on each idler at its centre (N).
    front_sprocket : ndarray, shape (2,)
        Centre of the front sprocket (mm).
    gearbox_ratio : float
        Crank turns per output-sprocket turn (1 without a gearbox).
    fork : str
        Fork mode (``top``, ``sag``, ``follow``; the pitch attitude's front axle).
    """

    stroke: float
    gear: tuple[int, int]
    crank_torque: float
    attitude: str
    axle: np.ndarray
    axle_topout: np.ndarray
    axle_end: np.ndarray
    r_ring: float
    r_cog: float
    rear_radius: float
    cog_point: np.ndarray
    chain_direction: np.ndarray
    ground: Ground
    chain_tension: float
    traction: float
    load_transfer: float
    resultant: np.ndarray
    idlers: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    swingarm_idlers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    idler_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    front_sprocket: np.ndarray = field(default_factory=lambda: np.zeros(2))
    gearbox_ratio: float = 1.0
    fork: str = "top"

    def forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Application points (mm) and force vectors (N) on a candidate swingarm, shape (3 + j, 2) each.

        T, F, dN, then the resultant of each of the j swingarm idlers.
        """
        g = self.ground
        on = np.asarray(self.swingarm_idlers, dtype=bool)
        points = np.concatenate([np.array([self.cog_point, g.rear_contact, g.rear_contact]), self.idlers[on]])
        forces = np.concatenate([np.array([self.chain_tension * self.chain_direction, self.traction * g.along,
                                           self.load_transfer * g.normal]), self.idler_forces[on]])
        return points, forces


@dataclass(frozen=True)
class ZeroLine:
    """The line ``M(P) = 0``: the line of action of the resultant force.

    Attributes
    ----------
    point : ndarray, shape (2,)
        The point of the line nearest the BB (mm).
    direction : ndarray, shape (2,)
        Unit direction of the resultant force.
    """

    point: np.ndarray
    direction: np.ndarray

    def distance(self, p) -> np.ndarray:
        """Signed distance (mm) of ``p`` (..., 2) from the line, positive to its left."""
        return cross(self.direction, np.asarray(p, dtype=float) - self.point)

    def segment(self, xmin: float, xmax: float, ymin: float, ymax: float) -> np.ndarray | None:
        """Where the line crosses the rectangle: shape (2, 2) ``[[x0, y0], [x1, y1]]``, or None if it misses."""
        p, d = self.point, self.direction
        t0, t1 = -np.inf, np.inf
        for k, (lo, hi) in enumerate(((xmin, xmax), (ymin, ymax))):
            if abs(d[k]) < 1e-15:
                if not lo <= p[k] <= hi:
                    return None
                continue
            a, b = (lo - p[k]) / d[k], (hi - p[k]) / d[k]
            t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        if t0 > t1:
            return None
        return np.array([p + t0 * d, p + t1 * d])


@dataclass(frozen=True)
class PivotTorque:
    """Torque about candidate pivots, and what a single pivot there would give.

    Attributes
    ----------
    points : ndarray, shape (..., 2)
        Candidate pivots ``P`` (mm).
    torque : ndarray, shape (...)
        ``M(P)`` (N·m), positive when it would compress a swingarm pivoted
        at ``P`` ahead of the axle (``M = -(z-moment)``; see module docstring).
    anti_squat, anti_rise : ndarray, shape (...)
        Of a single pivot at ``P`` at the state (%); NaN where the axle would
        move along the ground.
    chain_growth_end : ndarray, shape (...)
        Chain growth (mm) of a single pivot at ``P`` from the bike's top-out
        axle height to its full-stroke axle height; NaN where the swingarm
        cannot reach those heights.
    kickback_end : ndarray, shape (...)
        Pedal kickback (degrees) over the same travel.
    state : DriveState
    zero_line : ZeroLine
    """

    points: np.ndarray
    torque: np.ndarray
    anti_squat: np.ndarray
    anti_rise: np.ndarray
    chain_growth_end: np.ndarray
    kickback_end: np.ndarray
    state: DriveState
    zero_line: ZeroLine

    def fields(self) -> dict[str, np.ndarray]:
        """Every map field by name (see :data:`TORQUE_FIELDS`)."""
        return {k: getattr(self, k) for k in TORQUE_FIELDS}


@dataclass(frozen=True, repr=False)
class TorqueMap(MapOutputs, PivotTorque):
    """A :class:`PivotTorque` over a grid: arrays have shape (NY, NX).

    Attributes
    ----------
    grid : Grid
        Nodes outside ``grid.region`` hold NaN.
    """

    grid: Any = None
    bike: object = field(default=None, repr=False, compare=False)

    @property
    def valid(self) -> np.ndarray:
        """Nodes inside the region, shape (NY, NX)."""
        return self.grid.inside


def state_stroke(bike, stroke) -> float:
    """The shock stroke (mm) of a drive state: ``stroke`` checked against the shock, or the sag stroke (None)."""
    if stroke is None:
        return float(bike.shock.sag_stroke)
    try:
        s = float(stroke)
    except (TypeError, ValueError):
        raise UsageError(f"stroke must be a number of mm, not {stroke!r}") from None
    full = bike.shock.stroke
    if not (math.isfinite(s) and -1e-9 <= s <= full + 1e-9):
        raise UsageError(f"stroke {stroke} mm is outside the shock's stroke 0..{full:g} mm")
    return min(max(s, 0.0), full)


def drive_state(bike, *, stroke=None, gear=None, crank_torque: float = 100.0, attitude: str = "level",
                gearbox_ratio=None, fork: str | None = None) -> DriveState:
    """The drivetrain, wheel and pedalling forces of ``bike`` at shock stroke ``stroke`` (default: sag).

    ``fork`` is the fork mode of the pitch attitude (default: ``sag`` with a
    ``[fork]`` table, else ``top``).
    """
    Attitude.parse(attitude)
    fork = fork_mode(bike, fork)
    try:
        tau = float(crank_torque)
    except (TypeError, ValueError):
        raise UsageError(f"crank torque must be a number of N*m, not {crank_torque!r}") from None
    if not (math.isfinite(tau) and tau > 0):
        raise UsageError(f"crank torque must be a positive number of N*m, not {crank_torque}")
    s = state_stroke(bike, stroke)
    ring, cog = bike.gear(gear)
    ratio = bike.drivetrain.gearbox_ratio(gearbox_ratio)
    w = bike.wheels
    sol = solve(bike, [0.0, s, bike.shock.stroke])
    axle0, axle, axle1 = sol[w.rear_axle]
    at = rear_curves(bike, rear_state(bike, sol, index=slice(1, 2), fork=fork), gear=(ring, cog),
                     attitude=attitude).take(0)
    line, gr = at.chain, at.ground
    r_ring, r_cog = float(line.r_ring), float(line.r_cog)
    tension = ratio * tau * 1000.0 / r_ring  # N (tau in N*m, radius in mm)
    traction = tension * r_cog / w.rear_radius
    transfer = traction * float(gr.cg_height) / float(gr.wheelbase)
    d = bike.drivetrain
    route = {"gearbox_ratio": ratio}
    if d.routed:
        assert isinstance(line, Run)
        carried = set(bike.axle_body.points)
        on = np.array([i.point in carried for i in d.idlers], dtype=bool)
        route.update(idlers=np.asarray(line.centres[1:-1]).copy(), swingarm_idlers=on,
                     idler_forces=np.asarray(line.idler_forces(tension)).reshape(-1, 2),
                     front_sprocket=np.asarray(line.centres[0]).copy())
    resultant = tension * line.direction + traction * gr.along + transfer * gr.normal
    if d.routed:
        resultant = resultant + route["idler_forces"][route["swingarm_idlers"]].sum(axis=0)
    return DriveState(s, (ring, cog), tau, attitude, axle.copy(), axle0.copy(), axle1.copy(), r_ring, r_cog,
                      float(w.rear_radius), line.cog_point.copy(), line.direction.copy(), gr, float(tension),
                      float(traction), float(transfer), resultant, fork=fork, **route)


def _moment(state: DriveState, P: np.ndarray) -> np.ndarray:
    """M(P) (N·m) straight from the definition: minus the z-moment of T, F, dN at their points."""
    pts, forces = state.forces()
    mz = sum(cross(q - P, f) for q, f in zip(pts, forces))  # N*mm, counter-clockwise positive
    return np.asarray(-mz / 1000.0)


def _zero_line(state: DriveState) -> ZeroLine:
    # M(P) = -(sum q_i x f_i - P x R) / 1000 = c + g.P with g = (R_y, -R_x)/1000
    pts, forces = state.forces()
    c = -float(sum(cross(q, f) for q, f in zip(pts, forces))) / 1000.0
    g = np.array([state.resultant[1], -state.resultant[0]]) / 1000.0
    point = -c * g / float(g @ g)
    return ZeroLine(point, state.resultant / np.hypot(*state.resultant))


def single_pivot_axle(P, axle, height) -> np.ndarray:
    """Axle of a swingarm pinned at ``P`` through ``axle``, moved to height ``height`` (mm).

    Parameters
    ----------
    P : ndarray, shape (..., 2)
    axle : ndarray, shape (2,) or (..., 2)
        The axle at the state; the swingarm keeps the side of ``P`` it is on.
    height : float or ndarray, shape (...)
        Axle y (mm).

    Returns
    -------
    ndarray, shape (..., 2)
        NaN where the swingarm cannot reach that height (or is vertical at the state).
    """
    P = np.asarray(P, dtype=float)
    axle = np.asarray(axle, dtype=float)
    rel = axle - P
    L2 = rel[..., 0] ** 2 + rel[..., 1] ** 2
    dy = np.asarray(height, dtype=float) - P[..., 1]
    side = np.sign(rel[..., 0])
    with np.errstate(invalid="ignore"):
        dx = np.where((L2 >= dy * dy) & (side != 0), side * np.sqrt(np.maximum(L2 - dy * dy, 0.0)), np.nan)
    x = P[..., 0] + dx
    return np.stack([x, np.where(np.isfinite(x), P[..., 1] + dy, np.nan)], axis=-1)


def pivot_torque(bike, P, *, stroke=None, gear=None, crank_torque: float = 100.0, attitude: str = "level",
                 gearbox_ratio=None, fork: str | None = None, state: DriveState | None = None) -> PivotTorque:
    """Torque of the pedalling forces about candidate pivots ``P``, and their single-pivot metrics.

    Parameters
    ----------
    bike : Bike
    P : array_like, shape (..., 2)
        Candidate pivot locations (mm).
    stroke : float, optional
        Shock stroke (mm) of the state; default: sag.
    gear : str or (int, int), optional
        Default: the bike's default gear.
    crank_torque : float
        ``tau`` (N·m), positive.
    attitude : {"level", "pitch"}
    gearbox_ratio : float, optional
        One of the bike's gearbox ratios (default the first); scales ``T``.
    fork : {"top", "sag", "follow"}, optional
        Fork mode of the pitch attitude (default: ``sag`` with ``[fork]``, else ``top``).
    state : DriveState, optional
        A precomputed :func:`drive_state` (then the other options are ignored).

    Returns
    -------
    PivotTorque
        ``torque`` (N·m, positive compressing a swingarm pivoted at ``P``
        ahead of the axle), single-pivot ``anti_squat``/``anti_rise`` (%),
        ``chain_growth_end`` (mm), ``kickback_end`` (deg), the zero-torque line.

    Examples
    --------
    >>> from linkage import examples
    >>> from linkage.pivots import pivot_torque
    >>> bike = examples.load("single_pivot")
    >>> r = pivot_torque(bike, [(0.0, 0.0), bike.point("main_pivot")], gear="32x24")
    >>> [f"{m:.1f}" for m in r.torque]  # N*m about the BB and about the main pivot
    ['126.0', '-21.3']
    >>> [f"{a:.0f}" for a in r.anti_squat]  # % of a single pivot there
    ['-49', '126']
    """
    P = np.asarray(P, dtype=float)
    if P.ndim < 1 or P.shape[-1] != 2:
        raise UsageError(f"candidate pivots must have shape (..., 2), not {P.shape}")
    if not np.all(np.isfinite(P)):
        raise UsageError("candidate pivots must be finite")
    st = state if state is not None else drive_state(bike, stroke=stroke, gear=gear, crank_torque=crank_torque,
                                                     attitude=attitude, gearbox_ratio=gearbox_ratio, fork=fork)
    torque = _moment(st, P)
    c = rear_curves(bike, _single_pivot_state(bike, st, P), gear=st.gear, attitude=st.attitude, invalid="nan",
                    gearbox_ratio=st.gearbox_ratio if bike.drivetrain.gearbox_ratios else None)
    squat, rise = c.anti_squat[..., 2], c.anti_rise[..., 2]
    growth, kick = c.chain_growth[..., 1], c.pedal_kickback[..., 1]
    return PivotTorque(P, torque, squat, rise, growth, kick, st, _zero_line(st))


def _single_pivot_state(bike, st: DriveState, P: np.ndarray) -> RearState:
    """Hypothetical single pivots at ``P`` (..., 2), samples [top-out, full stroke, state] on a last axis of 3.

    A swingarm pinned at ``P`` through the state's axle, turning at unit
    rate (``omega = 1``, axle velocity ``z x (axle - P)``), its brake on the
    swingarm; its axle at the bike's top-out and full-stroke heights.
    """
    top = single_pivot_axle(P, st.axle, st.axle_topout[1])
    end = single_pivot_axle(P, st.axle, st.axle_end[1])
    axle = np.stack([top, end, np.broadcast_to(st.axle, top.shape)], axis=-2)
    shape = axle.shape[:-1]
    ones = np.ones(shape)
    route = {}
    if bike.drivetrain.routed:
        route["front_sprocket"] = st.front_sprocket
    if bike.drivetrain.idlers:
        # idlers on the axle-carrying body turn with the swingarm about P; the others stay put
        rel = axle - P[..., None, :]
        ref = (st.axle - P)[..., None, :]
        n2 = (ref[..., 0] ** 2 + ref[..., 1] ** 2)[..., None]  # (..., 1, 1)
        cos = (rel[..., 0] * ref[..., 0] + rel[..., 1] * ref[..., 1])[..., None] / n2  # (..., 3, 1)
        sin = (ref[..., 0] * rel[..., 1] - ref[..., 1] * rel[..., 0])[..., None] / n2
        q = st.idlers - P[..., None, None, :]  # (..., 1, m, 2) about P
        turned = P[..., None, None, :] + np.stack([cos * q[..., 0] - sin * q[..., 1],
                                                   sin * q[..., 0] + cos * q[..., 1]], axis=-1)
        on = st.swingarm_idlers[:, None]
        idl = np.where(on, turned, np.broadcast_to(st.idlers, turned.shape))
        vel = np.where(on, perp(idl - P[..., None, None, :]), 0.0)
        route.update(idlers=idl, idler_velocity=vel, idler_topout=idl[..., 0:1, :, :])
    y0, y1 = st.axle_topout[1], st.axle_end[1]
    f = fork_compression(bike, st.fork, np.array([0.0, y1 - y0, st.axle[1] - y0]), y1 - y0)
    return RearState(stroke=np.broadcast_to(np.array([0.0, bike.shock.stroke, st.stroke]), shape),
                     axle=axle, axle_velocity=perp(axle - P[..., None, :]), axle_topout=top[..., None, :],
                     axle_omega=ones, brake_omega=ones, front_axle=bike.point(bike.wheels.front_axle),
                     fork_compression=None if f is None else np.broadcast_to(f, shape), **route)


def torque_map(bike, grid, **options) -> TorqueMap:
    """:func:`pivot_torque` at every node of ``grid`` (a :class:`~linkage.pivots.regions.Grid`); NaN outside its region.

    The grid is evaluated in blocks of rows (about :data:`linkage.curves.CHUNK`
    nodes each) into the map's arrays, so time and memory grow linearly with
    the number of nodes.
    """
    P = grid.points
    state = options.pop("state", None)
    if state is None:
        state = drive_state(bike, **options)
    ny = P.shape[0]
    rows = max(1, CHUNK // max(1, P[0].size // 2 * 3))
    fields = {k: np.empty(P.shape[:-1]) for k in TORQUE_FIELDS}
    for r0 in range(0, ny, rows):
        sl = slice(r0, min(ny, r0 + rows))
        part = pivot_torque(bike, P[sl], state=state)
        if r0 == 0:
            res = part
        inside = grid.inside[sl]
        for k, v in part.fields().items():
            np.copyto(fields[k][sl], np.where(inside, v, np.nan))
    return TorqueMap(P, state=state, zero_line=res.zero_line, grid=grid, bike=bike, **fields)
