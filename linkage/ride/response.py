"""Time response of the ride model to a road: linear, or nonlinear along the linkage.

Linear: ``x' = A x + B [u, u']`` about sag, integrated exactly for
piecewise-linear inputs by :func:`scipy.signal.lsim`.

Nonlinear (``suspension=RearSuspension(...)``): the rear suspension force
follows the linkage, ``F_wheel(w) = F_shock(s(w)) / LR(s(w))`` and
``c_wheel(w) = c_shock / LR(s(w))^2`` through the travel ``w``, with stiff
end stops at top-out and bottom-out, and optionally tyres that can leave the
ground; stepped by :mod:`linkage.ride.nonlinear`.  The other springs
stay linear.  Both start from the static equilibrium at sag; gravity is in
that equilibrium: the nonlinear spring is entered at the travel where it
carries the given static force and only its change acts, so ``q = 0`` is an
equilibrium of both.

The frequency response and critical speeds are :mod:`linkage.ride.frequency`;
the ISO 2631 comfort of a ride is :mod:`linkage.ride.comfort`.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from ..errors import UsageError
from ..options import InitialState
from .model import RideModel
from .roads import RoadInput
from .nonlinear import simulate_nonlinear
from .time_response import RearSuspension, TimeResponse, rear_travel_row, ride_outputs

__all__ = ["RearSuspension", "TimeResponse", "simulate"]


def simulate(model: RideModel, road: RoadInput, *, suspension: RearSuspension | None = None,
             sag_travel: float = 0.0, static: dict | None = None, tyre_liftoff: bool = True,
             initial: str = "auto", method: str = "discrete",
             rtol: float = 1e-6, atol: float = 1e-9) -> TimeResponse:
    """Time response to a road input.

    Parameters
    ----------
    model : RideModel
    road : RoadInput
        Sampled wheel inputs; the output has the same time grid.
    suspension : RearSuspension, optional, keyword-only
        Given: the nonlinear simulation along the leverage curve; else linear.
    sag_travel : float
        Rear wheel travel at sag (mm), for ``rear_travel`` of a linear run.
    static : dict, optional
        Nonlinear only: static forces (N) ``rear_suspension``, ``front_tyre``,
        ``rear_tyre`` (default :meth:`RideModel.static_forces`); the spring is
        entered at the travel that carries ``rear_suspension``.
    tyre_liftoff : bool
        Nonlinear only: a tyre pushes but never pulls.
    initial : {"auto", "steady", "static"}
        ``steady``: the periodic steady state (sine roads, linear model
        only); ``static``: equilibrium under the road heights at ``t = 0``;
        ``auto``: steady for a linear run on a sine road, else static.
    method : {"discrete", "ivp"}
        Nonlinear only: exact-discretisation stepping at the output rate
        (fast, default) or :func:`scipy.integrate.solve_ivp` LSODA (reference).
    rtol, atol : float
        Nonlinear tolerances (residual-force iteration; integrator).
    """
    A, B = model.state_space()
    U = road.values()
    t = road.t
    x0 = np.zeros(10)
    x0[:5] = np.linalg.solve(model.K, model.Ku @ U[0, :2])
    InitialState.parse(initial, what="initial state")
    if initial == "steady" or (initial == "auto" and suspension is None and road.harmonic is not None):
        x0 = _steady_state_x0(model, road)
    b = rear_travel_row(model)
    if suspension is None:
        from scipy import signal

        sys = signal.StateSpace(A, B, np.eye(10), np.zeros((10, 4)))
        _, _, x = signal.lsim(sys, U, t, X0=x0)
        q, qd = x[:, :5], x[:, 5:]
        qdd = x @ A[5:].T + U @ B[5:].T
        travel = sag_travel - 1000.0 * (q @ b)
        return ride_outputs(model, t, q, qd, qdd, road, travel, False)
    return simulate_nonlinear(model, road, suspension, x0, static or model.static_forces(), tyre_liftoff,
                               rtol, atol, method)


def _steady_state_x0(model: RideModel, road: RoadInput) -> np.ndarray:
    """State at t = 0 of the periodic response to a sine road."""
    if road.harmonic is None:
        raise UsageError("initial='steady' needs a sine road")
    w, uc = road.harmonic
    Z = model.K - w**2 * model.M + 1j * w * model.C
    qc = np.linalg.solve(Z, (model.Ku + 1j * w * model.Cu) @ uc)
    return np.concatenate([qc.real, (1j * w * qc).real])


#: Names that moved, still served from here: to :mod:`linkage.ride.frequency` and :mod:`linkage.ride.comfort`.
_MOVED = {"FrequencyResponse": "frequency", "CriticalSpeeds": "frequency", "frequency_response": "frequency",
          "critical_speeds": "frequency", "PointComfort": "comfort", "RideComfort": "comfort",
          "ride_comfort": "comfort"}


def __getattr__(name: str) -> Any:
    if name in _MOVED:
        return getattr(importlib.import_module(f".{_MOVED[name]}", __package__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
