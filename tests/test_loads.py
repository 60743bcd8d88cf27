"""Pivot loads: every number checked against an independent computation.

* virtual work: the shock force equals the load case's power over the
  stroke rate, from the solver's exact velocities (the wheel locked to the
  axle-carrying body, as docs/definitions.md allows);
* every body's force and moment balance, summed from the reported forces;
* a second formulation: Lagrange multipliers ``J^T lambda + Q = 0`` in
  absolute body coordinates with a finite-difference constraint Jacobian;
* a single pivot by hand, a symmetric parallelogram, hypothesis over random four-bars;
* every bundled layout and every case; exact zeros where the statics say so.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import bikes
import linkage
from linkage import examples
from linkage.bike import Bike
from linkage.errors import LinkageError, UsageError
from linkage.kinematics.solver import solve
from linkage.statics import loads, pivot_load_map, structure
from linkage.statics.api import case_options
from linkage.statics.cases import GRAVITY, case_loads

CASES = ("static", "pedal", "brake", "bump", "landing")
UP, FORWARD = np.array([0.0, 1.0]), np.array([1.0, 0.0])


def perp(v):
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def material_velocity(bike, sol, body, q):
    """d/ds of the material point of ``body`` now at ``q`` (N, 2): rigid-body velocity from the solver's rates."""
    if body == "frame":
        return np.zeros_like(q)
    ref = bike.body(body).points[0]
    return sol.velocity(ref) + sol.body_omega(body)[:, None] * perp(q - sol[ref])


def case_power(bike, r, sol):
    """The load case's power per unit stroke (N), straight from the case's forces on wheel, idlers, caliper."""
    w = r.wheel
    arm = bike.axle_body.name
    contact = w.normal[:, None] * UP + w.along[:, None] * FORWARD  # level attitude
    p = np.einsum("ij,ij->i", contact, material_velocity(bike, sol, arm, w.contact_point))
    chain = w.chain_tension[:, None] * w.chain_direction
    p += np.einsum("ij,ij->i", chain, material_velocity(bike, sol, arm, w.chain_point))
    for k, name in enumerate(w.idler_points):
        p += np.einsum("ij,ij->i", w.idler_forces[:, k], sol.velocity(name))
    if r.brake_model == "couple":
        p += w.brake_torque * (sol.body_omega(arm) - sol.body_omega(bike.brake_link))
    elif r.brake_model == "pad":
        rel = material_velocity(bike, sol, arm, w.pad_point) - material_velocity(bike, sol, bike.brake_link,
                                                                                 w.pad_point)
        p += np.einsum("ij,ij->i", w.pad_force, rel)
    return p


def check_virtual_work(bike, r, sol, rtol=1e-9):
    power = case_power(bike, r, sol)
    scale = np.max(np.abs(power)) + np.max(np.abs(r.shock))
    assert np.allclose(r.shock, power, rtol=0, atol=rtol * scale)


def check_balance(bike, r, sol, opts):
    """Every moving body's force and moment sums, from the reported joint forces and the case's inputs."""
    st = structure(bike)
    ext, _ = case_loads(bike, sol, st, opts, sag_index=r.sag_index)
    N = sol.stroke.size
    F = {b.name: np.zeros((N, 2)) for b in bike.links}
    M = {b.name: np.zeros(N) for b in bike.links}

    def add(body, where, f):
        if body != "frame":
            F[body] += f
            M[body] += cross(where, f)

    for j in r.joints:
        for i, b in enumerate(j.bodies):
            add(b, sol[j.point], j.force[:, i])
    e0, e1 = bike.shock.eyes
    u = sol[e0] - sol[e1]
    u /= np.linalg.norm(u, axis=1)[:, None]
    for eye, sign in ((e0, 1.0), (e1, -1.0)):
        owners = [b.name for b in bike.bodies if eye in b.points]
        if len(owners) == 1:
            add(owners[0], sol[eye], sign * r.shock[:, None] * u)
    for p, f in ext.at_points.items():
        name = bike.point_names[p]
        owners = [b.name for b in bike.bodies if name in b.points]
        if len(owners) == 1:
            add(owners[0], sol[name], np.broadcast_to(f, (N, 2)))
    for b, where, f in ext.on_bodies:
        if b >= 0:
            add(bike.links[b].name, np.broadcast_to(where, (N, 2)), np.broadcast_to(f, (N, 2)))
    for b, c in ext.couples:
        if b >= 0:
            M[bike.links[b].name] += c
    scale = max(1.0, float(np.max(np.abs(r.shock))))
    for name in F:
        assert np.max(np.abs(F[name])) < 1e-8 * scale, name
        assert np.max(np.abs(M[name])) < 1e-8 * scale * 1000.0, name


def lagrange(bike, sol, k, ext):
    """Joint and shock forces at sample ``k`` from ``J^T lambda + Q = 0`` (absolute coordinates, FD Jacobian).

    Returns (shock force, {(point, body): force on body by the constraint}).
    A load at a point several bodies share is put on the first of them.
    """
    links = [b.name for b in bike.links]
    X = {n: sol[n][k] for n in bike.point_names}

    def position(q, body, name):
        if body == "frame":
            return X[name]
        i = links.index(body)
        ref = bike.body(body).points[0]
        c, s = np.cos(q[3 * i + 2]), np.sin(q[3 * i + 2])
        d = X[name] - X[ref]
        return q[3 * i:3 * i + 2] + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])

    pins = []
    for name in bike.point_names:
        owners = [b.name for b in bike.bodies if name in b.points]
        if len(owners) > 1:
            pins.append((name, owners))
    first = {name: [b.name for b in bike.bodies if name in b.points][0] for name in bike.point_names}

    def constraints(q):
        out = []
        for name, owners in pins:
            for b in owners[1:]:
                out.extend(position(q, b, name) - position(q, owners[0], name))
        e0, e1 = bike.shock.eyes
        out.append(np.linalg.norm(position(q, first[e0], e0) - position(q, first[e1], e1)))
        return np.array(out)

    q0 = np.concatenate([[*X[bike.body(n).points[0]], 0.0] for n in links])
    h = 1e-5
    J = np.empty((len(q0), len(q0)))
    for c in range(len(q0)):
        dq = np.zeros_like(q0)
        dq[c] = h
        J[:, c] = (constraints(q0 + dq) - constraints(q0 - dq)) / (2 * h)
    Q = np.zeros(len(q0))

    def load(body, where, f):
        if body == "frame":
            return
        i = links.index(body)
        ref = X[bike.body(body).points[0]]
        Q[3 * i:3 * i + 2] += f
        Q[3 * i + 2] += cross(where - ref, f)

    for p, f in ext.at_points.items():
        name = bike.point_names[p]
        load(first[name], X[name], np.broadcast_to(f, (sol.stroke.size, 2))[k])
    for b, where, f in ext.on_bodies:
        if b >= 0:
            load(links[b], np.broadcast_to(where, (sol.stroke.size, 2))[k], np.broadcast_to(f, (sol.stroke.size, 2))[k])
    for b, c in ext.couples:
        if b >= 0:
            Q[3 * b + 2] += np.broadcast_to(c, sol.stroke.shape)[k]
    lam = np.linalg.solve(J.T, -Q)
    forces = {}
    row = 0
    for name, owners in pins:
        for b in owners[1:]:
            forces[(name, b)] = lam[row:row + 2]
            row += 2
    return lam[-1], forces, first


# ---------------------------------------------------------------- every layout, every case
@pytest.mark.parametrize("name", examples.names())
@pytest.mark.parametrize("case", CASES)
def test_every_layout_virtual_work_and_balance(name, case):
    bike = examples.load(name)
    r = loads(bike, case=case, steps=21)
    sol = solve(bike, r.stroke)
    check_virtual_work(bike, r, sol)
    check_balance(bike, r, sol, r.options)
    assert all(np.all(np.isfinite(j.force)) for j in r.joints)
    table = r.to_table()
    assert "shock" in table and all(j.point in table for j in r.joints)


def check_lagrange(bike, r, sol, k, *, floor=0.0):
    """The shock force and every joint force of ``r`` at stroke sample ``k`` are the Lagrange multipliers'
    (to 1e-5 of the shock force, or of ``floor`` when larger); returns (loads, multipliers, that scale)."""
    ext, _ = case_loads(bike, sol, structure(bike), r.options, sag_index=r.sag_index)
    S, forces, _ = lagrange(bike, sol, k, ext)
    scale = max(abs(S), floor)
    assert abs(S - r.shock[k]) < 1e-5 * scale
    for (point, body), f in forces.items():
        j = r.joint(point)
        assert np.allclose(j.force[k, j.bodies.index(body)], f, atol=1e-5 * scale), (point, body)
    return ext, forces, scale


@pytest.mark.parametrize("name", ["horst", "stephenson_six_bar", "watt_six_bar", "split_pivot", "floating_shock",
                                  "high_pivot_four_bar", "downhill_idler", "gearbox"])
@pytest.mark.parametrize("case", ["pedal", "brake"])
def test_lagrange_multipliers_agree(name, case):
    bike = examples.load(name)
    r = loads(bike, case=case, steps=5)
    sol = solve(bike, r.stroke)
    for k in (0, 2, 4):
        ext, forces, scale = check_lagrange(bike, r, sol, k, floor=100.0)
        # the first body of each joint: the pin's load (given to it here) minus the others' constraint forces
        for j in r.joints:
            total = sum(forces[(j.point, b)] for b in j.bodies[1:])
            p = bike.point_names.index(j.point)
            applied = np.broadcast_to(ext.at_points.get(p, np.zeros(2)), (sol.stroke.size, 2))[k]
            if j.point in bike.shock.eyes:
                u = sol[bike.shock.eyes[0]][k] - sol[bike.shock.eyes[1]][k]
                applied = applied + (1 if j.point == bike.shock.eyes[0] else -1) * r.shock[k] * u / np.hypot(*u)
            if j.bodies[0] != "frame":
                assert np.allclose(j.force[k, 0], applied - total, atol=1e-5 * scale)


def test_single_pivot_by_hand():
    """A swingarm's pivot force is minus the sum of its other forces; the shock's from moments about the pivot."""
    bike = examples.load("single_pivot")
    for case in ("static", "pedal", "brake", "bump"):
        r = loads(bike, case=case, steps=11)
        sol = solve(bike, r.stroke)
        P, A = sol["main_pivot"], sol[bike.wheels.rear_axle]
        eye = [e for e in bike.shock.eyes if e in bike.body("swingarm").points][0]
        other = [e for e in bike.shock.eyes if e != eye][0]
        u = sol[eye] - sol[other]
        u /= np.linalg.norm(u, axis=1)[:, None]
        hub = r.wheel.hub
        couple = r.wheel.brake_torque if r.brake_model == "couple" else 0.0
        # moments about P: the hub at the axle, the couple on the swingarm (-torque), the shock at its eye
        S = -(cross(A - P, hub) - couple) / cross(sol[eye] - P, u)
        assert np.allclose(r.shock, S, rtol=1e-10, atol=1e-9)
        pivot = -(hub + S[:, None] * u)
        j = r.joint("main_pivot")
        assert np.allclose(j.force[:, j.bodies.index("swingarm")], pivot, rtol=1e-10, atol=1e-8)
        assert np.allclose(j.force[:, 0], -pivot, rtol=1e-10, atol=1e-8)


def _parallelogram():
    points = {"top": [0.0, 250.0], "bottom": [0.0, 150.0], "coupler_top": [-440.0, 250.0],
              "coupler_bottom": [-440.0, 150.0], "rear_axle": [-440.0, 200.0], "eye": [-440.0, 200.0],
              "shock_frame": [-440.0, 600.0], "front_axle": [760.0, 200.0]}
    data = {"bike": {"name": "test parallelogram"}, "points": points,
            "frame": {"points": ["top", "bottom", "shock_frame", "front_axle"]},
            "links": [{"name": "coupler", "points": ["coupler_top", "coupler_bottom", "rear_axle", "eye"]},
                      {"name": "upper", "points": ["top", "coupler_top"]},
                      {"name": "lower", "points": ["bottom", "coupler_bottom"]}],
            "shock": {"eyes": ["shock_frame", "eye"], "stroke": 40.0},
            "wheels": {"rear_axle": "rear_axle", "front_axle": "front_axle", "rear_radius": 350.0,
                       "front_radius": 350.0},
            "drivetrain": {"chainrings": [32], "cogs": [24]}, "mass": {"centre": [300.0, 1000.0], "total": 90.0}}
    return Bike.from_dict(data)


@pytest.mark.filterwarnings("ignore::linkage.errors.LinkageWarning")
def test_symmetric_parallelogram():
    """Links mirror-symmetric about the axle's line, vertical load and shock through the axle: the links carry 0."""
    bike = _parallelogram()
    r = loads(bike, case="static", steps=5)
    static = 90.0 * GRAVITY * (760.0 - 300.0) / 1200.0  # rear share of the weight, by hand
    assert r.wheel.normal[0] == pytest.approx(static, rel=1e-12)
    assert r.shock[0] == pytest.approx(static, rel=1e-12)
    for name in ("top", "bottom", "coupler_top", "coupler_bottom"):
        assert np.all(r.joint(name).force[0] == 0.0), name
    assert r.links["upper"][0] == 0.0 and r.links["lower"][0] == 0.0
    # off the symmetric position the shock tilts and the links do carry load
    assert r.links["upper"][-1] != 0.0 and r.links["lower"][-1] != 0.0


def test_unloaded_joints_report_exact_zeros():
    """A force at a frame pivot goes to the frame; a force along a two-force link's line goes through it only."""
    bike = examples.load("horst")
    r = loads(bike, case="custom", custom={"force": [{"point": "rocker_pivot", "force": [300.0, -200.0]}]}, steps=5)
    assert np.all(r.shock == 0.0)
    for j in r.joints:
        moving = [i for i, b in enumerate(j.bodies) if b != "frame"]
        assert np.all(j.force[:, moving] == 0.0), j.point
    assert np.all(r.joint("rocker_pivot").force[:, 0] == [300.0, -200.0])  # the frame takes it all
    # along the chainstay, applied to the chainstay at the Horst pivot: only the main pivot carries it
    sol = solve(bike, [0.0])
    d = sol["horst_pivot"][0] - sol["main_pivot"][0]
    f = 500.0 * d / np.hypot(*d)
    r = loads(bike, case="custom", custom={"force": [{"point": "horst_pivot", "body": "chainstay",
                                                       "force": f.tolist()}]}, steps=2)
    k = 0
    assert r.shock[k] == 0.0
    for name in ("rocker_stay", "rocker_pivot", "horst_pivot"):
        assert np.all(r.joint(name).force[k] == 0.0), name
    mp = r.joint("main_pivot")
    assert np.allclose(mp.force[k, mp.bodies.index("chainstay")], -f, rtol=1e-12)


def _with_caliper(rotor=None):
    bike = examples.load("horst")
    data = bike.to_dict()
    axle = bike.point("rear_axle")
    data["points"]["caliper"] = [float(axle[0] + 40.0), float(axle[1] + 75.0)]
    data["links"][0]["points"].append("caliper")
    data["brake"] = {"link": "seatstay", "caliper": "caliper", **({"rotor_radius": rotor} if rotor else {})}
    return Bike.from_dict(data)


def test_pad_model_and_couple_model():
    """Same shock force (virtual work); different forces near the axle; the pad force F R / r at the pads."""
    couple = loads(examples.load("horst"), case="brake", steps=11)
    pad = loads(_with_caliper(90.0), case="brake", steps=11)
    assert couple.brake_model == "couple" and pad.brake_model == "pad"
    assert np.allclose(pad.shock, couple.shock, rtol=1e-10)
    R = 372.0
    assert np.allclose(np.hypot(*pad.wheel.pad_force.T), -pad.wheel.along * R / 90.0, rtol=1e-12)
    assert np.allclose(np.hypot(*(pad.wheel.pad_point - solve(pad_bike := _with_caliper(90.0),
                                                              pad.stroke)["rear_axle"]).T), 90.0)
    assert np.max(np.abs(pad.wheel.hub - couple.wheel.hub)) > 500.0
    sol = solve(pad_bike, pad.stroke)
    check_virtual_work(pad_bike, pad, sol)
    check_balance(pad_bike, pad, sol, pad.options)
    assert "pad force" in pad.to_table() and "pure couple" in couple.to_table()


def test_case_forces_by_hand():
    """Pedal: T = tau / r_ring, F = T r_cog / R, dN = F h / wb; brake: the rear's share and the load transfer."""
    bike = examples.load("horst")
    r = loads(bike, case="pedal", crank_torque=120.0, gear="32x24", steps=5)
    r_ring, r_cog = 12.7 / (2 * np.sin(np.pi / 32)), 12.7 / (2 * np.sin(np.pi / 24))
    T = 120.0e3 / r_ring
    assert np.allclose(r.wheel.chain_tension, T, rtol=1e-12)
    assert np.allclose(r.wheel.along, T * r_cog / 372.0, rtol=1e-12)
    sol = solve(bike, r.stroke)
    axle = sol["rear_axle"]
    wb = 805.0 - axle[:, 0]
    h = 900.0 - (axle[:, 1] - 372.0)
    W_r = 100.0 * GRAVITY * (805.0 - 50.0) / wb
    assert np.allclose(r.wheel.static_rear, W_r, rtol=1e-12)
    assert np.allclose(r.wheel.normal, W_r + T * r_cog / 372.0 * h / wb, rtol=1e-12)
    b = loads(bike, case="brake", decel=0.5, rear_share=0.4, mass=80.0, steps=5)
    assert np.allclose(b.wheel.along, -0.4 * 80.0 * GRAVITY * 0.5, rtol=1e-12)
    assert np.allclose(b.wheel.normal, 80.0 * GRAVITY * ((805.0 - 50.0) - 0.5 * h) / wb, rtol=1e-12)
    bump = loads(bike, case="bump", factor=2.5, angle=30.0, steps=5)
    mag = np.hypot(bump.wheel.normal, bump.wheel.along)
    assert np.allclose(mag, 2.5 * bump.wheel.static_rear[bump.sag_index], rtol=1e-12)
    assert np.allclose(np.degrees(np.arctan2(-bump.wheel.along, bump.wheel.normal)), 30.0)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bikes.random_four_bar())
def test_random_four_bars(bike):
    for case in ("static", "pedal", "brake"):
        try:
            r = loads(bike, case=case, steps=9)
        except UsageError:  # the rear wheel lifts under braking on some random frames
            continue
        sol = solve(bike, r.stroke)
        check_virtual_work(bike, r, sol, rtol=1e-8)
        check_balance(bike, r, sol, r.options)


def test_bearing_swing_by_hand():
    """The main pivot's swing is the chainstay's rotation: the angle of main->horst over the travel."""
    bike = examples.load("horst")
    r = loads(bike, case="static", steps=31)
    sol = solve(bike, r.stroke)
    d = sol["horst_pivot"] - sol["main_pivot"]
    ang = np.degrees(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))
    rel = ang - ang[0]
    j = r.joint("main_pivot")
    assert np.allclose(j.rotation[:, 1], rel, atol=1e-9)
    total, lo, hi = j.swing()
    assert total == pytest.approx(rel.max() - rel.min())
    # the load's direction in the chainstay's frame: the frame force turned back by the chainstay's angle
    f = j.force[:, 1]
    expect = np.degrees(np.arctan2(f[:, 1], f[:, 0])) - rel
    assert np.allclose(np.angle(np.exp(1j * np.radians(j.direction(1) - expect))), 0.0, atol=1e-9)


@pytest.mark.filterwarnings("ignore::linkage.errors.LinkageWarning")
def test_concentric_joint():
    """Three bodies on one point (rocker pivot moved onto the main pivot): per-body forces balance the pin."""
    data = examples.load("linkage_single_pivot").to_dict()
    data["links"][2]["points"] = ["main_pivot" if p == "rocker_pivot" else p for p in data["links"][2]["points"]]
    data["frame"]["points"] = [p for p in data["frame"]["points"] if p != "rocker_pivot"]
    del data["points"]["rocker_pivot"]
    data["shock"]["stroke"] = 8.0  # swingarm, seatstay and rocker now turn as one triangle about the pivot
    try:
        bike = Bike.from_dict(data)
        r = loads(bike, case="pedal", steps=9)
    except LinkageError as exc:  # pragma: no cover - the layout must stay valid
        pytest.fail(str(exc))
    j = r.joint("main_pivot")
    assert len(j.bodies) == 3
    assert np.allclose(j.force.sum(axis=1), 0.0, atol=1e-8 * np.max(np.abs(j.force)))
    sol = solve(bike, r.stroke)
    check_virtual_work(bike, r, sol)
    check_balance(bike, r, sol, r.options)
    assert np.allclose(r.joint("stay_pivot").rotation[:, 1], 0.0, atol=1e-9)  # the rigid triangle: no swing


def test_pivot_load_map_matches_the_statics():
    """At the bike's own pivot the map is the single pivot's statics; elsewhere by hand."""
    bike = examples.load("single_pivot")
    r = loads(bike, case="pedal", steps=3, strokes=[bike.shock.sag_stroke])
    k = r.sag_index
    P = bike.point("main_pivot")
    grid = P + np.stack(np.meshgrid(np.linspace(-50, 50, 5), np.linspace(-40, 40, 4)), axis=-1)
    m = pivot_load_map(bike, grid, case="pedal")
    j = r.joint("main_pivot")
    own = pivot_load_map(bike, P[None], case="pedal")
    assert np.allclose(own.force[0], j.force[k, 1], rtol=1e-9)
    assert np.allclose(own.shock[0], r.shock[k], rtol=1e-9)
    # by hand at each candidate: moments about it fix S, the pivot takes the rest
    sol = solve(bike, [0.0, bike.shock.sag_stroke])
    A, eye, fixed = sol["rear_axle"][1], sol["shock_swingarm"][1], sol["shock_frame"][1]
    u = (eye - fixed) / np.hypot(*(eye - fixed))
    hub = r.wheel.hub[k]
    S = -cross(A - grid, np.broadcast_to(hub, grid.shape)) / cross(eye - grid, np.broadcast_to(u, grid.shape))
    assert np.allclose(m.shock, S, rtol=1e-9)
    assert np.allclose(m.force, -(hub + S[..., None] * u), rtol=1e-9)


def test_outputs_and_errors(tmp_path):
    bike = examples.load("horst")
    r = linkage.loads(bike, case="pedal", steps=11)
    doc = json.loads(r.to_json())
    assert doc["case"] == "pedal" and len(doc["curves"]["stroke"]) == r.stroke.size
    rows = r.to_csv().splitlines()
    assert len(rows) == r.stroke.size + 1
    fea = r.fea_csv().splitlines()
    assert len(fea) == 1 + 3 * sum(len(j.bodies) for j in r.joints)
    with pytest.raises(UsageError, match="unknown load case 'jump'"):
        loads(bike, case="jump")
    with pytest.raises(UsageError, match="unknown body 'rokcer'"):
        loads(bike, case="custom", custom={"force": [{"body": "rokcer", "at": [0, 0], "force": [1, 0]}]})
    with pytest.raises(UsageError, match="force must be two finite numbers"):
        loads(bike, case="custom", custom={"force": [{"point": "rear_axle", "force": [1, "x"]}]})
    with pytest.raises(UsageError, match="rear wheel lifts"):
        loads(bike, case="brake", decel=1.5)
    with pytest.raises(UsageError, match="crank torque"):
        case_options(bike, "pedal", crank_torque=-3)
    bad = tmp_path / "bad.toml"
    bad.write_text("[[force]]\npoint = 'nowhere'\nforce = [1.0, 2.0]\n")
    with pytest.raises(UsageError, match="unknown point 'nowhere'"):
        loads(bike, case="custom", custom=bad)


def test_cli(tmp_path, capsys):
    from linkage.cli import main

    forces = tmp_path / "f.toml"
    forces.write_text("[[force]]\npoint = 'rear_axle'\nforce = [0.0, 2000.0]\n")
    fea = tmp_path / "fea.csv"
    assert main(["loads", "--case", "custom", "--forces", str(forces), "--fea", str(fea),
                 "--fea-strokes", "top,10,full"]) == 0
    out = capsys.readouterr().out
    assert "main_pivot" in out and "custom case" in out
    lines = fea.read_text().splitlines()
    assert lines[0].startswith("case,stroke_mm") and any(",10.0000," in x for x in lines)
    assert main(["loads", "--case", "pedal", "--gear", "32x24", "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["gear"] == "32x24"
    assert main(["loads", "--case", "pedal", "--forces", str(forces)]) == 2
    assert "--forces is for --case custom" in capsys.readouterr().err


def test_reduced_and_full_systems_agree():
    """The m x m moment system (the force rows solved by a constant pseudo-inverse) is the full 3m x 3m solve."""
    import dataclasses

    from linkage.statics import solve_statics

    bike = examples.load("watt_six_bar")
    sol = solve(bike, np.linspace(0, bike.shock.stroke, 7))
    st = structure(bike)
    assert st._reduction is not None
    ext, _ = case_loads(bike, sol, st, case_options(bike, "brake"), sag_index=3)
    a = solve_statics(st, sol.points, ext)
    b = solve_statics(dataclasses.replace(st, _reduction=None), sol.points, ext)
    assert np.allclose(a.shock, b.shock, rtol=1e-10)
    for fa, fb in zip(a.pin_forces, b.pin_forces):
        assert np.allclose(fa, fb, rtol=1e-9, atol=1e-8)
    # a batch of geometries with one that does not assemble: NaN there, the others as alone
    pts = np.stack([sol.points, np.full_like(sol.points, np.nan), sol.points])
    c = solve_statics(st, pts, ext)
    assert np.all(np.isnan(c.shock[1])) and np.allclose(c.shock[0], a.shock) and np.allclose(c.shock[2], a.shock)


def test_the_docs_page_quotes_the_table():
    from pathlib import Path

    page = (Path(__file__).resolve().parent.parent / "docs" / "loads.md").read_text(encoding="utf-8")
    r = loads(examples.load("horst"), case="pedal", crank_torque=100.0, gear="32x24")
    assert r.to_table() in page


@pytest.mark.parametrize("pad", [False, True])
def test_caliper_on_another_body(pad):
    """A caliper on the chainstay (not the axle's body): virtual work, balance and Lagrange still agree."""
    data = examples.load("horst").to_dict()
    axle = data["points"]["rear_axle"]
    data["points"]["caliper"] = [axle[0] + 70.0, axle[1] - 50.0]
    data["links"][1]["points"].append("caliper")  # the chainstay
    data["brake"] = {"link": "chainstay", **({"caliper": "caliper", "rotor_radius": 80.0} if pad else {})}
    bike = Bike.from_dict(data)
    r = loads(bike, case="brake", steps=7)
    assert r.brake_model == ("pad" if pad else "couple")
    assert "chainstay" not in r.links  # it now carries the caliper's reaction: no two-force link
    sol = solve(bike, r.stroke)
    check_virtual_work(bike, r, sol)
    check_balance(bike, r, sol, r.options)
    check_lagrange(bike, r, sol, 3)


@pytest.mark.parametrize("name", examples.names())
def test_a_load_on_a_frame_pivot_loads_no_link(name):
    """Every bundled layout: a force on a frame pivot's pin goes to the frame, every link's force is exactly 0."""
    bike = examples.load(name)
    frame_pins = [p for p in bike.frame.points if any(p in b.points for b in bike.links)]
    r = loads(bike, case="custom", custom={"force": [{"point": frame_pins[0], "force": [250.0, -400.0]}]}, steps=5)
    assert np.all(r.shock == 0.0)
    for j in r.joints:
        moving = [i for i, b in enumerate(j.bodies) if b != "frame"]
        assert np.all(j.force[:, moving] == 0.0), j.point
    assert all(np.all(a == 0.0) for a in r.links.values())


def test_landing_and_plot(tmp_path):
    from linkage.cli import main

    bike = examples.load("horst")
    r = loads(bike, case="landing", steps=9)
    assert np.allclose(np.hypot(*r.wheel.hub.T), 3.0 * r.wheel.static_rear[r.sag_index], rtol=1e-12)
    png = tmp_path / "loads.png"
    assert main(["loads", "--case", "landing", "--plot", str(png), "--steps", "21"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("case", ["pedal", "brake", "bump"])
def test_a_batch_of_geometries_is_each_geometry_alone(case):
    """loads_batch over G geometries (one that cannot assemble) gives what loads gives for each."""
    from linkage.statics import loads_batch

    bike = examples.load("horst")
    coords = np.broadcast_to(bike.coords, (4,) + bike.coords.shape).copy()
    i = bike.index("horst_pivot")
    coords[1, i] += [6.0, -4.0]
    coords[2, i] = np.nan  # no geometry: does not assemble
    coords[3, i] += [-5.0, 8.0]
    res, valid = loads_batch(bike, coords, case=case, steps=11)
    assert valid.tolist() == [True, True, False, True]
    assert np.all(np.isnan(res.shock[2]))
    for g in (0, 1, 3):
        one = loads(bike.with_points({"horst_pivot": coords[g, i]}), case=case, steps=11)
        assert np.allclose(res.shock[g], one.shock, rtol=1e-9)
        for f, j in zip(res.pin_forces, one.joints):
            assert np.allclose(f[g], j.force, rtol=1e-9, atol=1e-6)


def test_the_docs_custom_example_runs(tmp_path):
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parent.parent / "docs" / "loads.md").read_text(encoding="utf-8")
    block = re.search(r"```toml\n(.*?)```", page, flags=re.S).group(1)
    path = tmp_path / "my_loads.toml"
    path.write_text("\n".join(line.strip() for line in block.splitlines()) + "\n")
    bike = examples.load("horst")
    r = loads(bike, case="custom", custom=path, steps=9)
    sol = solve(bike, r.stroke)
    check_balance(bike, r, sol, r.options)
    assert np.all(r.shock > 0)  # 2.5 kN up at the axle compresses the shock


def test_map_command(tmp_path, capsys):
    """linkage loads --map: the table's least-loaded candidate, the CSV grid and the plot."""
    from linkage.cli import main
    from linkage.statics.maps import pivot_load_map

    out = tmp_path / "map.csv"
    png = tmp_path / "map.png"
    assert main(["loads", "--case", "pedal", "--map", "-200", "300", "-100", "400", "11", "6",
                 "--out", str(out), "--plot", str(png)]) == 0
    rows = out.read_text().splitlines()
    assert rows[0] == "x,y,fx,fy,magnitude,shock" and len(rows) == 1 + 66
    bike = examples.load("horst")
    x, y, fx, fy, mag, s = (float(v) for v in rows[7].split(","))
    m = pivot_load_map(bike, [[x, y]], case="pedal")
    assert np.allclose([fx, fy, mag, s], [*m.force[0], m.magnitude[0], m.shock[0]], rtol=1e-5)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["loads", "--map", "-200", "300", "-100", "400", "5", "5"]) == 0
    assert "least loaded" in capsys.readouterr().out
    assert main(["loads", "--map", "1", "0", "0", "1", "3", "3"]) == 2
    assert "XMIN 1 must be less than XMAX 0" in capsys.readouterr().err


def test_map_is_a_three_force_member():
    """The candidate swingarm is a three-force member: the pivot force passes through the meeting point of the
    shock's line and the wheel's resultant, so its magnitude is constant along every ray from that point."""
    from linkage.statics.maps import pivot_load_map, swingarm_loads

    bike = examples.load("horst")
    st = swingarm_loads(bike, case="pedal")
    F, u = st.total, st.unit
    # the resultant's line: points q with q x F = moment; the shock's line: eye + t u
    t = (st.moment - cross(st.eye, F)) / cross(u, F)
    X = st.eye + t * u
    ray = X + np.outer([40.0, 90.0, 200.0], [np.cos(0.7), np.sin(0.7)])
    m = pivot_load_map(bike, ray, state=st)
    assert np.allclose(m.magnitude, m.magnitude[0], rtol=1e-9)
    d = m.pivots - X
    assert np.allclose(cross(d, m.force), 0.0, atol=1e-6 * np.max(m.magnitude) * 200)


def test_force_arrows():
    """Each arrow's shaft is the force times the scale, from its joint; the largest is the asked length."""
    from linkage.statics.arrows import auto_scale, force_arrows

    bike = examples.load("horst")
    r = loads(bike, case="pedal", steps=11)
    sol = solve(bike, r.stroke)
    scale = auto_scale(r, length=120.0)
    a = force_arrows(r, r.sag_index, scale=scale)
    assert len(a.labels) == len(r.joints) + 1 and a.segments.shape == (3 * len(a.labels), 2, 2)
    longest = 0.0
    for n, label in enumerate(a.labels):
        shaft = a.segments[3 * n]
        point = label.split("[")[0] if label != "rear hub" else "rear_axle"
        assert np.allclose(shaft[0], sol[point][r.sag_index])
        assert np.allclose(shaft[1] - shaft[0], scale * a.forces[n])
        longest = max(longest, float(np.hypot(*(shaft[1] - shaft[0]))))
    assert longest <= 120.0 + 1e-9
    j = r.joint("main_pivot")
    assert np.allclose(a.forces[a.labels.index("main_pivot[chainstay]")], j.force[r.sag_index, 1])


@pytest.mark.filterwarnings("ignore::linkage.errors.LinkageWarning")
def test_shock_eye_on_a_joint():
    """The shock's eye on the seatstay-rocker joint: the pin takes the shock, the two bodies' forces add up to it."""
    data = examples.load("horst").to_dict()
    data["shock"]["eyes"] = ["shock_frame", "rocker_stay"]
    data["links"][2]["points"] = ["rocker_pivot", "rocker_stay"]
    del data["points"]["shock_rocker"]
    data["points"]["shock_frame"] = [-100.0, 540.0]
    data["shock"].pop("eye_to_eye", None)
    bike = Bike.from_dict(data)
    r = loads(bike, case="pedal", steps=9)
    sol = solve(bike, r.stroke)
    j = r.joint("rocker_stay")
    assert j.pin_load and not j.simple
    u = sol["shock_frame"] - sol["rocker_stay"]
    u /= np.linalg.norm(u, axis=1)[:, None]
    # bike.shock.eyes[1] is the joint: the shock pushes it away from the frame eye, along -u
    assert np.allclose(j.force.sum(axis=1), -r.shock[:, None] * u, rtol=1e-9, atol=1e-6)
    assert "rocker" in r.links  # a two-force link again: its two points are joints
    check_virtual_work(bike, r, sol)
    check_balance(bike, r, sol, r.options)
    check_lagrange(bike, r, sol, 4)


def test_positions_are_the_solved_points():
    bike = examples.load("watt_six_bar")
    r = loads(bike, case="brake", steps=7)
    sol = solve(bike, r.stroke)
    for j in r.joints:
        assert np.array_equal(j.position, sol[j.point])
    assert np.array_equal(r.axle, sol[bike.wheels.rear_axle])
