"""The sympy Lagrange derivation of the ride model (sympy is imported when deriving).

The model, its coordinates and its limitations are described in
:mod:`linkage.ride.model`; this module derives its matrices.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

__all__ = ["COORDINATES", "PARAMETERS", "MATRICES", "derive_equations", "symbolic"]

#: Names of the generalised coordinates, in order.
COORDINATES = ("rider_heave", "frame_heave", "frame_pitch", "front_unsprung_heave", "rear_unsprung_heave")

#: Names of the model's 21 parameters (SI: kg, kg m^2, N/m, N s/m, m), the argument order of the
#: numeric matrix function.
PARAMETERS = ("m_r", "m_b", "J_b", "m_f", "m_u", "k_s", "c_s", "k_h", "c_h", "k_fk", "c_fk",
              "k_w", "c_w", "k_tf", "c_tf", "k_tr", "c_tr", "a_s", "a_h", "a_f", "a_r")
#: The matrices of ``M q'' + C q' + K q = Ku u + Cu u'``, in the order the numeric function returns them.
MATRICES = ("M", "C", "K", "Ku", "Cu")


@functools.lru_cache(maxsize=1)
def derive_equations():
    """Derive the linear equations of motion with sympy's Lagrange method (cached; imports sympy).

    Returns
    -------
    Derivation
        ``.symbolic``: dict of sympy matrices ``M, C, K, Ku, Cu`` in the
        symbols named in :data:`PARAMETERS`;
        ``.numeric``: a function of the 21 parameters in :data:`PARAMETERS`
        order returning ``(M, C, K, Ku, Cu)`` as float arrays, shapes
        (5,5), (5,5), (5,5), (5,2), (5,2), lambdified now (the reference
        for the generated module; :func:`numeric` is the fast path).
    """
    import sympy as sp
    from sympy.physics import mechanics as me

    syms = sp.symbols(" ".join(PARAMETERS), real=True)
    (m_r, m_b, J_b, m_f, m_u, k_s, c_s, k_h, c_h, k_fk, c_fk, k_w, c_w,
     k_tf, c_tf, k_tr, c_tr, a_s, a_h, a_f, a_r) = syms
    q = me.dynamicsymbols("z_r z_b theta z_f z_u")
    qd = [me.dynamicsymbols(f"{n}", 1) for n in ("z_r", "z_b", "theta", "z_f", "z_u")]
    z_r, z_b, th, z_f, z_u = q
    u_f, u_r = me.dynamicsymbols("u_f u_r")
    t = me.dynamicsymbols._t

    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (th, N.z))
    O = me.Point("O")
    O.set_vel(N, 0)

    def point(name, height):
        p = O.locatenew(name, height * N.y)
        p.set_vel(N, sp.diff(height, t) * N.y)
        return p

    rider = point("R", z_r)
    cg = point("G", z_b)
    front = point("F", z_f)
    rear = point("U", z_u)
    # frame points (small-angle heights about the mass centre)
    saddle = point("S", z_b + a_s * th)
    bar = point("H", z_b + a_h * th)
    fork_top = point("FT", z_b + a_f * th)
    rear_top = point("RT", z_b + a_r * th)
    road_f = point("RF", u_f)
    road_r = point("RR", u_r)

    bodies = [me.Particle("rider", rider, m_r),
              me.RigidBody("frame", cg, B, m_b, (me.inertia(B, 0, 0, J_b), cg)),
              me.Particle("front", front, m_f), me.Particle("rear", rear, m_u)]
    # springs: (stiffness, damping, upper point, lower point)
    elements = [(k_s, c_s, rider, saddle), (k_h, c_h, rider, bar), (k_fk, c_fk, fork_top, front),
                (k_w, c_w, rear_top, rear), (k_tf, c_tf, front, road_f), (k_tr, c_tr, rear, road_r)]
    V = 0
    forces = []
    for k, c, top, bottom in elements:
        stretch = top.pos_from(O).dot(N.y) - bottom.pos_from(O).dot(N.y)
        V += k * stretch**2 / 2
        rate = top.vel(N).dot(N.y) - bottom.vel(N).dot(N.y)
        forces.append((top, -c * rate * N.y))
        if bottom not in (road_f, road_r):
            forces.append((bottom, c * rate * N.y))
    for b in bodies:
        b.potential_energy = 0
    L = me.Lagrangian(N, *bodies) - V
    lm = me.LagrangesMethod(L, q, forcelist=forces, frame=N)
    lm.form_lagranges_equations()
    Mq = lm.mass_matrix
    # The rigid-body kinetic energy is exact in theta; at theta -> 0 it is J_b.
    Mq = Mq.subs(th, 0)
    f = lm.forcing
    qdd = [sp.diff(x, t) for x in qd]
    if any(f.has(x) for x in qdd):  # pragma: no cover - guards the derivation
        raise RuntimeError("the forcing term of the ride model depends on accelerations")
    # plain symbols instead of functions of t make the Jacobians fast
    Q = sp.symbols("q0:5")
    QD = sp.symbols("qd0:5")
    U = sp.symbols("uf ur")
    UD = sp.symbols("ufd urd")
    rep = dict(zip(qd, QD)) | {sp.diff(u_f, t): UD[0], sp.diff(u_r, t): UD[1]}
    f = f.xreplace(rep).xreplace(dict(zip(q, Q)) | {u_f: U[0], u_r: U[1]})
    f = f.applyfunc(sp.expand)
    K = -f.jacobian(Q)
    C = -f.jacobian(QD)
    Ku = f.jacobian(U)
    Cu = f.jacobian(UD)
    # the model is linear: the residual must vanish
    resid = (f - (-K * sp.Matrix(Q) - C * sp.Matrix(QD) + Ku * sp.Matrix(U) + Cu * sp.Matrix(UD))).applyfunc(sp.expand)
    if resid != sp.zeros(5, 1):  # pragma: no cover - guards the derivation
        raise RuntimeError(f"the ride model is not linear in its coordinates: residual {resid}")
    mats = {"M": Mq, "C": C, "K": K, "Ku": Ku, "Cu": Cu}
    fn = sp.lambdify(syms, [mats[k] for k in ("M", "C", "K", "Ku", "Cu")], modules="numpy")

    def numeric(*values):
        return tuple(np.array(a, dtype=float) for a in fn(*values))

    return _Derivation(mats, numeric)


@dataclass(frozen=True)
class _Derivation:
    symbolic: dict
    numeric: object


def symbolic() -> MappingProxyType:
    """The sympy matrices ``M, C, K, Ku, Cu`` by name (derives on first use; imports sympy).

    Their free symbols are named in :data:`PARAMETERS`; shapes (5,5), (5,5),
    (5,5), (5,2), (5,2).
    """
    return MappingProxyType(derive_equations().symbolic)
