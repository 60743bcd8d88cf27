"""Force metrics: anti-squat and anti-rise, by virtual work and by their line constructions.

Every metric is computed by virtual work on the mechanism (exact velocities
from :mod:`linkage.kinematics.solver`); :func:`anti_squat_construction` and
:func:`anti_rise_construction` give the classical line constructions, which
the tests show agree.
"""

from __future__ import annotations

import numpy as np

from .ground import Ground
from .kinematics.instant_centre import instant_centre
from .vector2d import dot, line_intersection, perp

__all__ = ["anti_squat", "anti_squat_from_rate", "anti_rise", "brake_centre",
           "anti_squat_construction", "anti_rise_construction"]


def anti_squat(axle_velocity, chain_direction, ground: Ground, r_cog, rear_radius: float) -> np.ndarray:
    """Anti-squat (%) by virtual work.

    100 x (generalised force of chain tension and traction that extends the
    suspension) / (generalised force of the load transfer that compresses
    it), with ``F R_rear = T r_cog`` and ``dN = F h_cg / wb``.  Both forces
    reduce to the axle because the rear wheel is in torque balance.  NaN
    where the axle moves along the ground (no load-transfer work).
    """
    f = np.asarray(r_cog) / rear_radius  # traction per unit chain tension
    extend = -(dot(chain_direction, axle_velocity) + f * dot(ground.along, axle_velocity))
    compress = f * ground.cg_height / ground.wheelbase * dot(ground.normal, axle_velocity)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(compress) > 1e-12, 100.0 * extend / compress, np.nan)


def anti_squat_from_rate(locked_rate, axle_velocity, axle_omega, ground: Ground, r_cog,
                         rear_radius: float) -> np.ndarray:
    """Anti-squat (%) by virtual work for any chain routing.

    The generalised force of the chain is ``-T dL/ds`` with ``locked_rate =
    dL/ds`` taken with the front sprocket locked to the frame, the rear
    wheel locked to the axle-carrying body and the idlers free; traction
    ``F = T r_cog / R_rear`` and load transfer ``dN = F h_cg / wb`` act at
    the rear contact patch as a point of that body (angular velocity
    ``axle_omega``).  NaN where the axle moves along the ground.
    """
    f = np.asarray(r_cog) / rear_radius
    # the contact patch lies R_rear below the axle along the ground normal, in both attitudes
    v_c = axle_velocity + np.asarray(axle_omega)[..., None] * perp(-rear_radius * ground.normal)
    extend = locked_rate - f * dot(ground.along, v_c)
    compress = f * ground.cg_height / ground.wheelbase * dot(ground.normal, v_c)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(compress) > 1e-12, 100.0 * extend / compress, np.nan)


def brake_centre(axle, axle_velocity, omega) -> np.ndarray:
    """Instant centre of the caliper body: ``axle + (w x v_axle)/|w|^2``; NaN if it translates."""
    return instant_centre(axle, axle_velocity, omega)


def anti_rise(axle, axle_velocity, omega_brake, ground: Ground) -> np.ndarray:
    """Anti-rise (%) by virtual work, rear wheel locked to the caliper body.

    100 x (generalised force of the braking force that compresses) /
    (generalised force of the rear load transfer that extends).
    """
    v_c = axle_velocity + omega_brake[..., None] * perp(ground.rear_contact - axle)
    compress = -dot(ground.along, v_c)
    extend = ground.cg_height / ground.wheelbase * dot(ground.normal, v_c)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(extend) > 1e-12, 100.0 * compress / extend, np.nan)


def _line_height_at_front(through, ground: Ground) -> np.ndarray:
    """Height, over the front contact patch, of the line from the rear contact through ``through``."""
    rel = through - ground.rear_contact
    run = dot(rel, ground.along)
    rise = dot(rel, ground.normal)
    with np.errstate(divide="ignore", invalid="ignore"):
        return rise / run * ground.wheelbase


def anti_squat_construction(axle, ic, chain_point, chain_direction, ground: Ground, *, axle_velocity=None):
    """Anti-squat (%) by the line construction, and the construction point.

    The line from the rear contact patch through the point where the chain
    line meets the line axle-IC; anti-squat = 100 x its height over the front
    contact patch / ``h_cg``.  Where the IC is at infinity, the line axle-IC
    is the normal to the axle path (``axle_velocity`` rotated 90 degrees).

    Returns
    -------
    percent : ndarray, shape (...)
    point : ndarray, shape (..., 2)
    """
    towards = ic - axle
    if axle_velocity is not None:
        towards = np.where(np.isfinite(ic), towards, perp(axle_velocity))
    x = line_intersection(chain_point, chain_direction, axle, towards)
    return 100.0 * _line_height_at_front(x, ground) / ground.cg_height, x


def anti_rise_construction(brake_point, ground: Ground):
    """Anti-rise (%) by the line from the rear contact patch through the brake centre."""
    return 100.0 * _line_height_at_front(brake_point, ground) / ground.cg_height
