r"""The five-coordinate planar bike-rider vibration model.

It is the model of section 3 of Bereket Tesfaye and Gudeta Berhanu, "Design
of a bicycle rear suspension system", engineering design report (undated)
(below: "the report").

Generalised coordinates, all measured from static equilibrium at sag, SI
units (m, rad), positive up / nose-up::

    q = [z_rider, z_frame, pitch, z_front, z_rear]

* rider heave: the rider (a point mass) sits on the saddle and holds the bar,
  each a spring-damper to the frame at ``x_saddle`` and ``x_bar``;
* frame heave and pitch at the frame's mass centre; a frame point ``x`` mm
  ahead of it rises by ``z_frame + x pitch`` (small angles);
* front and rear unsprung heave, each on a point-contact tyre spring-damper
  to the road; the fork joins the front unsprung mass to the frame at the
  front axle, the rear suspension (wheel rate and wheel damping seen through
  the linkage) joins the rear one at the rear axle.

The equations come from :class:`sympy.physics.mechanics.LagrangesMethod`
(kinetic energy of two particles, a pitching rigid body and two unsprung
particles; spring potential energy; dampers as applied forces); the result
has the form::

    M q'' + C q' + K q = K_u u + C_u u',    u = [road_front, road_rear]

The derivation (:mod:`linkage.ride.derive`: :func:`derive_equations`,
:func:`symbolic`) is the source of truth; its matrices are written once as
plain numpy code to :mod:`linkage.ride._generated_model` by
:mod:`linkage.ride.generate` (``python -m linkage.ride --regenerate``;
``--check`` tells whether it is stale), which :func:`build_model` uses, so
building and riding a model never imports sympy.

The report's printed MATLAB state matrix ``[zeros eye; -M\K  M\C]`` has the
damping term's sign wrong (it must be ``-M\C``: with ``+`` every damper
feeds energy in and the response grows); :meth:`RideModel.state_space` uses
``[[0, I], [-M^-1 K, -M^-1 C]]``.  The report's printed K is also not symmetric,
which a Lagrangian model's stiffness matrix must be.

Limitations (inherited from the report's model, stated plainly): no feet on the
pedals (the rider's weight is shared between saddle and bar in proportion to
their stiffness and the frame pitch), no rider pitch, point-contact tyres.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..codegen import load_generated
from ..errors import UsageError
from ._linalg import eigh_generalized
from .derive import COORDINATES, MATRICES, PARAMETERS, derive_equations, symbolic
from .generate import check, generate_source, main, reference_inputs, regenerate
from .params import GRAVITY, RideParameters

__all__ = ["RideGeometry", "RideModel", "Modes", "build_model", "derive_equations", "symbolic", "numeric",
           "generate_source", "regenerate", "check", "reference_inputs", "main", "COORDINATES", "PARAMETERS",
           "MATRICES"]


@functools.cache
def numeric():
    """The numeric matrix function: ``f(*values) -> (M, C, K, Ku, Cu)`` (never imports sympy).

    ``values`` in :data:`PARAMETERS` order.  It is ``matrices`` of the
    generated module :mod:`linkage.ride._generated_model`.

    Raises
    ------
    GeneratedCodeError
        If that module is missing or does not match :data:`PARAMETERS` /
        :data:`MATRICES` (``python -m linkage.ride --regenerate`` rewrites it).
    """
    gen = load_generated("linkage.ride._generated_model", expected={"PARAMETERS": PARAMETERS, "OUTPUTS": MATRICES},
                         command="python -m linkage.ride")
    return gen.matrices


@dataclass(frozen=True)
class RideGeometry:
    """Where the model's elements act, mm in frame coordinates at sag.

    Attributes
    ----------
    rear_axle_x, front_axle_x, saddle_x, handlebar_x, frame_cg_x : float
        mm (x forward, origin at the bottom bracket).
    saddle_y, handlebar_y, frame_cg_y : float
        mm; used only for the horizontal acceleration that pitch gives at the
        saddle and bar (``a_x = -(y - y_cg) pitch''``).
    """

    rear_axle_x: float
    front_axle_x: float
    saddle_x: float
    handlebar_x: float
    frame_cg_x: float
    saddle_y: float = 0.0
    handlebar_y: float = 0.0
    frame_cg_y: float = 0.0

    def __post_init__(self):
        if not self.front_axle_x > self.rear_axle_x:
            raise UsageError(f"front axle x {self.front_axle_x:g} mm must be ahead of the rear axle x "
                             f"{self.rear_axle_x:g} mm")

    @property
    def wheelbase(self) -> float:
        """mm."""
        return self.front_axle_x - self.rear_axle_x

    def arms(self) -> dict[str, float]:
        """x of saddle, bar, front and rear axle relative to the frame mass centre (m)."""
        g = self.frame_cg_x
        return {"a_s": (self.saddle_x - g) / 1000, "a_h": (self.handlebar_x - g) / 1000,
                "a_f": (self.front_axle_x - g) / 1000, "a_r": (self.rear_axle_x - g) / 1000}


@dataclass(frozen=True)
class Modes:
    """Undamped and damped modes of the linear model.

    Attributes
    ----------
    frequencies : ndarray, shape (5,)
        Undamped natural frequencies (Hz), ascending.
    shapes : ndarray, shape (5, 5)
        Column ``j`` is mode ``j``'s shape over :data:`COORDINATES`, scaled so
        its largest entry is +1 (pitch entries in rad per m of heave).
    damped_frequencies : ndarray, shape (5,)
        Imaginary parts of the state matrix's eigenvalues (Hz), ascending
        (0 for an overdamped mode).
    damping_ratios : ndarray, shape (5,)
        ``-Re(lambda)/|lambda|`` of the same eigenvalues.
    dominant : tuple of str
        Coordinate with the largest share of each mode's kinetic energy.
    """

    frequencies: np.ndarray
    shapes: np.ndarray
    damped_frequencies: np.ndarray
    damping_ratios: np.ndarray
    dominant: tuple[str, ...]


@dataclass(frozen=True)
class RideModel:
    """The linear model about sag, with its matrices.

    Attributes
    ----------
    parameters : RideParameters
    geometry : RideGeometry
    rear_wheel_rate : float
        N/m (tangent wheel rate at sag).
    rear_wheel_damping : float
        N s/m at the wheel.
    M, C, K : ndarray, shape (5, 5)
        Mass, damping, stiffness (SI).
    Ku, Cu : ndarray, shape (5, 2)
        Road displacement and road velocity input matrices (front, rear).
    """

    parameters: RideParameters
    geometry: RideGeometry
    rear_wheel_rate: float
    rear_wheel_damping: float
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Ku: np.ndarray
    Cu: np.ndarray

    # ------------------------------------------------------------ derived
    def state_space(self):
        """``(A, B)`` of ``x' = A x + B [u, u']``, ``x = [q, q']``; shapes (10, 10), (10, 4)."""
        Minv = np.linalg.inv(self.M)
        A = np.block([[np.zeros((5, 5)), np.eye(5)], [-Minv @ self.K, -Minv @ self.C]])
        B = np.block([[np.zeros((5, 4))], [Minv @ self.Ku, Minv @ self.Cu]])
        return A, B

    def point_rows(self, x_mm: float) -> np.ndarray:
        """Row vector (5,) giving a frame point's heave from ``q`` (point ``x_mm`` frame coordinate)."""
        row = np.zeros(5)
        row[1] = 1.0
        row[2] = (x_mm - self.geometry.frame_cg_x) / 1000.0
        return row

    def static_deflection(self) -> np.ndarray:
        """``q`` (5,) of the gravity load from the unloaded springs: ``K q = -g m``."""
        g = -GRAVITY * np.array([self.parameters.rider_mass, self.parameters.frame_mass, 0.0,
                                 self.parameters.front_unsprung_mass, self.parameters.rear_unsprung_mass])
        return np.linalg.solve(self.K, g)

    def static_forces(self) -> dict[str, float]:
        """Static compressive force (N) in each spring element at equilibrium."""
        q = self.static_deflection()
        a = self.geometry.arms()
        p = self.parameters
        zs = q[1] + a["a_s"] * q[2]
        zh = q[1] + a["a_h"] * q[2]
        zf = q[1] + a["a_f"] * q[2]
        zr = q[1] + a["a_r"] * q[2]
        return {"saddle": -p.saddle_stiffness * (q[0] - zs), "handlebar": -p.handlebar_stiffness * (q[0] - zh),
                "fork": -p.fork_stiffness * (zf - q[3]), "rear_suspension": -self.rear_wheel_rate * (zr - q[4]),
                "front_tyre": -p.front_tyre_stiffness * q[3], "rear_tyre": -p.rear_tyre_stiffness * q[4]}

    def modes(self) -> Modes:
        """Natural frequencies and mode shapes (see :class:`Modes`)."""
        w2, phi = eigh_generalized(self.K, self.M)
        w2 = np.clip(w2, 0.0, None)
        freqs = np.sqrt(w2) / (2 * math.pi)
        idx = np.argmax(np.abs(phi), axis=0)
        phi = phi / phi[idx, np.arange(5)]
        energy = (self.M @ phi) * phi
        dominant = tuple(COORDINATES[i] for i in np.argmax(np.abs(energy), axis=0))
        A, _ = self.state_space()
        lam = np.linalg.eigvals(A)
        lam = lam[np.argsort(np.abs(lam))]
        pairs = _pair_eigenvalues(lam)
        fd = np.array([abs(l.imag) for l in pairs]) / (2 * math.pi)
        zeta = np.array([-l.real / abs(l) if abs(l) > 0 else 0.0 for l in pairs])
        order = np.argsort(np.abs(np.array(pairs)))
        return Modes(freqs, phi, fd[order], zeta[order], dominant)


def _pair_eigenvalues(lam: np.ndarray) -> list[complex]:
    """Five representative eigenvalues: one of each complex pair, and overdamped reals merged."""
    out, reals = [], []
    for l in lam:
        if l.imag > 1e-9:
            out.append(complex(l))
        elif abs(l.imag) <= 1e-9:
            reals.append(complex(l.real))
    reals.sort(key=abs)
    # an overdamped mode gives two real roots; its "undamped" magnitude is their geometric mean
    while len(out) < 5 and len(reals) >= 2:
        a, b = reals.pop(0), reals.pop(0)
        out.append(complex(-math.sqrt(a.real * b.real) if a.real * b.real > 0 else 0.0))
    return out[:5] + [0j] * (5 - len(out[:5]))


def build_model(parameters: RideParameters, geometry: RideGeometry, *, rear_wheel_rate: float,
                rear_wheel_damping: float) -> RideModel:
    """Numeric matrices for one parameter set.

    Parameters
    ----------
    parameters : RideParameters
    geometry : RideGeometry
    rear_wheel_rate : float
        N/m at the wheel (linearised about sag).
    rear_wheel_damping : float
        N s/m at the wheel.
    """
    if not rear_wheel_rate > 0:
        raise UsageError(f"rear wheel rate must be positive, not {rear_wheel_rate:g} N/m")
    if rear_wheel_damping < 0:
        raise UsageError(f"rear wheel damping must not be negative, not {rear_wheel_damping:g} N s/m")
    p = parameters
    a = geometry.arms()
    values = dict(m_r=p.rider_mass, m_b=p.frame_mass, J_b=p.frame_pitch_inertia, m_f=p.front_unsprung_mass,
                  m_u=p.rear_unsprung_mass, k_s=p.saddle_stiffness, c_s=p.saddle_damping,
                  k_h=p.handlebar_stiffness, c_h=p.handlebar_damping, k_fk=p.fork_stiffness,
                  c_fk=p.fork_damping, k_w=rear_wheel_rate, c_w=rear_wheel_damping,
                  k_tf=p.front_tyre_stiffness, c_tf=p.front_tyre_damping, k_tr=p.rear_tyre_stiffness,
                  c_tr=p.rear_tyre_damping, **a)
    mats = tuple(np.array(m, dtype=float) for m in numeric()(*(values[s] for s in PARAMETERS)))
    for m in mats:
        m.setflags(write=False)
    if p.saddle_stiffness + p.handlebar_stiffness <= 0:
        raise UsageError("the rider needs a saddle or handlebar stiffness above zero")
    return RideModel(p, geometry, float(rear_wheel_rate), float(rear_wheel_damping), *mats)
