"""Load cases: the external forces on the mechanism and on the rear wheel at each stroke.

Every case is a set of forces on the rear wheel (a free body pinned at the
axle) and, for some, on the links; docs/definitions.md, "Pivot loads",
defines each one.  The wheel's resultant goes to the axle; the caliper's
body receives the rotor's reaction (a pad force, or a pure couple).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..chain import sprocket_radius
from ..errors import UsageError
from ..ground import ground
from ..routing import chain_run, signed_radii
from ..vector2d import cross, perp
from .bearings import body_angles
from .solver import ExternalLoads, Structure

__all__ = ["Case", "BrakeModel", "CaseOptions", "WheelLoads", "case_loads", "GRAVITY", "DEFAULT_MASS"]

#: Standard gravity (m/s^2).
GRAVITY = 9.80665
#: Bike + rider mass (kg) when ``[mass] total`` is not given.
DEFAULT_MASS = 100.0


class Case(enum.StrEnum):
    """The load cases."""

    STATIC = "static"
    PEDAL = "pedal"
    BRAKE = "brake"
    BUMP = "bump"
    LANDING = "landing"
    CUSTOM = "custom"

    @classmethod
    def parse(cls, value) -> "Case":
        """``value`` as a member, else a one-line :class:`UsageError` naming the cases."""
        try:
            return cls(value)
        except ValueError:
            raise UsageError(f"unknown load case {value!r} (choose from {', '.join(m.value for m in cls)})") \
                from None


class BrakeModel(enum.StrEnum):
    """How the rotor's reaction reaches the caliper's body."""

    NONE = "none"      #: the case does not brake
    PAD = "pad"        #: the tangential pad force at the pads ([brake] caliper)
    COUPLE = "couple"  #: a pure couple on the caliper's body


#: Default factor of the static rear load for the bump and landing cases.
DEFAULT_FACTORS = {Case.BUMP: 2.0, Case.LANDING: 3.0}


@dataclass(frozen=True)
class CaseOptions:
    """The inputs of a load case (every number in its unit; None: the documented default).

    Attributes
    ----------
    case : Case
    mass : float
        Bike + rider (kg).
    crank_torque : float
        Pedal case: crank torque (N*m).
    gear : (int, int)
    gearbox_ratio : float
        Crank turns per output-sprocket turn.
    decel : float
        Brake case: deceleration (g).
    rear_share : float
        Brake case: the rear brake's share of the braking force.
    factor : float
        Bump / landing: the wheel force over the static rear load (at sag).
    angle : float
        Bump / landing: the force's direction, degrees from the ground normal, positive rearwards.
    custom : mapping
        Custom case: the parsed TOML table.
    attitude : str
        ``level`` or ``pitch`` (the front axle as drawn).
    """

    case: Case
    mass: float = DEFAULT_MASS
    crank_torque: float = 100.0
    gear: tuple[int, int] = (32, 24)
    gearbox_ratio: float = 1.0
    decel: float = 0.4
    rear_share: float = 0.5
    factor: float = 2.0
    angle: float = 0.0
    custom: Mapping[str, Any] = field(default_factory=dict)
    attitude: str = "level"
    custom_source: str = "custom loads"


@dataclass(frozen=True)
class WheelLoads:
    """The loads of a case at each stroke (shape N unless said).

    Attributes
    ----------
    normal, along : ndarray
        Rear tyre contact force (N): along the ground normal (up) and along
        the ground (forwards: traction; negative: braking).
    contact_point : ndarray, shape (N, 2)
        Where the tyre force acts (the patch; for bump/landing the tyre point
        on the force's line through the axle).
    chain_tension : ndarray
        ``T`` (N) on the cog at ``chain_point`` along ``chain_direction``.
    chain_point, chain_direction : ndarray, shape (N, 2)
    brake_torque : ndarray
        Rotor torque on the wheel (N*mm, counter-clockwise).
    pad_point, pad_force : ndarray, shape (N, 2) or None
        Pad model: where the pads grip the rotor and the force on the wheel there.
    hub : ndarray, shape (N, 2)
        Force on the axle by the wheel (N): the sum of the wheel's other loads.
    idler_points : tuple of str
    idler_forces : ndarray, shape (N, j, 2)
        Resultant chain force on each idler at its centre (N).
    brake_model : BrakeModel
    static_rear : ndarray
        Static rear tyre load (N) at each stroke.
    """

    normal: np.ndarray
    along: np.ndarray
    contact_point: np.ndarray
    chain_tension: np.ndarray
    chain_point: np.ndarray
    chain_direction: np.ndarray
    brake_torque: np.ndarray
    pad_point: np.ndarray | None
    pad_force: np.ndarray | None
    hub: np.ndarray
    idler_points: tuple[str, ...]
    idler_forces: np.ndarray
    brake_model: BrakeModel
    static_rear: np.ndarray


def _ground(bike, axle, front, attitude):
    return ground(axle, front, bike.wheels.rear_radius, bike.wheels.front_radius, bike.mass_centre,
                  attitude=attitude)


def _chain(bike, sol, ring, cog, invalid="raise"):
    """The tension run at each stroke: (cog point, unit tension direction on the cog, idler names, forces/T)."""
    d = bike.drivetrain
    axle = sol[bike.wheels.rear_axle]
    shape = axle.shape[:-1]
    front = np.zeros(2) if d.output is None else sol[d.output]
    names = [i.point for i in d.idlers]
    radii = sprocket_radius(np.array([ring, *[i.teeth for i in d.idlers], cog], dtype=float), d.pitch)
    rho = signed_radii(radii, [i.side for i in d.idlers])
    c = np.empty(shape + (len(names) + 2, 2))
    c[..., 0, :] = front
    for k, n in enumerate(names):
        c[..., 1 + k, :] = sol[n]
    c[..., -1, :] = axle
    run = chain_run(c, np.broadcast_to(rho, shape + (len(rho),)), names=names, invalid=invalid,
                    stroke=np.broadcast_to(sol.stroke, shape), gear=(ring, cog))
    return run, tuple(names)


def case_loads(bike, sol, st: Structure, opts: CaseOptions, *, sag_index: int,
               invalid: str = "raise") -> tuple[ExternalLoads, WheelLoads]:
    """The external loads of a case at every stroke of ``sol`` (a Solution, or a BatchSolution: shapes (G, N)).

    ``invalid="nan"``: a chain that cannot be routed gives NaN there (batches) instead of an error.
    """
    w = bike.wheels
    axle = sol[w.rear_axle]
    shape = axle.shape[:-1]  # strokes, or geometries x strokes
    R = float(w.rear_radius)
    front = sol[w.front_axle] if w.front_axle in sol.point_names else bike.point(w.front_axle)
    g = _ground(bike, axle, front, opts.attitude)
    W = opts.mass * GRAVITY
    # static rear load: moment balance of the whole bike about the front patch
    static = W * np.einsum("...i,...i->...", g.front_contact - bike.mass_centre, g.along) / g.wheelbase
    zero = np.zeros(shape)
    normal, along, torque = static.copy(), zero.copy(), zero.copy()
    tension = zero.copy()
    contact = g.rear_contact.copy()
    run, idlers = _chain(bike, sol, *opts.gear, invalid=invalid) if opts.case == Case.PEDAL else (None, ())
    chain_point = axle.copy()
    chain_dir = np.zeros(shape + (2,))
    idler_forces = np.zeros(shape + (len(idlers), 2))
    case = opts.case
    if case == Case.PEDAL:
        assert run is not None
        r_front, r_cog = run.r_ring, run.r_cog
        tension = opts.gearbox_ratio * opts.crank_torque * 1000.0 / r_front * np.ones(shape)
        along = tension * r_cog / R
        normal = static + along * g.cg_height / g.wheelbase
        chain_point, chain_dir = run.cog_point, run.direction
        idler_forces = run.idler_forces(tension)
    elif case == Case.BRAKE:
        total = W * opts.decel
        along = -opts.rear_share * total * np.ones(shape)
        normal = static - total * g.cg_height / g.wheelbase
        if np.any(normal <= 0.0):
            at = np.unravel_index(int(np.argmax(normal <= 0.0)), shape)
            raise UsageError(f"brake case: the rear wheel lifts at stroke {sol.stroke[at[-1]]:.2f} mm "
                             f"(deceleration {opts.decel:g} g with h_cg/wb = {g.cg_height[at] / g.wheelbase[at]:.3f})")
        torque = -along * R  # the rotor's torque on the wheel balances the braking force's moment
    elif case in (Case.BUMP, Case.LANDING):
        a = math.radians(opts.angle)
        direction = math.cos(a) * g.normal - math.sin(a) * g.along
        force = opts.factor * static[..., sag_index, None, None] * direction
        contact = axle - R * direction
        normal = np.einsum("...i,...i->...", force, g.normal)
        along = np.einsum("...i,...i->...", force, g.along)
    elif case == Case.CUSTOM:
        normal = zero.copy()
    elif case != Case.STATIC:  # pragma: no cover - every case is handled above
        raise UsageError(f"unknown load case {case!r}")
    contact_force = normal[..., None] * g.normal + along[..., None] * g.along
    hub = contact_force + tension[..., None] * chain_dir
    loads = ExternalLoads()
    pad_point = pad_force = None
    model = BrakeModel.NONE
    if case == Case.BRAKE:
        caliper_body = st.body_index(bike.brake_link)
        caliper = getattr(bike, "brake_caliper", None)
        if caliper is not None:
            model = BrakeModel.PAD
            c = sol[caliper]
            rel = c - axle
            dist = np.hypot(rel[..., 0], rel[..., 1])
            r_rotor = getattr(bike, "brake_rotor_radius", None)
            r_rotor = dist if r_rotor is None else float(r_rotor)
            unit = rel / dist[..., None]
            pad_point = axle + np.asarray(r_rotor)[..., None] * unit
            pad_force = (torque / r_rotor)[..., None] * perp(unit)
            hub = hub + pad_force
            loads.on_bodies.append((caliper_body, pad_point, -pad_force))
        else:
            model = BrakeModel.COUPLE
            loads.couples.append((caliper_body, -torque))
    # the wheel's moment balance about the axle (the case's own consistency)
    mz = cross(contact - axle, contact_force) + tension * cross(chain_point - axle, chain_dir)
    mz = mz + (torque if pad_force is None else cross(pad_point - axle, pad_force))
    scale = max(1.0, float(np.nanmax(np.abs(hub)))) * R
    if np.any(np.abs(mz) > 1e-9 * scale):  # pragma: no cover - each case balances the wheel by construction
        raise UsageError("load case: the rear wheel is not in moment balance")
    loads.add_point(st.point_names.index(w.rear_axle), hub)
    for i, name in enumerate(idlers):
        loads.add_point(st.point_names.index(name), idler_forces[..., i, :])
    if case == Case.CUSTOM:
        _custom(bike, sol, st, opts, loads)
    wl = WheelLoads(normal, along, contact, tension, chain_point, chain_dir, torque, pad_point, pad_force, hub,
                    idlers, idler_forces, model, static)
    return loads, wl


def _custom(bike, sol, st: Structure, opts: CaseOptions, loads: ExternalLoads) -> None:
    """Forces and couples of a custom case's table (``[[force]]``, ``[[couple]]``)."""
    where = opts.custom_source
    data = dict(opts.custom)
    unknown = set(data) - {"force", "couple"}
    if unknown:
        raise UsageError(f"{where}: unknown table {sorted(unknown)[0]!r} (use [[force]] and [[couple]])")
    if not data.get("force") and not data.get("couple"):
        raise UsageError(f"{where}: no [[force]] or [[couple]] entry")
    angles = None

    def number_pair(entry, key, i, kind):
        v = entry.get(key)
        if not (isinstance(v, (list, tuple)) and len(v) == 2 and all(isinstance(x, (int, float))
                                                                       and not isinstance(x, bool)
                                                                       and math.isfinite(x) for x in v)):
            raise UsageError(f"{where}: [[{kind}]] entry {i + 1}: {key} must be two finite numbers, not {v!r}")
        return np.array(v, dtype=float)

    def body_of(entry, i, kind):
        name = entry.get("body")
        if not isinstance(name, str):
            raise UsageError(f"{where}: [[{kind}]] entry {i + 1}: body must be a body name, not {name!r}")
        if name != "frame" and name not in st.body_names:
            raise UsageError(f"{where}: [[{kind}]] entry {i + 1}: unknown body {name!r} "
                             f"(choose from frame, {', '.join(st.body_names)})")
        return name

    for i, entry in enumerate(data.get("force", ()) or ()):
        if not isinstance(entry, Mapping):
            raise UsageError(f"{where}: [[force]] entry {i + 1} is not a table")
        extra = set(entry) - {"point", "body", "at", "force"}
        if extra:
            raise UsageError(f"{where}: [[force]] entry {i + 1}: unknown key {sorted(extra)[0]!r}")
        f = number_pair(entry, "force", i, "force")
        if "point" in entry:
            p = entry["point"]
            if p not in st.point_names:
                raise UsageError(f"{where}: [[force]] entry {i + 1}: unknown point {p!r}")
            if "at" in entry:
                raise UsageError(f"{where}: [[force]] entry {i + 1}: give point or at, not both")
            if "body" in entry:
                name = body_of(entry, i, "force")
                if name != "frame" and p not in bike.body(name).points:
                    raise UsageError(f"{where}: [[force]] entry {i + 1}: point {p!r} is not on body {name!r}")
                loads.on_bodies.append((st.body_index(name), sol[p], np.broadcast_to(f, sol[p].shape)))
            else:
                loads.add_point(st.point_names.index(p), np.broadcast_to(f, sol[p].shape).copy())
        elif "at" in entry:
            name = body_of(entry, i, "force")
            at = number_pair(entry, "at", i, "force")
            b = st.body_index(name)
            if b < 0:
                continue
            if angles is None:
                angles = body_angles(bike, sol)
            body = bike.links[b]
            ref = sol[body.points[0]]
            th = angles[..., b]
            rel = at - bike.point(body.points[0])
            pos = ref + np.stack([np.cos(th) * rel[0] - np.sin(th) * rel[1],
                                  np.sin(th) * rel[0] + np.cos(th) * rel[1]], axis=-1)
            loads.on_bodies.append((b, pos, np.broadcast_to(f, pos.shape)))
        else:
            raise UsageError(f"{where}: [[force]] entry {i + 1}: give point (a point name) or body and at")
    for i, entry in enumerate(data.get("couple", ()) or ()):
        if not isinstance(entry, Mapping):
            raise UsageError(f"{where}: [[couple]] entry {i + 1} is not a table")
        extra = set(entry) - {"body", "moment"}
        if extra:
            raise UsageError(f"{where}: [[couple]] entry {i + 1}: unknown key {sorted(extra)[0]!r}")
        name = body_of(entry, i, "couple")
        mo = entry.get("moment")
        if not (isinstance(mo, (int, float)) and not isinstance(mo, bool) and math.isfinite(mo)):
            raise UsageError(f"{where}: [[couple]] entry {i + 1}: moment must be a finite number of N*m")
        loads.couples.append((st.body_index(name), np.full(sol[st.point_names[0]].shape[:-1], float(mo) * 1000.0)))
