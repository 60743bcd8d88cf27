"""Instant centres from velocity analysis."""

from __future__ import annotations

import numpy as np

from ..vector2d import norm, perp

__all__ = ["instant_centre", "AT_INFINITY"]

#: An instant centre farther than this from the point (mm) is reported at infinity.
AT_INFINITY = 1e7


def instant_centre(point: np.ndarray, velocity: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Point of zero velocity of a body, relative to the frame, shape (..., 2).

    Parameters
    ----------
    point : ndarray, shape (..., 2)
        Any point of the body.
    velocity : ndarray, shape (..., 2)
        Its velocity (per unit of any generalised coordinate).
    omega : ndarray, shape (...)
        The body's angular velocity (same unit).

    Returns
    -------
    ndarray, shape (..., 2)
        ``point + (z x velocity) / omega``; NaN where the body translates
        (instant centre at infinity, farther than :data:`AT_INFINITY`).
    """
    omega = np.asarray(omega, dtype=float)
    speed = norm(velocity)
    finite = np.abs(omega) * AT_INFINITY > speed
    with np.errstate(divide="ignore", invalid="ignore"):
        ic = point + perp(velocity) / omega[..., None]
    return np.where(finite[..., None], ic, np.nan)
