"""Physical plausibility: refuse what assembles but is not a rear suspension.

Two pure checks, each called from one place:

- :func:`check_static` after a bike is validated (:meth:`linkage.Bike.from_dict`):
  the front axle ahead of the rear one, the wheels apart, the mass centre above
  the ground.
- :func:`check_motion` after the solver has solved its assembly-check grid
  (:func:`linkage.solve`): the rear axle moves, wheel travel rises as the shock
  compresses, and the leverage ratio stays finite-sized.  An end of the stroke
  close to a toggle is a :class:`~linkage.errors.LinkageWarning` naming the
  leverage ratio it reaches; an absurd one is an error.

Every refusal is an :class:`~linkage.errors.ImplausibleError` with one line
naming the point or body.
"""

from __future__ import annotations

import warnings

import numpy as np

from .errors import ImplausibleError, LinkageWarning
from .schema import COORDINATE_LIMIT

__all__ = ["check_static", "check_motion", "COORDINATE_BOUND", "MIN_LEVERAGE", "MAX_LEVERAGE",
           "TOGGLE_WARN_RATIO"]

#: Largest coordinate (mm) a bike, a region or a length range may use: the schema's bound (100 m).
COORDINATE_BOUND = COORDINATE_LIMIT
#: A rear axle whose leverage ratio stays below this everywhere does not move (mm wheel per mm shock).
MIN_LEVERAGE = 0.05
#: A leverage ratio above this anywhere in the stroke is refused: the shock is at a toggle.
MAX_LEVERAGE = 50.0
#: An end of the stroke whose leverage ratio is this many times its mid-stroke value (or that fraction of
#: it) is near a toggle: warned, not refused.
TOGGLE_WARN_RATIO = 3.0


def _where(bike) -> str:
    return f"{bike.source}: " if getattr(bike, "source", None) else ""


def check_static(bike) -> None:
    """Refuse a drawn bike whose wheels or mass centre are not where a bicycle has them.

    Raises
    ------
    ImplausibleError
        The front axle is not ahead of the rear axle, the two wheels overlap,
        the mass centre is not between the axles,
        or the mass centre is at or below the ground (level attitude: the line
        ``rear_axle_y - rear_radius``).
    """
    w = bike.wheels
    where = _where(bike)
    rear, front = bike.point(w.rear_axle), bike.point(w.front_axle)
    if not front[0] > rear[0]:
        raise ImplausibleError(f"{where}front axle {w.front_axle!r} (x = {front[0]:g} mm) is not ahead of the "
                               f"rear axle {w.rear_axle!r} (x = {rear[0]:g} mm): x points towards the front wheel")
    gap = float(np.hypot(*(front - rear)))
    if not gap > w.rear_radius + w.front_radius:
        raise ImplausibleError(f"{where}the wheels overlap: axles {w.rear_axle!r} and {w.front_axle!r} are "
                               f"{gap:.1f} mm apart, less than the radii's sum "
                               f"{w.rear_radius + w.front_radius:g} mm")
    if not rear[0] < bike.mass_centre[0] < front[0]:
        raise ImplausibleError(f"{where}[mass] centre (x = {bike.mass_centre[0]:g} mm) is not between the axles "
                               f"{w.rear_axle!r} (x = {rear[0]:g} mm) and {w.front_axle!r} (x = {front[0]:g} mm): "
                               "the bike would tip over")
    ground = rear[1] - w.rear_radius
    if not bike.mass_centre[1] > ground:
        raise ImplausibleError(f"{where}[mass] centre (y = {bike.mass_centre[1]:g} mm) is at or below the ground "
                               f"(y = {ground:g} mm, under the rear axle {w.rear_axle!r})")


def check_motion(bike, stroke: np.ndarray, axle_y: np.ndarray, leverage: np.ndarray) -> None:
    """Refuse a solved stroke range over which the rear wheel does not work as a suspension.

    Parameters
    ----------
    bike : Bike
    stroke : ndarray, shape (N,)
        Increasing shock strokes covering 0..full stroke (mm).
    axle_y : ndarray, shape (N,)
        Rear-axle height (mm, frame coordinates) at each stroke.
    leverage : ndarray, shape (N,)
        ``d axle_y / ds`` (the leverage ratio) at each stroke, exact.

    Raises
    ------
    ImplausibleError
        The axle does not move (leverage ratio below :data:`MIN_LEVERAGE`
        everywhere), wheel travel goes down as the shock compresses (a
        negative leverage ratio), the mass centre is at or below the ground
        somewhere in the travel, or the leverage ratio exceeds
        :data:`MAX_LEVERAGE` (a toggle).

    Warns
    -----
    LinkageWarning
        When top-out or bottom-out is near a toggle: the leverage ratio there
        is :data:`TOGGLE_WARN_RATIO` times its mid-stroke value or more (or
        that fraction of it or less).
    """
    where = _where(bike)
    s = np.asarray(stroke, dtype=float)
    y = np.asarray(axle_y, dtype=float)
    lr = np.asarray(leverage, dtype=float)
    axle = bike.wheels.rear_axle
    body = bike.axle_body.name
    if not np.all(np.isfinite(lr)) or not np.all(np.isfinite(y)):
        k = int(np.argmax(~(np.isfinite(lr) & np.isfinite(y))))
        raise ImplausibleError(f"{where}rear axle {axle!r} has no defined motion at stroke {s[k]:.2f} mm "
                               f"(body {body!r} at a toggle)")
    if np.max(np.abs(lr)) < MIN_LEVERAGE:
        raise ImplausibleError(f"{where}rear axle {axle!r} does not move over the stroke (body {body!r} is "
                               f"held by the frame: {y[-1] - y[0]:.3g} mm of wheel travel for "
                               f"{s[-1] - s[0]:g} mm of shock stroke)")
    if np.any(lr < 0.0):
        k = int(np.argmax(lr < 0.0))
        raise ImplausibleError(f"{where}wheel travel goes down as the shock compresses (leverage ratio "
                               f"{lr[k]:.3g} at stroke {s[k]:.2f} mm): shock eye {bike.shock.eyes[1]!r} or "
                               f"{bike.shock.eyes[0]!r} acts on the far side of a pivot of {body!r}")
    height = bike.mass_centre[1] - (y - bike.wheels.rear_radius)
    if np.any(height <= 0.0):
        k = int(np.argmax(height <= 0.0))
        raise ImplausibleError(f"{where}[mass] centre is at or below the ground at stroke {s[k]:.2f} mm "
                               f"(rear axle {axle!r} at y = {y[k]:g} mm)")
    if np.max(lr) > MAX_LEVERAGE:
        k = int(np.argmax(lr))
        raise ImplausibleError(f"{where}leverage ratio of {body!r} reaches {lr[k]:.4g} at stroke {s[k]:.3f} mm, "
                               f"above {MAX_LEVERAGE:g}: the linkage is at a toggle (dead-centre) position there")
    mid = float(np.interp(0.5 * (s[0] + s[-1]), s, lr))
    for k, end in ((0, "top-out"), (-1, "bottom-out")):
        ratio = lr[k] / mid
        if ratio >= TOGGLE_WARN_RATIO or ratio <= 1.0 / TOGGLE_WARN_RATIO:
            warnings.warn(f"{where}{end} (stroke {s[k]:g} mm) is near a toggle: the leverage ratio reaches "
                          f"{lr[k]:.3g} there, {ratio:.2g} times its mid-stroke value {mid:.3g}",
                          LinkageWarning, stacklevel=3)
