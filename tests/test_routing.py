"""Chain routing through idlers and gearboxes, each number against an independent computation.

* run length: a shapely convex hull of finely polygonised sprockets (``over``
  idlers: the tension run is part of the hull), and, for ``under`` idlers, a
  brute-force tangent solve (scipy ``fsolve`` on the tangency conditions);
* an idler concentric with a single pivot: growth ``(r_idler - r_cog) x
  swingarm rotation`` (zero when idler and cog are the same size);
* the exact run-length rate against finite differences of the run length;
  anti-squat against the virtual work of the stated forces over a finite
  displacement of the brute-force mechanism; the pulley theorem (chain forces
  at the idler centres do the work ``-T dL``);
* the line construction with the last span as chain line (frame idlers only);
* kickback linear in the gearbox ratio, anti-squat independent of it;
* a bike without idlers routed through the routing stage gives today's numbers;
* pivot maps: the zero line stays the 100 % anti-squat line with swingarm idlers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Point

import bikes
from linkage import examples
from linkage.analysis import analyze
from linkage.anti_squat import anti_squat_construction
from linkage.bike import Bike
from linkage.chain import chain_growth, chain_line
from linkage.ground import ground
from linkage.kinematics.solver import solve
from linkage.pivots import pivot_torque
from linkage.routing import chain_run, length_rate, run_growth, signed_radii

ROUTED_EXAMPLES = ("high_pivot_idler", "high_pivot_four_bar", "downhill_idler", "gearbox")


def radius(teeth, pitch=12.7):
    return pitch / (2.0 * math.sin(math.pi / teeth))


def sprockets(bike, gear):
    """(names of centre points or None for the BB, pitch radii, sides) of the run, front to cog."""
    d = bike.drivetrain
    names = [d.output] + [i.point for i in d.idlers] + [bike.wheels.rear_axle]
    radii = [radius(gear[0])] + [radius(i.teeth) for i in d.idlers] + [radius(gear[1])]
    return names, np.array(radii), [i.side for i in d.idlers]


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def centres_of(bike, pts, names):
    return np.array([np.zeros(2) if n is None else pts[bike.index(n)] for n in names])


# ------------------------------------------------ independent run lengths
def hull_run(centres, radii, n=8000):
    """Hull-boundary length from the front sprocket's point at -45 degrees, over the top, to the cog's rear point.

    Every sprocket is a polygon of ``n`` vertices; the chain is the convex
    hull (valid when every idler is ``over`` and sticks out of the straight
    run).  The marked points are polygon vertices that lie on the hull.
    """
    t = 2.0 * np.pi * np.arange(n) / n
    polys = [c + r * np.c_[np.cos(t), np.sin(t)] for c, r in zip(centres, radii)]
    ring = MultiPoint(np.vstack(polys)).convex_hull.exterior
    coords = np.asarray(ring.coords)
    top = Point(coords[np.argmax(coords[:, 1])])
    length = ring.length
    a = ring.project(Point(polys[0][7 * n // 8]))  # the front sprocket at -45 degrees
    b = ring.project(Point(polys[-1][n // 2]))     # the cog's rearmost point
    d_top = ring.project(top)
    forward = (b - a) % length
    return forward if (d_top - a) % length < forward else length - forward


def fsolve_run(centres, rho):
    """Run length (up to a constant) by solving each span's tangency conditions numerically.

    Tangent points ``p = c + |r| (cos a, sin a)``; a span from ``p_i`` to
    ``p_j`` is tangent to both circles when it is perpendicular to both
    radii; the branch is picked from a start guess on the chain's side.  The
    length adds the arcs between consecutive tangent points on the idlers and
    the arcs from fixed directions on the front sprocket (to +x) and the cog
    (from -x), walked in each sprocket's wrap sense.
    """
    from scipy.optimize import fsolve

    k = len(centres)
    pts_out, pts_in = [], []
    for i in range(k - 1):
        ci, cj, ri, rj = centres[i], centres[i + 1], rho[i], rho[i + 1]
        d = cj - ci
        base = math.atan2(d[1], d[0])
        # guess: walking from i to j, a sprocket with rho > 0 lies left of the chain, so its tangent
        # point is on the right of the centre line (angle base - 90 degrees); rho < 0: on the left
        gi = base - (math.pi / 2 if ri > 0 else -math.pi / 2)
        gj = base - (math.pi / 2 if rj > 0 else -math.pi / 2)

        def eqs(x):
            pi = ci + abs(ri) * np.array([math.cos(x[0]), math.sin(x[0])])
            pj = cj + abs(rj) * np.array([math.cos(x[1]), math.sin(x[1])])
            s = pj - pi
            return [s @ (pi - ci), s @ (pj - cj)]

        a, b = fsolve(eqs, [gi, gj], xtol=1e-12)
        pts_out.append((a, ci + abs(ri) * np.array([math.cos(a), math.sin(a)])))
        pts_in.append((b, cj + abs(rj) * np.array([math.cos(b), math.sin(b)])))
    total = sum(np.hypot(*(q[1] - p[1])) for p, q in zip(pts_out, pts_in))
    for j in range(1, k - 1):  # idlers: arc between arrival and departure, in the wrap sense
        da = pts_out[j][0] - pts_in[j - 1][0]
        sense = 1.0 if rho[j] > 0 else -1.0
        total += abs(rho[j]) * ((sense * da) % (2 * math.pi))
    # front sprocket: from angle 0, counter-clockwise to the departure point; cog: from arrival to angle pi
    total += abs(rho[0]) * (pts_out[0][0] % (2 * math.pi))
    total += abs(rho[-1]) * ((math.pi - pts_in[-1][0]) % (2 * math.pi))
    return total


@pytest.mark.parametrize("name", ["high_pivot_idler", "swingarm_idler"])
def test_growth_matches_shapely_hull_of_over_idlers(name):
    bike = bikes.bike(name)
    result = analyze(bike, steps=7)
    names, radii, sides = sprockets(bike, result.gear)
    assert set(sides) == {"over"}
    pts = bikes.brute_force(bike, result.curves.shock_stroke)
    runs = np.array([hull_run(centres_of(bike, p, names), radii) for p in pts])
    np.testing.assert_allclose(result.curves.chain_growth, runs - runs[0], rtol=0, atol=5e-5)
    assert abs(result.curves.chain_growth[-1]) > 1.0


@pytest.mark.parametrize("name", ["high_pivot_idler", "high_pivot_four_bar", "downhill_idler"])
def test_examples_growth_matches_shapely_hull(name):
    bike = examples.load(name)
    result = analyze(bike, steps=5, gear="32x14")
    names, radii, _ = sprockets(bike, result.gear)
    sol = solve(bike, result.curves.shock_stroke)
    runs = np.array([hull_run(centres_of(bike, p, names), radii) for p in sol.points])
    np.testing.assert_allclose(result.curves.chain_growth, runs - runs[0], rtol=0, atol=5e-5)


def test_under_idler_growth_matches_tangent_solve():
    bike = bikes.bike("under_idler")
    result = analyze(bike, steps=7)
    names, radii, sides = sprockets(bike, result.gear)
    assert "under" in sides
    rho = signed_radii(radii, sides)
    pts = bikes.brute_force(bike, result.curves.shock_stroke)
    runs = np.array([fsolve_run(centres_of(bike, p, names), rho) for p in pts])
    np.testing.assert_allclose(result.curves.chain_growth, runs - runs[0], rtol=0, atol=1e-7)
    assert abs(result.curves.chain_growth[-1]) > 1.0


def test_tangent_spans_touch_both_circles_on_the_chain_side():
    bike = bikes.bike("under_idler")
    run = analyze(bike, steps=5).curves.chain
    c, rho, u = run.centres, run.radii, run.directions
    for end, centre, r in ((run.starts, c[..., :-1, :], rho[..., :-1]), (run.ends, c[..., 1:, :], rho[..., 1:])):
        rel = end - centre
        np.testing.assert_allclose(np.hypot(rel[..., 0], rel[..., 1]), np.abs(r), atol=1e-9)
        np.testing.assert_allclose(np.sum(rel * u, axis=-1), 0.0, atol=1e-9)  # perpendicular: tangent
        side = np.sign(u[..., 0] * rel[..., 1] - u[..., 1] * rel[..., 0])  # centre left of the chain: rho > 0
        assert np.all(side == -np.sign(r))
    np.testing.assert_allclose(np.hypot(*np.moveaxis(run.ends - run.starts, -1, 0)), run.spans, atol=1e-9)
    assert np.all(run.wraps > 0)


# ----------------------------------------------------- concentric idlers
@pytest.mark.parametrize("idler_teeth, cog", [(16, 24), (24, 24), (20, 12)])
def test_idler_concentric_with_a_single_pivot(idler_teeth, cog):
    data = bikes.with_idlers(bikes.single_pivot(), [("main_pivot", idler_teeth, "over")])
    bike = Bike.from_dict(data)
    result = analyze(bike, steps=9, gear=f"32x{cog}")
    pts = bikes.brute_force(bike, result.curves.shock_stroke)
    arm = pts[:, bike.index("rear_axle")] - pts[:, bike.index("main_pivot")]
    phi = np.unwrap(np.arctan2(arm[:, 1], arm[:, 0]))
    expected = (radius(idler_teeth) - radius(cog)) * (phi - phi[0])
    np.testing.assert_allclose(result.curves.chain_growth, expected, rtol=0, atol=1e-9)
    if idler_teeth == cog:
        assert np.max(np.abs(result.curves.chain_growth)) < 1e-9
    else:
        assert np.max(np.abs(result.curves.chain_growth)) > 0.5


# ------------------------------------------------------ without idlers
@pytest.mark.parametrize("name, gear", [("single_pivot", None), ("horst", "34x10"), ("floating_shock", "32x51")])
def test_a_bike_routed_through_the_bb_gives_todays_numbers(name, gear):
    plain = bikes.bike(name)
    routed = Bike.from_dict(bikes.with_idlers(bikes.data(name), [], points={"bb": (0.0, 0.0)}, frame=["bb"],
                                              output="bb"))
    assert routed.drivetrain.routed and not plain.drivetrain.routed
    for attitude in ("level", "pitch"):
        a = analyze(plain, gear=gear, steps=21, attitude=attitude)
        b = analyze(routed, gear=gear, steps=21, attitude=attitude)
        for k in a.curves:
            np.testing.assert_allclose(b.curves[k], a.curves[k], rtol=1e-10, atol=1e-9, err_msg=k)
        np.testing.assert_allclose([r["anti_squat"] for r in b.gear_table], [r["anti_squat"] for r in a.gear_table],
                                   rtol=1e-10)


def test_two_sprocket_run_is_the_chain_line():
    rng = np.random.default_rng(3)
    axle = np.c_[rng.uniform(-460, -400, 50), rng.uniform(-20, 120, 50)]
    r1, r2 = rng.uniform(40, 80, 50), rng.uniform(20, 100, 50)
    line = chain_line(axle, r1, r2)
    run = chain_run(np.stack([np.zeros_like(axle), axle], axis=-2), np.stack([r1, r2], axis=-1))
    np.testing.assert_allclose(run.spans[:, 0], line.span, atol=1e-9)
    np.testing.assert_allclose(run.direction, line.direction, atol=1e-12)
    np.testing.assert_allclose(run.cog_point, line.cog_point, atol=1e-9)
    line0, run0 = chain_line(axle[:1], r1, r2), chain_run(np.stack([np.zeros_like(axle[:1]), axle[:1]], axis=-2),
                                                          np.stack([r1, r2], axis=-1))
    np.testing.assert_allclose(run_growth(run, run0), chain_growth(line, line0, r1, r2), atol=1e-9)


# ------------------------------------------- exact rate, virtual work
def locked_length(bike, sol, gear):
    """Run length since sample 0 with the cog locked to the axle-carrying body (growth + r_cog x its rotation)."""
    c = analyze_at(bike, sol, gear)
    body = bike.axle_body.points
    p, q = (sol.points[:, bike.index(n)] for n in (body[0], body[1]))
    ang = np.unwrap(np.arctan2(*(q - p).T[::-1]))
    return c.chain_growth + radius(gear[1]) * (ang - ang[0])


def analyze_at(bike, sol, gear, attitude="level"):
    from linkage.curves import rear_curves, rear_state

    return rear_curves(bike, rear_state(bike, sol), gear=gear, attitude=attitude)


CASES = [("high_pivot_idler", None), ("swingarm_idler", None), ("under_idler", "32x21"),
         ("gearbox_single_pivot", None)]


@pytest.mark.parametrize("name, gear", CASES)
def test_exact_length_rate_against_finite_differences(name, gear):
    bike = bikes.bike(name)
    gear = bike.gear(gear)
    h = 1e-4
    for s in (3.0, 20.0, bike.shock.stroke - 3.0):
        sol = solve(bike, [0.0, s - h, s, s + h])
        L = locked_length(bike, sol, gear)
        fd = (L[3] - L[1]) / (2 * h)
        from linkage.curves import rear_state

        from linkage.routing import route_stage
        state = rear_state(bike, sol)
        stage = route_stage(bike, state, (4,), radius(gear[0]), radius(gear[1]))
        assert stage.locked_rate[2] == pytest.approx(fd, abs=1e-6)
        # with the cog keeping its orientation: the growth's own derivative
        g = analyze_at(bike, sol, gear).chain_growth
        free = length_rate(stage.run, np.concatenate([np.zeros((4, 1, 2)),
                                                      *((state.idler_velocity,) if bike.drivetrain.idlers else ()),
                                                      state.axle_velocity[:, None, :]], axis=-2))
        assert free[2] == pytest.approx((g[3] - g[1]) / (2 * h), abs=1e-6)


@pytest.mark.parametrize("attitude", ["level", "pitch"])
@pytest.mark.parametrize("name, gear", CASES)
def test_anti_squat_is_the_virtual_work_of_the_forces(name, gear, attitude):
    """-T dL over a finite displacement of the brute-force mechanism, traction and load transfer on the
    contact patch moving with the axle-carrying body; T = 1."""
    bike = bikes.bike(name)
    gear = bike.gear(gear)
    R = bike.wheels.rear_radius
    h = 1e-3
    for s in (5.0, 25.0):
        pts = bikes.brute_force(bike, [0.0, s - h, s, s + h])
        sol = solve(bike, [0.0, s - h, s, s + h])
        exact = analyze_at(bike, sol, gear, attitude).anti_squat[2]
        L = locked_length(bike, sol, gear)
        g = ground(pts[2, bike.index("rear_axle")], bike.point("front_axle"), R, R, bike.mass_centre,
                   attitude=attitude)
        # contact patch as a point of the axle body: move it with the body's two first points
        body = bike.axle_body.points

        def contact(k):
            a, p, q = (pts[k, bike.index(n)] for n in ("rear_axle", body[0], body[1]))
            a2, p2, q2 = (pts[2, bike.index(n)] for n in ("rear_axle", body[0], body[1]))
            t = math.atan2(*(q - p)[::-1]) - math.atan2(*(q2 - p2)[::-1])
            rel = g.rear_contact - a2
            cos, sin = math.cos(t), math.sin(t)
            return a + np.array([cos * rel[0] - sin * rel[1], sin * rel[0] + cos * rel[1]])
        dC = (contact(3) - contact(1)) / (2 * h)
        f = radius(gear[1]) / R
        work_extend = -(-(L[3] - L[1]) / (2 * h) + f * dC @ g.along)  # chain + traction, extension positive
        work_compress = f * g.cg_height / g.wheelbase * (dC @ g.normal)
        assert exact == pytest.approx(100.0 * work_extend / work_compress, abs=1e-4)


@pytest.mark.parametrize("name", ["swingarm_idler", "under_idler", "downhill_idler"])
def test_pulley_theorem_forces_at_idler_centres_do_the_chain_work(name):
    """A free idler carries no torque: T along the last span at the cog plus T (u_out - u_in) at each
    moving idler's centre do the work -T dL/ds (cog locked to the axle body, front sprocket on the frame)."""
    bike = examples.load(name) if name == "downhill_idler" else bikes.bike(name)
    gear = bike.gear(None)
    sol = solve(bike, [0.0, 12.0, 30.0])
    from linkage.curves import rear_state
    from linkage.routing import route_stage

    state = rear_state(bike, sol)
    stage = route_stage(bike, state, (3,), radius(gear[0]), radius(gear[1]))
    run = stage.run
    v_axle, w = state.axle_velocity, state.axle_omega
    cog_v = v_axle + w[:, None] * np.stack([-(run.cog_point - state.axle)[:, 1], (run.cog_point - state.axle)[:, 0]],
                                           axis=-1)
    power = np.sum(run.direction * cog_v, axis=-1)
    forces = run.idler_forces(1.0)
    power = power + np.sum(forces * state.idler_velocity, axis=(-1, -2))
    np.testing.assert_allclose(power, -stage.locked_rate, rtol=1e-10, atol=1e-12)
    # and each idler's two span tensions have no moment about its centre
    starts, ends, u = run.starts, run.ends, run.directions
    for k in range(1, run.centres.shape[-2] - 1):
        c = run.centres[:, k]
        m_in = cross(ends[:, k - 1] - c, -u[:, k - 1])
        m_out = cross(starts[:, k] - c, u[:, k])
        np.testing.assert_allclose(m_in + m_out, 0.0, atol=1e-9)
        assert np.all(np.abs(m_in) > 1.0)


# ----------------------------------------------------- line construction
@pytest.mark.parametrize("name", ["high_pivot_idler", "high_pivot_four_bar", "gearbox"])
@pytest.mark.parametrize("attitude", ["level", "pitch"])
def test_line_construction_with_the_last_span_for_frame_idlers(name, attitude):
    bike = examples.load(name)
    a = analyze(bike, steps=21, attitude=attitude)
    c = a.curves
    axle = np.c_[c.axle_x, c.axle_y]
    ic = np.c_[c.ic_x, c.ic_y]
    v = a.solution.velocity(bike.wheels.rear_axle)
    pct, _ = anti_squat_construction(axle, ic, c.chain.cog_point, c.chain.direction, c.ground, axle_velocity=v)
    np.testing.assert_allclose(pct, c.anti_squat, rtol=1e-8, atol=1e-8)


def test_line_construction_fails_for_a_swingarm_idler():
    bike = examples.load("downhill_idler")
    a = analyze(bike, steps=11)
    c = a.curves
    v = a.solution.velocity(bike.wheels.rear_axle)
    pct, _ = anti_squat_construction(np.c_[c.axle_x, c.axle_y], np.c_[c.ic_x, c.ic_y], c.chain.cog_point,
                                     c.chain.direction, c.ground, axle_velocity=v)
    assert np.max(np.abs(pct - c.anti_squat)) > 5.0  # only the virtual-work value is defined


# -------------------------------------------------------------- gearbox
def test_kickback_linear_in_the_gearbox_ratio_and_anti_squat_unchanged():
    bike = examples.load("gearbox")
    ratios = bike.drivetrain.gearbox_ratios
    runs = [analyze(bike, steps=41, gearbox_ratio=i) for i in ratios]
    base = runs[0].curves.pedal_kickback / ratios[0]
    for i, a in zip(ratios, runs):
        np.testing.assert_allclose(a.curves.pedal_kickback, i * base, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(a.curves.anti_squat, runs[0].curves.anti_squat)
        np.testing.assert_array_equal(a.curves.chain_growth, runs[0].curves.chain_growth)
    # by hand: the crank turns i times the output sprocket's angle
    a = runs[0]
    r_front, r_cog = radius(a.gear[0]), radius(a.gear[1])
    c = a.curves
    hand = np.degrees(ratios[0] * (c.chain_growth + r_cog * (c.axle_x[0] - c.axle_x) / bike.wheels.rear_radius)
                      / r_front)
    np.testing.assert_allclose(c.pedal_kickback, hand, rtol=1e-12, atol=1e-12)
    assert analyze(bike).gearbox_ratio == ratios[0]
    rows = analyze(bike).gear_table
    assert len(rows) == len(bike.drivetrain.chainrings) * len(bike.drivetrain.cogs) * len(ratios)
    assert {r["gearbox_ratio"] for r in rows} == set(ratios)


def test_pivot_torque_tension_scales_with_the_gearbox_ratio():
    bike = examples.load("gearbox")
    P = np.array([[-10.0, 85.4], [50.0, 200.0]])
    t = [pivot_torque(bike, P, gearbox_ratio=i) for i in bike.drivetrain.gearbox_ratios]
    for i, r in zip(bike.drivetrain.gearbox_ratios, t):
        assert r.state.chain_tension == pytest.approx(i * 100.0 * 1000.0 / radius(30), rel=1e-12)
        np.testing.assert_allclose(r.torque, i / bike.drivetrain.gearbox_ratios[0] * t[0].torque, rtol=1e-10)
        np.testing.assert_allclose(r.anti_squat, t[0].anti_squat, rtol=1e-12)


# ----------------------------------------------------------- pivot maps
@pytest.mark.parametrize("name", ["high_pivot_idler", "downhill_idler", "high_pivot_four_bar"])
def test_zero_line_is_100_percent_anti_squat_with_idlers(name):
    bike = examples.load(name)
    res = pivot_torque(bike, np.array([[0.0, 0.0]]))
    zl = res.zero_line
    P = zl.point + np.linspace(-300, 300, 7)[:, None] * zl.direction
    on = pivot_torque(bike, P, state=res.state)
    np.testing.assert_allclose(on.torque, 0.0, atol=1e-9)
    ok = np.isfinite(on.anti_squat)
    assert ok.sum() >= 5
    np.testing.assert_allclose(on.anti_squat[ok], 100.0, atol=1e-8)


@pytest.mark.parametrize("name", ["high_pivot_idler", "downhill_idler"])
def test_single_pivot_candidate_at_the_bikes_own_pivot_reproduces_the_bike(name):
    """For a single pivot, the candidate at the real main pivot is the bike: same anti-squat at the state
    (a swingarm idler turns with the candidate swingarm), same growth and kickback at full travel."""
    bike = examples.load(name)
    a = analyze(bike, steps=3)
    res = pivot_torque(bike, bike.point("main_pivot")[None])
    assert res.anti_squat[0] == pytest.approx(a.at_sag["anti_squat"], abs=1e-8)
    assert res.chain_growth_end[0] == pytest.approx(a.curves.chain_growth[-1], abs=1e-7)
    assert res.kickback_end[0] == pytest.approx(a.curves.pedal_kickback[-1], abs=1e-7)


def test_sensitivity_map_moving_an_idler():
    from linkage.pivots import sensitivity_map
    from linkage.pivots.regions import make_grid

    bike = examples.load("high_pivot_idler")
    grid = make_grid(-40.0, 0.0, 290.0, 320.0, 3, 3)
    m = sensitivity_map(bike, "idler", grid, "anti_squat", steps=21, progress=False)
    a = analyze(bike, steps=3)
    assert m.current["anti_squat"] == pytest.approx(a.at_sag["anti_squat"], abs=1e-8)
    moved = analyze(bike.with_points({"idler": (0.0, 320.0)}), steps=3)
    assert m.values[-1, -1] == pytest.approx(moved.at_sag["anti_squat"], abs=1e-8)
    assert np.all(np.isfinite(m.values))


# ------------------------------------------------------------ invariants
@settings(max_examples=40, deadline=None)
@given(x=st.floats(-60.0, 20.0), y=st.floats(260.0, 340.0), teeth=st.integers(10, 24))
def test_growth_is_the_integral_of_the_exact_rate(x, y, teeth):
    data = bikes.high_pivot_idler()
    data["points"]["idler"] = [x, y]
    data["drivetrain"]["idlers"][0]["teeth"] = teeth
    bike = Bike.from_dict(data)
    try:
        a = analyze(bike, steps=801, gear="32x14")
    except Exception as exc:  # the chain may not touch the idler there: the error must say so
        assert "idler 'idler'" in str(exc)
        return
    from linkage.curves import rear_state
    from linkage.routing import route_stage

    sol = a.solution
    state = rear_state(bike, sol)
    stage = route_stage(bike, state, sol.stroke.shape, radius(32), radius(14))
    rate = length_rate(stage.run, np.concatenate([np.zeros(sol.stroke.shape + (1, 2)), state.idler_velocity,
                                                  state.axle_velocity[:, None, :]], axis=-2))
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(sol.stroke))])
    np.testing.assert_allclose(a.curves.chain_growth, integral, atol=2e-4)
    assert np.all(a.curves.chain.wraps >= 0)


def test_sensitivity_map_masks_idler_positions_the_chain_would_not_touch():
    from linkage.pivots import sensitivity_map
    from linkage.pivots.regions import make_grid

    bike = examples.load("high_pivot_idler")
    grid = make_grid(-25.0, -15.0, 20.0, 320.0, 2, 7)  # low idlers sit below the straight run
    m = sensitivity_map(bike, "idler", grid, "anti_squat", steps=21, progress=False)
    assert 0 < m.failed < m.valid.size
    for j, y in enumerate(m.y):
        for i, x in enumerate(m.x):
            moved = bike.with_points({"idler": (x, y)})
            try:
                analyze(moved, steps=21)
                routable = True
            except Exception as exc:
                assert "idler 'idler'" in str(exc)
                routable = False
            assert m.valid[j, i] == routable, (x, y)
            assert np.isfinite(m.values[j, i]) == routable


@settings(max_examples=30, deadline=None)
@given(x=st.floats(-120.0, 0.0), y=st.floats(300.0, 380.0), teeth=st.integers(10, 20),
       on_arm=st.booleans(), s=st.floats(2.0, 55.0))
def test_locked_rate_matches_finite_differences_anywhere(x, y, teeth, on_arm, s):
    """An idler anywhere above the run, on the frame or on the swingarm: exact dL/ds = central differences."""
    from linkage.curves import rear_state
    from linkage.errors import LinkageError
    from linkage.routing import route_stage

    data = bikes.high_pivot_idler()
    data["points"]["idler"] = [x, y]
    data["drivetrain"]["idlers"][0]["teeth"] = teeth
    if on_arm:
        data["frame"]["points"].remove("idler")
        data["links"][0]["points"].append("idler")
    bike = Bike.from_dict(data)
    h = 1e-4
    try:
        sol = solve(bike, [0.0, s - h, s, s + h])
        state = rear_state(bike, sol)
        stage = route_stage(bike, state, (4,), radius(32), radius(14))
    except LinkageError as exc:
        assert "idler 'idler'" in str(exc) or "cannot assemble" in str(exc)
        return
    L = stage.growth + radius(14) * np.unwrap(np.arctan2(*(sol["rear_axle"] - sol["main_pivot"]).T[::-1]))
    assert stage.locked_rate[2] == pytest.approx((L[3] - L[1]) / (2 * h), abs=2e-6)
