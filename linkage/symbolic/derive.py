"""The sympy derivations of the single pivot and the four-bar (sympy is imported when deriving).

Each derivation is a :class:`Model`: the loop-closure equations, their
closed-form solution in stages, the stage derivatives in the stroke, the
instant-centre and anti-squat constructions, and every kernel output fully
substituted (functions of ``s`` and the parameters only).  The notation is
given in :mod:`linkage.symbolic`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

from ..errors import UsageError
from .spec import DRIVE_PARAMETERS, KERNEL_OUTPUTS, PARAMETERS

__all__ = ["Model", "single_pivot", "four_bar", "model"]


@dataclass(frozen=True)
class Model:
    """A symbolic derivation of one layout.

    Attributes
    ----------
    name : str
        ``"single_pivot"`` or ``"four_bar"``.
    s : sympy.Symbol
        Shock stroke (mm).
    symbols : mapping of str to sympy.Symbol
        Every parameter symbol (kernel arguments after ``s``, then the
        drivetrain ones), by name.
    unknowns : tuple of sympy.Symbol
        Coordinates solved by the loop closure.
    equations : tuple of sympy.Eq
        Loop-closure equations (distance and rigid-body constraints) in the
        unknowns, the parameters and ``s``.
    solution : tuple of (sympy.Symbol, sympy.Expr)
        The closed-form solution, in stages: each symbol is defined from the
        parameters and the symbols before it.
    derivatives : tuple of (sympy.Symbol, sympy.Expr)
        ``d(stage)/ds`` of each stage by the chain rule, in stage symbols.
    construction : tuple of (sympy.Symbol, sympy.Expr)
        Instant centre and anti-squat construction, in stages.
    expressions : mapping of str to sympy.Expr
        Every kernel output fully substituted: functions of ``s`` and the
        parameters only.  ``leverage_ratio`` is ``d y_P/ds`` by the chain
        rule through the stages (``derivatives``, substituted).
    leverage_ratio_direct : sympy.Expr
        ``diff(y_P, s)`` of the fully substituted ``y_P`` (the same function,
        a longer expression).
    """

    name: str
    s: Any
    symbols: Mapping[str, Any]
    unknowns: tuple
    equations: tuple
    solution: tuple
    derivatives: tuple
    construction: tuple
    expressions: Mapping[str, Any]
    leverage_ratio_direct: Any = None

    def latex(self) -> dict[str, str]:
        """LaTeX strings for ``IPython.display.Math``.

        Returns
        -------
        dict
            ``loop_closure``, ``solution``, ``instant_centre``,
            ``leverage_ratio``, ``anti_squat``: each one ``aligned`` block.
        """
        import sympy as sp

        def block(rows):
            return r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}"

        primes = {k: "{" + sp.latex(sp.Symbol(k.name[:-1])) + "}'" for k, _ in self.derivatives}

        def tex(e):
            return sp.latex(e, symbol_names=primes)

        def assign(pairs):
            return [f"{tex(k)} &= {tex(v)}" for k, v in pairs]

        ic_keys = [k for k in self.construction if k[0].name.startswith("ic_")]
        as_keys = [k for k in self.construction if not k[0].name.startswith("ic_")]
        ic_rows = assign(ic_keys)
        ic_rows.append(r"\mathrm{IC} &= \left(\frac{ic_{x}}{ic_{w}},\ \frac{ic_{y}}{ic_{w}}\right)")
        dyP = dict(self.derivatives)[sp.Symbol("y_P'")]
        lr_rows = [r"\mathrm{LR} &= \frac{d y_{P}}{d s} = " + tex(dyP),
                   r"&\text{with } q' = \frac{dq}{ds}:"]
        lr_rows += assign([(k, v) for k, v in self.derivatives if k != sp.Symbol("y_P'")])
        return {
            "loop_closure": block([f"{tex(e.lhs)} &= {tex(e.rhs)}" for e in self.equations]),
            "solution": block(assign(self.solution)),
            "instant_centre": block(ic_rows),
            "leverage_ratio": block(lr_rows),
            "anti_squat": block(assign(as_keys)),
        }

    def kernel_expressions(self, kind: str) -> list:
        """Expressions of kernel ``kind`` (``kinematics``, ``assembly``, ``anti_squat``)."""
        return [self.expressions[k] for k in KERNEL_OUTPUTS[f"{self.name}_{kind}"]]

    def arguments(self, kind: str) -> list:
        """Kernel arguments (sympy symbols) of kernel ``kind``."""
        names = PARAMETERS[self.name] + (DRIVE_PARAMETERS if kind == "anti_squat" else ())
        return [self.s] + [self.symbols[n] for n in names]


def _rot(c, s_, v):
    return (c * v[0] - s_ * v[1], s_ * v[0] + c * v[1])


def _stage_derivatives(sp, s, solution, implicit=()):
    """Forward-mode derivatives ``d(stage)/ds`` of the staged solution: (q', expr) pairs.

    Each stage is differentiated by sympy and chained through the stages
    before it; a group of stages listed in ``implicit`` as ``(symbols,
    constraints)`` is differentiated implicitly instead: the total
    derivatives of its loop-closure constraints (each ``= 0``) are solved for
    the group's derivatives (same function, shorter expressions).
    """
    ders = {}
    out = []
    groups = {q: grp for grp in implicit for q in grp[0]}
    for q, expr in solution:
        if q in groups:
            qs, constraints = groups[q]
            if q != qs[0]:
                continue
            primes = [sp.Symbol(p.name + "'") for p in qs]
            # J q' = r: J the Jacobian of the constraints in the group, r the rest (Cramer's rule)
            J = [[sp.diff(g, p) / 2 for p in qs] for g in constraints]
            r = []
            for g in constraints:
                d = sp.diff(g, s)
                for p, dp in ders.items():
                    part = sp.diff(g, p)
                    if part != 0:
                        d += part * dp
                r.append(-d / 2)
            det = sp.Symbol("J_" + qs[0].name[0])
            out.append((det, J[0][0] * J[1][1] - J[0][1] * J[1][0]))
            sol = [(r[0] * J[1][1] - r[1] * J[0][1]) / det, (J[0][0] * r[1] - J[1][0] * r[0]) / det]
            for p, dp, e in zip(qs, primes, sol):
                ders[p] = dp
                out.append((dp, e))
            continue
        d = sp.diff(expr, s)
        for p, dp in ders.items():
            part = sp.diff(expr, p)
            if part != 0:
                d += part * dp
        dq = sp.Symbol(q.name + "'") if d != 0 else sp.Integer(0)
        ders[q] = dq
        if d != 0:
            out.append((dq, d))
    return tuple(out)


def _unit_implicit(sp, S, s):
    """Implicit group of the unit vector ``e`` = A->E: |e| = 1 and |A + r_AE e - F| = L."""
    e_x, e_y = sp.symbols("e_x e_y")
    x_A, y_A, x_F, y_F, r_AE = (S[n] for n in ("x_A", "y_A", "x_F", "y_F", "r_AE"))
    return ((e_x, e_y), (e_x ** 2 + e_y ** 2 - 1,
                         (x_A + r_AE * e_x - x_F) ** 2 + (y_A + r_AE * e_y - y_F) ** 2 - (S["L_0"] - s) ** 2))


def _anti_squat_stages(sp, S, x_P, y_P, w_x, w_y):
    """Anti-squat construction, level attitude, in stages (see module notes)."""
    r_ring, r_cog, R_w, x_W, y_G = (S[n] for n in DRIVE_PARAMETERS)
    rho, k, n_x, n_y, nw, X_x, X_y, AS = sp.symbols("rho k n_x n_y n_w X_x X_y AS")
    return [
        (rho, sp.sqrt(x_P ** 2 + y_P ** 2)),
        (k, (r_cog - r_ring) / rho),
        # chain-line normal: BB->axle... the cog->ring unit vector (-P/rho) turned by acos(k)
        (n_x, (-k * x_P + sp.sqrt(1 - k ** 2) * y_P) / rho),
        (n_y, (-k * y_P - sp.sqrt(1 - k ** 2) * x_P) / rho),
        # chain line {X: n.X = r_ring}; line axle-IC: P + t w; they meet at X
        (nw, n_x * w_x + n_y * w_y),
        (X_x, x_P + r_cog * w_x / nw),
        (X_y, y_P + r_cog * w_y / nw),
        # line from the rear contact (x_P, y_P - R_w) through X, height over the front contact / h_cg
        (AS, 100 * (x_W - x_P) * (X_y - (y_P - R_w)) / ((X_x - x_P) * (y_G - (y_P - R_w)))),
    ]


def _finish(sp, name, s, S, unknowns, equations, solution, ic_stages, extra, discs, implicit):
    """Build the Model: derivatives, construction and fully substituted expressions."""
    derivatives = _stage_derivatives(sp, s, solution, implicit)
    x_P, y_P = sp.Symbol("x_P"), sp.Symbol("y_P")
    ic_x, ic_y, ic_w = sp.symbols("ic_x ic_y ic_w")
    w_x, w_y = sp.symbols("w_x w_y")
    as_stages = [(w_x, ic_x - ic_w * x_P), (w_y, ic_y - ic_w * y_P)] + _anti_squat_stages(sp, S, x_P, y_P, w_x, w_y)
    construction = tuple(ic_stages) + tuple(as_stages)
    done = {}
    for q, e in list(solution) + list(construction):
        done[q] = e.xreplace(done)
    full = {q.name: e for q, e in done.items()}
    expressions = {k: full[k] for k in ("x_P", "y_P", "ic_x", "ic_y", "ic_w")}
    for k in extra:
        expressions[k] = full[k]
    for k, e in discs.items():  # squared half-chords of the closures: > 0 where they assemble
        expressions[k] = e.xreplace(done)
    # LR = d y_P / ds: the chain rule through the stages (each stage differentiated by sympy),
    # then substituted; it shares the position sub-expressions, so the kernel stays short.
    # ``lr_direct`` is diff() of the fully substituted y_P; the tests show both agree.
    for dq, e in derivatives:
        done[dq] = e.xreplace(done)
    expressions["leverage_ratio"] = done[sp.Symbol("y_P'")]
    expressions["axle_vx"] = done[sp.Symbol("x_P'")]
    lr_direct = sp.diff(full["y_P"], s)
    expressions["anti_squat"] = full["AS"]
    return Model(name, s, MappingProxyType(S), tuple(unknowns), tuple(equations), tuple(solution),
                 derivatives, construction, MappingProxyType(expressions), lr_direct)


def _symbols(sp, names):
    S = {}
    for n in names:
        S[n] = sp.Symbol(n, real=True)
    return S


def _shock_triangle(sp, S, s):
    """Stages that turn the driven link about ``A`` to shock length ``L = L_0 - s``."""
    L, d, f_x, f_y, c_a, s_a, e_x, e_y = sp.symbols("L d_AF f_x f_y c_alpha s_alpha e_x e_y")
    x_A, y_A, x_F, y_F, r_AE, sigma_1 = (S[n] for n in ("x_A", "y_A", "x_F", "y_F", "r_AE", "sigma_1"))
    return [
        (L, S["L_0"] - s),
        (d, sp.sqrt((x_F - x_A) ** 2 + (y_F - y_A) ** 2)),
        (f_x, (x_F - x_A) / d),
        (f_y, (y_F - y_A) / d),
        # law of cosines in triangle A F E: alpha = angle FAE
        (c_a, (d ** 2 + r_AE ** 2 - L ** 2) / (2 * d * r_AE)),
        (s_a, sigma_1 * sp.sqrt(1 - c_a ** 2)),
        (e_x, c_a * f_x - s_a * f_y),  # unit vector A->E
        (e_y, s_a * f_x + c_a * f_y),
    ]


@functools.cache
def single_pivot() -> Model:
    """Derive the single pivot (swingarm pinned to the frame at ``A``, shock ``F``-``E``).

    Returns
    -------
    Model
        Cached: derived once per process.
    """
    import sympy as sp

    s = sp.Symbol("s", real=True)
    S = _symbols(sp, PARAMETERS["single_pivot"] + DRIVE_PARAMETERS)
    x_A, y_A, x_F, y_F = S["x_A"], S["y_A"], S["x_F"], S["y_F"]
    r_AE, r_AP, delta_P = S["r_AE"], S["r_AP"], S["delta_P"]
    x_E, y_E, x_P, y_P = sp.symbols("x_E y_E x_P y_P")
    ic_x, ic_y, ic_w = sp.symbols("ic_x ic_y ic_w")
    stages = _shock_triangle(sp, S, s)
    e = (sp.Symbol("e_x"), sp.Symbol("e_y"))
    pu = _rot(sp.cos(delta_P), sp.sin(delta_P), e)
    stages += [(x_E, x_A + r_AE * e[0]), (y_E, y_A + r_AE * e[1]),
               (x_P, x_A + r_AP * pu[0]), (y_P, y_A + r_AP * pu[1])]
    equations = [
        sp.Eq((x_E - x_F) ** 2 + (y_E - y_F) ** 2, (S["L_0"] - s) ** 2),
        sp.Eq((x_E - x_A) ** 2 + (y_E - y_A) ** 2, r_AE ** 2),
        sp.Eq((x_P - x_A) ** 2 + (y_P - y_A) ** 2, r_AP ** 2),
        sp.Eq((x_E - x_A) * (x_P - x_A) + (y_E - y_A) * (y_P - y_A), r_AE * r_AP * sp.cos(delta_P)),
        sp.Eq((x_E - x_A) * (y_P - y_A) - (y_E - y_A) * (x_P - x_A), r_AE * r_AP * sp.sin(delta_P)),
    ]
    ic = [(ic_x, x_A), (ic_y, y_A), (ic_w, sp.Integer(1))]  # the IC is the main pivot
    return _finish(sp, "single_pivot", s, S, (x_E, y_E, x_P, y_P), equations, stages, ic, ("x_E", "y_E"),
                   {"disc_1": 1 - sp.Symbol("c_alpha") ** 2}, [_unit_implicit(sp, S, s)])


@functools.cache
def four_bar() -> Model:
    """Derive the four-bar ``ABCD`` (driven link ``AB`` carries shock eye ``E``; axle on coupler ``BC``).

    Returns
    -------
    Model
        Cached: derived once per process.
    """
    import sympy as sp

    s = sp.Symbol("s", real=True)
    S = _symbols(sp, PARAMETERS["four_bar"] + DRIVE_PARAMETERS)
    x_A, y_A, x_D, y_D, x_F, y_F = (S[n] for n in ("x_A", "y_A", "x_D", "y_D", "x_F", "y_F"))
    r_AE, r_AB, delta_B, r_BC, r_CD = (S[n] for n in ("r_AE", "r_AB", "delta_B", "r_BC", "r_CD"))
    p_u, p_v, sigma_2 = S["p_u"], S["p_v"], S["sigma_2"]
    x_E, y_E, x_B, y_B, x_C, y_C, x_P, y_P = sp.symbols("x_E y_E x_B y_B x_C y_C x_P y_P")
    g_x, g_y, g, a, h, u_x, u_y = sp.symbols("g_x g_y g a h u_x u_y")
    ic_x, ic_y, ic_w = sp.symbols("ic_x ic_y ic_w")
    stages = _shock_triangle(sp, S, s)
    e = (sp.Symbol("e_x"), sp.Symbol("e_y"))
    b = _rot(sp.cos(delta_B), sp.sin(delta_B), e)
    stages += [
        (x_E, x_A + r_AE * e[0]), (y_E, y_A + r_AE * e[1]),
        (x_B, x_A + r_AB * b[0]), (y_B, y_A + r_AB * b[1]),
        # dyad B-C-D: circles (B, r_BC) and (D, r_CD), branch sigma_2
        (g_x, x_D - x_B), (g_y, y_D - y_B), (g, sp.sqrt(g_x ** 2 + g_y ** 2)),
        (a, (r_BC ** 2 - r_CD ** 2 + g ** 2) / (2 * g)),
        (h, sigma_2 * sp.sqrt(r_BC ** 2 - a ** 2)),
        (x_C, x_B + (a * g_x - h * g_y) / g), (y_C, y_B + (a * g_y + h * g_x) / g),
        # the coupler: unit vector B->C and the axle in its frame
        (u_x, (x_C - x_B) / r_BC), (u_y, (y_C - y_B) / r_BC),
        (x_P, x_B + p_u * u_x - p_v * u_y), (y_P, y_B + p_u * u_y + p_v * u_x),
    ]
    equations = [
        sp.Eq((x_E - x_F) ** 2 + (y_E - y_F) ** 2, (S["L_0"] - s) ** 2),
        sp.Eq((x_E - x_A) ** 2 + (y_E - y_A) ** 2, r_AE ** 2),
        sp.Eq((x_B - x_A) ** 2 + (y_B - y_A) ** 2, r_AB ** 2),
        sp.Eq((x_E - x_A) * (x_B - x_A) + (y_E - y_A) * (y_B - y_A), r_AE * r_AB * sp.cos(delta_B)),
        sp.Eq((x_E - x_A) * (y_B - y_A) - (y_E - y_A) * (x_B - x_A), r_AE * r_AB * sp.sin(delta_B)),
        sp.Eq((x_C - x_B) ** 2 + (y_C - y_B) ** 2, r_BC ** 2),
        sp.Eq((x_C - x_D) ** 2 + (y_C - y_D) ** 2, r_CD ** 2),
        sp.Eq((x_P - x_B) * (x_C - x_B) + (y_P - y_B) * (y_C - y_B), p_u * r_BC),
        sp.Eq((x_C - x_B) * (y_P - y_B) - (y_C - y_B) * (x_P - x_B), p_v * r_BC),
    ]
    # IC of the coupler: lines AB and DC meet at (ic_x, ic_y) / ic_w (homogeneous; ic_w = 0 at infinity)
    w = (x_B - x_A) * (y_C - y_D) - (y_B - y_A) * (x_C - x_D)
    t = (x_D - x_A) * (y_C - y_D) - (y_D - y_A) * (x_C - x_D)
    ic = [(ic_w, w), (ic_x, x_A * ic_w + t * (x_B - x_A)), (ic_y, y_A * ic_w + t * (y_B - y_A))]
    return _finish(sp, "four_bar", s, S, (x_E, y_E, x_B, y_B, x_C, y_C, x_P, y_P), equations, stages, ic,
                   ("x_E", "y_E", "x_B", "y_B", "x_C", "y_C"),
                   {"disc_1": 1 - sp.Symbol("c_alpha") ** 2, "disc_2": r_BC ** 2 - a ** 2},
                   [_unit_implicit(sp, S, s),
                    ((x_C, y_C), ((x_C - x_B) ** 2 + (y_C - y_B) ** 2 - r_BC ** 2,
                                  (x_C - x_D) ** 2 + (y_C - y_D) ** 2 - r_CD ** 2))])


def model(name: str) -> Model:
    """The derivation ``name`` (``"single_pivot"`` or ``"four_bar"``), cached.

    Raises
    ------
    UsageError
        If ``name`` is not a model.
    """
    derivations = {"single_pivot": single_pivot, "four_bar": four_bar}
    if name not in derivations:
        raise UsageError(f"unknown symbolic model {name!r} (choose from {', '.join(derivations)})")
    return derivations[name]()
