"""Every curve of :func:`linkage.analysis.analyze` against an independent computation.

* chain growth: the upper run of a shapely convex hull of finely polygonised
  sprockets, measured between a point fixed on each sprocket;
* chain line: distances of the centres from the line equal the radii;
* pedal kickback: its definition, by hand, from the shapely growth;
* anti-squat / anti-rise: line constructions built here from the brute-force
  positions (IC from the links' lines, ground from the wheels), and virtual
  work of the stated forces over a finite displacement of the brute-force
  mechanism, in both attitudes; a hand-computed single pivot;
* summary, default gear, JSON and CSV output.
"""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
import shapely
import shapely.ops
from shapely.geometry import MultiPoint, Point

import bikes
from linkage.analysis import CURVE_NAMES, analyze
from linkage.anti_squat import anti_rise_construction, anti_squat_construction, brake_centre
from linkage.ground import ground
from linkage.bike import Drivetrain
from linkage.chain import chain_line, sprocket_radius
from linkage.errors import UsageError

H = 1e-3


def radius(teeth, pitch=12.7):
    return pitch / (2.0 * math.sin(math.pi / teeth))


# ------------------------------------------------------------ shapely chain
def upper_run_length(axle, r_ring, r_cog, n=8000):
    """Hull-boundary length from the chainring's front point over the top to the cog's rear point (mm).

    Both sprockets are polygons of ``n`` vertices (vertices at angles 0 and
    pi, so both marked points are vertices); the chain is the convex hull.
    """
    t = 2.0 * np.pi * np.arange(n) / n
    ring = np.c_[r_ring * np.cos(t), r_ring * np.sin(t)]
    cog = np.asarray(axle) + np.c_[r_cog * np.cos(t), r_cog * np.sin(t)]
    hull = MultiPoint(np.vstack([ring, cog])).convex_hull
    ring_line = hull.exterior
    coords = np.asarray(ring_line.coords)
    top = Point(coords[np.argmax(coords[:, 1])])
    length = ring_line.length
    d_ring = ring_line.project(Point(r_ring, 0.0))
    d_cog = ring_line.project(Point(axle[0] - r_cog, axle[1]))
    d_top = ring_line.project(top)
    forward = (d_cog - d_ring) % length
    run = forward if (d_top - d_ring) % length < forward else length - forward
    # the same with shapely.ops.substring, as a cross-check of the bookkeeping
    lo, hi = sorted((d_ring, d_cog))
    piece = shapely.ops.substring(ring_line, lo, hi)
    assert min(abs(piece.length - run), abs(length - piece.length - run)) < 1e-9
    return run


@pytest.mark.parametrize("name, gear", [("single_pivot", None), ("horst", None), ("horst", "34x10"),
                                        ("horst", "32x51"), ("split_pivot", None), ("floating_shock", "32x14")])
def test_chain_growth_matches_shapely_hull(name, gear):
    bike = bikes.bike(name)
    result = analyze(bike, gear=gear, steps=9)
    ring, cog = result.gear
    r_ring, r_cog = radius(ring), radius(cog)
    axles = bikes.brute_force(bike, result.curves.shock_stroke)[:, bike.index("rear_axle")]
    runs = np.array([upper_run_length(a, r_ring, r_cog) for a in axles])
    # polygon error ~ r (pi / n)^2 ~ 1e-5 mm of hull length; measured 3e-7 mm at n = 8000
    np.testing.assert_allclose(result.curves.chain_growth, runs - runs[0], rtol=0, atol=2e-5)
    assert abs(result.curves.chain_growth[-1]) > 1.0  # the test has something to measure


def test_chain_growth_sign_and_size_on_a_single_pivot():
    """A high single pivot grows the chain as it compresses (pulls the axle away from the BB)."""
    c = analyze(bikes.bike("single_pivot"), steps=5).curves
    assert c.chain_growth[0] == 0.0
    assert np.all(np.diff(c.chain_growth) > 0)


# ------------------------------------------------------------ chain line
@pytest.mark.parametrize("ring, cog", [(32, 10), (32, 51), (30, 30), (40, 12), (28, 45)])
def test_chain_line_is_the_upper_external_tangent(ring, cog):
    rng = np.random.default_rng(ring * 100 + cog)
    axle = np.c_[rng.uniform(-470, -400, 50), rng.uniform(-80, 150, 50)]
    r_ring, r_cog = radius(ring), radius(cog)
    line = chain_line(axle, r_ring, r_cog)
    d = line.direction
    np.testing.assert_allclose(np.hypot(*d.T), 1.0, atol=1e-12)
    assert np.all(d[:, 0] > 0)  # chain runs forward, from the cog to the chainring

    def signed(p):  # left of the direction (upwards) positive
        rel = p - line.cog_point
        return d[:, 0] * rel[:, 1] - d[:, 1] * rel[:, 0]

    # both centres below the line (upper tangent) at distance = radius
    np.testing.assert_allclose(signed(np.zeros_like(axle)), -r_ring, atol=1e-9)
    np.testing.assert_allclose(signed(axle), -r_cog, atol=1e-9)
    # tangent points lie on their circles and on the line
    np.testing.assert_allclose(np.hypot(*line.ring_point.T), r_ring, atol=1e-9)
    np.testing.assert_allclose(np.hypot(*(line.cog_point - axle).T), r_cog, atol=1e-9)
    np.testing.assert_allclose(signed(line.ring_point), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.hypot(*(line.ring_point - line.cog_point).T), line.span, atol=1e-9)
    np.testing.assert_allclose(line.gamma, np.arctan2(d[:, 1], d[:, 0]), atol=1e-12)
    assert np.all(line.cog_point[:, 1] > axle[:, 1] - r_cog)  # upper half region


def test_sprocket_radius_formula():
    # pitch radius of a 32 tooth ring: 12.7 / (2 sin(pi/32)) = 12.7 / 0.196034 = 64.7846 mm
    assert sprocket_radius(32) == pytest.approx(64.78459, abs=1e-5)
    assert Drivetrain((32,), (10,), pitch=12.0).radius(10) == pytest.approx(12.0 / (2 * math.sin(math.pi / 10)))


# ------------------------------------------------------------ kickback
def test_pedal_kickback_by_hand():
    """(growth + r_cog * rearward / R_rear) / r_ring in degrees, at full stroke of the single pivot."""
    bike = bikes.bike("single_pivot")
    result = analyze(bike, gear="32x24", steps=5)
    r_ring, r_cog, big_r = radius(32), radius(24), 372.0
    axle = bikes.brute_force(bike, [0.0, bike.shock.stroke])[:, bike.index("rear_axle")]
    growth = upper_run_length(axle[1], r_ring, r_cog) - upper_run_length(axle[0], r_ring, r_cog)
    rearward = axle[0][0] - axle[1][0]
    expected = math.degrees((growth + r_cog * rearward / big_r) / r_ring)
    assert result.curves.pedal_kickback[-1] == pytest.approx(expected, abs=1e-4)
    assert expected > 0  # crank pulled backwards


# ------------------------------------------------------------ force metrics
def tangent_below(c1, r1, c2, r2):
    """Lower external tangent of circles (c1, r1), (c2, r2), c2 ahead: (unit upward normal n, offset k) with n.p = k."""
    d = np.asarray(c2, float) - np.asarray(c1, float)
    dist = np.hypot(*d)
    u = d / dist
    # n.c1 - r1 = n.c2 - r2 = k  =>  n.d = r2 - r1
    cos = (r2 - r1) / dist
    sin = math.sqrt(1 - cos * cos)
    n = cos * u + sin * np.array([-u[1], u[0]])  # the one pointing up (left of forward)
    return n, float(n @ c1 - r1)


def my_ground(bike, axle, attitude):
    """(rear contact, front contact, along, normal) from the wheels, built here."""
    front = bike.point("front_axle")
    rr, rf = bike.wheels.rear_radius, bike.wheels.front_radius
    if attitude == "level":
        normal = np.array([0.0, 1.0])
        rear_c = axle - rr * normal
        front_c = np.array([front[0], rear_c[1]])
    else:
        normal, _ = tangent_below(axle, rr, front, rf)
        rear_c = axle - rr * normal
        front_c = front - rf * normal
    along = np.array([normal[1], -normal[0]])
    return rear_c, front_c, along, normal


def intersect(p, d, q, e):
    den = d[0] * e[1] - d[1] * e[0]
    t = ((q - p)[0] * e[1] - (q - p)[1] * e[0]) / den
    return p + t * d


def pole(bike, pts, body):
    """Instant centre of ``body`` relative to the frame from the links' geometry: a point or a direction.

    Returns (point, None) or (None, direction) when at infinity.
    """
    P = {n: pts[bike.index(n)] for n in bike.point_names}
    if body in ("swingarm", "chainstay") and "horst_pivot" not in P:
        return P["main_pivot"], None  # pinned to the frame
    if body == "seatstay" and "horst_pivot" not in P:  # split pivot: chainstay line x rocker line
        a, b = ("main_pivot", "rear_axle"), ("rocker_pivot", "rocker_stay")
    else:  # four-bar coupler: chainstay line x rocker line
        a, b = ("main_pivot", "horst_pivot"), ("rocker_pivot", "rocker_stay")
    d1, d2 = P[a[1]] - P[a[0]], P[b[1]] - P[b[0]]
    if abs(d1[0] * d2[1] - d1[1] * d2[0]) < 1e-12 * np.hypot(*d1) * np.hypot(*d2):
        return None, d1
    return intersect(P[a[0]], d1, P[b[0]], d2), None


def construction(bike, pts, gear, attitude):
    """Anti-squat and anti-rise (%) by the line constructions, from positions ``pts`` (n, 2)."""
    axle = pts[bike.index("rear_axle")]
    r_ring, r_cog = radius(gear[0]), radius(gear[1])
    line = chain_line(axle, r_ring, r_cog)  # verified separately (test_chain_line_...)
    rear_c, front_c, along, normal = my_ground(bike, axle, attitude)
    wb = (front_c - rear_c) @ along
    h_cg = (bike.mass_centre - rear_c) @ normal

    def height_at_front(x):
        rel = x - rear_c
        return (rel @ normal) / (rel @ along) * wb

    ic, towards = pole(bike, pts, bike.axle_body.name)
    towards = ic - axle if ic is not None else towards
    x = intersect(line.cog_point, line.direction, axle, towards)
    squat = 100.0 * height_at_front(x) / h_cg
    bc, bdir = pole(bike, pts, bike.brake_link)
    if bc is not None:
        rise = 100.0 * height_at_front(bc) / h_cg
    else:
        rise = 100.0 * (bdir @ normal) / (bdir @ along) * wb / h_cg
    return squat, rise


CASES = [("single_pivot", None), ("horst", None), ("horst", "34x45"), ("parallel_four_bar", None),
         ("split_pivot", "32x12"), ("floating_shock", None)]


@pytest.mark.parametrize("attitude", ["level", "pitch"])
@pytest.mark.parametrize("name, gear", CASES)
def test_anti_squat_and_anti_rise_match_line_constructions(name, gear, attitude):
    bike = bikes.bike(name)
    result = analyze(bike, gear=gear, steps=7, attitude=attitude)
    c = result.curves
    pts = bikes.brute_force(bike, c.shock_stroke)
    for k in range(len(c.shock_stroke)):
        squat, rise = construction(bike, pts[k], result.gear, attitude)
        assert c.anti_squat[k] == pytest.approx(squat, rel=1e-7, abs=1e-7), k
        assert c.anti_rise[k] == pytest.approx(rise, rel=1e-7, abs=1e-7), k


@pytest.mark.parametrize("attitude", ["level", "pitch"])
@pytest.mark.parametrize("name", ["horst", "split_pivot", "single_pivot"])
def test_library_constructions_agree_with_virtual_work(name, attitude):
    """The library's own construction functions against its virtual-work curves."""
    bike = bikes.bike(name)
    result = analyze(bike, steps=9, attitude=attitude)
    sol, c = result.solution, result.curves
    axle, v = sol["rear_axle"], sol.velocity("rear_axle")
    ring, cog = result.gear
    line = chain_line(axle, sprocket_radius(ring), sprocket_radius(cog))
    w = bike.wheels
    gr = ground(axle, bike.point(w.front_axle), w.rear_radius, w.front_radius, bike.mass_centre, attitude=attitude)
    ic = np.stack([c.ic_x, c.ic_y], axis=-1)
    squat, _ = anti_squat_construction(axle, ic, line.cog_point, line.direction, gr, axle_velocity=v)
    np.testing.assert_allclose(c.anti_squat, squat, rtol=1e-8, atol=1e-8)
    bc = brake_centre(axle, v, sol.body_omega(bike.brake_link))
    np.testing.assert_allclose(c.anti_rise, anti_rise_construction(bc, gr), rtol=1e-8, atol=1e-8)


def carried(bike, p0, p1, body, point):
    """Where ``point`` (given at configuration p0) goes when ``body`` moves rigidly from p0 to p1."""
    names = bike.body(body).points
    i, j = bike.index(names[0]), bike.index(names[1])

    def frame(P):
        u = (P[j] - P[i]) / np.hypot(*(P[j] - P[i]))
        return P[i], u, np.array([-u[1], u[0]])

    a, u, v = frame(p0)
    local = np.array([(point - a) @ u, (point - a) @ v])
    a1, u1, v1 = frame(p1)
    return a1 + local[0] * u1 + local[1] * v1


@pytest.mark.parametrize("attitude", ["level", "pitch"])
@pytest.mark.parametrize("name, gear", CASES)
def test_force_metrics_by_work_over_a_finite_displacement(name, gear, attitude):
    """Apply the forces of the definitions and measure their work when the mechanism moves s -> s +- h.

    Anti-squat: chain tension T = 1 N at the cog's tangent point towards the
    chainring's, traction F = T r_cog / R_rear forwards along the ground at
    the contact patch, the rear wheel turning with the axle-carrying body
    (any wheel rotation does no net work: the wheel is in torque balance);
    load transfer dN = F h_cg / wb upwards at the contact patch.
    Anti-rise: the wheel locked to the caliper body; braking force B = 1 N
    rearwards at the contact patch, rear unloading dN = B h_cg / wb.
    """
    bike = bikes.bike(name)
    result = analyze(bike, gear=gear, steps=5, attitude=attitude)
    c = result.curves
    r_cog = radius(result.gear[1])
    big_r = bike.wheels.rear_radius
    for k, s in enumerate(c.shock_stroke):
        # a small finite displacement s -> s + dq of the brute-force mechanism; at the ends of
        # the stroke, second-order one-sided stencils
        if s - H < 0:
            offsets, weights = [0.0, H, 2 * H], np.array([-3.0, 4.0, -1.0]) / (2 * H)
        elif s + H > bike.shock.stroke:
            offsets, weights = [-2 * H, -H, 0.0], np.array([1.0, -4.0, 3.0]) / (2 * H)
        else:
            offsets, weights = [-H, 0.0, H], np.array([-1.0, 0.0, 1.0]) / (2 * H)
        p, *stencil = bikes.brute_force(bike, [s] + [s + o for o in offsets])
        axle = p[bike.index("rear_axle")]
        line = chain_line(axle, radius(result.gear[0]), r_cog)
        rear_c, front_c, along, normal = my_ground(bike, axle, attitude)
        wb = (front_c - rear_c) @ along
        h_cg = (bike.mass_centre - rear_c) @ normal

        def work(force, point, body):
            """Generalised force (N) of ``force`` at ``point`` carried by ``body``: positive compresses."""
            moved = sum(w * carried(bike, p, q, body, point) for w, q in zip(weights, stencil))
            return force @ moved

        traction = r_cog / big_r
        drive = work(line.direction, line.cog_point, bike.axle_body.name) + \
            work(traction * along, rear_c, bike.axle_body.name)
        transfer = work(traction * h_cg / wb * normal, rear_c, bike.axle_body.name)
        assert c.anti_squat[k] == pytest.approx(100.0 * -drive / transfer, rel=2e-6, abs=1e-5), k
        braking = work(-along, rear_c, bike.brake_link)
        unload = work(-h_cg / wb * normal, rear_c, bike.brake_link)
        assert c.anti_rise[k] == pytest.approx(100.0 * braking / -unload, rel=2e-6, abs=1e-5), k


def test_anti_squat_hand_computed_single_pivot():
    """Main pivot on the chain line of a 32x32 gear: the construction point is the pivot itself.

    Axle (-430, 0), R = 372: contact (-430, -372); pivot (-60, r)
    (the chain line of equal sprockets is y = r, r = 64.7846 mm).  Line contact -> pivot:
    slope (r + 372) / 370; over the front contact (x = 800, wb = 1230) it is
    1230 * slope high; h_cg = 1080 + 372 = 1452.  The caliper is on the
    swingarm, so anti-rise uses the same point.
    """
    r = 12.7 / (2 * math.sin(math.pi / 32))
    data = bikes.single_pivot(points={"main_pivot": [-60.0, r], "rear_axle": [-430.0, 0.0],
                                      "shock_swingarm": [-120.0, 260.0], "shock_frame": [150.0, 200.0],
                                      "front_axle": [800.0, 0.0]},
                              shock={"stroke": 20.0}, drivetrain={"chainrings": [32], "cogs": [32]})
    expected = 100.0 * 1230.0 * (r + 372.0) / 370.0 / 1452.0  # = 100.0009 %
    c = analyze(bikes.Bike.from_dict(data), steps=3).curves
    assert c.anti_squat[0] == pytest.approx(expected, rel=1e-10)
    assert c.anti_rise[0] == pytest.approx(expected, rel=1e-10)
    assert expected == pytest.approx(100.0009, abs=1e-4)


def test_anti_squat_hand_computed_pitch_equals_level_when_axles_level():
    """Equal radii and both axles at the same height: the pitch ground is the level ground."""
    data = bikes.single_pivot(points={"rear_axle": [-432.0, 30.0]})
    bike = bikes.Bike.from_dict(data)
    level = analyze(bike, steps=3, attitude="level").curves
    pitch = analyze(bike, steps=3, attitude="pitch").curves
    assert pitch.anti_squat[0] == pytest.approx(level.anti_squat[0], rel=1e-9)
    assert pitch.anti_rise[0] == pytest.approx(level.anti_rise[0], rel=1e-9)
    assert abs(pitch.anti_squat[-1] - level.anti_squat[-1]) > 0.1  # differ once the axle moves


@pytest.mark.parametrize("rear_r, front_r", [(372.0, 372.0), (360.0, 380.0), (380.0, 350.0)])
def test_pitch_ground_is_tangent_to_both_wheels(rear_r, front_r):
    rng = np.random.default_rng(3)
    axle = np.c_[rng.uniform(-460, -400, 20), rng.uniform(-40, 160, 20)]
    front = np.array([800.0, 30.0])
    centre = np.array([330.0, 1080.0])
    gr = ground(axle, front, rear_r, front_r, centre, attitude="pitch")
    n = gr.normal
    np.testing.assert_allclose(np.hypot(*n.T), 1.0, atol=1e-12)
    assert np.all(n[:, 1] > 0)  # upwards
    offset = np.sum(gr.rear_contact * n, axis=-1)  # the line: n.p = offset
    np.testing.assert_allclose(np.sum(axle * n, axis=-1) - offset, rear_r, atol=1e-9)
    np.testing.assert_allclose(front @ n.T - offset, front_r, atol=1e-9)
    np.testing.assert_allclose(np.sum(gr.front_contact * n, axis=-1) - offset, 0.0, atol=1e-9)
    np.testing.assert_allclose(np.hypot(*(gr.front_contact - front).T), front_r, atol=1e-9)
    np.testing.assert_allclose(np.sum(gr.along * n, axis=-1), 0.0, atol=1e-12)
    np.testing.assert_allclose(gr.wheelbase, np.hypot(*(gr.front_contact - gr.rear_contact).T), atol=1e-9)
    np.testing.assert_allclose(gr.cg_height, centre @ n.T - offset, atol=1e-9)
    # against the tangent built here
    for k in range(len(axle)):
        mine, off = tangent_below(axle[k], rear_r, front, front_r)
        np.testing.assert_allclose(n[k], mine, atol=1e-12)


def test_level_ground():
    axle = np.array([[-430.0, 40.0]])
    gr = ground(axle, np.array([800.0, 30.0]), 372.0, 360.0, np.array([330.0, 1080.0]), attitude="level")
    np.testing.assert_allclose(gr.rear_contact, [[-430.0, -332.0]])
    np.testing.assert_allclose(gr.front_contact, [[800.0, -332.0]])
    np.testing.assert_allclose(gr.wheelbase, [1230.0])
    np.testing.assert_allclose(gr.cg_height, [1412.0])
    with pytest.raises(UsageError, match="attitude"):
        ground(axle, np.array([800.0, 30.0]), 372.0, 360.0, np.array([330.0, 1080.0]), attitude="uphill")


# ------------------------------------------------------------ summary
def _fd_lr(bike, s):
    """Leverage ratio from brute-force positions (Richardson, one-sided at the ends)."""
    def d(h):
        if s - 2 * h < 0:
            p = bikes.brute_force(bike, [s, s + h, s + 2 * h])[:, bike.index("rear_axle"), 1]
            return (-3 * p[0] + 4 * p[1] - p[2]) / (2 * h)
        if s + 2 * h > bike.shock.stroke:
            p = bikes.brute_force(bike, [s - 2 * h, s - h, s])[:, bike.index("rear_axle"), 1]
            return (p[0] - 4 * p[1] + 3 * p[2]) / (2 * h)
        p = bikes.brute_force(bike, [s - h, s + h])[:, bike.index("rear_axle"), 1]
        return (p[1] - p[0]) / (2 * h)
    return (4 * d(H / 2) - d(H)) / 3


@pytest.mark.parametrize("name", ["horst", "single_pivot"])
def test_summary_values(name):
    bike = bikes.bike(name, shock={"sag": 0.27})  # sag off the grid
    result = analyze(bike, steps=31)
    summary = result.summary
    full, sag = bike.shock.stroke, 0.27 * bike.shock.stroke
    lr0, lr_sag, lr1 = (_fd_lr(bike, s) for s in (0.0, sag, full))
    assert summary["leverage_ratio_start"] == pytest.approx(lr0, abs=1e-7)
    assert summary["leverage_ratio_sag"] == pytest.approx(lr_sag, abs=1e-7)
    assert summary["leverage_ratio_end"] == pytest.approx(lr1, abs=1e-7)
    assert summary["progression"] == pytest.approx(100.0 * (lr0 - lr1) / lr0, abs=1e-5)
    y = bikes.brute_force(bike, [0.0, sag, full])[:, bike.index("rear_axle")]
    assert summary["wheel_travel"] == pytest.approx(y[2, 1] - y[0, 1], abs=1e-7)
    at = summary["at_sag"]
    assert set(at) == set(CURVE_NAMES)
    assert at["shock_stroke"] == pytest.approx(sag, abs=1e-12)
    assert at["wheel_travel"] == pytest.approx(y[1, 1] - y[0, 1], abs=1e-7)
    assert at["axle_x"] == pytest.approx(y[1, 0], abs=1e-7)
    # every value at sag equals the curves of a grid that samples the sag exactly
    exact = analyze(bikes.bike(name, shock={"sag": 0.3}), steps=11)  # 0.3 of the stroke is grid point 3
    k = 3
    assert exact.curves.shock_stroke[k] == pytest.approx(exact.bike.shock.sag_stroke, abs=1e-12)
    for key, value in exact.summary["at_sag"].items():
        assert value == pytest.approx(float(getattr(exact.curves, key)[k]), rel=1e-9, abs=1e-9), key


def test_gear_table_covers_every_gear_at_sag():
    bike = bikes.bike("horst")
    result = analyze(bike, steps=11)
    rows = result.summary["gears"]
    assert [tuple(r["gear"]) for r in rows] == [(r, c) for r in (32, 34) for c in bikes.CASSETTE]
    for row in rows[::7]:
        other = analyze(bike, gear=tuple(row["gear"]), steps=11)
        assert row["anti_squat"] == pytest.approx(other.at_sag["anti_squat"], rel=1e-12)
        assert row["pedal_kickback"] == pytest.approx(other.at_sag["pedal_kickback"], rel=1e-12)


@pytest.mark.parametrize("cogs, expected", [((51, 10, 24, 12, 45), 24), ((10, 12, 14, 16), 14),
                                            ((11,), 11), ((42, 10), 42)])
def test_default_gear_is_first_chainring_and_middle_cog(cogs, expected):
    assert Drivetrain((34, 30), cogs).default_gear() == (34, expected)
    bike = bikes.bike("single_pivot", drivetrain={"chainrings": [34, 30], "cogs": list(cogs)})
    assert analyze(bike, steps=3).gear == (34, expected)


# ------------------------------------------------------------ outputs
def test_json_schema():
    bike = bikes.bike("parallel_four_bar")  # IC at infinity at top-out -> null
    result = analyze(bike, steps=6)
    text = result.to_json()

    def no_constants(token):
        raise AssertionError(f"non-JSON constant {token} in output")

    doc = json.loads(text, parse_constant=no_constants)
    assert list(doc) == ["bike", "gear", "attitude", "fork", "sprocket_radius", "summary", "curves"]
    assert doc["bike"] == "test parallel four-bar"
    assert doc["gear"] == [32, 24]
    assert doc["attitude"] == "level"
    assert list(doc["curves"]) == ["shock_stroke", "wheel_travel", "axle_x", "axle_y", "leverage_ratio", "ic_x",
                                   "ic_y", "chain_growth", "pedal_kickback", "anti_squat", "anti_rise", "frame_pitch"]
    assert doc["sprocket_radius"] == "exact"
    for key, values in doc["curves"].items():
        assert len(values) == 6, key
    assert doc["curves"]["ic_x"][0] is None and doc["curves"]["ic_y"][0] is None
    assert all(isinstance(v, float) for v in doc["curves"]["ic_x"][1:])
    np.testing.assert_allclose(doc["curves"]["shock_stroke"], np.linspace(0, 45.0, 6))
    summary = doc["summary"]
    for key in ("wheel_travel", "leverage_ratio_start", "leverage_ratio_sag", "leverage_ratio_end",
                "progression", "at_sag", "gears"):
        assert key in summary, key
    assert set(summary["at_sag"]) == set(CURVE_NAMES)
    assert len(summary["gears"]) == 2 * len(bikes.CASSETTE)
    assert set(summary["gears"][0]) >= {"gear", "anti_squat", "pedal_kickback"}
    assert doc["curves"]["wheel_travel"][-1] == pytest.approx(summary["wheel_travel"])


def test_csv_has_one_column_per_curve():
    result = analyze(bikes.bike("parallel_four_bar"), steps=6, attitude="pitch")
    rows = list(csv.reader(io.StringIO(result.to_csv())))
    header, body = rows[0], rows[1:]
    assert len(header) == len(CURVE_NAMES)
    for column, name in zip(header, CURVE_NAMES):
        assert column.split(" ")[0] == name
    assert len(body) == 6 and all(len(r) == len(CURVE_NAMES) for r in body)
    ic_x = header.index(next(h for h in header if h.startswith("ic_x")))
    assert body[0][ic_x] == ""  # undefined -> empty
    for r, k in zip(body, range(6)):
        assert float(r[0]) == pytest.approx(result.curves.shock_stroke[k])
        assert float(r[CURVE_NAMES.index("anti_squat")]) == pytest.approx(result.curves.anti_squat[k])


@pytest.mark.parametrize("attitude", ["level", "pitch"])
def test_split_pivot_anti_squat_does_not_depend_on_which_body_carries_the_axle(attitude):
    """Listing the seatstay first makes it the axle body: another IC, the same anti-squat and anti-rise."""
    data = bikes.split_pivot()
    swapped = bikes.merge(data, {"links": [data["links"][1], data["links"][0], data["links"][2]]})
    a = analyze(bikes.Bike.from_dict(data), steps=9, attitude=attitude).curves
    b = analyze(bikes.Bike.from_dict(swapped), steps=9, attitude=attitude).curves
    assert bikes.Bike.from_dict(swapped).axle_body.name == "seatstay"
    assert np.max(np.abs(a.ic_x - b.ic_x)) > 10.0  # different bodies, different instant centres
    np.testing.assert_allclose(b.anti_squat, a.anti_squat, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.anti_rise, a.anti_rise, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.leverage_ratio, a.leverage_ratio, rtol=1e-12)
