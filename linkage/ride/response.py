"""Time and frequency responses of the ride model, and ISO 2631 comfort of a ride.

Linear: ``x' = A x + B [u, u']`` about sag, integrated exactly for
piecewise-linear inputs by :func:`scipy.signal.lsim`.

Nonlinear (``suspension=RearSuspension(...)``): the rear suspension force
follows the linkage, ``F_wheel(w) = F_shock(s(w)) / LR(s(w))`` and
``c_wheel(w) = c_shock / LR(s(w))^2`` through the travel ``w``, with stiff
end stops at top-out and bottom-out, and optionally tyres that can leave the
ground; integrated with :func:`scipy.integrate.solve_ivp`.  The other springs
stay linear.  Both start from the static equilibrium at sag; gravity is in
that equilibrium: the nonlinear spring is entered at the travel where it
carries the given static force and only its change acts, so ``q = 0`` is an
equilibrium of both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from .iso2631 import ComfortResult, evaluate, vibration_total_value, comfort_reaction
from .model import RideModel
from .roads import RoadInput

__all__ = ["RearSuspension", "TimeResponse", "FrequencyResponse", "CriticalSpeeds", "PointComfort",
           "RideComfort", "simulate", "frequency_response", "critical_speeds", "ride_comfort"]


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


def _outputs(model: RideModel, t, q, qd, qdd, road, rear_travel, nonlinear):
    g = model.geometry
    s_row, h_row = model.point_rows(g.saddle_x), model.point_rows(g.handlebar_x)
    hs = -(g.saddle_y - g.frame_cg_y) / 1000.0
    hh = -(g.handlebar_y - g.frame_cg_y) / 1000.0
    return TimeResponse(t, q, qd, qdd, road, qdd @ s_row, qdd @ h_row, hs * qdd[:, 2], hh * qdd[:, 2],
                        qdd[:, 0].copy(), rear_travel, nonlinear)


def _rear_row(model):
    b = np.zeros(5)
    b[1], b[2], b[4] = 1.0, model.geometry.arms()["a_r"], -1.0
    return b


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
    from scipy import signal

    A, B = model.state_space()
    U = road.values()
    t = road.t
    x0 = np.zeros(10)
    x0[:5] = np.linalg.solve(model.K, model.Ku @ U[0, :2])
    if initial not in ("auto", "steady", "static"):
        raise UsageError(f"initial must be auto, steady or static, not {initial!r}")
    if initial == "steady" or (initial == "auto" and suspension is None and road.harmonic is not None):
        x0 = _steady_state_x0(model, road)
    b = _rear_row(model)
    if suspension is None:
        sys = signal.StateSpace(A, B, np.eye(10), np.zeros((10, 4)))
        _, _, x = signal.lsim(sys, U, t, X0=x0)
        q, qd = x[:, :5], x[:, 5:]
        qdd = x @ A[5:].T + U @ B[5:].T
        travel = sag_travel - 1000.0 * (q @ b)
        return _outputs(model, t, q, qd, qdd, road, travel, False)
    return _simulate_nonlinear(model, road, suspension, x0, static or model.static_forces(), tyre_liftoff,
                               rtol, atol, method)


def _steady_state_x0(model: RideModel, road: RoadInput) -> np.ndarray:
    """State at t = 0 of the periodic response to a sine road."""
    if road.harmonic is None:
        raise UsageError("initial='steady' needs a sine road")
    w, uc = road.harmonic
    Z = model.K - w**2 * model.M + 1j * w * model.C
    qc = np.linalg.solve(Z, (model.Ku + 1j * w * model.Cu) @ uc)
    return np.concatenate([qc.real, (1j * w * qc).real])


def _foh_matrices(A: np.ndarray, B: np.ndarray, h: float):
    """Exact discretisation for inputs linear between samples (first-order hold).

    ``x[k+1] = Phi x[k] + G0 w[k] + G1 w[k+1]``.
    """
    from scipy.linalg import expm

    n, m = B.shape
    blk = np.zeros((n + 2 * m, n + 2 * m))
    blk[:n, :n] = A * h
    blk[:n, n:n + m] = B * h
    blk[n:n + m, n + m:] = np.eye(m)
    E = expm(blk)
    Phi, Ga, Gb = E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
    return Phi, Ga - Gb, Gb


def _piecewise_pair(x, y, z):
    """Scalar linear interpolation of two tables on one sorted grid (clamped): ``v -> (y(v), z(v))``."""
    import bisect

    x, y, z = ([float(v) for v in a] for a in (x, y, z))
    right = bisect.bisect_right
    x0, x1 = x[0], x[-1]

    def at(v: float):
        if v <= x0:
            return y[0], z[0]
        if v >= x1:
            return y[-1], z[-1]
        i = right(x, v) - 1
        f = (v - x[i]) / (x[i + 1] - x[i])
        return y[i] + (y[i + 1] - y[i]) * f, z[i] + (z[i + 1] - z[i]) * f

    return at


def _residual_array(X, U, ar, w0, F0, F0f, F0r, w_end, k_stop, susp, kw, cw, ktf, ctf, ktr, ctr, liftoff):
    """The residual forces of :func:`_simulate_nonlinear` for many states at once, shape (N, 3)."""
    s = X[:, 1] + ar * X[:, 2] - X[:, 4]
    sd = X[:, 6] + ar * X[:, 7] - X[:, 9]
    w = w0 - 1000.0 * s
    P = np.interp(w, susp.travel, susp.force) - F0 - np.interp(w, susp.travel, susp.damping) * sd
    P = P + np.where(w < 0, k_stop * w, 0.0) + np.where(w > w_end, k_stop * (w - w_end), 0.0)
    R = np.zeros((X.shape[0], 3))
    R[:, 0] = P + kw * s + cw * sd
    if liftoff:
        pf = -ktf * (X[:, 3] - U[:, 0]) - ctf * (X[:, 8] - U[:, 2])
        pr = -ktr * (X[:, 4] - U[:, 1]) - ctr * (X[:, 9] - U[:, 3])
        R[:, 1] = np.maximum(-F0f - pf, 0.0)
        R[:, 2] = np.maximum(-F0r - pr, 0.0)
    return R


def _simulate_nonlinear(model, road, susp, x0, static, liftoff, rtol, atol, method="discrete"):
    """Nonlinear ride: the linear model plus residual forces (leverage curve, stops, tyre lift-off).

    ``x' = A x + B v + G r(x)``: ``A, B`` the linear model, ``r`` the three
    generalised-force residuals (rear suspension's actual force minus the
    linear one; each tyre's lift-off correction) along ``G``.  ``discrete``:
    exact first-order-hold discretisation of the linear part at the output
    step, with the residual's end-of-step value found by fixed-point
    iteration (trapezoidal in the residual, converged to ``rtol`` times the
    largest static force); ``ivp``:
    :func:`scipy.integrate.solve_ivp` (LSODA) on the same equations, the
    slow reference.
    """
    p = model.parameters
    A, B = model.state_space()
    b = _rear_row(model)
    ar = b[2]
    kw, cw = model.rear_wheel_rate, model.rear_wheel_damping
    ktf, ctf, ktr, ctr = p.front_tyre_stiffness, p.front_tyre_damping, p.rear_tyre_stiffness, p.rear_tyre_damping
    Minv = np.linalg.inv(model.M)
    G = np.vstack([np.zeros((5, 3)), Minv @ np.column_stack([b, np.eye(5)[3], np.eye(5)[4]])])
    F0 = static["rear_suspension"]
    w0 = susp.travel_at_force(F0)
    F0f, F0r = static["front_tyre"], static["rear_tyre"]
    w_end, k_stop = float(susp.travel[-1]), susp.stop_rate / 1000.0
    curve_at = _piecewise_pair(susp.travel, susp.force, susp.damping)
    U = road.values()
    t = road.t

    def residual_y(y, u):
        # rear suspension: actual minus linear generalised force, from the six
        # state combinations y = (s, s', front and rear unsprung heave and rates)
        s, sd = y[0], y[1]
        w = w0 - 1000.0 * s
        fw, cwn = curve_at(w)
        P = fw - F0 - cwn * sd
        if w < 0.0:
            P += k_stop * w
        elif w > w_end:
            P += k_stop * (w - w_end)
        r0 = P + kw * s + cw * sd
        r1 = r2 = 0.0
        if liftoff:
            pf = -ktf * (y[2] - u[0]) - ctf * (y[4] - u[2])
            pr = -ktr * (y[3] - u[1]) - ctr * (y[5] - u[3])
            if pf < -F0f:
                r1 = -F0f - pf
            if pr < -F0r:
                r2 = -F0r - pr
        return r0, r1, r2

    def residual(x, u):
        return residual_y((x[1] + ar * x[2] - x[4], x[6] + ar * x[7] - x[9], x[3], x[4], x[8], x[9]), u)

    if method == "ivp":
        from scipy.integrate import solve_ivp

        fs, n = road.fs, U.shape[0]

        def rhs(tt, y):
            i = min(int(tt * fs), n - 2)
            fr_ = tt * fs - i
            u = U[i] * (1.0 - fr_) + U[i + 1] * fr_
            return A @ y + B @ u + G @ np.array(residual(y.tolist(), u.tolist()))

        sol = solve_ivp(rhs, (t[0], t[-1]), x0, t_eval=t, method="LSODA", rtol=rtol, atol=atol,
                        max_step=4.0 / fs)
        if not sol.success:  # pragma: no cover
            raise UsageError(f"nonlinear ride simulation failed: {sol.message}")
        X = sol.y.T
    elif method == "discrete":
        h = float(t[1] - t[0])
        Phi, G0, G1 = _foh_matrices(A, np.hstack([B, G]), h)
        drive = U[:-1] @ G0[:, :4].T + U[1:] @ G1[:, :4].T  # road part, (N-1, 10)
        PhiG = np.hstack([Phi, G0[:, 4:]])  # acts on [x, r]
        G1r = G1[:, 4:]
        # the residual needs six combinations of the state only: y = Pm x
        Pm = np.zeros((6, 10))
        Pm[0, [1, 2, 4]] = 1.0, ar, -1.0
        Pm[1, [6, 7, 9]] = 1.0, ar, -1.0
        Pm[2, 3] = Pm[3, 4] = Pm[4, 8] = Pm[5, 9] = 1.0
        Q = (Pm @ G1r).tolist()
        Q0, Q1, Q2, Q3, Q4, Q5 = Q

        Ul = U.tolist()
        X = np.empty((t.size, 10))
        X[0] = x0
        z = np.empty(13)
        z[:10] = x0
        r = list(residual(x0.tolist(), Ul[0]))
        r_prev = r
        tol = rtol * max(abs(F0), abs(F0f), abs(F0r), 1.0)  # N
        for k in range(t.size - 1):
            z[10:] = r
            base = PhiG @ z
            base += drive[k]
            b0, b1, b2, b3, b4, b5 = (Pm @ base).tolist()
            uk = Ul[k + 1]
            # predictor: linear extrapolation of the residual; then fixed-point iteration
            a0, a1, a2 = 2.0 * r[0] - r_prev[0], 2.0 * r[1] - r_prev[1], 2.0 * r[2] - r_prev[2]
            for _ in range(50):
                y = (b0 + Q0[0] * a0 + Q0[1] * a1 + Q0[2] * a2, b1 + Q1[0] * a0 + Q1[1] * a1 + Q1[2] * a2,
                     b2 + Q2[0] * a0 + Q2[1] * a1 + Q2[2] * a2, b3 + Q3[0] * a0 + Q3[1] * a1 + Q3[2] * a2,
                     b4 + Q4[0] * a0 + Q4[1] * a1 + Q4[2] * a2, b5 + Q5[0] * a0 + Q5[1] * a1 + Q5[2] * a2)
                c0, c1, c2 = residual_y(y, uk)
                err = abs(c0 - a0) + abs(c1 - a1) + abs(c2 - a2)
                a0, a1, a2 = c0, c1, c2
                if err <= tol:
                    break
            r_prev, r = r, [a0, a1, a2]
            xn = base + G1r @ r
            X[k + 1] = xn
            z[:10] = xn
    else:
        raise UsageError(f"unknown simulation method {method!r} (use discrete or ivp)")
    q, qd = X[:, :5], X[:, 5:]
    R = _residual_array(X, U, ar, w0, F0, F0f, F0r, w_end, k_stop, susp, kw, cw, ktf, ctf, ktr, ctr, liftoff)
    qdd = X @ A[5:].T + U @ B[5:].T + R @ G[5:].T
    travel = w0 - 1000.0 * (q @ b)
    return _outputs(model, t, q, qd, qdd, road, travel, True)


@dataclass(frozen=True)
class FrequencyResponse:
    """Steady-state response to a unit road height under the front wheel.

    Attributes
    ----------
    frequency : ndarray, shape (F,)
        Hz.
    q : ndarray, shape (F, 5), complex
        Coordinate amplitudes per m of road amplitude (rad/m for pitch).
    saddle, handlebar, rider : ndarray, shape (F,), complex
        Vertical displacement per m of road: their magnitudes are the
        displacement (= acceleration) transmissibilities.
    saddle_acceleration, handlebar_acceleration : ndarray, shape (F,), complex
        m/s^2 per m of road amplitude (``-w^2 x``).
    speed : float or None
        m/s; with it the rear wheel sees the front's input delayed by
        ``wheelbase / speed``.
    inputs : str
        "both", "front" or "rear".
    """

    frequency: np.ndarray
    q: np.ndarray
    saddle: np.ndarray
    handlebar: np.ndarray
    rider: np.ndarray
    saddle_acceleration: np.ndarray
    handlebar_acceleration: np.ndarray
    speed: float | None
    inputs: str

    @property
    def saddle_transmissibility(self) -> np.ndarray:
        """``|saddle|``: the saddle's displacement (= acceleration) transmissibility."""
        return np.abs(self.saddle)

    @property
    def handlebar_transmissibility(self) -> np.ndarray:
        """``|handlebar|``: the handlebar's displacement (= acceleration) transmissibility."""
        return np.abs(self.handlebar)


def frequency_response(model: RideModel, frequency, *, speed: float | None = None,
                       inputs: str = "both") -> FrequencyResponse:
    """Road-to-body frequency response (see :class:`FrequencyResponse`).

    ``inputs="both"`` needs ``speed`` (m/s) for the wheelbase delay.
    """
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if inputs not in ("both", "front", "rear"):
        raise UsageError(f"inputs must be both, front or rear, not {inputs!r}")
    if inputs == "both":
        if speed is None or not speed > 0:
            raise UsageError(f"speed must be positive for the wheelbase delay, not {speed!r} m/s")
        tau = model.geometry.wheelbase / 1000.0 / speed
    w = 2 * np.pi * f
    if inputs == "both":
        u = np.stack([np.ones_like(w), np.exp(-1j * w * tau)], axis=1).astype(complex)
    elif inputs == "front":
        u = np.tile([1.0 + 0j, 0j], (w.size, 1))
    else:
        u = np.tile([0j, 1.0 + 0j], (w.size, 1))
    Z = model.K[None] - w[:, None, None] ** 2 * model.M[None] + 1j * w[:, None, None] * model.C[None]
    F = np.einsum("ij,fj->fi", model.Ku, u) + 1j * w[:, None] * np.einsum("ij,fj->fi", model.Cu, u)
    q = np.linalg.solve(Z, F[..., None])[..., 0]
    g = model.geometry
    sad = q @ model.point_rows(g.saddle_x)
    bar = q @ model.point_rows(g.handlebar_x)
    return FrequencyResponse(f, q, sad, bar, q[:, 0], -(w**2) * sad, -(w**2) * bar, speed, inputs)


@dataclass(frozen=True)
class CriticalSpeeds:
    """Speeds at which a sine road's excitation ``v / wavelength`` meets a natural frequency.

    Attributes
    ----------
    wavelength : float
        mm.
    frequencies : ndarray, shape (5,)
        Natural frequencies (Hz).
    speeds : ndarray, shape (5,)
        m/s, ``f_n * wavelength``.
    modes : tuple of str
        Dominant coordinate of each mode.
    """

    wavelength: float
    frequencies: np.ndarray
    speeds: np.ndarray
    modes: tuple[str, ...]

    @property
    def speeds_kmh(self) -> np.ndarray:
        """The critical speeds in km/h."""
        return self.speeds * 3.6


def critical_speeds(model: RideModel, wavelength: float) -> CriticalSpeeds:
    """Critical speeds for a sine road of ``wavelength`` mm (see :class:`CriticalSpeeds`).

    Tesfaye & Berhanu's figure (0.127 m/s for 8 Hz and L = 0.1 m; see
    :mod:`linkage.ride.model` for the reference) divides by
    ``2 pi`` twice: ``v = f L = 8 * 0.1 = 0.8 m/s`` (2.88 km/h).
    """
    if not wavelength > 0:
        raise UsageError(f"wavelength must be positive, not {wavelength:g} mm")
    m = model.modes()
    return CriticalSpeeds(float(wavelength), m.frequencies, m.frequencies * wavelength / 1000.0, m.dominant)


@dataclass(frozen=True)
class PointComfort:
    """ISO 2631-1 values at one contact point.

    Attributes
    ----------
    vertical : ComfortResult
        Wk on the vertical acceleration.
    horizontal : ComfortResult
        Wd on the fore-aft acceleration (from pitch).
    total : float
        ``sqrt(awz^2 + awx^2)`` (k = 1), m/s^2.
    comfort : str
        Wording for ``total``.
    """

    vertical: ComfortResult
    horizontal: ComfortResult
    total: float
    comfort: str

    def as_dict(self) -> dict:
        """The results by name (nested ``vertical`` and ``horizontal``)."""
        return {"vertical": self.vertical.as_dict(), "horizontal": self.horizontal.as_dict(),
                "total": self.total, "comfort": self.comfort}


@dataclass(frozen=True)
class RideComfort:
    """Comfort at the saddle and the handlebar for one time response."""

    saddle: PointComfort
    handlebar: PointComfort
    discard: float

    def as_dict(self) -> dict:
        """The results by name (nested ``saddle`` and ``handlebar``)."""
        return {"saddle": self.saddle.as_dict(), "handlebar": self.handlebar.as_dict(), "discard": self.discard}


def ride_comfort(response: TimeResponse, *, discard: float | None = None) -> RideComfort:
    """ISO 2631-1 weighted values of a ride at the saddle and bar.

    ``discard`` (s) skips the start: default 0 for a single bump, else
    ``min(1, duration / 5)`` (start-up transients of model and filter).
    """
    fs = response.fs
    if discard is None:
        discard = 0.0 if response.road.kind == "bump" else min(1.0, 0.2 * (response.t[-1] - response.t[0]))

    def point(vert, hor):
        v = evaluate(vert, fs, weighting="Wk", discard=discard)
        h = evaluate(hor, fs, weighting="Wd", discard=discard)
        tot = vibration_total_value(v.av, h.av)
        return PointComfort(v, h, tot, comfort_reaction(tot))

    return RideComfort(point(response.saddle_acceleration, response.saddle_horizontal),
                       point(response.handlebar_acceleration, response.handlebar_horizontal), float(discard))
