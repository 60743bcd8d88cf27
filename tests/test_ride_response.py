"""Time and frequency responses (linkage.ride.response, linkage.ride.frequency)."""

import numpy as np
import pytest

from linkage.ride.model import RideGeometry, build_model
from linkage.ride.params import DEFAULTS
from linkage.ride.frequency import critical_speeds, frequency_response
from linkage.ride.response import RearSuspension, simulate
from linkage.ride.roads import ISO8608Road, SineRoad, road_input
from linkage.ride.spring import CoilSpring, LeverageCurve, wheel_rate

GEOM = RideGeometry(rear_axle_x=-440, front_axle_x=760, saddle_x=-180, handlebar_x=430, frame_cg_x=40,
                    saddle_y=700, handlebar_y=650, frame_cg_y=600)


def model_for(curve, spring, sag_stroke, c_shock):
    lr = float(curve.ratio_at(sag_stroke))
    kt = float(np.interp(sag_stroke, curve.stroke, wheel_rate(spring, curve, tangent=True)))
    return build_model(DEFAULTS, GEOM, rear_wheel_rate=kt * 1000, rear_wheel_damping=c_shock / lr**2)


@pytest.fixture(scope="module")
def linear_setup():
    curve = LeverageCurve.constant(2.8, 60.0)
    spring = CoilSpring(55.0)
    return curve, spring, model_for(curve, spring, 18.0, 3500.0)


@pytest.mark.parametrize("f_exc", [1.5, 2.6, 6.0, 12.0])
def test_time_response_matches_frequency_response_in_steady_state(linear_setup, f_exc):
    _, _, model = linear_setup
    wavelength, amp = 1500.0, 10.0
    speed = f_exc * wavelength / 1000
    ri = road_input(SineRoad(amp, wavelength), speed=speed, wheelbase=GEOM.wheelbase, duration=8.0, fs=1000)
    resp = simulate(model, ri, initial="static")  # start at rest: the transient must die out on its own
    keep = ri.t > 5.0
    t = ri.t[keep]
    w = 2 * np.pi * f_exc
    X = np.column_stack([np.cos(w * t), -np.sin(w * t)])  # Re(c e^{iwt}) = Re c cos - Im c sin
    fr = frequency_response(model, [f_exc], speed=speed)
    for series, H in ((resp.saddle_acceleration, fr.saddle_acceleration[0]),
                      (resp.handlebar_acceleration, fr.handlebar_acceleration[0]),
                      (resp.q[:, 2], fr.q[0, 2])):
        coef, *_ = np.linalg.lstsq(X, series[keep], rcond=None)
        measured = coef[0] + 1j * coef[1]
        expected = H * (-1j * amp / 1000)  # front road u = A sin(wt) = Re(-iA e^{iwt})
        assert abs(measured - expected) <= 2e-3 * abs(expected)


def test_steady_initial_state_has_no_transient(linear_setup):
    _, _, model = linear_setup
    ri = road_input(SineRoad(10, 1500), speed=4.0, wheelbase=GEOM.wheelbase, duration=2.0, fs=1000)
    a = simulate(model, ri, initial="steady").saddle_acceleration
    n = int(1500 / 4.0)  # samples per period
    # what is left is the O(h^2) difference between a sampled (piecewise-linear) and a true sine input
    np.testing.assert_allclose(a[:n], a[3 * n:4 * n], atol=2e-3 * np.abs(a).max())
    b = simulate(model, ri, initial="static").saddle_acceleration
    assert np.abs(b[:n] - b[3 * n:4 * n]).max() > 0.05 * np.abs(b).max()  # a real transient, for contrast


def test_nonlinear_equals_linear_for_a_linear_linkage(linear_setup):
    """Constant leverage ratio, coil spring, no lift-off: the residual forces vanish."""
    curve, spring, model = linear_setup
    susp = RearSuspension.from_curve(spring, curve, shock_damping=3500.0)
    ri = road_input(ISO8608Road("B", seed=2), speed=5.0, wheelbase=GEOM.wheelbase, duration=3.0, fs=1000)
    static = {"rear_suspension": float(susp.force[np.searchsorted(curve.stroke, 18.0)]),
              "front_tyre": 500.0, "rear_tyre": 500.0}
    lin = simulate(model, ri, initial="static")
    nl = simulate(model, ri, suspension=susp, static=static, tyre_liftoff=False, initial="static")
    scale = np.abs(lin.saddle_acceleration).max()
    np.testing.assert_allclose(nl.saddle_acceleration, lin.saddle_acceleration, atol=1e-8 * scale)
    np.testing.assert_allclose(nl.q, lin.q, atol=1e-10)


def test_nonlinear_fast_stepping_agrees_with_solve_ivp():
    s = np.linspace(0, 60, 121)
    lr = 3.1 - 0.9 * s / 60  # strongly progressive
    curve = LeverageCurve(s, 3.1 * s - 0.45 * s**2 / 60, lr)
    spring = CoilSpring(50.0)
    model = model_for(curve, spring, 20.0, 3500.0)
    susp = RearSuspension.from_curve(spring, curve, shock_damping=3500.0)
    f0 = float(np.interp(20.0, s, spring.force(s) / lr))
    static = {"rear_suspension": f0, "front_tyre": 450.0, "rear_tyre": 500.0}
    ri = road_input(SineRoad(25, 500), speed=2.0, wheelbase=GEOM.wheelbase, duration=1.0, fs=1000)
    fast = simulate(model, ri, suspension=susp, static=static)
    ref = simulate(model, ri, suspension=susp, static=static, method="ivp", rtol=1e-9, atol=1e-12)
    scale = np.abs(ref.saddle_acceleration).max()
    assert np.abs(fast.saddle_acceleration - ref.saddle_acceleration).max() < 5e-3 * scale
    assert np.abs(fast.rear_travel - ref.rear_travel).max() < 0.05  # mm
    # the travel really does move along the progressive curve
    assert np.ptp(fast.rear_travel) > 10


def test_critical_speed_is_natural_frequency_times_wavelength(linear_setup):
    _, _, model = linear_setup
    cs = critical_speeds(model, 500.0)
    np.testing.assert_allclose(cs.speeds, model.modes().frequencies * 0.5)
    np.testing.assert_allclose(cs.speeds_kmh, cs.speeds * 3.6)


def test_transmissibility_limits(linear_setup):
    _, _, model = linear_setup
    fr = frequency_response(model, [0.001, 300.0], speed=5.0)
    # quasi-static: both wheels lift together (the delay is negligible) and everything follows the road;
    # far above every mode almost nothing is transmitted
    for x in (fr.saddle, fr.handlebar, fr.rider):
        assert abs(x[0]) == pytest.approx(1.0, abs=1e-5)
        assert abs(x[1]) < 2e-2
