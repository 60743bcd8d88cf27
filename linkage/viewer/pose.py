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
from ..kinematics.solver import solve
from ..routing import Run

__all__ = ["Pose", "pose_at"]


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



def pose_at(analysis: Analysis, *, stroke: float, gear: tuple[int, int], attitude: str, fork: str) -> Pose:
    """The :class:`Pose` of the analysed bike at shock stroke ``stroke`` (mm), in the analysis' settings."""
    bike = analysis.bike
    sol = solve(bike, [stroke])
    at = curves_from_solution(bike, sol, gear=gear, attitude=attitude, topout=analysis.solution,
                              fork=fork, travel=float(analysis.curves.wheel_travel[-1])).take(0)
    values = {k: float(v) for k, v in at.items()}
    line, gr = at.chain, at.ground
    r_ring, r_cog = float(line.r_ring), float(line.r_cog)
    axle = sol[bike.wheels.rear_axle][0]
    ic = np.array([values["ic_x"], values["ic_y"]])
    _, point = anti_squat_construction(axle, ic, line.cog_point, line.direction, gr,
                                       axle_velocity=sol.velocity(bike.wheels.rear_axle)[0])
    height = float(values["anti_squat"]) * float(gr.cg_height) / 100.0
    end = np.asarray(gr.front_contact) + height * np.asarray(gr.normal)
    return Pose(stroke, sol.points[0].copy(), values, line, r_ring, r_cog,
                np.asarray(gr.rear_contact), np.asarray(gr.front_contact), np.asarray(gr.along),
                np.asarray(gr.normal), ic, np.asarray(point), end,
                compressed_front_axle(bike, sol[bike.wheels.front_axle][0], values.get("fork_compression")))

