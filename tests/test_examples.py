"""The bundled example bikes: each loads, solves over its full stroke and is realistic.

Positions are checked against an independent brute-force closure: scipy's
least squares on every distance constraint of the mechanism (all pairwise
point distances within each body, plus the shock length), continued along
the stroke from the drawn configuration.
"""

from __future__ import annotations

import numpy as np
import pytest

import bikes
from linkage import examples
from linkage.analysis import analyze
from linkage.kinematics.solver import solve

NAMES = examples.names()

EXPECTED = ("single_pivot", "linkage_single_pivot", "horst", "short_link", "split_pivot", "floating_shock",
            "stephenson_six_bar", "watt_six_bar")


def test_every_layout_is_bundled():
    assert NAMES[: len(EXPECTED)] == list(EXPECTED)


@pytest.fixture(scope="module", params=NAMES)
def bike(request):
    return examples.load(request.param)


#: Targets that differ for the chain-routing examples: high pivots carry high anti-rise, an idler keeps
#: chain growth small, and the downhill bike has more travel.
ROUTED_TARGETS = {
    "high_pivot_idler": {"anti_rise": (40.0, 160.0), "chain_growth": (1.0, 10.0)},
    "high_pivot_four_bar": {"anti_rise": (40.0, 160.0), "chain_growth": (1.0, 10.0)},
    "downhill_idler": {"anti_rise": (40.0, 165.0), "chain_growth": (1.0, 10.0), "travel": (190.0, 210.0)},
    "gearbox": {},
}


def target(bike, key, default):
    for name, t in ROUTED_TARGETS.items():
        if bike.source is not None and bike.source.stem == name:
            return t.get(key, default)
    return default


def test_every_routed_example_is_routed():
    for name in ROUTED_TARGETS:
        assert name in NAMES and examples.load(name).drivetrain.routed


def test_travel_and_leverage_ratio(bike):
    a = analyze(bike)
    lr = a.curves.leverage_ratio
    travel = a.curves.wheel_travel[-1]
    lo, hi = target(bike, "travel", (130.0, 170.0))
    assert lo <= travel <= hi
    assert np.all(np.isfinite(lr)) and np.all(lr > 0.0)
    # independent: wheel travel is the integral of LR over the stroke (trapezoid on a fine grid)
    fine = analyze(bike, steps=4001).curves
    integral = np.trapezoid(fine.leverage_ratio, fine.shock_stroke)
    assert integral == pytest.approx(travel, abs=1e-3)


def test_realistic_targets(bike):
    """The brief's design targets: LR start, progression, anti-squat, anti-rise, chain growth, geometry."""
    for attitude in ("level", "pitch"):
        a = analyze(bike, attitude=attitude)
        s = a.summary
        assert 2.3 <= s["leverage_ratio_start"] <= 3.3
        assert 5.0 <= s["progression"] <= 30.0
        assert 80.0 <= a.at_sag["anti_squat"] <= 140.0
        lo, hi = target(bike, "anti_rise", (40.0, 120.0))
        assert lo <= a.at_sag["anti_rise"] <= hi
        lo, hi = target(bike, "chain_growth", (5.0, 25.0))
        assert lo <= a.at_sag["chain_growth"] <= hi
    sol = solve(bike, [0.0])
    axle = sol[bike.wheels.rear_axle][0]
    front = bike.point(bike.wheels.front_axle)
    assert 430.0 <= np.hypot(*axle) <= 445.0  # chainstay length at top-out
    assert 1200.0 <= front[0] - axle[0] <= 1280.0  # wheelbase
    assert bike.wheels.rear_radius == pytest.approx(372.0, abs=5.0)


def test_body_lengths_and_shock_length(bike):
    sol = solve(bike, steps=401)
    pts = sol.points
    for i, j, d0 in bikes.body_pairs(bike):
        d = np.hypot(*(pts[:, i] - pts[:, j]).T)
        assert np.max(np.abs(d - d0)) < 1e-9, (bike.point_names[i], bike.point_names[j])
    e1, e2 = (bike.index(e) for e in bike.shock.eyes)
    length = np.hypot(*(pts[:, e1] - pts[:, e2]).T)
    np.testing.assert_allclose(length, bike.shock.eye_to_eye - sol.stroke, rtol=0, atol=1e-9)
    # the frame does not move
    for p in bike.frame.points:
        assert np.all(pts[:, bike.index(p)] == bike.point(p))


def test_brute_force_closure(bike):
    """Least squares on every distance constraint, continued from the drawn configuration."""
    targets = np.linspace(0.0, bike.shock.stroke, 5)
    found = bikes.brute_force(bike, targets, step=0.5)
    sol = solve(bike, targets)
    np.testing.assert_allclose(sol.points, found, rtol=0, atol=1e-6)
