"""Spring and damper sizing through the linkage (linkage.ride.spring)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from linkage.errors import UsageError
from linkage.ride.sizing import size_air, size_coil, size_damper, tesfaye_rear_sizing
from linkage.ride.spring import (AirSpring, CoilSpring, LeverageCurve, N_PER_MM_PER_LB_PER_IN, mass_split, wheel_force,
                                 wheel_rate)


def progressive(lr0, lr1, stroke, n=201):
    """LR falling linearly from lr0 to lr1 over the stroke; wheel travel is its exact integral."""
    s = np.linspace(0.0, stroke, n)
    lr = lr0 + (lr1 - lr0) * s / stroke
    w = lr0 * s + (lr1 - lr0) * s**2 / (2 * stroke)
    return LeverageCurve(s, w, lr)


@settings(max_examples=40, deadline=None)
@given(lr0=st.floats(1.8, 3.5), drop=st.floats(-0.3, 0.5), stroke=st.floats(40, 75),
       load=st.floats(150, 1200), sag=st.floats(0.1, 0.45))
def test_coil_sag_equals_target(lr0, drop, stroke, load, sag):
    curve = progressive(lr0, lr0 - drop, stroke)
    sizing = size_coil(curve, rear_sprung_load=load, sag=sag)
    # independent check: find where the wheel force F_shock/LR equals the load
    s = np.linspace(0, stroke, 20001)
    f_wheel = sizing.spring.rate * s / (lr0 + (-drop) * s / stroke)
    s_eq = np.interp(load, f_wheel, s)
    assert s_eq / stroke == pytest.approx(sag, abs=2e-4)


@settings(max_examples=30, deadline=None)
@given(lr0=st.floats(2.0, 3.2), drop=st.floats(0.0, 0.5), load=st.floats(200, 900), sag=st.floats(0.15, 0.4),
       volume=st.floats(250, 600), n=st.sampled_from([1.0, 1.2, 1.4]))
def test_air_sag_equals_target(lr0, drop, load, sag, volume, n):
    curve = progressive(lr0, lr0 - drop, 60.0)
    area = math.pi * 32.0**2 / 4
    sizing = size_air(curve, rear_sprung_load=load, sag=sag, volume=volume * 1000, piston_area=area,
                      polytropic_index=n)
    a = sizing.spring
    # independent: Boyle/polytropic law by hand at the sag stroke
    s_sag = sag * 60.0
    v0, v = volume * 1000, volume * 1000 - area * s_sag
    p_abs = (a.pressure + 0.101325) * (v0 / v) ** n
    f_shock = (p_abs - 0.101325) * area
    assert f_shock / curve.ratio_at(s_sag) == pytest.approx(load, rel=1e-9)
    assert a.pressure_bar == pytest.approx(a.pressure * 10)


def test_air_volume_too_small_is_a_usage_error():
    curve = LeverageCurve.constant(2.8, 60.0)
    area = math.pi * 30.0**2 / 4
    # the chamber would empty before the end of the stroke
    with pytest.raises(UsageError, match="air volume 40 cm\\^3 is too small"):
        size_air(curve, rear_sprung_load=300, sag=0.3, volume=40_000, piston_area=area)
    # compression alone, from 0 bar at top-out, gives more than the sag force
    with pytest.raises(UsageError, match="too small to reach sag 0.95"):
        size_air(curve, rear_sprung_load=50, sag=0.95, volume=44_000, piston_area=area)
    # spacers count against the volume
    size_air(curve, rear_sprung_load=300, sag=0.3, volume=60_000, piston_area=area)
    with pytest.raises(UsageError, match="too small"):
        size_air(curve, rear_sprung_load=300, sag=0.3, volume=60_000, spacers=20_000, piston_area=area)


@pytest.mark.parametrize("sag", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_bad_sag(sag):
    with pytest.raises(UsageError, match="sag"):
        size_coil(LeverageCurve.constant(2.5, 60), rear_sprung_load=300, sag=sag)


def test_wheel_rate_is_k_over_lr_squared_and_tangent_matches_force_derivative():
    curve = progressive(3.0, 2.5, 60.0)
    coil = CoilSpring(60.0)
    np.testing.assert_allclose(wheel_rate(coil, curve), 60.0 / curve.leverage_ratio**2)
    # tangent rate = d(wheel force)/d(wheel travel), by finite differences of the force
    fw = wheel_force(coil, curve)
    fd = np.gradient(fw, curve.wheel_travel)
    np.testing.assert_allclose(wheel_rate(coil, curve, tangent=True)[5:-5], fd[5:-5], rtol=1e-3)
    # air: spring's own rate is n p A^2 / V
    air = AirSpring(pressure=1.2, volume=400e3, piston_area=700.0, polytropic_index=1.4)
    ds = 1e-4
    num = (air.force(30 + ds) - air.force(30 - ds)) / (2 * ds)
    assert air.rate_at(30.0) == pytest.approx(num, rel=1e-6)


def test_lb_per_in_conversion():
    # 1 lb/in = 4.4482216 N / 25.4 mm
    assert N_PER_MM_PER_LB_PER_IN == pytest.approx(4.4482216152605 / 25.4, rel=1e-12)
    assert CoilSpring(N_PER_MM_PER_LB_PER_IN * 450).rate_lb_per_in == pytest.approx(450)


def test_mass_split_moments():
    m = mass_split(total_mass=100, mass_centre_x=-50, rear_axle_x=-450, front_axle_x=750,
                   rear_unsprung_mass=6, front_unsprung_mass=5)
    g = 9.80665
    assert m.rear_load + m.front_load == pytest.approx(100 * g)
    # moments about the rear contact patch
    assert m.front_load * 1200 == pytest.approx(100 * g * 400)
    assert m.rear_sprung_load == pytest.approx(m.rear_load - 6 * g)
    with pytest.raises(UsageError, match="negative"):
        mass_split(total_mass=-5, mass_centre_x=0, rear_axle_x=-450, front_axle_x=750)


def test_damper_c_shock_is_c_wheel_lr_squared():
    d = size_damper(wheel_rate=8.0, sprung_mass=40.0, leverage_ratio=2.7, damping_ratio=0.3)
    assert d.wheel_damping == pytest.approx(2 * 0.3 * math.sqrt(8000 * 40))
    assert d.shock_damping == pytest.approx(d.wheel_damping * 2.7**2)


def test_tesfaye_k4_c4_reproduction():
    """Tesfaye & Berhanu, section 4: (2 pi 8)^2 = 0.19 k4 / 0.2 -> K4 = 2659.59; C4 = 121.4 N s/m."""
    seed = tesfaye_rear_sizing()
    assert seed.k4 == pytest.approx(2659.59, abs=0.02)
    assert seed.c4 == pytest.approx(121.4, abs=0.05)
    assert seed.k4_front_case == pytest.approx(1943.5, abs=0.1)
    # by hand from the printed numbers
    assert (2 * math.pi * 8) ** 2 * 0.2 / 0.19 == pytest.approx(seed.k4)
    assert 2 * 0.5 * (2659.59 * 0.2) ** 0.5 / 0.19 == pytest.approx(121.4, abs=0.05)
    # the dimensionally consistent damping: critical damping of J th'' + c l^2 th' + k l^2 th
    zeta = seed.consistent_c4 * 0.19 / (2 * math.sqrt(seed.k4 * 0.19 * 0.2))
    assert zeta == pytest.approx(0.5)
    assert seed.consistent_c4 == pytest.approx(52.9, abs=0.05)
