"""The five-coordinate Lagrange model (linkage.ride.model)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from linkage.ride.model import RideGeometry, build_model, derive_equations
from linkage.ride.params import DEFAULTS, RideParameters


def two_mass_frequencies(m1, k1, m2, k2):
    """m1 on k1 over m2 on k2 to ground: roots of m1 m2 w^4 - (m1 (k1 + k2) + m2 k1) w^2 + k1 k2 = 0 (Hz)."""
    a, b, c = m1 * m2, -(m1 * (k1 + k2) + m2 * k1), k1 * k2
    disc = math.sqrt(b * b - 4 * a * c)
    return sorted(math.sqrt(x) / (2 * math.pi) for x in ((-b - disc) / (2 * a), (-b + disc) / (2 * a)))


@settings(max_examples=25, deadline=None)
@given(mb=st.floats(5, 40), J=st.floats(0.3, 5), mu=st.floats(2, 8), ks=st.floats(5e3, 6e4),
       kt=st.floats(5e4, 3e5), a=st.floats(300, 700))
def test_symmetric_bike_decouples_into_two_mass_systems(mb, J, mu, ks, kt, a):
    """Frame centred between equal suspensions, rider springs removed: bounce and pitch are two-mass systems.

    Bounce: m_b on 2 k_s over 2 m_u on 2 k_t.  Pitch, with phi = a theta: J / a^2 on 2 k_s over 2 m_u on 2 k_t.
    """
    p = RideParameters(rider_mass=70, frame_mass=mb, frame_pitch_inertia=J, front_unsprung_mass=mu,
                       rear_unsprung_mass=mu, saddle_stiffness=0, saddle_damping=0, handlebar_stiffness=1e-9,
                       handlebar_damping=0, fork_stiffness=ks, front_tyre_stiffness=kt, rear_tyre_stiffness=kt)
    g = RideGeometry(rear_axle_x=-a, front_axle_x=a, saddle_x=-100, handlebar_x=200, frame_cg_x=0)
    m = build_model(p, g, rear_wheel_rate=ks, rear_wheel_damping=0)
    f = m.modes().frequencies
    expected = two_mass_frequencies(mb, 2 * ks, 2 * mu, 2 * kt) + two_mass_frequencies(J / (a / 1000) ** 2, 2 * ks,
                                                                                      2 * mu, 2 * kt)
    assert f[0] == pytest.approx(0.0, abs=1e-3)  # the (nearly) free rider
    np.testing.assert_allclose(f[1:], sorted(expected), rtol=1e-6)


def test_sympy_matrices_match_hand_assembly():
    """K and C from Lagrange's equations equal the sum over elements of k g g^T (g: the element's stretch)."""
    g = RideGeometry(rear_axle_x=-440, front_axle_x=760, saddle_x=-180, handlebar_x=430, frame_cg_x=40)
    p = DEFAULTS
    kw, cw = 9000.0, 500.0
    m = build_model(p, g, rear_wheel_rate=kw, rear_wheel_damping=cw)
    arm = {k: v for k, v in g.arms().items()}
    e = np.eye(5)

    def frame(a):
        return e[1] + a * e[2]

    elems = [(p.saddle_stiffness, p.saddle_damping, e[0] - frame(arm["a_s"])),
             (p.handlebar_stiffness, p.handlebar_damping, e[0] - frame(arm["a_h"])),
             (p.fork_stiffness, p.fork_damping, frame(arm["a_f"]) - e[3]),
             (kw, cw, frame(arm["a_r"]) - e[4]),
             (p.front_tyre_stiffness, p.front_tyre_damping, e[3]),
             (p.rear_tyre_stiffness, p.rear_tyre_damping, e[4])]
    K = sum(k * np.outer(v, v) for k, _, v in elems)
    C = sum(c * np.outer(v, v) for _, c, v in elems)
    np.testing.assert_allclose(m.K, K, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(m.C, C, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(m.M, np.diag([70, p.frame_mass, 0.2, 5, 6]))
    np.testing.assert_allclose(m.Ku, np.array([[0, 0], [0, 0], [0, 0], [p.front_tyre_stiffness, 0],
                                               [0, p.rear_tyre_stiffness]]))
    np.testing.assert_allclose(m.Cu[3:], np.diag([p.front_tyre_damping, p.rear_tyre_damping]))
    assert np.allclose(m.K, m.K.T)  # (the published K is not symmetric)


def test_state_matrix_damping_sign_is_stable():
    """[[0, I], [-M^-1 K, -M^-1 C]] decays; the published +M^-1 C grows."""
    g = RideGeometry(rear_axle_x=-440, front_axle_x=760, saddle_x=-180, handlebar_x=430, frame_cg_x=40)
    m = build_model(DEFAULTS, g, rear_wheel_rate=9000, rear_wheel_damping=500)
    A, _ = m.state_space()
    assert np.all(np.linalg.eigvals(A).real < 0)
    Minv = np.linalg.inv(m.M)
    printed_A = np.block([[np.zeros((5, 5)), np.eye(5)], [-Minv @ m.K, Minv @ m.C]])
    assert np.any(np.linalg.eigvals(printed_A).real > 0)


def test_static_forces_balance_gravity():
    g = RideGeometry(rear_axle_x=-440, front_axle_x=760, saddle_x=-180, handlebar_x=430, frame_cg_x=40)
    m = build_model(DEFAULTS, g, rear_wheel_rate=9000, rear_wheel_damping=500)
    f = m.static_forces()
    total = DEFAULTS.rider_mass + DEFAULTS.bike_mass
    assert f["front_tyre"] + f["rear_tyre"] == pytest.approx(total * 9.80665)
    assert f["saddle"] + f["handlebar"] == pytest.approx(DEFAULTS.rider_mass * 9.80665)


def test_derivation_is_cached():
    assert derive_equations() is derive_equations()
    assert derive_equations().symbolic["K"].shape == (5, 5)
