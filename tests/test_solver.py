"""The dyad solver against independent computations.

Positions against a brute-force least-squares closure of every distance
constraint; velocities, leverage ratio and body angular velocities against
central (one-sided at the stroke ends) finite differences of separately
solved positions; the instant centre against the intersection of the two
frame-pinned links' lines; the batch solver against the single solver.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

import bikes
from linkage.bike import Bike
from linkage.analysis import analyze
from linkage.errors import AssemblyError, BikeFileError
from linkage.kinematics.topology import plan_for
from linkage.kinematics.solver import solve, solve_batch

H = 1e-3  # finite-difference step in shock stroke (mm)
FD_TOL = 1e-7  # Richardson: truncation ~ h^4 |f'''''|, round-off ~ 1e-13 / h


def fd_points(bike, s, *, h=H, solver=None):
    """d(points)/ds by finite differences of positions solved at s +- h, (N, n, 2).

    Central differences inside the stroke, second-order one-sided ones at
    its ends, each Richardson-extrapolated from steps h and h/2 (error
    O(h^4)), so that steep ends (high leverage near a toggle) stay accurate.
    """
    solver = solver or (lambda b, q: solve(b, q).points)
    s = np.asarray(s, dtype=float)
    full = bike.shock.stroke

    def once(sk, h):
        if sk - 2 * h < 0:  # second-order forward difference
            p = solver(bike, np.array([sk, sk + h, sk + 2 * h]))
            return (-3 * p[0] + 4 * p[1] - p[2]) / (2 * h)
        if sk + 2 * h > full:  # second-order backward difference
            p = solver(bike, np.array([sk - 2 * h, sk - h, sk]))
            return (p[0] - 4 * p[1] + 3 * p[2]) / (2 * h)
        p = solver(bike, np.array([sk - h, sk + h]))
        return (p[1] - p[0]) / (2 * h)

    out = np.empty(s.shape + bike.coords.shape)
    for k, sk in enumerate(s):
        out[k] = (4 * once(sk, h / 2) - once(sk, h)) / 3
    return out


def line_intersection(p1, p2, q1, q2):
    """Intersection of lines p1p2 and q1q2, shape (N, 2), by Cramer's rule (NaN where parallel)."""
    d1, d2 = p2 - p1, q2 - q1
    den = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    w = q1 - p1
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * d2[..., 1] - w[..., 1] * d2[..., 0]) / den
    return p1 + t[..., None] * d1


def strokes_for(bike, n=13):
    return np.union1d(np.linspace(0.0, bike.shock.stroke, n), [bike.shock.sag_stroke])


# ------------------------------------------------------------------ positions
@pytest.mark.parametrize("name", bikes.GOOD)
def test_positions_match_brute_force_closure(name):
    bike = bikes.bike(name)
    s = strokes_for(bike, 21)
    ref = bikes.brute_force(bike, s)
    got = solve(bike, s).points
    assert np.max(np.abs(got - ref)) < 1e-7


@pytest.mark.parametrize("name", bikes.GOOD)
def test_body_lengths_and_shock_length(name):
    bike = bikes.bike(name)
    sol = solve(bike, steps=401)
    for i, j, d in bikes.body_pairs(bike):
        lengths = np.hypot(*(sol.points[:, i] - sol.points[:, j]).T)
        assert np.max(np.abs(lengths - d)) < 1e-9, (bike.point_names[i], bike.point_names[j])
    e1, e2 = (bike.index(e) for e in bike.shock.eyes)
    shock = np.hypot(*(sol.points[:, e1] - sol.points[:, e2]).T)
    assert np.max(np.abs(shock - (bike.shock.eye_to_eye - sol.stroke))) < 1e-9
    # frame points never move
    for p in bike.frame.points:
        assert np.all(sol[p] == bike.point(p))


@pytest.mark.parametrize("name", bikes.GOOD)
def test_top_out_is_the_drawn_configuration(name):
    bike = bikes.bike(name)  # every fixture is drawn at top-out
    assert np.max(np.abs(solve(bike, [0.0]).points[0] - bike.coords)) < 1e-9


@pytest.mark.parametrize("name", ["horst", "floating_shock", "single_pivot"])
@pytest.mark.parametrize("drawn_at", [0.35, 1.0])
def test_bike_drawn_part_way_reproduces_itself(name, drawn_at):
    """A bike drawn at stroke s_d (eye_to_eye given) is moved to top-out and passes its drawing at s_d."""
    top = bikes.bike(name)
    s_d = drawn_at * top.shock.stroke
    drawn = bikes.brute_force(top, [s_d])[0]
    data = bikes.data(name, points={n: list(map(float, xy)) for n, xy in zip(top.point_names, drawn)},
                      shock={"eye_to_eye": top.shock.eye_to_eye})
    part = Bike.from_dict(data)
    s = np.union1d(strokes_for(top), [s_d])
    sol = solve(part, s)
    k = int(np.flatnonzero(s == s_d)[0])
    assert np.max(np.abs(sol.points[k] - drawn)) < 1e-9
    assert np.max(np.abs(sol.points - solve(top, s).points)) < 1e-8
    assert np.max(np.abs(sol.points[0] - top.coords)) < 1e-8


# ------------------------------------------------------------------ derivatives
@pytest.mark.parametrize("name", bikes.GOOD)
def test_velocities_match_finite_differences(name):
    bike = bikes.bike(name)
    s = strokes_for(bike)
    sol = solve(bike, s)
    fd = fd_points(bike, s)
    assert np.max(np.abs(sol.velocities - fd)) < FD_TOL


@pytest.mark.parametrize("name", bikes.GOOD)
def test_leverage_ratio_is_derivative_of_wheel_travel(name):
    """LR against finite differences of brute-force wheel travel, one-sided at s = 0 and s = stroke."""
    bike = bikes.bike(name)
    result = analyze(bike, steps=11)
    s = result.curves.shock_stroke
    assert s[0] == 0.0 and s[-1] == bike.shock.stroke
    axle = bike.index(bike.wheels.rear_axle)
    fd = fd_points(bike, s, solver=lambda b, q: bikes.brute_force(b, q))[:, axle, 1]
    np.testing.assert_allclose(result.curves.leverage_ratio, fd, rtol=0, atol=FD_TOL)
    # wheel travel itself from the brute force
    ref = bikes.brute_force(bike, s)[:, axle, 1]
    np.testing.assert_allclose(result.curves.wheel_travel, ref - ref[0], rtol=0, atol=1e-7)


@pytest.mark.parametrize("name", bikes.GOOD)
def test_body_omega_matches_finite_differences_of_angles(name):
    bike = bikes.bike(name)
    s = strokes_for(bike)
    sol = solve(bike, s)
    assert np.all(sol.body_omega("frame") == 0.0)
    for body in bike.links:
        i, j = bike.index(body.points[0]), bike.index(body.points[1])

        def angles(b, q, i=i, j=j):
            p = solve(b, q).points
            d = p[:, j] - p[:, i]
            a = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            return np.broadcast_to(a[:, None, None], p.shape)  # fd_points wants (N, n, 2)

        fd = fd_points(bike, s, solver=angles)[:, 0, 0]
        np.testing.assert_allclose(sol.body_omega(body.name), fd, rtol=0, atol=1e-8, err_msg=body.name)


# ------------------------------------------------------------------ instant centre
@pytest.mark.parametrize("name", ["horst", "parallel_four_bar", "floating_shock"])
def test_ic_of_four_bar_is_intersection_of_frame_links(name):
    bike = bikes.bike(name)
    result = analyze(bike, steps=41)
    pts = bikes.brute_force(bike, result.curves.shock_stroke)
    ix = {n: bike.index(n) for n in ("main_pivot", "horst_pivot", "rocker_pivot", "rocker_stay")}
    ref = line_intersection(pts[:, ix["main_pivot"]], pts[:, ix["horst_pivot"]],
                            pts[:, ix["rocker_pivot"]], pts[:, ix["rocker_stay"]])
    ic = np.stack([result.curves.ic_x, result.curves.ic_y], axis=-1)
    finite = np.all(np.isfinite(ic), axis=-1)
    if name == "parallel_four_bar":
        assert not finite[0], "parallel frame links at top-out: IC at infinity must be NaN (null)"
        assert np.all(finite[1:])
        ic, ref = ic[1:], ref[1:]
    else:
        assert np.all(finite)
    err = np.hypot(*(ic - ref).T)
    scale = 1.0 + np.hypot(*(ref - pts[1:, ix["main_pivot"]] if name == "parallel_four_bar"
                             else ref - pts[:, ix["main_pivot"]]).T)
    assert np.max(err / scale) < 1e-7


@pytest.mark.parametrize("name", ["single_pivot", "split_pivot"])
def test_ic_of_a_swingarm_is_its_main_pivot(name):
    """Single pivot; split pivot (the first link listing the axle is the chainstay)."""
    bike = bikes.bike(name)
    assert bike.axle_body.name in ("swingarm", "chainstay")
    c = analyze(bike, steps=21).curves
    main = bike.point("main_pivot")
    np.testing.assert_allclose(c.ic_x, main[0], atol=1e-8)
    np.testing.assert_allclose(c.ic_y, main[1], atol=1e-8)


def test_ic_zero_velocity_of_axle_body():
    """The IC is the point of zero velocity of the axle body (finite differences of a rigid extension)."""
    bike = bikes.bike("horst")
    c = analyze(bike, steps=13).curves
    grid = c.shock_stroke
    body = bike.axle_body
    i, j = bike.index(body.points[0]), bike.index(body.points[1])
    for k, sk in enumerate(grid[1:-1], 1):
        ic = np.array([c.ic_x[k], c.ic_y[k]])
        p = bikes.brute_force(bike, [sk - H, sk, sk + H])

        def carried(P):
            # the IC as a point carried by the body: body-frame coordinates at sk, moved rigidly
            a, b = P[i], P[j]
            u = (b - a) / np.hypot(*(b - a))
            v = np.array([-u[1], u[0]])
            return a, u, v

        a, u, v = carried(p[1])
        local = np.array([np.dot(ic - a, u), np.dot(ic - a, v)])
        moved = []
        for P in (p[0], p[2]):
            a2, u2, v2 = carried(P)
            moved.append(a2 + local[0] * u2 + local[1] * v2)
        speed = np.hypot(*((moved[1] - moved[0]) / (2 * H)))
        axle_speed = np.hypot(*(fd_points(bike, [sk])[0, bike.index("rear_axle")]))
        assert speed < 1e-5 * max(1.0, axle_speed)


# ------------------------------------------------------------------ plans
def test_floating_shock_uses_the_rotation_driven_plan():
    bike = bikes.bike("floating_shock")
    plan = plan_for(bike)
    assert not plan.shock_driven
    s = np.linspace(0.0, bike.shock.stroke, 57)
    ref = bikes.brute_force(bike, s)
    sol = solve(bike, s)
    assert np.max(np.abs(sol.points - ref)) < 1e-7
    fd = fd_points(bike, s[::8], solver=lambda b, q: bikes.brute_force(b, q))
    assert np.max(np.abs(sol.velocities[::8] - fd)) < FD_TOL


@pytest.mark.parametrize("name", ["horst", "single_pivot", "split_pivot", "parallel_four_bar"])
def test_shock_driven_fixtures_use_the_closed_form_plan(name):
    assert plan_for(bikes.bike(name)).shock_driven


# ------------------------------------------------------------------ batch
def _perturbed(name, count, spread, seed):
    base = bikes.bike(name)
    rng = np.random.default_rng(seed)
    coords = np.repeat(base.coords[None], count, axis=0).copy()
    moving = [i for i in range(len(base.point_names)) if base.point_names[i] != base.wheels.front_axle]
    coords[1:, moving] += rng.uniform(-spread, spread, size=(count - 1, len(moving), 2))
    e1, e2 = (base.index(e) for e in base.shock.eyes)
    e2e = np.hypot(*(coords[:, e1] - coords[:, e2]).T)  # each geometry drawn at top-out
    return base, coords, e2e


@pytest.mark.parametrize("name, count", [("horst", 40), ("single_pivot", 30), ("floating_shock", 8)])
def test_solve_batch_agrees_with_solve_and_masks_invalid(name, count, monkeypatch):
    # the batch masks what cannot assemble; physical plausibility is solve's own later check
    monkeypatch.setattr("linkage.kinematics.solver.check_motion", lambda *a, **k: None)
    base, coords, e2e = _perturbed(name, count, 30.0, seed=7)
    s = np.linspace(0.0, base.shock.stroke, 31)
    batch = solve_batch(base, coords, s, eye_to_eye=e2e)
    assert batch.points.shape == (count, s.size, len(base.point_names), 2)
    assert batch.valid.shape == (count,)
    assert batch.valid[0]
    for g in range(count):
        if batch.valid[g]:
            sol = solve(bikes.redrawn(name, base, coords[g], e2e[g]), s)
            np.testing.assert_allclose(batch.points[g], sol.points, rtol=0, atol=1e-9)
            np.testing.assert_allclose(batch.velocities[g], sol.velocities, rtol=0, atol=1e-9)
            np.testing.assert_allclose(batch.omega[g], sol.omega, rtol=0, atol=1e-12)
        else:
            assert np.all(np.isnan(batch.points[g])) and np.all(np.isnan(batch.velocities[g]))
            with pytest.raises((AssemblyError, BikeFileError)):
                solve(bikes.redrawn(name, base, coords[g], e2e[g]), s)
    if name == "horst":  # the perturbation must exercise both outcomes
        assert 0 < batch.valid.sum() < count


def test_solve_batch_masks_a_geometry_that_cannot_assemble():
    """The cannot-assemble fixture in a batch with a geometry that can: masked, and solve raises."""
    bad = bikes.bike("cannot_assemble")
    good = bikes.bike("horst", shock={"stroke": bad.shock.stroke}, points={"shock_rocker": [-35.0, 480.0]})
    coords = np.stack([bad.coords, good.coords])
    e2e = np.array([bad.shock.eye_to_eye, good.shock.eye_to_eye])
    s = np.linspace(0.0, bad.shock.stroke, 11)
    batch = solve_batch(bad, coords, s, eye_to_eye=e2e)
    assert batch.valid.tolist() == [False, True]
    assert np.all(np.isnan(batch.points[0]))
    np.testing.assert_allclose(batch.points[1], solve(good, s).points, atol=1e-9)
    with pytest.raises(AssemblyError):
        solve(bad, s)


# ------------------------------------------------------------------ properties
PROPS = settings(max_examples=50, deadline=None)


def _lengths_preserved(bike, sol):
    for i, j, d in bikes.body_pairs(bike):
        assert np.max(np.abs(np.hypot(*(sol.points[:, i] - sol.points[:, j]).T) - d)) < 1e-9


def _lr_matches_fd(bike, c):
    s = c.shock_stroke[[0, len(c.shock_stroke) // 2, -1]]
    fd = fd_points(bike, s)[:, bike.index(bike.wheels.rear_axle), 1]
    lr = c.leverage_ratio[[0, len(c.shock_stroke) // 2, -1]]
    np.testing.assert_allclose(lr, fd, rtol=1e-6, atol=FD_TOL)


@PROPS
@given(bikes.random_four_bar())
def test_property_random_four_bars(bike):
    result = analyze(bike, steps=21)
    sol = result.solution
    _lengths_preserved(bike, sol)
    _lr_matches_fd(bike, result.curves)
    c = result.curves
    ic = np.stack([c.ic_x, c.ic_y], axis=-1)
    for a, b in (("main_pivot", "horst_pivot"), ("rocker_pivot", "rocker_stay")):
        pa, pb = sol[a], sol[b]
        d = pb - pa
        dist = (d[:, 0] * (ic - pa)[:, 1] - d[:, 1] * (ic - pa)[:, 0]) / np.hypot(*d.T)
        finite = np.isfinite(dist)
        scale = 1.0 + np.hypot(*(ic - pa).T)
        assert np.all(np.abs(dist[finite]) < 1e-7 * scale[finite]), (a, b)
        # where the IC is at infinity the two links are parallel
    d1 = sol["horst_pivot"] - sol["main_pivot"]
    d2 = sol["rocker_stay"] - sol["rocker_pivot"]
    sine = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / (np.hypot(*d1.T) * np.hypot(*d2.T))
    assert np.all(np.abs(sine[~np.isfinite(c.ic_x)]) < 1e-4)


@PROPS
@given(bikes.random_single_pivot())
def test_property_random_single_pivots(bike):
    result = analyze(bike, steps=21)
    _lengths_preserved(bike, result.solution)
    _lr_matches_fd(bike, result.curves)
    main = bike.point("main_pivot")
    np.testing.assert_allclose(result.curves.ic_x, main[0], atol=1e-7)
    np.testing.assert_allclose(result.curves.ic_y, main[1], atol=1e-7)
