"""Drivetrain geometry: the chain line, chain growth and pedal kickback.

The chain wraps the pitch circles of the chainring (centre: BB, the origin)
and the cog (centre: rear axle).  The chain line is their upper external
common tangent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import GeometryError

__all__ = ["ChainLine", "chain_line", "sprocket_radius", "chain_growth", "pedal_kickback"]


def sprocket_radius(teeth, pitch: float = 12.7) -> np.ndarray:
    """Pitch radius ``p / (2 sin(pi / N))`` (mm)."""
    return pitch / (2.0 * np.sin(np.pi / np.asarray(teeth, dtype=float)))


@dataclass(frozen=True)
class ChainLine:
    """The upper run of the chain.

    Attributes
    ----------
    cog_point : ndarray, shape (..., 2)
        Tangent point on the cog (mm); chain tension acts on the cog here.
    ring_point : ndarray, shape (..., 2)
        Tangent point on the chainring (mm).
    direction : ndarray, shape (..., 2)
        Unit vector from the cog's tangent point to the chainring's.
    gamma : ndarray, shape (...)
        Direction angle of ``direction`` (rad, counter-clockwise from +x).
    span : ndarray, shape (...)
        Free length of the upper run between the tangent points (mm).
    """

    cog_point: np.ndarray
    ring_point: np.ndarray
    direction: np.ndarray
    gamma: np.ndarray
    span: np.ndarray


def chain_line(axle: np.ndarray, r_ring, r_cog) -> ChainLine:
    """Upper external common tangent of the chainring (at the origin) and the cog (at ``axle``)."""
    axle = np.asarray(axle, dtype=float)
    r_ring = np.asarray(r_ring, dtype=float)
    r_cog = np.asarray(r_cog, dtype=float)
    dx, dy = -axle[..., 0], -axle[..., 1]  # cog centre -> ring centre
    dist = np.hypot(dx, dy)
    if np.any(dist <= np.abs(r_ring - r_cog)):
        raise GeometryError("the cog lies inside the chainring: no chain line")
    # normal of the line: the unit vector d/|d| turned counter-clockwise by
    # alpha, cos(alpha) = (r_cog - r_ring)/|d|, so that it points upwards
    ca = (r_cog - r_ring) / dist
    sa = np.sqrt(1.0 - ca * ca)
    ux, uy = dx / dist, dy / dist
    nx = ca * ux - sa * uy
    ny = ca * uy + sa * ux
    cog_point = np.stack([axle[..., 0] + r_cog * nx, axle[..., 1] + r_cog * ny], axis=-1)
    ring_point = np.stack([r_ring * nx, r_ring * ny], axis=-1)
    direction = np.stack([ny, -nx], axis=-1)
    gamma = np.arctan2(-nx, ny)
    span = dist * sa
    return ChainLine(cog_point, ring_point, direction, gamma, span)


def chain_growth(line: ChainLine, topout: ChainLine, r_ring, r_cog) -> np.ndarray:
    """Upper-run chain length change since top-out (mm).

    ``delta(span) + (r_ring - r_cog) * delta(gamma)``: sprockets keep their
    orientation in the frame; the tangent points turn with the chain line.
    """
    dgamma = np.angle(np.exp(1j * (line.gamma - topout.gamma)))
    return (line.span - topout.span) + (np.asarray(r_ring) - np.asarray(r_cog)) * dgamma


def pedal_kickback(growth, rearward, r_ring, r_cog, rear_radius) -> np.ndarray:
    """Crank rotation (degrees, backwards positive) taking up chain growth and wheel roll.

    ``(growth + r_cog * rearward / R_rear) / r_ring`` in degrees, with
    ``rearward = axle_x(0) - axle_x(s)``.
    """
    return np.degrees((growth + np.asarray(r_cog) * rearward / rear_radius) / np.asarray(r_ring))
