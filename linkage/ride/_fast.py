"""Compiled ride loops (numba, the ``fast`` extra), used when ``LINKAGE_KERNEL=numba``.

Each reproduces the plain-Python loop it replaces operation for operation.
"""

from __future__ import annotations

import numpy as np

from .._jit import numba

__all__ = ["sosfilt"]


@numba.njit(cache=True, error_model="numpy")
def _sosfilt(sos, x, out):
    for r in range(x.shape[0]):
        for n in range(x.shape[1]):
            out[r, n] = x[r, n]
        for s in range(sos.shape[0]):
            b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
            z0 = 0.0
            z1 = 0.0
            for n in range(x.shape[1]):
                xv = out[r, n]
                y = b0 * xv + z0
                z0 = b1 * xv - a1 * y + z1
                z1 = b2 * xv - a2 * y
                out[r, n] = y


def sosfilt(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x`` (R, N) through second-order sections ``sos`` (n, 6), from rest."""
    out = np.empty_like(x)
    _sosfilt(np.ascontiguousarray(sos, dtype=float), x, out)
    return out


@numba.njit(cache=True, error_model="numpy")
def _residual(y0, y1, y2, y3, y4, y5, u0, u1, u2, u3, c, travel, force, damping, liftoff):
    w0, F0, w_end, k_stop, kw, cw, ktf, ctf, ktr, ctr, F0f, F0r = (c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7],
                                                                   c[8], c[9], c[10], c[11])
    s, sd = y0, y1
    w = w0 - 1000.0 * s
    n = travel.shape[0]
    if w <= travel[0]:
        fw, cwn = force[0], damping[0]
    elif w >= travel[n - 1]:
        fw, cwn = force[n - 1], damping[n - 1]
    else:
        i = np.searchsorted(travel, w, side="right") - 1
        f = (w - travel[i]) / (travel[i + 1] - travel[i])
        fw = force[i] + (force[i + 1] - force[i]) * f
        cwn = damping[i] + (damping[i + 1] - damping[i]) * f
    P = fw - F0 - cwn * sd
    if w < 0.0:
        P += k_stop * w
    elif w > w_end:
        P += k_stop * (w - w_end)
    r0 = P + kw * s + cw * sd
    r1 = 0.0
    r2 = 0.0
    if liftoff:
        pf = -ktf * (y2 - u0) - ctf * (y4 - u2)
        pr = -ktr * (y3 - u1) - ctr * (y5 - u3)
        if pf < -F0f:
            r1 = -F0f - pf
        if pr < -F0r:
            r2 = -F0r - pr
    return r0, r1, r2


@numba.njit(cache=True, error_model="numpy")
def _discrete(PhiG, drive, Pm, Q, G1r, U, x0, r, tol, c, travel, force, damping, liftoff, X):
    nt = X.shape[0]
    z = np.empty(13)
    z[:10] = x0
    X[0] = x0
    base = np.empty(10)
    ra = np.empty(3)
    r_prev = r.copy()
    r = r.copy()
    for k in range(nt - 1):
        z[10:] = r
        for i in range(10):
            acc = 0.0
            for j in range(13):
                acc += PhiG[i, j] * z[j]
            base[i] = acc + drive[k, i]
        b = np.zeros(6)
        for i in range(6):
            acc = 0.0
            for j in range(10):
                acc += Pm[i, j] * base[j]
            b[i] = acc
        u0, u1, u2, u3 = U[k + 1, 0], U[k + 1, 1], U[k + 1, 2], U[k + 1, 3]
        a0 = 2.0 * r[0] - r_prev[0]
        a1 = 2.0 * r[1] - r_prev[1]
        a2 = 2.0 * r[2] - r_prev[2]
        for _ in range(50):
            y = np.empty(6)
            for i in range(6):
                y[i] = b[i] + Q[i, 0] * a0 + Q[i, 1] * a1 + Q[i, 2] * a2
            c0, c1, c2 = _residual(y[0], y[1], y[2], y[3], y[4], y[5], u0, u1, u2, u3, c, travel, force, damping,
                                   liftoff)
            err = abs(c0 - a0) + abs(c1 - a1) + abs(c2 - a2)
            a0, a1, a2 = c0, c1, c2
            if err <= tol:
                break
        r_prev[:] = r
        ra[0], ra[1], ra[2] = a0, a1, a2
        r[:] = ra
        for i in range(10):
            acc = 0.0
            for j in range(3):
                acc += G1r[i, j] * ra[j]
            X[k + 1, i] = base[i] + acc
            z[i] = X[k + 1, i]


def discrete(PhiG, drive, Pm, Q, G1r, U, x0, r0, tol, consts, travel, force, damping, liftoff) -> np.ndarray:
    """The nonlinear ride's discrete stepping (see ``linkage.ride.nonlinear``), compiled; states (N, 10)."""
    X = np.empty((U.shape[0], 10))
    f = np.ascontiguousarray
    _discrete(f(PhiG), f(drive), f(Pm), f(Q), f(G1r), f(U), f(x0, dtype=float), np.asarray(r0, dtype=float),
              float(tol), np.asarray(consts, dtype=float), f(travel, dtype=float), f(force, dtype=float),
              f(damping, dtype=float), bool(liftoff), X)
    return X
