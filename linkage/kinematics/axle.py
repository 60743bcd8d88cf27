"""Rear-axle curves: wheel travel, axle path and leverage ratio."""

from __future__ import annotations

import numpy as np

__all__ = ["wheel_travel", "leverage_ratio", "rearward_travel"]


def wheel_travel(axle: np.ndarray, axle_topout: np.ndarray) -> np.ndarray:
    """Vertical axle travel since top-out (mm): ``axle_y(s) - axle_y(0)``, shape (...)."""
    return axle[..., 1] - axle_topout[..., 1]


def leverage_ratio(axle_velocity: np.ndarray) -> np.ndarray:
    """Instantaneous leverage ratio ``d wheel_travel / d s`` from the exact axle velocity ``d axle / ds``."""
    return axle_velocity[..., 1]


def rearward_travel(axle: np.ndarray, axle_topout: np.ndarray) -> np.ndarray:
    """Rearward axle travel since top-out (mm): ``axle_x(0) - axle_x(s)``."""
    return axle_topout[..., 0] - axle[..., 0]
