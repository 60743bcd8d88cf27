"""What solving returns: positions, exact velocities and body rates over the stroke.

:class:`Solution` is one geometry over N strokes (what :func:`~linkage.kinematics.solver.solve`
returns); :class:`BatchSolution` is G geometries of one topology at once
(:func:`~linkage.kinematics.solver.solve_batch`), with a validity mask and,
when asked for, the instant centre of the axle-carrying body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Solution", "BatchSolution"]


@dataclass(frozen=True)
class Solution:
    """Positions and velocities of every point over the stroke.

    Attributes
    ----------
    stroke : ndarray, shape (N,)
        Shock stroke ``s`` (mm) of each sample.
    points : ndarray, shape (N, n, 2)
        Point positions (mm), in ``point_names`` order.
    velocities : ndarray, shape (N, n, 2)
        ``d(point)/ds`` (mm/mm), exact.
    omega : ndarray, shape (N, m)
        ``d(body angle)/ds`` (rad/mm), counter-clockwise positive, for the
        ``m`` bodies in ``body_names`` order (frame first, always 0).
    point_names : tuple of str, length n
    body_names : tuple of str, length m
    """

    stroke: np.ndarray
    points: np.ndarray
    velocities: np.ndarray
    omega: np.ndarray
    point_names: tuple[str, ...]
    body_names: tuple[str, ...]

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(points shape {self.points.shape}, "
                f"stroke {float(np.min(self.stroke)):g}..{float(np.max(self.stroke)):g} mm)")

    def __getitem__(self, name: str) -> np.ndarray:
        """Positions of point ``name``, shape (N, 2)."""
        return self.points[..., self.point_names.index(name), :]

    def velocity(self, name: str) -> np.ndarray:
        """``d(point)/ds`` of point ``name``, shape (N, 2)."""
        return self.velocities[..., self.point_names.index(name), :]

    def body_omega(self, name: str) -> np.ndarray:
        """``d(angle)/ds`` of body ``name`` (rad/mm), shape (N,)."""
        return self.omega[..., self.body_names.index(name)]


@dataclass(frozen=True)
class BatchSolution(Solution):
    """A :class:`Solution` for G geometries at once.

    ``points`` and ``velocities`` have shape (G, N, n, 2), ``omega`` (G, N, m).

    Attributes
    ----------
    valid : ndarray of bool, shape (G,)
        Geometries that assemble without a toggle over the whole stroke; the
        others hold NaN and are counted by the caller, never silently used.
    ic : ndarray, shape (G, N, 2), or None
        Instant centre of the axle-carrying body when asked for
        (``instant_centre=True``); NaN where it is at infinity.
    """

    valid: np.ndarray = None  # type: ignore[assignment]  # always given by solve_batch
    ic: np.ndarray | None = None
