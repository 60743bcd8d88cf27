"""Levelling a drawing: the inclination of a bike's ground and the rotation that removes it.

A drawing is **level** when the ground under the bike at top-out, fork at
top-out, is parallel to the file's x axis (see docs/definitions.md,
"Geometry charts and a level drawing").  That ground is the lower common
tangent of the two tyre circles: centres at the rear and front axles, radii
the two tyre radii.  Levelling rotates every point about the BB (the origin)
by minus that inclination; nothing else changes.

Pure functions of numbers: no bike file, no solver.  A caller with a bike
passes its axles at top-out (the drawn points, since bike files are drawn at
top-out) and its radii::

    >>> a = ground_inclination((-435.0, 30.0), (805.0, 30.0), 372.0, 372.0)
    >>> round(math.degrees(a), 12)
    0.0
    >>> tilted = rotate_points({"rear_axle": (-435.0, 30.0), "front_axle": (805.0, 30.0)}, math.radians(3))
    >>> round(math.degrees(ground_inclination(tilted["rear_axle"], tilted["front_axle"], 372.0, 372.0)), 9)
    3.0
    >>> level = rotate_points(tilted, -ground_inclination(tilted["rear_axle"], tilted["front_axle"], 372.0, 372.0))
    >>> [round(v, 9) for v in level["front_axle"]]
    [805.0, 30.0]
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, Mapping, Sequence, Union

from .errors import InclinedDrawingWarning, LinkageError
from .kinematics.solver import solve

if TYPE_CHECKING:
    import numpy as np

#: A point: two numbers (a sequence or a numpy array of shape (2,)).
Point = Union[Sequence[float], "np.ndarray"]

__all__ = ["LEVEL_TOLERANCE_DEG", "ground_inclination", "levelling_angle", "rotate_points", "rotate_point",
           "level_drawing", "bike_inclination", "warn_if_inclined"]

#: Inclination (deg) beyond which a drawing counts as not level (commands warn).
LEVEL_TOLERANCE_DEG = 0.5


def ground_inclination(rear_axle: Point, front_axle: Point, rear_radius: float,
                       front_radius: float) -> float:
    """The inclination of a bike's ground to the file's x axis.

    The ground is the lower common tangent of the two tyre circles (centres
    ``rear_axle`` and ``front_axle``, radii ``rear_radius`` and
    ``front_radius``), the line both tyres stand on.  Give the axles at
    top-out with the fork at top-out to get the inclination that
    :func:`levelling_angle` removes.

    Parameters
    ----------
    rear_axle, front_axle : sequence of 2 floats
        Axle centres (mm, file coordinates: x forward, y up).
    rear_radius, front_radius : float
        Tyre radii (mm, > 0).

    Returns
    -------
    float
        The angle (rad) from the file's +x axis to the ground's forward
        direction, counter-clockwise positive: positive when the ground
        rises towards the front wheel (the drawing is rotated nose-up).
        In ``(-pi/2, pi/2)`` for a bike whose front axle is ahead of its
        rear axle.

    Raises
    ------
    LinkageError
        When no lower common tangent exists (one tyre circle contains the
        other) or a radius is not positive.
    """
    rx, ry = float(rear_axle[0]), float(rear_axle[1])
    fx, fy = float(front_axle[0]), float(front_axle[1])
    r_rear, r_front = float(rear_radius), float(front_radius)
    if not (r_rear > 0 and r_front > 0):
        raise LinkageError(f"tyre radii must be positive (rear {r_rear:g} mm, front {r_front:g} mm)")
    dx, dy = fx - rx, fy - ry
    dist = math.hypot(dx, dy)
    if not dist > abs(r_front - r_rear):
        raise LinkageError(f"the tyres have no common tangent: axles {dist:g} mm apart, radii "
                           f"{r_rear:g} and {r_front:g} mm")
    # Unit normal of the tangent (pointing up, away from the ground) at angle
    # beta + alpha, beta the direction rear -> front axle and cos(alpha) =
    # (r_front - r_rear) / dist; the ground runs along (n_y, -n_x), i.e. at
    # angle beta + alpha - pi/2.
    beta = math.atan2(dy, dx)
    alpha = math.acos((r_front - r_rear) / dist)
    angle = beta + alpha - 0.5 * math.pi
    return math.atan2(math.sin(angle), math.cos(angle))


def levelling_angle(rear_axle: Point, front_axle: Point, rear_radius: float,
                    front_radius: float) -> float:
    """The rotation (rad, counter-clockwise positive) about the BB that makes a drawing level.

    Minus :func:`ground_inclination` of the same arguments: rotating every
    point of the drawing by it with :func:`rotate_points` puts the ground
    parallel to the x axis.
    """
    return -ground_inclination(rear_axle, front_axle, rear_radius, front_radius)


def rotate_point(point: Point, angle: float, centre: Point = (0.0, 0.0)) -> tuple[float, float]:
    """One point rotated by ``angle`` (rad, counter-clockwise) about ``centre``; see :func:`rotate_points`."""
    c, s = math.cos(angle), math.sin(angle)
    x, y = float(point[0]) - float(centre[0]), float(point[1]) - float(centre[1])
    return (float(centre[0]) + c * x - s * y, float(centre[1]) + s * x + c * y)


def rotate_points(points: Mapping[str, Point], angle: float,
                  centre: Point = (0.0, 0.0)) -> dict[str, tuple[float, float]]:
    """Rotate a mapping of named points about the BB (or ``centre``) by an angle.

    Parameters
    ----------
    points : mapping of str -> sequence of 2 floats
        Named points (mm, file coordinates), e.g. a bike file's ``[points]``.
    angle : float
        Rotation (rad), counter-clockwise positive (x towards y).  Use
        :func:`levelling_angle` to level a drawing.
    centre : sequence of 2 floats, default (0, 0)
        The centre of rotation; the BB is the origin of a bike file.

    Returns
    -------
    dict of str -> tuple of 2 floats
        The same names, in the same order, at their rotated positions.
        Distances and angles between points are unchanged.
    """
    return {name: rotate_point(p, angle, centre) for name, p in points.items()}


def bike_inclination(bike) -> float:
    """:func:`ground_inclination` of a bike: rear axle at top-out, front axle as drawn (fork at top-out).

    The rear axle is the drawn one when the file gives no ``eye_to_eye``
    (the drawing is then top-out); otherwise it is solved at stroke 0.

    Returns
    -------
    float
        The inclination (rad); see :func:`ground_inclination`.
    """
    rear = bike.point(bike.wheels.rear_axle)
    if bike.shock.eye_to_eye_given:
        rear = solve(bike, [0.0]).points[0, bike.index(bike.wheels.rear_axle)]
    return ground_inclination(rear, bike.point(bike.wheels.front_axle), bike.wheels.rear_radius,
                              bike.wheels.front_radius)


def warn_if_inclined(bike, *, size: str | None = None) -> float | None:
    """Warn (:class:`~linkage.errors.InclinedDrawingWarning`) when a bike's drawing is not level.

    Not level: its ground (see :func:`bike_inclination`) is inclined to the
    x axis by more than :data:`LEVEL_TOLERANCE_DEG`.  ``size``, the frame
    size it was loaded as, is named in the message.  A bike that does not
    assemble at top-out is not checked (the command reports that itself).

    Returns
    -------
    float or None
        The inclination (deg), or None when it could not be computed.
    """
    try:
        angle = math.degrees(bike_inclination(bike))
    except LinkageError:
        return None
    if abs(angle) > LEVEL_TOLERANCE_DEG:
        name = f"{bike.source}" if bike.source else "the bike"
        if size is not None:
            name += f" (size {size})"
        fix = f"{bike.source or 'BIKE.toml'}" + (f" --size {size}" if size is not None else "")
        warnings.warn(f"{name}: the drawing is inclined {angle:+.2f} deg to its ground (the line under both "
                      f"tyres at top-out); travel, anti-squat and the level attitude are measured along the "
                      f"file's axes: level it with `linkage level {fix} --out LEVEL.toml`",
                      InclinedDrawingWarning, stacklevel=2)
    return angle


def level_drawing(points: Mapping[str, Point], rear_axle: str, front_axle: str, rear_radius: float,
                  front_radius: float, *, bb: Point = (0.0, 0.0)) -> dict[str, tuple[float, float]]:
    """A drawing moved so the BB is the origin and rotated about it so the ground is horizontal.

    For a traced photo or a CAD export: any rotation and translation of a
    bike's drawing gives back the same level drawing.

    Parameters
    ----------
    points : mapping of str -> 2 floats
        Named points in any frame (mm), drawn at top-out with the fork at top-out.
    rear_axle, front_axle : str
        The names of the axles in ``points``.
    rear_radius, front_radius : float
        Tyre radii (mm).
    bb : 2 floats, default (0, 0)
        Where the BB is in that frame.

    Returns
    -------
    dict of str -> tuple of 2 floats
        The level drawing (BB at the origin, the ground parallel to x).
    """
    bx, by = float(bb[0]), float(bb[1])
    moved = {k: (float(p[0]) - bx, float(p[1]) - by) for k, p in points.items()}
    return rotate_points(moved, levelling_angle(moved[rear_axle], moved[front_axle], rear_radius, front_radius))
