"""The bike at one shock stroke: everything the viewer's scene draws (:class:`Pose`).

Pure numpy: every number comes from the library (:func:`linkage.kinematics.solver.solve`,
:func:`linkage.analysis.curves_from_solution`, :mod:`linkage.anti_squat`,
:mod:`linkage.geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import Analysis, curves_from_solution
from ..anti_squat import anti_squat_construction
from ..chain import ChainLine
from ..geometry import compressed_front_axle
from ..ground import Ground, ground
from ..kinematics.solver import solve
from ..routing import Run

__all__ = ["Pose", "pose_at", "construction_note"]


@dataclass(frozen=True)
class Pose:
    """The bike at one shock stroke, everything the scene draws.

    Attributes
    ----------
    stroke : float
        Shock stroke (mm).
    points : ndarray, shape (n, 2)
        Point positions (mm), in ``bike.point_names`` order.
    values : dict
        Every curve's value at this stroke (see :class:`~linkage.analysis.Curves`).
    chain : ChainLine or Run
        Upper chain run (arrays of shape (2,) / scalars); a
        :class:`~linkage.routing.Run` through the idlers of a routed drivetrain.
    r_ring, r_cog : float
        Sprocket pitch radii (mm).
    rear_contact, front_contact, ground_along : ndarray, shape (2,)
        Ground line through the contact patches (mm) and its direction.
    ic : ndarray, shape (2,)
        Instant centre of the axle body (NaN at infinity).
    squat_point : ndarray, shape (2,)
        Anti-squat construction point: chain line meets line axle-IC.
    squat_end : ndarray, shape (2,)
        Where the anti-squat line (from the rear contact through
        ``squat_point``) is over the front contact patch: its height there
        is ``anti_squat / 100 * h_cg``.
    front_axle : ndarray, shape (2,), optional
        The front axle at the fork's compression (the drawn one in ``points``
        is at top-out).
    squat_note : str or None
        Why the anti-squat line construction is not drawn (an idler on a
        moving body: the construction is not the pipeline's anti-squat, see
        :func:`construction_note`); None when it is drawn.  ``squat_point``
        and ``squat_end`` are NaN then.
    geometry_ground : Ground or None
        The ground the geometry read-outs are measured on (bikes with
        ``[geometry]``): the pitch attitude at the fork's compression, both
        tyres touching it; arrays of shape (2,) / scalars.  In the ``pitch``
        attitude it is the force metrics' ground too.
    """

    stroke: float
    points: np.ndarray
    values: dict
    chain: ChainLine | Run
    r_ring: float
    r_cog: float
    rear_contact: np.ndarray
    front_contact: np.ndarray
    ground_along: np.ndarray
    ground_normal: np.ndarray
    ic: np.ndarray
    squat_point: np.ndarray
    squat_end: np.ndarray
    front_axle: np.ndarray | None = None
    squat_note: str | None = None
    geometry_ground: Ground | None = None


def construction_note(bike) -> str | None:
    """Why the anti-squat line construction does not give the pipeline's anti-squat, or None when it does.

    The construction (rear contact patch through the point where the chain
    line crosses the line axle - instant centre) is the pipeline's
    anti-squat when the chain's last span (to the cog) pulls on the
    axle-carrying body and nothing else of the run moves: no idler, or
    every idler on the frame (then the last span, idler to cog, is the
    chain line; see docs/definitions.md, "Chain routing").  An idler on a
    moving body, the swingarm above all, puts chain forces on the rear end
    at its centre too: no line construction holds, and only the virtual-work
    value (the force balance of :func:`linkage.curves.rear_curves`) is
    defined.
    """
    axle_body = bike.axle_body
    for idler in bike.drivetrain.idlers:
        if idler.point in bike.frame.points:
            continue
        if idler.point in axle_body.points:
            where = f"on the axle-carrying body {axle_body.name!r}"
        else:
            where = f"on the moving link {next(b.name for b in bike.links if idler.point in b.points)!r}"
        return (f"the idler at {idler.point!r} rides {where}: the chain also pulls on the rear end at the "
                "idler, so no line through the contact patch gives anti-squat; the value shown is the "
                "pipeline's force balance (virtual work)")
    return None


def pose_at(analysis: Analysis, *, stroke: float, gear: tuple[int, int], attitude: str, fork: str,
            gearbox_ratio=None) -> Pose:
    """The :class:`Pose` of the analysed bike at shock stroke ``stroke`` (mm), in the analysis' settings.

    ``gearbox_ratio``: one of the bike's gearbox ratios (default the first).
    """
    bike = analysis.bike
    sol = solve(bike, [stroke])
    at = curves_from_solution(bike, sol, gear=gear, attitude=attitude, topout=analysis.solution,
                              fork=fork, travel=float(analysis.curves.wheel_travel[-1]),
                              gearbox_ratio=gearbox_ratio).take(0)
    values = {k: float(v) for k, v in at.items()}
    line, gr = at.chain, at.ground
    r_ring, r_cog = float(line.r_ring), float(line.r_cog)
    axle = sol[bike.wheels.rear_axle][0]
    ic = np.array([values["ic_x"], values["ic_y"]])
    _, point = anti_squat_construction(axle, ic, line.cog_point, line.direction, gr,
                                       axle_velocity=sol.velocity(bike.wheels.rear_axle)[0])
    height = float(values["anti_squat"]) * float(gr.cg_height) / 100.0
    end = np.asarray(gr.front_contact) + height * np.asarray(gr.normal)
    note = construction_note(bike)
    if note is not None:
        point, end = np.full(2, np.nan), np.full(2, np.nan)
    w = bike.wheels
    front = compressed_front_axle(bike, sol[w.front_axle][0], values.get("fork_compression"))
    geo = None
    if bike.geometry is not None:  # the ground of the geometry curves (linkage.geometry.geometry_curves)
        geo = gr if attitude == "pitch" else ground(axle, front, w.rear_radius, w.front_radius, bike.mass_centre,
                                                    attitude="pitch")
    return Pose(stroke, sol.points[0].copy(), values, line, r_ring, r_cog,
                np.asarray(gr.rear_contact), np.asarray(gr.front_contact), np.asarray(gr.along),
                np.asarray(gr.normal), ic, np.asarray(point), end, front, note, geo)

