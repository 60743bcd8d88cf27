"""Vectorised planar geometry on points stored as ``(..., 2)`` arrays.

Pure functions, no state: everything broadcasts over leading dimensions, so
one call handles a whole stroke or a batch of candidate geometries.
"""

from __future__ import annotations

import numpy as np

__all__ = ["dot", "cross", "perp", "norm", "line_intersection"]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product of ``(..., 2)`` vectors, shape (...)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z-component of the cross product of ``(..., 2)`` vectors, shape (...)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def perp(a: np.ndarray) -> np.ndarray:
    """``a`` turned 90 degrees counter-clockwise (``z x a``), shape (..., 2)."""
    return np.stack([-a[..., 1], a[..., 0]], axis=-1)


def norm(a: np.ndarray) -> np.ndarray:
    """Euclidean length of ``(..., 2)`` vectors, shape (...).

    ``sqrt(x*x + y*y)``: several times faster than ``np.hypot`` here, and
    exact enough for lengths in mm (no overflow below 1e150 mm).
    """
    x, y = a[..., 0], a[..., 1]
    return np.sqrt(x * x + y * y)


def line_intersection(p1, d1, p2, d2):
    """Intersection of lines ``p1 + t d1`` and ``p2 + u d2``, shape (..., 2).

    NaN where the lines are parallel (``|d1 x d2|`` below 1e-12 of their lengths).
    """
    p1, d1, p2, d2 = map(np.asarray, (p1, d1, p2, d2))
    den = cross(d1, d2)
    scale = norm(d1) * norm(d2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.abs(den) > 1e-12 * scale, cross(p2 - p1, d2) / den, np.nan)
    return p1 + t[..., None] * d1
