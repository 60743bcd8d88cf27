"""Symbolic single pivot and four-bar: loop closure, IC, leverage ratio, anti-squat.

The two classic layouts are derived once with sympy, in closed form in the
shock stroke ``s``, and turned into numpy kernels (``lambdify(..., cse=True)``)
that broadcast over strokes and over batches of geometries.

* :func:`single_pivot` / :func:`four_bar` -- the derivations, as
  :class:`Model` objects holding the sympy symbols and expressions
  (``model.latex()`` gives LaTeX for a notebook's ``display(Math(...))``).
* :func:`kernels` -- the numpy kernels (the generated module
  :mod:`linkage.symbolic._generated_kernels`, so that using them never imports sympy;
  ``python -m linkage.symbolic --regenerate`` rewrites it).
* :func:`evaluate` -- adapter: a :class:`~linkage.bike.Bike` whose topology
  is a single pivot or a four-bar -> axle path, IC, leverage ratio and
  anti-squat (level attitude) at strokes ``s``.
* :func:`four_bar_batch` -- positions, IC and leverage ratio for a batch of
  four-bar geometries x strokes (the benchmark hook).

Notation (mm, radians, BB origin, x forward, y up).  Single pivot: frame
pivot ``A``, shock eye ``F`` on the frame and ``E`` on the swingarm, axle
``P`` on the swingarm.  Four-bar ``ABCD``: frame pivots ``A`` (of the driven
link, the one carrying shock eye ``E``) and ``D`` (of the other frame-pinned
link), moving joints ``B`` (driven link-coupler) and ``C`` (other
link-coupler), axle ``P`` on the coupler ``BC``.  ``L = L_0 - s`` is the shock
length; ``sigma_1``, ``sigma_2`` (+-1) pick the assembly branch drawn in the
bike file.

Importing this module does not import sympy; deriving (:func:`single_pivot`,
:func:`four_bar`, :func:`lambdified`) does.
"""

from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..errors import AssemblyError, GeometryError, UsageError

__all__ = ["Model", "single_pivot", "four_bar", "kernels", "lambdified", "generate_source", "regenerate",
           "Topology", "topology", "parameters", "SymbolicCurves", "evaluate", "FourBarBatch", "four_bar_batch",
           "KERNEL_OUTPUTS", "PARAMETERS"]

#: Kernel argument names after ``s``, per model.
PARAMETERS = {
    "single_pivot": ("L_0", "x_A", "y_A", "x_F", "y_F", "r_AE", "r_AP", "delta_P", "sigma_1"),
    "four_bar": ("L_0", "x_A", "y_A", "x_D", "y_D", "x_F", "y_F", "r_AE", "r_AB", "delta_B", "r_BC", "r_CD",
                 "p_u", "p_v", "sigma_1", "sigma_2"),
}
#: Extra arguments of the anti-squat kernels (drivetrain, wheels, mass; level attitude).
DRIVE_PARAMETERS = ("r_ring", "r_cog", "R_w", "x_W", "y_G")

#: Outputs of each kernel, in order.
KERNEL_OUTPUTS = {
    "single_pivot_kinematics": ("x_E", "y_E", "x_P", "y_P", "ic_x", "ic_y", "ic_w", "leverage_ratio", "disc_1"),
    "single_pivot_assembly": ("disc_1",),
    "single_pivot_anti_squat": ("anti_squat",),
    "four_bar_kinematics": ("x_E", "y_E", "x_B", "y_B", "x_C", "y_C", "x_P", "y_P", "ic_x", "ic_y", "ic_w",
                            "leverage_ratio", "disc_1", "disc_2"),
    "four_bar_assembly": ("disc_1", "disc_2"),
    "four_bar_anti_squat": ("anti_squat",),
}

_GENERATED = Path(__file__).with_name("_generated_kernels.py")
#: Elements (geometries x strokes) per block of :func:`four_bar_batch`: small enough to stay in cache.
_BLOCK = 8192
#: Threads of :func:`four_bar_batch` (numpy releases the GIL inside each operation).
_THREADS = min(4, os.cpu_count() or 1)


# ---------------------------------------------------------------------------
# The derivations (sympy, imported lazily)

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


def _model(name: str) -> Model:
    return {"single_pivot": single_pivot, "four_bar": four_bar}[name]()


# ---------------------------------------------------------------------------
# Kernels: lambdify (in process) and the generated module

def _split(name):
    for model_name in PARAMETERS:
        if name.startswith(model_name + "_"):
            return model_name, name[len(model_name) + 1:]
    raise UsageError(f"unknown kernel {name!r} (choose from {', '.join(KERNEL_OUTPUTS)})")


def _hoist(expr, s, table, memo=None):
    """``expr`` with every maximal sub-expression free of ``s`` replaced by a symbol ``k<i>``.

    The replaced parts (``table``: expression -> symbol) depend on the geometry
    only, so a batch evaluates them once per geometry, not once per stroke.
    """
    import sympy as sp

    memo = {} if memo is None else memo
    if expr.is_Atom and not (expr.is_Symbol and expr != s):
        return expr
    if expr in memo:
        return memo[expr]
    if not expr.has(s):
        if expr not in table:
            table[expr] = sp.Symbol(f"k{len(table)}", real=True)
        out = table[expr]
    elif expr.is_Add or expr.is_Mul:
        const = [a for a in expr.args if not a.has(s)]
        parts = [_hoist(a, s, table, memo) for a in expr.args if a.has(s)]
        if const:
            parts.insert(0, _hoist(expr.func(*const), s, table, memo))
        out = expr.func(*parts)
    else:
        out = expr.func(*[_hoist(a, s, table, memo) for a in expr.args])
    memo[expr] = out
    return out


def _printer():
    """numpy printer that writes small integer and half-integer powers as products (no ``pow``)."""
    from sympy.printing.numpy import NumPyPrinter

    class Printer(NumPyPrinter):
        def _print_Pow(self, expr, rational=False):
            b, e = expr.as_base_exp()
            if e.is_Rational and e.q in (1, 2) and 1 <= abs(e.p) <= 9 and not (e.q == 1 and abs(e.p) == 1):
                base = self.parenthesize(b, 1000)  # atoms after cse
                n = abs(e.p) // e.q if e.q == 1 else (abs(e.p) - 1) // 2
                factors = [base] * n + ([f"sqrt({self._print(b)})"] if e.q == 2 else [])
                prod = "*".join(factors)
                return f"(1/({prod}))" if e.p < 0 else f"({prod})"
            if e == -1:
                return f"(1/{self.parenthesize(b, 1000)})"
            return super()._print_Pow(expr, rational=rational)

    return Printer({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": False,
                    "user_functions": {}})


@functools.cache
def _stages(name):
    """Geometry arguments, geometry expressions, their symbols and the stroke expressions of a kernel."""
    model_name, kind = _split(name)
    model = _model(model_name)
    args = model.arguments(kind)
    table = {}
    memo = {}
    main = [_hoist(e, model.s, table, memo) for e in model.kernel_expressions(kind)]
    return args, list(table), list(table.values()), main


@functools.cache
def _lambdified_parts(name):
    import sympy as sp

    args, geo_exprs, hoisted, main = _stages(name)
    geo = sp.lambdify(args[1:], geo_exprs, modules="numpy", cse=True, printer=_printer())
    stroke = sp.lambdify([args[0]] + hoisted, main, modules="numpy", cse=True, printer=_printer())
    return geo, stroke


@functools.cache
def lambdified(name: str):
    """Kernel ``name`` (a key of :data:`KERNEL_OUTPUTS`), by ``sympy.lambdify(..., cse=True)`` now.

    Two lambdified stages: the sub-expressions free of ``s`` (per geometry),
    then the rest (per geometry x stroke).  The generated module holds the
    same code; :func:`kernels` is the fast path.
    """
    geo, stroke = _lambdified_parts(name)

    def kernel(s, *params):
        return stroke(s, *geo(*params))

    kernel.__name__ = name
    return kernel


_NUMPY_NAMES = ("sqrt", "sin", "cos", "arctan2", "arccos", "power", "abs")


def generate_source() -> str:
    """Text of :mod:`linkage.symbolic._generated_kernels` (every kernel, from ``lambdify(..., cse=True)``)."""
    import inspect

    import sympy as sp

    parts = ['"""Generated by ``python -m linkage.symbolic --regenerate`` -- do not edit.',
             "",
             "numpy kernels of the sympy derivations in :mod:`linkage.symbolic`",
             f"(sympy {sp.__version__}, ``lambdify(..., modules='numpy', cse=True)``).",
             "Each public kernel takes the stroke ``s`` and the parameters as arrays that",
             "broadcast together and returns the list of outputs named in ``OUTPUTS``;",
             "``_<name>_geometry`` evaluates the sub-expressions free of ``s`` once per",
             "geometry, ``_<name>_stroke`` the rest.",
             '"""',
             "",
             "from numpy import " + ", ".join(sorted(_NUMPY_NAMES)),
             "",
             "OUTPUTS = {"]
    parts += [f"    {k!r}: {v!r}," for k, v in KERNEL_OUTPUTS.items()]
    parts += ["}", ""]
    for name in KERNEL_OUTPUTS:
        args, *_ = _stages(name)
        for stage, fn in zip(("geometry", "stroke"), _lambdified_parts(name)):
            unknown = set(fn.__code__.co_names) - set(_NUMPY_NAMES)
            if unknown:  # pragma: no cover - guards against a sympy printer change
                raise RuntimeError(f"kernel {name} uses names {sorted(unknown)} missing from the import list")
            src = inspect.getsource(fn).replace("def _lambdifygenerated(", f"def _{name}_{stage}(", 1)
            parts += ["", src.rstrip(), ""]
        names = ", ".join(a.name for a in args)
        params = ", ".join(a.name for a in args[1:])
        parts += ["", f"def {name}({names}):",
                  f'    """Outputs ``OUTPUTS[{name!r}]`` at strokes ``s``."""',
                  f"    return _{name}_stroke({args[0].name}, *_{name}_geometry({params}))", ""]
    return "\n".join(parts).rstrip() + "\n"


def regenerate(path: str | Path | None = None) -> Path:
    """Rewrite the generated kernel module (atomically); returns its path."""
    from ..fileio import atomic_write_text

    return atomic_write_text(_GENERATED if path is None else path, generate_source())


@functools.cache
def kernels() -> Mapping[str, Any]:
    """Every kernel by name (keys of :data:`KERNEL_OUTPUTS`), from the generated module.

    Falls back to :func:`lambdified` (deriving with sympy) if the generated
    module is missing or stale.
    """
    try:
        from . import _generated_kernels as gen

        if gen.OUTPUTS == KERNEL_OUTPUTS:
            return MappingProxyType({name: getattr(gen, name) for name in KERNEL_OUTPUTS})
    except ImportError:  # pragma: no cover - only while regenerating
        pass
    return MappingProxyType({name: lambdified(name) for name in KERNEL_OUTPUTS})


def _call(name, s, params, drive=None):
    args = [params[n] for n in PARAMETERS[_split(name)[0]]]
    if drive is not None:
        args += [drive[n] for n in DRIVE_PARAMETERS]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = kernels()[name](s, *args)
    shape = np.broadcast_shapes(np.shape(s), *(np.shape(a) for a in args))
    return {k: np.broadcast_to(np.asarray(v, dtype=float), shape)
            for k, v in zip(KERNEL_OUTPUTS[name], out)}


# ---------------------------------------------------------------------------
# Adapter: Bike -> topology -> parameters -> kernel results

@dataclass(frozen=True)
class Topology:
    """Which points of a bike play which role in a symbolic model.

    Attributes
    ----------
    kind : str
        ``"single_pivot"`` or ``"four_bar"``.
    roles : mapping of str to int
        Point index of each role: ``A``, ``F``, ``E``, ``P`` and, for a
        four-bar, ``B``, ``C``, ``D``.
    bodies : mapping of str to str
        Body names: ``driven`` (carries ``E``) and, for a four-bar,
        ``coupler`` and ``other``.
    ic_body_pivot : int or None
        For a four-bar whose axle body (docs/definitions.md: first link listing the
        axle) is a frame-pinned link (split pivot), that link's frame pivot:
        the IC is there; None when the IC is the coupler's.
    """

    kind: str
    roles: Mapping[str, int]
    bodies: Mapping[str, str]
    ic_body_pivot: int | None = None


def _fail(bike, why):
    return UsageError(f"bike {bike.name!r} is not a single pivot or a four-bar the symbolic kernels cover: {why}")


def topology(bike) -> Topology:
    """Detect a single pivot or a four-bar in ``bike.frame``/``links``/``shock``.

    Raises
    ------
    UsageError
        Naming the bike, if it is neither (or its shock is not between the
        frame and a frame-pinned link).
    """
    frame = set(bike.frame.points)
    links = bike.links
    e1, e2 = bike.shock.eyes
    axle = bike.wheels.rear_axle
    pinned = [(b, [p for p in b.points if p in frame]) for b in links]
    if any(len(shared) > 1 for _, shared in pinned):
        raise _fail(bike, "a link shares more than one point with the frame")
    grounded = [(b, shared[0]) for b, shared in pinned if shared]
    if e1 in frame and e2 in frame:
        raise _fail(bike, "both shock eyes are on the frame")
    f_eye, m_eye = (e1, e2) if e1 in frame else (e2, e1)
    if f_eye not in frame:
        raise _fail(bike, "no shock eye is on the frame (floating shock)")
    idx = bike.index
    if len(links) == 1:
        (arm, pivot), = grounded if grounded else [(None, None)]
        if arm is None:
            raise _fail(bike, "its one link is not pinned to the frame")
        if m_eye not in arm.points or axle not in arm.points or m_eye == pivot or axle == pivot:
            raise _fail(bike, f"the shock eye and the axle must be points of {arm.name!r} off its pivot")
        return Topology("single_pivot", MappingProxyType({"A": idx(pivot), "F": idx(f_eye), "E": idx(m_eye),
                                                         "P": idx(axle)}),
                        MappingProxyType({"driven": arm.name}))
    if len(links) != 3 or len(grounded) != 2:
        raise _fail(bike, f"it has {len(links)} links, {len(grounded)} of them pinned to the frame "
                          "(a single pivot has 1 of 1, a four-bar 2 of 3)")
    coupler = next(b for b, shared in pinned if not shared)
    (l1, p1), (l2, p2) = grounded
    if p1 == p2:
        raise _fail(bike, f"{l1.name!r} and {l2.name!r} share their frame pivot")
    if set(l1.points) & set(l2.points):
        raise _fail(bike, f"{l1.name!r} and {l2.name!r} are joined to each other")
    joints = []
    for lk in (l1, l2):
        shared = [p for p in lk.points if p in coupler.points]
        if len(shared) != 1:
            raise _fail(bike, f"{lk.name!r} and {coupler.name!r} must share exactly one joint")
        joints.append(shared[0])
    driven = [i for i, lk in enumerate((l1, l2)) if m_eye in lk.points]
    if len(driven) != 1:
        raise _fail(bike, "the shock must run from the frame to one of the two frame-pinned links")
    i = driven[0]
    (dl, dp, dj), (ol, op, oj) = [((l1, l2)[k], (p1, p2)[k], joints[k]) for k in (i, 1 - i)]
    if m_eye == dp:
        raise _fail(bike, f"the shock eye is at the pivot of {dl.name!r}")
    if axle not in coupler.points:
        raise _fail(bike, f"the rear axle is not on the coupler {coupler.name!r}")
    ic_pivot = None
    if bike.axle_body.name != coupler.name:  # split pivot: the axle is also the joint of a pinned link
        ic_pivot = idx(dp) if bike.axle_body.name == dl.name else idx(op)
    roles = {"A": idx(dp), "B": idx(dj), "C": idx(oj), "D": idx(op), "E": idx(m_eye), "F": idx(f_eye),
             "P": idx(axle)}
    return Topology("four_bar", MappingProxyType(roles),
                    MappingProxyType({"driven": dl.name, "coupler": coupler.name, "other": ol.name}), ic_pivot)


def _angle(u, v):
    """Signed angle from vectors u to v, shape (...)."""
    return np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0], np.sum(u * v, axis=-1))


def parameters(topo: Topology, coords, eye_to_eye) -> dict[str, np.ndarray]:
    """Kernel parameters of drawn coordinates.

    Parameters
    ----------
    topo : Topology
    coords : array_like, shape (..., n, 2)
        Drawn coordinates (mm); leading axes are a batch of geometries.
    eye_to_eye : float or array_like, shape (...)
        Shock length at top-out (mm).

    Returns
    -------
    dict of str to ndarray, each shape (...)
        Keyed by :data:`PARAMETERS` names.
    """
    c = np.asarray(coords, dtype=float)
    pt = {k: c[..., i, :] for k, i in topo.roles.items()}
    A, E, F, P = pt["A"], pt["E"], pt["F"], pt["P"]
    hyp = lambda v: np.hypot(v[..., 0], v[..., 1])  # noqa: E731
    cross = lambda u, v: u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]  # noqa: E731
    out = {"L_0": np.broadcast_to(np.asarray(eye_to_eye, dtype=float), c.shape[:-2]),
           "x_A": A[..., 0], "y_A": A[..., 1], "x_F": F[..., 0], "y_F": F[..., 1],
           "r_AE": hyp(E - A), "sigma_1": np.sign(cross(F - A, E - A))}
    if topo.kind == "single_pivot":
        out.update(r_AP=hyp(P - A), delta_P=_angle(E - A, P - A))
        return out
    B, C, D = pt["B"], pt["C"], pt["D"]
    bc = C - B
    r_bc = hyp(bc)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_u = np.sum((P - B) * bc, axis=-1) / r_bc
        p_v = cross(bc, P - B) / r_bc
    out.update(x_D=D[..., 0], y_D=D[..., 1], r_AB=hyp(B - A), delta_B=_angle(E - A, B - A), r_BC=r_bc,
               r_CD=hyp(C - D), p_u=p_u, p_v=p_v, sigma_2=np.sign(cross(D - B, C - B)))
    return out


@dataclass(frozen=True)
class SymbolicCurves:
    """Kernel results for one bike over the stroke (level attitude).

    Attributes
    ----------
    kind : str
        ``"single_pivot"`` or ``"four_bar"``.
    stroke : ndarray, shape (N,)
        Shock stroke (mm).
    axle : ndarray, shape (N, 2)
        Rear-axle path (mm).
    points : mapping of str to ndarray, each shape (N, 2)
        Every moving point the model solves, by bike point name.
    ic : ndarray, shape (N, 2)
        Instant centre of the axle body (mm); NaN where at infinity.
    leverage_ratio : ndarray, shape (N,)
        ``d axle_y / ds`` (symbolic derivative).
    wheel_travel : ndarray, shape (N,)
        ``axle_y(s) - axle_y(0)`` (mm).
    anti_squat : ndarray, shape (N,)
        Anti-squat (%) by the line construction; NaN where undefined.
    gear : (int, int)
    """

    kind: str
    stroke: np.ndarray
    axle: np.ndarray
    points: Mapping[str, np.ndarray]
    ic: np.ndarray
    leverage_ratio: np.ndarray
    wheel_travel: np.ndarray
    anti_squat: np.ndarray
    gear: tuple[int, int]


def _ic(out, topo, coords):
    from ..kinematics.instant_centre import AT_INFINITY

    w = out["ic_w"]
    with np.errstate(invalid="ignore", divide="ignore"):
        ic = np.stack([out["ic_x"] / w, out["ic_y"] / w], axis=-1)
    axle = np.stack([out["x_P"], out["y_P"]], axis=-1)
    far = ~(np.hypot(*(ic - axle).swapaxes(0, -1)).swapaxes(0, -1) <= AT_INFINITY)
    ic = np.where(far[..., None], np.nan, ic)
    if topo.ic_body_pivot is not None:
        ic = np.broadcast_to(np.asarray(coords)[..., topo.ic_body_pivot, :][..., None, :], ic.shape).copy()
    return ic


def _toggle_check(bike, topo, params, full, where):
    """AssemblyError (bodies, stroke) if the closure fails or toggles anywhere in 0..full."""
    from ..kinematics.solver import CHECK_STEPS, TOGGLE_TOLERANCE

    grid = np.linspace(0.0, full, CHECK_STEPS)
    disc = _call(f"{topo.kind}_assembly", grid, params)
    pairs = [("disc_1", (topo.bodies["driven"], "shock"), params["r_AE"])]
    if topo.kind == "four_bar":
        pairs.append(("disc_2", (topo.bodies["coupler"], topo.bodies["other"]),
                      np.minimum(params["r_BC"], params["r_CD"])))
    worst = None
    for key, bodies, scale in pairs:
        rel = disc[key] / (1.0 if key == "disc_1" else scale * scale)
        bad = ~(rel > TOGGLE_TOLERANCE ** 2)
        if np.any(bad):
            k = int(np.argmax(bad))
            if worst is None or grid[k] < worst[0]:
                worst = (grid[k], bodies, rel[k])
    if worst is not None:
        sk, bodies, rel = worst
        what = "cannot assemble" if not rel >= 0 else "pass a toggle (dead-centre) position"
        raise AssemblyError(f"{where}bodies {bodies[0]!r} and {bodies[1]!r} {what} at stroke {sk:.2f} mm",
                            bodies=bodies, stroke=float(sk))


def evaluate(bike, stroke=None, *, steps: int = 201, gear=None) -> SymbolicCurves:
    """Evaluate the symbolic kernels for ``bike`` (a single pivot or a four-bar).

    Parameters
    ----------
    bike : Bike
    stroke : array_like, shape (N,), optional
        Shock strokes in [0, full stroke] (mm); default ``steps`` uniform samples.
    steps : int
        Number of samples when ``stroke`` is not given.
    gear : str or (int, int), optional
        For anti-squat; default the bike's default gear.

    Returns
    -------
    SymbolicCurves

    Raises
    ------
    UsageError
        If the topology is neither a single pivot nor a four-bar (names the bike).
    AssemblyError
        If the mechanism cannot assemble or toggles inside the stroke.
    """
    from ..kinematics.solver import stroke_grid

    where = f"{bike.source}: " if bike.source else ""
    topo = topology(bike)
    ring, cog = bike.gear(gear)
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    full = bike.shock.stroke
    if s.ndim != 1 or not np.all(np.isfinite(s)) or np.any(s < -1e-9) or np.any(s > full + 1e-9):
        raise GeometryError(f"{where}stroke samples must be a finite 1-d array in 0..{full:g} mm")
    coords = np.asarray(bike.coords, dtype=float)
    params = parameters(topo, coords, bike.shock.eye_to_eye)
    if params["sigma_1"] == 0 or params.get("sigma_2", 1.0) == 0:
        raise AssemblyError(f"{where}bike {bike.name!r} is drawn at a toggle (dead-centre) position: "
                            "the assembly branch is ambiguous", bodies=tuple(topo.bodies.values()))
    _toggle_check(bike, topo, params, full, where)
    out = _call(f"{topo.kind}_kinematics", s, params)
    w = bike.wheels
    drive = {"r_ring": bike.drivetrain.radius(ring), "r_cog": bike.drivetrain.radius(cog), "R_w": w.rear_radius,
             "x_W": bike.point(w.front_axle)[0], "y_G": bike.mass_centre[1]}
    squat = _call(f"{topo.kind}_anti_squat", s, params, drive)["anti_squat"]
    top = _call(f"{topo.kind}_kinematics", np.zeros(1), params)
    names = {"E": "x_E", "P": "x_P", "B": "x_B", "C": "x_C"}
    points = {bike.point_names[topo.roles[r]]: np.stack([out[k], out["y" + k[1:]]], axis=-1)
              for r, k in names.items() if r in topo.roles}
    axle = np.stack([out["x_P"], out["y_P"]], axis=-1)
    return SymbolicCurves(topo.kind, s, axle, MappingProxyType(points), _ic(out, topo, coords),
                          out["leverage_ratio"].copy(), out["y_P"] - top["y_P"][0],
                          np.where(np.isfinite(squat), squat, np.nan), (ring, cog))


# ---------------------------------------------------------------------------
# Batches (the benchmark hook)

@dataclass(frozen=True)
class FourBarBatch:
    """Positions, IC and leverage ratio of G four-bar geometries at N strokes.

    Attributes
    ----------
    stroke : ndarray, shape (N,)
    points : mapping of str to ndarray, each shape (G, N, 2)
        Moving points (``E``, ``B``, ``C`` and the axle), by bike point name.
    axle : ndarray, shape (G, N, 2)
    ic : ndarray, shape (G, N, 2)
        The coupler's instant centre (NaN where at infinity).
    leverage_ratio : ndarray, shape (G, N)
    valid : ndarray of bool, shape (G,)
        Geometries that assemble without a toggle over the requested strokes
        and are drawn inside the stroke (as :func:`~linkage.kinematics.solver.solve_batch`);
        the others hold NaN.
    """

    stroke: np.ndarray
    points: Mapping[str, np.ndarray]
    axle: np.ndarray
    ic: np.ndarray
    leverage_ratio: np.ndarray
    valid: np.ndarray


def four_bar_batch(bike, coords, stroke=None, *, steps: int = 201, eye_to_eye=None) -> FourBarBatch:
    """Evaluate the four-bar kernel for G geometries of ``bike``'s topology at once.

    Parameters
    ----------
    bike : Bike
        A four-bar: supplies the topology, stroke and eye-to-eye length.
    coords : array_like, shape (G, n, 2)
        Drawn coordinates of each geometry, in ``bike.point_names`` order.
    stroke : array_like, shape (N,), optional
        Shock strokes (mm); default ``steps`` uniform samples.
    eye_to_eye : float or array_like, shape (G,), optional
        Top-out eye-to-eye lengths; default the bike's.

    Returns
    -------
    FourBarBatch
    """
    from ..kinematics.solver import TOGGLE_TOLERANCE, stroke_grid

    topo = topology(bike)
    if topo.kind != "four_bar":
        raise UsageError(f"bike {bike.name!r} is a {topo.kind.replace('_', ' ')}, not a four-bar")
    c = np.asarray(coords, dtype=float)
    if c.ndim != 3 or c.shape[1:] != bike.coords.shape:
        raise GeometryError(f"coords must have shape (G, {bike.coords.shape[0]}, 2), not {c.shape}")
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    e2e = bike.shock.eye_to_eye if eye_to_eye is None else eye_to_eye
    params = parameters(topo, c, e2e)
    G, N = c.shape[0], s.size
    names = [bike.point_names[topo.roles[r]] for r in ("E", "B", "C", "P")]
    pts = {name: np.empty((G, N, 2)) for name in names}
    ic = np.empty((G, N, 2))
    lr = np.empty((G, N))
    ok = np.ones((G, N), dtype=bool)
    kernel = kernels()["four_bar_kinematics"]
    rows = max(1, _BLOCK // max(N, 1))
    cols = min(N, _BLOCK)
    blocks = [(r, k) for r in range(0, G, rows) for k in range(0, N, cols)]
    tol = TOGGLE_TOLERANCE ** 2
    from ..kinematics.instant_centre import AT_INFINITY

    def work(block):
        r0, k0 = block
        r1, k1 = min(G, r0 + rows), min(N, k0 + cols)
        args = [params[n][r0:r1, None] for n in PARAMETERS["four_bar"]]
        with np.errstate(invalid="ignore", divide="ignore"):
            out = dict(zip(KERNEL_OUTPUTS["four_bar_kinematics"], kernel(s[None, k0:k1], *args)))
            for name, r in zip(names, "EBCP"):
                pts[name][r0:r1, k0:k1, 0] = out["x_" + r]
                pts[name][r0:r1, k0:k1, 1] = out["y_" + r]
            w = out["ic_w"]
            dx, dy = out["ic_x"] - w * out["x_P"], out["ic_y"] - w * out["y_P"]
            far = ~(np.hypot(dx, dy) <= AT_INFINITY * np.abs(w))  # |IC - axle| > AT_INFINITY
            ic[r0:r1, k0:k1, 0] = np.where(far, np.nan, out["ic_x"] / w)
            ic[r0:r1, k0:k1, 1] = np.where(far, np.nan, out["ic_y"] / w)
            lr[r0:r1, k0:k1] = out["leverage_ratio"]
            rmin = np.minimum(params["r_BC"][r0:r1], params["r_CD"][r0:r1])[:, None]
            ok[r0:r1, k0:k1] = (out["disc_1"] > tol) & (out["disc_2"] > tol * rmin * rmin)

    if len(blocks) > 1 and _THREADS > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(min(_THREADS, len(blocks))) as pool:
            list(pool.map(work, blocks))
    else:
        for block in blocks:
            work(block)
    drawn = params["L_0"] - np.hypot(*(c[:, topo.roles["E"]] - c[:, topo.roles["F"]]).T)  # drawn stroke
    valid = (ok.all(axis=1) & (params["sigma_1"] != 0) & (params["sigma_2"] != 0)
             & np.all(np.isfinite(c), axis=(1, 2)) & (drawn >= -1e-9) & (drawn <= bike.shock.stroke + 1e-9))
    bad = ~valid
    if np.any(bad):
        for arr in (ic, lr, *pts.values()):
            arr[bad] = np.nan
    return FourBarBatch(s, MappingProxyType(pts), pts[names[3]], ic, lr, valid)


# ---------------------------------------------------------------------------

def main(argv=None) -> int:
    """``python -m linkage.symbolic [--regenerate | --check | --latex MODEL]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m linkage.symbolic",
                                     description="Symbolic single-pivot and four-bar kernels.")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--regenerate", action="store_true", help=f"rewrite {_GENERATED.name}")
    group.add_argument("--check", action="store_true", help="exit 1 if the generated module is stale")
    group.add_argument("--latex", choices=sorted(PARAMETERS), help="print a model's LaTeX")
    args = parser.parse_args(argv)
    if args.regenerate:
        print(regenerate())
        return 0
    if args.check:
        from ..fileio import report_freshness

        return report_freshness(_GENERATED, generate_source())
    for key, text in _model(args.latex).latex().items():
        print(f"% {key}\n{text}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
