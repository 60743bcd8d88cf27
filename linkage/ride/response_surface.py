"""Second-order response surfaces (the method of Bu et al. 2010) and their constrained optima.

A response surface over ``d`` = 2 or 3 design variables is::

    y = b0 + sum_i b_i x_i + sum_{i<=j} b_ij x_i x_j

fitted by least squares to evaluations at design points (a face-centred
central composite design by default, or a full grid).  Variables are scaled
to [-1, 1] over their bounds for the fit, which keeps it well conditioned;
coefficients are reported in the original units.  The optimum within the
bounds comes from :func:`scipy.optimize.minimize` (L-BFGS-B, started from the
best design point and from the stationary point if it lies inside), and is
compared with minimising the metric itself directly.

The source is BU Yan, HUANG Tian, XIANG Zhongxia, WU Xiaofan, CHEN Chun,
"Optimal Design of Mountain Bicycle Based on Biomechanics", Transactions of
Tianjin University 16 (2010) 45-49, doi:10.1007/s12209-010-0009-2.  Its
eq. (5) for ``a_v`` (mm/s^2) in the rider mass
``m`` (kg), side link ``l_AB`` and connecting rod ``l_BC`` (mm), and eq. (6),
eq. (5) at m = 75 kg, are :func:`bu2010_equation_5` and :func:`bu2010_equation_6`.
Eq. (6)'s constant and ``l_AB`` term follow from eq. (5) to 4 digits
(22929.72 vs 22929.7359; -56.2068 vs -56.2089).  Its optimum within
90 <= l_AB <= 130 mm, 310 <= l_BC <= 380 mm is interior, at about
l_AB = 117.4 mm, l_BC = 350.3 mm (the paper: 117 and 350 mm, 4218.67 mm/s^2).
That is 4.2 m/s^2, far above ISO 2631-1's "extremely uncomfortable" 2 m/s^2;
the paper itself says its values are only relative.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError

__all__ = ["ResponseSurface", "Optimum", "SurfaceStudy", "fit_response_surface", "design_points",
           "minimise_surface", "minimise_direct", "study", "bu2010_equation_5", "bu2010_equation_6",
           "BU2010_BOUNDS"]

#: Bounds (mm) of l_AB and l_BC in Bu et al. (2010).
BU2010_BOUNDS = ((90.0, 130.0), (310.0, 380.0))


def bu2010_equation_5(m, l_ab, l_bc):
    """Bu et al. (2010) eq. (5): ``a_v`` (mm/s^2) for rider mass ``m`` (kg), ``l_AB``, ``l_BC`` (mm)."""
    m, a, b = (np.asarray(v, dtype=float) for v in (m, l_ab, l_bc))
    return (23563.9417 - 11.3783 * m - 32.9793 * a - 94.4416 * b - 0.3097 * m * a + 0.08626 * m * b
            + 0.06432 * a * b + 0.03896 * m**2 + 0.1434 * a**2 + 0.1148 * b**2)


def bu2010_equation_6(l_ab, l_bc):
    """Bu et al. (2010) eq. (6) (eq. (5) at m = 75 kg as printed): ``a_v`` (mm/s^2)."""
    a, b = np.asarray(l_ab, dtype=float), np.asarray(l_bc, dtype=float)
    return 22929.7359 - 56.2089 * a - 87.9722 * b + 0.06432 * a * b + 0.1434 * a**2 + 0.1148 * b**2


def _check_bounds(bounds) -> np.ndarray:
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or not 2 <= b.shape[0] <= 3:
        raise UsageError("bounds must be 2 or 3 (lower, upper) pairs")
    if np.any(~np.isfinite(b)) or np.any(b[:, 1] <= b[:, 0]):
        raise UsageError(f"each bound needs lower < upper, got {b.tolist()}")
    return b


def _terms(d: int) -> list[tuple[int, ...]]:
    out: list[tuple[int, ...]] = [()] + [(i,) for i in range(d)]
    out += [(i, j) for i in range(d) for j in range(i, d)]
    return out


def _features(Z: np.ndarray, terms) -> np.ndarray:
    cols = [np.ones(Z.shape[0]) if not t else np.prod(Z[:, list(t)], axis=1) for t in terms]
    return np.column_stack(cols)


@dataclass(frozen=True)
class ResponseSurface:
    """A fitted quadratic.

    Attributes
    ----------
    names : tuple of str, length d
    bounds : ndarray, shape (d, 2)
    coefficients : ndarray, shape (P,)
        In original units, for :attr:`terms` (``()`` constant, ``(i,)``
        linear, ``(i, j)`` product), ``P = 1 + d + d (d + 1) / 2``.
    terms : tuple of tuple of int
    r_squared : float
        Of the fit.
    rms_error : float
        Root-mean-square residual at the design points.
    """

    names: tuple[str, ...]
    bounds: np.ndarray
    coefficients: np.ndarray
    terms: tuple[tuple[int, ...], ...]
    r_squared: float
    rms_error: float

    def __call__(self, x) -> np.ndarray:
        """Value at points ``x``, shape (d,) or (N, d)."""
        X = np.atleast_2d(np.asarray(x, dtype=float))
        y = _features(X, self.terms) @ self.coefficients
        return y[0] if np.ndim(x) == 1 else y

    def gradient_and_hessian(self):
        """``(g, H)`` with ``y = c + g.x + x.H.x / 2``; shapes (d,), (d, d)."""
        d = len(self.names)
        g = np.zeros(d)
        H = np.zeros((d, d))
        for t, c in zip(self.terms, self.coefficients):
            if len(t) == 1:
                g[t[0]] += c
            elif len(t) == 2:
                i, j = t
                if i == j:
                    H[i, i] += 2 * c
                else:
                    H[i, j] += c
                    H[j, i] += c
        return g, H

    def stationary_point(self) -> np.ndarray | None:
        """Where the gradient vanishes (``None`` if the Hessian is singular)."""
        g, H = self.gradient_and_hessian()
        try:
            return np.linalg.solve(H, -g)
        except np.linalg.LinAlgError:
            return None

    def describe(self) -> str:
        """The fitted polynomial as one line of text."""
        parts = []
        for t, c in zip(self.terms, self.coefficients):
            name = "*".join(self.names[i] for i in t) if t else ""
            parts.append(f"{c:+.6g}{(' ' + name) if name else ''}")
        return " ".join(parts)


def design_points(bounds, *, kind: str = "ccd", levels: int = 5) -> np.ndarray:
    """Design points, shape (N, d): ``"ccd"`` face-centred composite, ``"grid"`` full ``levels^d``."""
    b = _check_bounds(bounds)
    d = b.shape[0]
    if kind == "ccd":
        rows = [np.array(c, float) for c in itertools.product((-1.0, 1.0), repeat=d)]
        for i in range(d):
            for s in (-1.0, 1.0):
                z = np.zeros(d)
                z[i] = s
                rows.append(z)
        rows.append(np.zeros(d))
        Z = np.array(rows)
    elif kind == "grid":
        if levels < 3:
            raise UsageError(f"a grid needs at least 3 levels for a quadratic, not {levels}")
        ax = np.linspace(-1.0, 1.0, levels)
        Z = np.array(list(itertools.product(ax, repeat=d)))
    else:
        raise UsageError(f"unknown design {kind!r} (use ccd or grid)")
    return b[:, 0] + (Z + 1.0) / 2.0 * (b[:, 1] - b[:, 0])


def fit_response_surface(X, y, *, bounds=None, names=None) -> ResponseSurface:
    """Least-squares quadratic through evaluations ``y`` (N,) at points ``X`` (N, d)."""
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    if X.ndim != 2 or y.shape != (X.shape[0],):
        raise UsageError("X must be (N, d) and y (N,)")
    d = X.shape[1]
    b = _check_bounds(bounds if bounds is not None else np.column_stack([X.min(0), X.max(0)]))
    terms = _terms(d)
    if X.shape[0] < len(terms):
        raise UsageError(f"a quadratic in {d} variables needs at least {len(terms)} points, got {X.shape[0]}")
    names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(d))
    # fit in scaled variables z = (x - c) / h, then expand to original units
    c, hw = b.mean(axis=1), (b[:, 1] - b[:, 0]) / 2.0
    Z = (X - c) / hw
    F = _features(Z, terms)
    beta, *_ = np.linalg.lstsq(F, y, rcond=None)
    resid = y - F @ beta
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss if ss > 0 else 1.0
    # expand: z_i = (x_i - c_i)/h_i; collect monomials in x
    coef = dict.fromkeys(terms, 0.0)
    for t, bt in zip(terms, beta):
        if not t:
            coef[()] += bt
        elif len(t) == 1:
            i = t[0]
            coef[(i,)] += bt / hw[i]
            coef[()] -= bt * c[i] / hw[i]
        else:
            i, j = t
            k = bt / (hw[i] * hw[j])
            coef[(i, j)] += k
            coef[(i,)] -= k * c[j]
            coef[(j,)] -= k * c[i]
            coef[()] += k * c[i] * c[j]
    coefficients = np.array([coef[t] for t in terms])
    return ResponseSurface(names, b, coefficients, tuple(terms), float(r2), float(np.sqrt(np.mean(resid**2))))


@dataclass(frozen=True)
class Optimum:
    """A constrained minimum.

    Attributes
    ----------
    x : ndarray, shape (d,)
    value : float
    success : bool
    evaluations : int
        Function evaluations the optimiser used.
    method : str
    on_bound : tuple of bool
        Whether each variable ended on a bound.
    """

    x: np.ndarray
    value: float
    success: bool
    evaluations: int
    method: str
    on_bound: tuple[bool, ...]


def _minimise(f, b, starts, method_name):
    from scipy.optimize import minimize

    best = None
    nfev = 0
    for x0 in starts:
        res = minimize(lambda x: float(f(x)), np.clip(x0, b[:, 0], b[:, 1]), method="L-BFGS-B",
                       bounds=[tuple(r) for r in b])
        nfev += int(res.nfev)
        if best is None or res.fun < best.fun:
            best = res
    tol = 1e-6 * (b[:, 1] - b[:, 0])
    on = tuple(bool(min(abs(best.x[i] - b[i, 0]), abs(best.x[i] - b[i, 1])) < tol[i]) for i in range(b.shape[0]))
    return Optimum(np.asarray(best.x), float(best.fun), bool(best.success), nfev, method_name, on)


def minimise_surface(surface: ResponseSurface, bounds=None) -> Optimum:
    """Minimum of the surface within ``bounds`` (default: the fit's)."""
    b = _check_bounds(bounds if bounds is not None else surface.bounds)
    starts = [b.mean(axis=1)]
    xs = surface.stationary_point()
    if xs is not None and np.all(xs >= b[:, 0]) and np.all(xs <= b[:, 1]):
        starts.append(xs)
    starts += [np.array(c) for c in itertools.product(*b)]
    return _minimise(surface, b, starts, "response surface")


def minimise_direct(func, bounds, *, x0=None) -> Optimum:
    """Minimum of ``func(x)`` (x shape (d,)) within ``bounds``, by L-BFGS-B from ``x0`` (default centre)."""
    b = _check_bounds(bounds)
    starts = [b.mean(axis=1) if x0 is None else np.asarray(x0, dtype=float)]
    return _minimise(func, b, starts, "direct")


@dataclass(frozen=True)
class SurfaceStudy:
    """A response-surface optimisation next to a direct one.

    Attributes
    ----------
    points : ndarray, shape (N, d)
    values : ndarray, shape (N,)
    surface : ResponseSurface
    surface_optimum : Optimum
    direct_optimum : Optimum or None
    true_value_at_surface_optimum : float
        The metric itself at the surface's optimum.
    """

    points: np.ndarray
    values: np.ndarray
    surface: ResponseSurface
    surface_optimum: Optimum
    direct_optimum: Optimum | None
    true_value_at_surface_optimum: float


def study(func, bounds, *, names=None, design: str = "ccd", levels: int = 5, direct: bool = True) -> SurfaceStudy:
    """Evaluate ``func`` at a design, fit a surface, optimise it, and optionally optimise ``func`` directly."""
    X = design_points(bounds, kind=design, levels=levels)
    y = np.array([float(func(x)) for x in X])
    surf = fit_response_surface(X, y, bounds=bounds, names=names)
    opt = minimise_surface(surf)
    d = minimise_direct(func, bounds, x0=opt.x) if direct else None
    return SurfaceStudy(X, y, surf, opt, d, float(func(opt.x)))
