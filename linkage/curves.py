"""The curve pipeline: every curve of the rear end, composed once.

One chain of formulas turns the kinematic state of the rear end into every
curve the project reports::

    RearState (axle, its exact velocity, body rotations, top-out axle, front axle)
      -> kinematics  (wheel travel, leverage ratio, instant centre)
      -> chain       (chain line, chain growth, pedal kickback)
      -> front end   (fork compression moves the front axle along the steering axis)
      -> ground      (attitude: contact patches, wheelbase, h_cg, frame pitch)
      -> forces      (anti-squat, anti-rise by virtual work)
      -> geometry    (with [geometry]: head and seat angles, BB height, ... in the
                      pitch attitude at the fork's compression; linkage.geometry)

:func:`rear_curves` runs it, vectorised over any leading batch shape
(geometries x strokes x gears all broadcast), and is the single place where
it is composed: :func:`linkage.analyze` (curves and gear table),
:mod:`linkage.pivots` (torque maps and sensitivity maps) and the viewer all
call it, so a curve cannot disagree between them.  A new curve is a new
stage here (a function of the state and of earlier stages), registered in
:data:`UNITS`.

:func:`rear_state` reads a :class:`RearState` off a solved mechanism;
pivot maps build one directly for hypothetical single pivots.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from . import anti_squat as _forces
from . import routing as _routing
from .chain import ChainLine, chain_growth, chain_line, pedal_kickback, sprocket_radius
from . import geometry as _geometry
from .errors import UsageError
from .ground import Ground, ground
from .options import Attitude, Invalid, SprocketRadius
from .kinematics.axle import leverage_ratio, rearward_travel, wheel_travel
from .kinematics.instant_centre import instant_centre

__all__ = ["CURVE_NAMES", "UNITS", "RearState", "Curves", "state_points", "state_bodies", "rear_state", "rear_curves",
           "gear_radii"]

#: Every curve of :func:`rear_curves`, in output order.
CURVE_NAMES = ("shock_stroke", "wheel_travel", "axle_x", "axle_y", "leverage_ratio", "ic_x", "ic_y",
               "chain_growth", "pedal_kickback", "anti_squat", "anti_rise", "frame_pitch")

#: Unit of each curve ("" for a ratio); the geometry curves follow the others when the bike has [geometry].
UNITS = {"shock_stroke": "mm", "wheel_travel": "mm", "axle_x": "mm", "axle_y": "mm", "leverage_ratio": "",
         "ic_x": "mm", "ic_y": "mm", "chain_growth": "mm", "pedal_kickback": "deg", "anti_squat": "%",
         "anti_rise": "%", "frame_pitch": "deg", **_geometry.UNITS}

#: Samples :func:`rear_curves` composes at once: its temporaries stay this small (and in cache),
#: so time and memory grow linearly with the batch.
CHUNK = 1 << 14

#: How sprocket pitch radii are computed (see :func:`linkage.chain.sprocket_radius`).
RADIUS_MODES = SprocketRadius.values()


@dataclass(frozen=True)
class RearState:
    """The kinematic state of the rear end at each sample; every array has batch shape ``B``.

    Attributes
    ----------
    stroke : ndarray, shape B
        Shock stroke ``s`` (mm).
    axle : ndarray, shape B + (2,)
        Rear axle (mm, frame coordinates).
    axle_velocity : ndarray, shape B + (2,)
        ``d axle / ds`` (exact).
    axle_topout : ndarray, shape B + (2,)
        The rear axle at top-out of the same geometry (reference of travel,
        chain growth and kickback).
    axle_omega : ndarray, shape B
        ``d angle / ds`` of the body carrying the axle (rad/mm), for the IC.
    brake_omega : ndarray, shape B
        ``d angle / ds`` of the body carrying the brake caliper.
    front_axle : ndarray, shape B + (2,)
        Front axle (mm).
    idlers, idler_velocity, idler_topout : ndarray, shape B + (m, 2), optional
        Idler centres (mm), their exact ``d/ds``, and the centres at top-out,
        in run order (bikes with idlers only).
    front_sprocket : ndarray, shape B + (2,), optional
        Centre of the front sprocket (a frame point; None: the BB).
        Front axle (mm) as drawn, with the fork at top-out.
    fork_compression : ndarray, shape B, optional
        Fork compression (mm) moving the front axle along the steering axis
        (pitch attitude and geometry); None: the axle as drawn.
    front_points : ndarray, shape B + (3, 2), optional
        Head tube top, bottom and saddle where a batch moves them; None: as drawn.
    """

    stroke: np.ndarray
    axle: np.ndarray
    axle_velocity: np.ndarray
    axle_topout: np.ndarray
    axle_omega: np.ndarray
    brake_omega: np.ndarray
    front_axle: np.ndarray
    idlers: np.ndarray | None = None
    idler_velocity: np.ndarray | None = None
    idler_topout: np.ndarray | None = None
    front_sprocket: np.ndarray | None = None
    fork_compression: np.ndarray | None = None
    front_points: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"RearState(batch shape {self.axle.shape[:-1]})"

    def front_end(self, shape) -> tuple:
        """The drawn front axle, the fork's compression and the front points, broadcast to batch shape ``shape``.

        ``(front_axle (shape + (2,)), fork_compression (shape) or None,
        front_points (shape + (3, 2)) or None)``: what
        :func:`linkage.geometry.compressed_front_axle` takes.
        """
        shape = tuple(shape)
        return (np.broadcast_to(self.front_axle, shape + (2,)),
                None if self.fork_compression is None else np.broadcast_to(self.fork_compression, shape),
                None if self.front_points is None else np.broadcast_to(self.front_points, shape + (3, 2)))


@dataclass(frozen=True)
class Curves(Mapping):
    """Every curve over a batch of samples; a read-only mapping name -> ndarray of batch shape ``B``.

    Curves are also attributes (``curves.anti_squat``).  NaN marks an
    undefined value: ``ic_x``/``ic_y`` where the instant centre is at
    infinity, anti-squat/anti-rise where the axle moves along the ground
    (no load-transfer work).  JSON and CSV write them as null/empty.

    Attributes
    ----------
    data : dict of str -> ndarray, shape B
        In :data:`CURVE_NAMES` order.
    chain : ChainLine or Run
        The chain line at each sample (for constructions and drawings); for
        a routed drivetrain the whole run (:class:`linkage.routing.Run`),
        whose ``direction`` and ``cog_point`` are those of the last span.
    ground : Ground
        The ground at each sample.
    """

    data: dict = field(repr=False)
    chain: ChainLine | _routing.Run = field(repr=False)
    ground: Ground = field(repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    def __iter__(self):
        return iter(self.data)

    def __len__(self) -> int:
        return len(self.data)

    def __getattr__(self, name: str) -> np.ndarray:
        data = self.__dict__.get("data")
        if data is not None and name in data:
            return data[name]
        raise AttributeError(name)

    def __repr__(self) -> str:
        shape = next(iter(self.data.values())).shape if self.data else ()
        return f"Curves({', '.join(self.data)}; batch shape {shape})"

    def as_dict(self) -> dict[str, np.ndarray]:
        """Curves by name, in :data:`CURVE_NAMES` order."""
        return dict(self.data)

    def at(self, k) -> dict[str, float]:
        """Values of every curve at sample ``k`` (an index into the batch)."""
        return {name: float(v[k]) for name, v in self.data.items()}

    def take(self, index) -> Curves:
        """The curves (and chain line and ground) at ``index`` of the batch."""
        def cut(obj):
            parts = {k: (np.asarray(v)[index] if isinstance(v, np.ndarray) else v) for k, v in vars(obj).items()}
            return type(obj)(**parts)

        return Curves({k: v[index] for k, v in self.data.items()}, cut(self.chain), cut(self.ground))


def gear_radii(bike, gear, *, radius: str = "exact") -> tuple[np.ndarray, np.ndarray]:
    """Pitch radii (mm) of chainring and cog for ``gear`` = (rings, cogs) teeth (arrays broadcast)."""
    SprocketRadius.parse(radius)
    ring, cog = gear
    p = bike.drivetrain.pitch
    return sprocket_radius(ring, p, mode=radius), sprocket_radius(cog, p, mode=radius)


def state_points(bike) -> tuple[str, ...]:
    """Point names :func:`rear_state` reads from a solution: the rear axle, then each idler and the output point."""
    d = bike.drivetrain
    names = (bike.wheels.rear_axle, *(i.point for i in d.idlers), *((d.output,) if d.output else ()))
    return tuple(dict.fromkeys(names))


def state_bodies(bike) -> tuple[str, ...]:
    """Body names :func:`rear_state` reads from a solution: the axle-carrying body and the brake link."""
    return tuple(dict.fromkeys((bike.axle_body.name, bike.brake_link)))


def rear_state(bike, sol, *, topout=None, index=slice(None), front=None, fork=None, travel=None,
               front_points=None) -> RearState:
    """The :class:`RearState` of a solved mechanism.

    Parameters
    ----------
    bike : Bike
    sol : Solution or BatchSolution
        Positions of shape (N, n, 2) or (G, N, n, 2); must contain the rear
        and front axles.
    topout : Solution, optional
        The solution at s = 0 (sample 0 is used); default: sample 0 of ``sol``.
    index : index, optional
        Which stroke samples to keep (along the stroke axis).
    front : array_like, shape (..., 2), optional
        The front axle (mm) where ``sol`` does not hold it (batches solved
        for the rear axle only); default: from ``sol``, else as drawn.
    fork : {"top", "sag", "follow"}, optional
        Fork mode (default: ``sag`` with a ``[fork]`` table, else ``top``).
    travel : float or array_like, optional
        Total rear wheel travel (mm) for ``follow``; default: from the
        full-stroke sample of ``sol``.
    front_points : array_like, shape (..., 3, 2), optional
        Head tube top, bottom and saddle of each geometry where a batch moves them.
    """
    w = bike.wheels
    ia = sol.point_names.index(w.rear_axle)
    pts = sol.points[..., index, ia, :]
    vel = sol.velocities[..., index, ia, :]
    omega = sol.omega[..., index, :]
    ref = sol if topout is None else topout
    top = ref.points[..., 0:1, ref.point_names.index(w.rear_axle), :]
    stroke = np.broadcast_to(sol.stroke[index], pts.shape[:-1])
    if front is None and w.front_axle in sol.point_names:
        front = sol.points[..., index, sol.point_names.index(w.front_axle), :]
    elif front is None:
        front = bike.point(w.front_axle)
    shape = pts.shape
    route = {}
    d = bike.drivetrain
    if d.idlers:
        ii = [sol.point_names.index(i.point) for i in d.idlers]
        it = [ref.point_names.index(i.point) for i in d.idlers]
        m = (len(ii), 2)
        route = {"idlers": sol.points[..., index, :, :][..., ii, :],
                 "idler_velocity": sol.velocities[..., index, :, :][..., ii, :],
                 "idler_topout": np.broadcast_to(ref.points[..., 0:1, it, :], shape[:-1] + m)}
    if d.output is not None:
        out = (sol.points[..., index, sol.point_names.index(d.output), :] if d.output in sol.point_names
               else bike.point(d.output))
        route["front_sprocket"] = np.broadcast_to(out, shape)
    mode = _geometry.fork_mode(bike, fork)
    if mode == "follow" and travel is None:
        full = np.flatnonzero(np.abs(np.asarray(sol.stroke) - bike.shock.stroke) <= 1e-9 * bike.shock.stroke)
        if full.size == 0:
            raise UsageError("fork mode 'follow' needs the total rear wheel travel: solve the full stroke too")
        travel = sol.points[..., full[0], ia, 1] - ref.points[..., 0, ref.point_names.index(w.rear_axle), 1]
    if travel is not None:
        travel = np.asarray(travel, dtype=float)[..., None]
    compression = _geometry.fork_compression(bike, mode, pts[..., 1] - top[..., 1], travel)
    if front_points is not None:
        front_points = np.asarray(front_points, dtype=float)[..., None, :, :]
    return RearState(stroke=stroke, axle=pts, axle_velocity=vel, axle_topout=np.broadcast_to(top, shape),
                     axle_omega=omega[..., sol.body_names.index(bike.axle_body.name)],
                     brake_omega=omega[..., sol.body_names.index(bike.brake_link)],
                     front_axle=np.broadcast_to(front, shape), fork_compression=compression,
                     front_points=front_points, **route)


def rear_curves(bike, state: RearState, *, gear, attitude: str = "level", radius: str = "exact",
                invalid: str = "raise", gearbox_ratio=None, chunk: int | None = CHUNK,
                geometry: bool = True) -> Curves:
    """Every curve of the rear end from its kinematic state (the one composition of the chain).

    Parameters
    ----------
    bike : Bike
        Supplies wheels, pitch, mass centre.
    state : RearState
        Batch shape ``B``.
    gear : (int or ndarray, int or ndarray)
        Chainring and cog teeth; arrays broadcast against ``B`` (a gear table).
    attitude : {"level", "pitch"}
    radius : {"exact", "approx"}
        Sprocket pitch radius: ``p / (2 sin(pi/N))`` or the approximation ``N p / (2 pi)``.
    invalid : {"raise", "nan"}
        Where the cog lies inside the chainring (no chain line): raise a
        :class:`~linkage.errors.GeometryError`, or give NaN there (batches
        of candidates, masked by the caller).  The same for a chain run
        that cannot be routed (bikes with idlers).
    gearbox_ratio : float or ndarray, optional
        Crank turns per output-sprocket turn (broadcasts like the gear);
        default: the bike's first gearbox ratio, 1 without a gearbox.
    chunk : int or None
        Samples composed at once (blocks of the first batch axis), default
        :data:`CHUNK`; the values do not depend on it.  None: all at once.
        Routed chains (idlers, an output sprocket) and arrays of gearbox
        ratios are composed at once.
    geometry : bool
        Also the geometry curves (:data:`linkage.geometry.GEOMETRY_NAMES`);
        False leaves them out (the other curves are the same).

    Returns
    -------
    Curves
        Batch shape ``B`` broadcast with the gear's shape.
    """
    Attitude.parse(attitude)
    shape = np.broadcast_shapes(state.axle.shape[:-1], np.shape(gear[0]), np.shape(gear[1]))
    size = int(np.prod(shape)) if shape else 1
    if chunk is not None and shape and size > chunk and not bike.drivetrain.routed and np.ndim(gearbox_ratio) == 0:
        return _chunked(bike, state, shape, gear, max(1, int(chunk) // max(1, size // shape[0])),
                        attitude=attitude, radius=radius, invalid=invalid, gearbox_ratio=gearbox_ratio,
                        geometry=geometry)
    w = bike.wheels
    r_ring, r_cog = gear_radii(bike, gear, radius=radius)
    shape = np.broadcast_shapes(state.axle.shape[:-1], np.shape(r_ring), np.shape(r_cog))
    vec = shape + (2,)
    axle = np.broadcast_to(state.axle, vec)
    v = np.broadcast_to(state.axle_velocity, vec)
    axle0 = np.broadcast_to(state.axle_topout, vec)
    r_ring, r_cog = np.broadcast_to(r_ring, shape), np.broadcast_to(r_cog, shape)

    # kinematics
    ic = instant_centre(axle, v, np.broadcast_to(state.axle_omega, shape))
    # chain (the routed run through idlers and off-BB front sprockets: linkage.routing)
    routed = bike.drivetrain.routed
    line: ChainLine | _routing.Run
    with np.errstate(invalid="ignore", divide="ignore"):
        if routed:
            stage = _routing.route_stage(bike, state, shape, r_ring, r_cog, radius=radius,
                                         invalid=_check_invalid(invalid), gear=gear)
            line, growth = stage.run, stage.growth
        else:
            line = _chain_line(axle, r_ring, r_cog, invalid)
            line0 = _chain_line(axle0, r_ring, r_cog, invalid)
            growth = chain_growth(line, line0, r_ring, r_cog)
    kick = pedal_kickback(growth, rearward_travel(axle, axle0), r_ring, r_cog, w.rear_radius)
    if bike.drivetrain.gearbox_ratios or gearbox_ratio is not None:
        ratio = bike.drivetrain.gearbox_ratio() if gearbox_ratio is None else np.asarray(gearbox_ratio, float)
        kick = np.broadcast_to(ratio * kick, shape) + 0.0
    # front end: the fork's compression moves the front axle (the level attitude ignores it)
    drawn, compression, points = state.front_end(shape)
    front = _geometry.compressed_front_axle(bike, drawn, compression, points)
    # ground
    with np.errstate(invalid="ignore", divide="ignore"):
        gr = ground(axle, front if attitude == "pitch" else drawn, w.rear_radius, w.front_radius,
                    bike.mass_centre, attitude=attitude)
        # forces
        if routed:
            squat = _forces.anti_squat_from_rate(stage.locked_rate, v, np.broadcast_to(state.axle_omega, shape),
                                                 gr, r_cog, w.rear_radius)
        else:
            squat = _forces.anti_squat(v, line.direction, gr, r_cog, w.rear_radius)
        rise = _forces.anti_rise(axle, v, np.broadcast_to(state.brake_omega, shape), gr)
    pitch = -np.degrees(np.arctan2(gr.along[..., 1], gr.along[..., 0]))
    values = {"shock_stroke": np.broadcast_to(state.stroke, shape).copy(),
              "wheel_travel": wheel_travel(axle, axle0), "axle_x": axle[..., 0].copy(),
              "axle_y": axle[..., 1].copy(), "leverage_ratio": leverage_ratio(v).copy(),
              "ic_x": ic[..., 0], "ic_y": ic[..., 1], "chain_growth": growth, "pedal_kickback": kick,
              "anti_squat": squat, "anti_rise": rise, "frame_pitch": np.broadcast_to(pitch, shape) + 0.0}
    # geometry, always in the pitch attitude at the fork's compression
    if geometry:
        with np.errstate(invalid="ignore", divide="ignore"):
            values.update(_geometry.geometry_curves(bike, axle, front, compression, points=points,
                                                    pitch_ground=gr if attitude == "pitch" else None))
    return Curves(values, line, gr)


def _check_invalid(invalid: str) -> str:
    return Invalid.parse(invalid, what="invalid handling").value


#: The trailing axes of the RearState fields that are points or vectors.
_TAILS = {"axle": (2,), "axle_velocity": (2,), "axle_topout": (2,), "front_axle": (2,), "front_points": (3, 2)}


def _chunked(bike, state: RearState, shape, gear, rows: int, **options) -> Curves:
    """:func:`rear_curves` over blocks of ``rows`` along the first batch axis, into full-size outputs."""
    def cut(a, sl, tail):
        return None if a is None else np.broadcast_to(a, shape + tail)[sl]

    teeth = [np.broadcast_to(np.asarray(t), shape) for t in gear]
    out: list[dict] = []
    for r0 in range(0, shape[0], rows):
        sl = slice(r0, min(shape[0], r0 + rows))
        part_state = RearState(**{k: cut(v, sl, _TAILS.get(k, ())) for k, v in vars(state).items()})
        part = rear_curves(bike, part_state, gear=(teeth[0][sl], teeth[1][sl]), chunk=None, **options)
        if not out:
            out = [{k: np.empty(shape + np.shape(v)[len(shape):]) for k, v in values.items()}
                   for values in (part.data, vars(part.chain), vars(part.ground))]
        for store, values in zip(out, (part.data, vars(part.chain), vars(part.ground))):
            for k, v in values.items():
                store[k][sl] = v
    return Curves(out[0], type(part.chain)(**out[1]), type(part.ground)(**out[2]))


def _chain_line(axle, r_ring, r_cog, invalid: str) -> ChainLine:
    if invalid == "nan":
        dist = np.sqrt(axle[..., 0] ** 2 + axle[..., 1] ** 2)
        axle = np.where((dist > np.abs(r_ring - r_cog))[..., None], axle, np.nan)
    else:
        Invalid.parse(invalid, what="invalid handling")
    return chain_line(axle, r_ring, r_cog)
