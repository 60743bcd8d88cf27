"""The curve pipeline: one composition, the same values in every consumer, and its new curves.

``linkage.curves.rear_curves`` is the only place where chain line, growth,
kickback, ground, anti-squat and anti-rise are composed.  These tests show
that analyze, its gear table, a torque map, a sensitivity map and the
viewer's pose return identical values for the same geometry, and check the
frame-pitch curve and the approximate sprocket radius against independent
constructions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import bikes
from linkage import examples
from linkage.analysis import analyze
from linkage.anti_squat import anti_squat_construction
from linkage.curves import Curves, rear_curves, rear_state
from linkage.ground import ground
from linkage.kinematics.solver import solve
from linkage.pivots import pivot_torque, sensitivity_map
from linkage.pivots.regions import make_grid
from linkage.viewer.state import EditorState

ATTITUDES = ("level", "pitch")


@pytest.mark.parametrize("attitude", ATTITUDES)
def test_every_consumer_returns_the_same_values(attitude):
    bike = examples.load("single_pivot")
    gear = bike.gear(None)
    ref = analyze(bike, attitude=attitude)
    sag = ref.at_sag

    row = next(r for r in ref.gear_table if tuple(r["gear"]) == gear)
    assert row["anti_squat"] == sag["anti_squat"]
    assert row["pedal_kickback"] == sag["pedal_kickback"]

    # a single pivot at the bike's own main pivot is the bike itself
    P = bike.point("main_pivot")
    tm = pivot_torque(bike, P[None], attitude=attitude)
    assert tm.anti_squat[0] == pytest.approx(sag["anti_squat"], abs=1e-9)
    assert tm.anti_rise[0] == pytest.approx(sag["anti_rise"], abs=1e-9)
    assert tm.kickback_end[0] == pytest.approx(ref.curves.pedal_kickback[-1], abs=1e-9)
    assert tm.chain_growth_end[0] == pytest.approx(ref.curves.chain_growth[-1], abs=1e-9)

    # the sensitivity map's candidate 0 is the bike as drawn
    grid = make_grid(P[0] - 1, P[0] + 1, P[1] - 1, P[1] + 1, 2, 2)
    sm = sensitivity_map(bike, "main_pivot", grid, attitude=attitude, steps=201, progress=False)
    assert sm.current["anti_squat"] == pytest.approx(sag["anti_squat"], abs=1e-9)
    assert sm.current["anti_rise"] == pytest.approx(sag["anti_rise"], abs=1e-9)
    assert sm.current["leverage_ratio"] == pytest.approx(sag["leverage_ratio"], abs=1e-12)
    assert sm.current["kickback_end"] == pytest.approx(ref.curves.pedal_kickback[-1], abs=1e-9)
    assert sm.current["travel"] == pytest.approx(ref.curves.wheel_travel[-1], abs=1e-9)
    lr = ref.curves.leverage_ratio
    assert sm.current["progression"] == pytest.approx(100 * (lr[0] - lr[-1]) / lr[0], abs=1e-9)

    # the viewer at the sag stroke
    state = EditorState(bike, attitude=attitude)
    pose = state.set_stroke(bike.shock.sag_stroke)
    for name, value in sag.items():
        if math.isnan(value):
            assert math.isnan(pose.values[name]), name
        else:
            assert pose.values[name] == pytest.approx(value, abs=1e-9), name


def test_batch_shapes_broadcast_strokes_against_gears():
    bike = examples.load("horst")
    sol = solve(bike, np.linspace(0.0, bike.shock.stroke, 7))
    state = rear_state(bike, sol)
    rings = np.array([[30], [34]])  # (2, 1) against 7 strokes
    c = rear_curves(bike, state, gear=(rings, 24))
    assert isinstance(c, Curves) and c.anti_squat.shape == (2, 7)
    for k, ring in enumerate((30, 34)):
        one = rear_curves(bike, state, gear=(ring, 24))
        np.testing.assert_array_equal(c.anti_squat[k], one.anti_squat)
        np.testing.assert_array_equal(c.pedal_kickback[k], one.pedal_kickback)
    assert len(repr(c)) < 300


@pytest.mark.parametrize("name", ["single_pivot", "horst", "short_link", "floating_shock"])
def test_frame_pitch_puts_both_tyres_on_level_ground(name):
    """Rotate the frame by the reported pitch: both tyres' lowest points are then at one height."""
    bike = examples.load(name)
    res = analyze(bike, attitude="pitch", steps=11, fork="top")  # the front axle as drawn
    w = bike.wheels
    front = bike.point(w.front_axle)
    for k in range(11):
        phi = math.radians(res.curves.frame_pitch[k])
        rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        rear = rot @ np.array([res.curves.axle_x[k], res.curves.axle_y[k]])
        fr = rot @ front
        assert rear[1] - w.rear_radius == pytest.approx(fr[1] - w.front_radius, abs=1e-9)
        assert fr[0] > rear[0]
    # compressing the rear lowers the back of the frame: nose up, positive
    assert res.curves.frame_pitch[-1] > res.curves.frame_pitch[0]
    level = analyze(bike, steps=11)
    np.testing.assert_array_equal(level.curves.frame_pitch, 0.0)


def test_approximate_sprocket_radius_against_the_construction():
    """``radius="approx"``: the line construction with ``N p / 2 pi`` radii gives the same anti-squat."""
    bike = examples.load("single_pivot")
    ring, cog = bike.gear(None)
    res = analyze(bike, radius="approx", steps=5)
    exact = analyze(bike, steps=5)
    p = bike.drivetrain.pitch
    r_ring, r_cog = ring * p / (2 * math.pi), cog * p / (2 * math.pi)
    s = bike.shock.sag_stroke
    sol = solve(bike, [s])
    axle = sol[bike.wheels.rear_axle][0]
    # the upper external tangent by hand: normal n with n.(0) - r_ring = n.axle - r_cog  (both circles below)
    d = -axle
    dist = math.hypot(*d)
    alpha = math.acos((r_cog - r_ring) / dist)
    base = math.atan2(d[1], d[0])
    n = np.array([math.cos(base + alpha), math.sin(base + alpha)])
    cog_point, direction = axle + r_cog * n, np.array([n[1], -n[0]])
    assert np.dot(r_ring * n - cog_point, direction) > 0  # from the cog towards the ring
    gr = ground(axle, bike.point(bike.wheels.front_axle), bike.wheels.rear_radius, bike.wheels.front_radius,
                bike.mass_centre)
    ic = bike.point("main_pivot")
    pct, _ = anti_squat_construction(axle, ic, cog_point, direction, gr)
    assert res.at_sag["anti_squat"] == pytest.approx(float(pct), abs=1e-9)
    assert 0.1 < res.at_sag["anti_squat"] - exact.at_sag["anti_squat"] < 0.5
    assert res.radius == "approx" and res.to_json_dict()["sprocket_radius"] == "approx"


def test_unknown_radius_and_attitude_are_one_line_errors():
    bike = bikes.bike("single_pivot")
    from linkage.errors import UsageError

    with pytest.raises(UsageError, match="sprocket radius"):
        analyze(bike, radius="roughly")
    with pytest.raises(UsageError, match="attitude"):
        analyze(bike, attitude="upside-down")


def test_reprs_are_short():
    res = analyze(examples.load("horst"))
    assert len(repr(res)) < 200 and "horst" in repr(res).lower()
    assert len(repr(res.curves)) < 300
