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


def sprocket_radius(teeth, pitch: float = 12.7, *, mode: str = "exact") -> np.ndarray:
    """Pitch radius of an ``N``-tooth sprocket (mm).

    ``mode="exact"``: ``p / (2 sin(pi / N))``, the circle through the roller
    centres.  ``mode="approx"``: ``N p / (2 pi)``, the circumference
    approximation some tools use (smaller by 0.16 % at 32 teeth and
    1.6 % at 10 teeth).
    """
    n = np.asarray(teeth, dtype=float)
    if mode == "approx":
        return n * pitch / (2.0 * np.pi)
    return pitch / (2.0 * np.sin(np.pi / n))


@dataclass(frozen=True)
class ChainLine:
    """The upper run of the chain.

    Attributes
    ----------
    axle : ndarray, shape (..., 2)
        Cog centre (mm); the chainring's is the origin.
    r_ring, r_cog : ndarray, shape (...)
        Pitch radii (mm).
    normal : ndarray, shape (..., 2)
        Unit normal of the line, pointing up (away from both centres).
    gamma : ndarray, shape (...)
        Direction angle of :attr:`direction` (rad, counter-clockwise from +x).
    span : ndarray, shape (...)
        Free length of the upper run between the tangent points (mm).
    """

    axle: np.ndarray
    r_ring: np.ndarray
    r_cog: np.ndarray
    normal: np.ndarray
    gamma: np.ndarray
    span: np.ndarray

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from the cog's tangent point to the chainring's, shape (..., 2)."""
        return np.stack([self.normal[..., 1], -self.normal[..., 0]], axis=-1)

    @property
    def cog_point(self) -> np.ndarray:
        """Tangent point on the cog (mm), where chain tension acts, shape (..., 2)."""
        return self.axle + self.r_cog[..., None] * self.normal

    @property
    def ring_point(self) -> np.ndarray:
        """Tangent point on the chainring (mm), shape (..., 2)."""
        return self.r_ring[..., None] * self.normal

    def segments(self) -> np.ndarray:
        """The run as ``[[ring point, cog point]]`` (mm), shape (..., 1, 2, 2) (for drawings)."""
        return np.stack([self.ring_point, self.cog_point], axis=-2)[..., None, :, :]

    def sprockets(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres (..., 2, 2) and pitch radii (..., 2) of chainring and cog (for drawings)."""
        centres = np.stack([np.zeros_like(self.axle), self.axle], axis=-2)
        return centres, np.stack([self.r_ring, self.r_cog], axis=-1)


def chain_line(axle: np.ndarray, r_ring, r_cog) -> ChainLine:
    """Upper external common tangent of the chainring (at the origin) and the cog (at ``axle``)."""
    axle = np.asarray(axle, dtype=float)
    r_ring = np.asarray(r_ring, dtype=float)
    r_cog = np.asarray(r_cog, dtype=float)
    dx, dy = -axle[..., 0], -axle[..., 1]  # cog centre -> ring centre
    dist = np.sqrt(dx * dx + dy * dy)
    if np.any(dist <= np.abs(r_ring - r_cog)):
        raise GeometryError("the cog lies inside the chainring: no chain line")
    # normal of the line: the unit vector d/|d| turned counter-clockwise by
    # alpha, cos(alpha) = (r_cog - r_ring)/|d|, so that it points upwards
    ca = (r_cog - r_ring) / dist
    sa = np.sqrt(1.0 - ca * ca)
    ux, uy = dx / dist, dy / dist
    nx = ca * ux - sa * uy
    ny = ca * uy + sa * ux
    shape = nx.shape
    return ChainLine(np.broadcast_to(axle, shape + (2,)), np.broadcast_to(r_ring, shape),
                     np.broadcast_to(r_cog, shape), np.stack([nx, ny], axis=-1), np.arctan2(-nx, ny), dist * sa)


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
