"""The ride model's time response as data: the rear suspension it runs with and the states it gives.

:mod:`linkage.ride.response` integrates the linear model and
:mod:`linkage.ride.nonlinear` steps the nonlinear one; both form their
result with :func:`ride_outputs`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from .model import RideModel
from .roads import RoadInput

__all__ = ["RearSuspension", "TimeResponse", "ride_outputs", "rear_travel_row"]


@dataclass(frozen=True)
class RearSuspension:
    """The rear suspension as seen at the wheel, along the travel.

    Attributes
    ----------
    travel : ndarray, shape (N,)
        Vertical wheel travel from top-out (mm), increasing.
    force : ndarray, shape (N,)
        Wheel force (N), ``F_shock / LR``.
    damping : ndarray, shape (N,)
        Wheel damping (N s/m), ``c_shock / LR^2``.
    stop_rate : float
        End-stop stiffness (N/m) beyond 0 and the last travel.
    """

    travel: np.ndarray
    force: np.ndarray
    damping: np.ndarray
    stop_rate: float = 2.0e6

    @classmethod
    def from_curve(cls, spring, curve, *, shock_damping: float, stop_rate: float = 2.0e6) -> "RearSuspension":
        """From a spring (``.force(stroke)``), a :class:`~linkage.ride.spring.LeverageCurve` and ``c_shock`` (N s/m)."""
        lr = curve.leverage_ratio
        travel = curve.wheel_travel - curve.wheel_travel[0]
        return cls(travel, spring.force(curve.stroke) / lr, shock_damping / lr**2, stop_rate)

    def travel_at_force(self, force: float) -> float:
        """Travel (mm) where the wheel force equals ``force`` (N)."""
        if not self.force[0] <= force <= self.force[-1]:
            raise UsageError(f"rear suspension cannot carry {force:.0f} N within its travel "
                             f"({self.force[0]:.0f} to {self.force[-1]:.0f} N)")
        return float(np.interp(force, self.force, self.travel))


@dataclass(frozen=True)
class TimeResponse:
    """A simulated ride.

    Attributes
    ----------
    t : ndarray, shape (N,)
        s.
    q, qd, qdd : ndarray, shape (N, 5)
        Coordinates (m, rad), their rates and accelerations, in
        :data:`~linkage.ride.model.COORDINATES` order.
    road : RoadInput
    saddle_acceleration, handlebar_acceleration : ndarray, shape (N,)
        Vertical acceleration (m/s^2) of the frame at the saddle and bar.
    saddle_horizontal, handlebar_horizontal : ndarray, shape (N,)
        Fore-aft acceleration (m/s^2) from pitch at the saddle and bar heights.
    rider_acceleration : ndarray, shape (N,)
        m/s^2.
    rear_travel : ndarray, shape (N,)
        Rear wheel travel from top-out (mm); sag travel plus compression.
    nonlinear : bool
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    road: RoadInput
    saddle_acceleration: np.ndarray
    handlebar_acceleration: np.ndarray
    saddle_horizontal: np.ndarray
    handlebar_horizontal: np.ndarray
    rider_acceleration: np.ndarray
    rear_travel: np.ndarray
    nonlinear: bool

    @property
    def fs(self) -> float:
        """Sample rate (Hz)."""
        return 1.0 / (self.t[1] - self.t[0])


def ride_outputs(model: RideModel, t, q, qd, qdd, road, rear_travel, nonlinear) -> TimeResponse:
    """The :class:`TimeResponse` of states ``q, qd, qdd`` (each (n, 5)) at times ``t`` (n,).

    The saddle's and the handlebar's accelerations follow from the frame's heave and pitch.
    """
    g = model.geometry
    s_row, h_row = model.point_rows(g.saddle_x), model.point_rows(g.handlebar_x)
    hs = -(g.saddle_y - g.frame_cg_y) / 1000.0
    hh = -(g.handlebar_y - g.frame_cg_y) / 1000.0
    return TimeResponse(t, q, qd, qdd, road, qdd @ s_row, qdd @ h_row, hs * qdd[:, 2], hh * qdd[:, 2],
                        qdd[:, 0].copy(), rear_travel, nonlinear)


def rear_travel_row(model) -> np.ndarray:
    """(5,) row ``b`` with ``q @ b`` the rear suspension's compression (m) of the model's states ``q``."""
    b = np.zeros(5)
    b[1], b[2], b[4] = 1.0, model.geometry.arms()["a_r"], -1.0
    return b
