"""The nonlinear ride: the rear suspension force along the linkage, end stops and tyre lift-off.

The rear suspension force follows the linkage, ``F_wheel(w) = F_shock(s(w)) /
LR(s(w))`` and ``c_wheel(w) = c_shock / LR(s(w))^2`` through the travel ``w``
(a :class:`~linkage.ride.response.RearSuspension`), with stiff end stops at
top-out and bottom-out, and optionally tyres that can leave the ground.  The
linear model plus these residual forces is stepped by exact first-order-hold
discretisation (or integrated with :func:`scipy.integrate.solve_ivp`, the
reference).  Called by :func:`linkage.ride.response.simulate` with a
``suspension``.
"""

from __future__ import annotations

import bisect

import numpy as np

from ..errors import UsageError
from ..kinematics.kernel import backend
from ._linalg import expm
from .time_response import rear_travel_row, ride_outputs


def _foh_matrices(A: np.ndarray, B: np.ndarray, h: float):
    """Exact discretisation for inputs linear between samples (first-order hold).

    ``x[k+1] = Phi x[k] + G0 w[k] + G1 w[k+1]``.
    """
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
    """The residual forces of :func:`simulate_nonlinear` for many states at once, shape (N, 3)."""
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


def simulate_nonlinear(model, road, susp, x0, static, liftoff, rtol, atol, method="discrete"):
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
    b = rear_travel_row(model)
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
        if backend() == "numba":
            from ._fast import discrete

            r0 = residual(x0.tolist(), U[0].tolist())
            consts = (w0, F0, w_end, k_stop, kw, cw, ktf, ctf, ktr, ctr, F0f, F0r)
            X = discrete(PhiG, drive, Pm, Pm @ G1r, G1r, U, x0, r0, rtol * max(abs(F0), abs(F0f), abs(F0r), 1.0),
                         consts, susp.travel, susp.force, susp.damping, liftoff)
            return _nonlinear_outputs(model, road, susp, X, U, A, B, G, b, ar, w0, F0, F0f, F0r, w_end, k_stop,
                                      kw, cw, ktf, ctf, ktr, ctr, liftoff)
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
    return _nonlinear_outputs(model, road, susp, X, U, A, B, G, b, ar, w0, F0, F0f, F0r, w_end, k_stop,
                              kw, cw, ktf, ctf, ktr, ctr, liftoff)


def _nonlinear_outputs(model, road, susp, X, U, A, B, G, b, ar, w0, F0, F0f, F0r, w_end, k_stop,
                       kw, cw, ktf, ctf, ktr, ctr, liftoff):
    t = road.t
    q, qd = X[:, :5], X[:, 5:]
    R = _residual_array(X, U, ar, w0, F0, F0f, F0r, w_end, k_stop, susp, kw, cw, ktf, ctf, ktr, ctr, liftoff)
    qdd = X @ A[5:].T + U @ B[5:].T + R @ G[5:].T
    travel = w0 - 1000.0 * (q @ b)
    return ride_outputs(model, t, q, qd, qdd, road, travel, True)

