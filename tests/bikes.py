"""Canonical test bikes, built in code in the bike-file schema.

Every fixture is a function returning a fresh ``dict`` (parsed-TOML shape),
so a test can change any table before validation::

    data = single_pivot(shock={"stroke": 80.0})
    b = bike("horst")                       # validated Bike
    b = bike("horst", points={"horst_pivot": [-395.0, 10.0]})

Overrides merge one level deep: a mapping replaces keys inside the table of
that name (``points={...}`` moves or adds points), anything else replaces the
table.  ``drop=("shock.eye_to_eye", ...)`` deletes keys.

The good bikes cover the supported layouts the tests need:
single pivot, Horst four-bar, a four-bar whose frame links are exactly
parallel at top-out (IC at infinity there), a split pivot (the axle is the
joint of chainstay and seatstay) and a floating shock (shock between two
moving links: rotation-driven solving plan).  The bad ones feed the error
tests.  :func:`random_single_pivot` and :func:`random_four_bar` are
hypothesis strategies of valid bikes.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from hypothesis import assume
from hypothesis import strategies as st

from linkage.bike import Bike
from linkage.errors import AssemblyError, ImplausibleError

CASSETTE = [10, 12, 14, 16, 18, 21, 24, 28, 33, 39, 45, 51]


def _common(name, points, frame, links, eyes, stroke, *, brake=None, eye_to_eye=None, sag=0.30):
    data = {
        "bike": {"name": name},
        "points": {k: [float(x), float(y)] for k, (x, y) in points.items()},
        "frame": {"points": list(frame)},
        "links": [{"name": n, "points": list(p)} for n, p in links],
        "shock": {"eyes": list(eyes), "stroke": float(stroke), "sag": sag},
        "wheels": {"rear_axle": "rear_axle", "front_axle": "front_axle",
                   "rear_radius": 372.0, "front_radius": 372.0},
        "drivetrain": {"chainrings": [32, 34], "cogs": list(CASSETTE)},
        "mass": {"centre": [330.0, 1080.0]},
    }
    if eye_to_eye is not None:
        data["shock"]["eye_to_eye"] = float(eye_to_eye)
    if brake is not None:
        data["brake"] = {"link": brake}
    return data


def merge(data: dict, overrides: dict, drop=()) -> dict:
    """``data`` with tables updated from ``overrides`` (one level deep) and ``drop`` keys removed."""
    data = copy.deepcopy(data)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key].update(copy.deepcopy(value))
        else:
            data[key] = copy.deepcopy(value)
    for dotted in drop:
        table, _, key = dotted.partition(".")
        if key:
            data[table].pop(key, None)
        else:
            data.pop(table, None)
    return data


# ---------------------------------------------------------------- good bikes
def single_pivot(drop=(), **overrides) -> dict:
    """Single pivot: the swingarm carries the axle and drives the shock. ~160 mm travel."""
    points = {"main_pivot": (40.0, 160.0), "rear_axle": (-432.0, 8.0), "shock_swingarm": (-15.0, 330.0),
              "shock_frame": (205.0, 255.0), "front_axle": (808.0, 30.0)}
    data = _common("test single pivot", points, ["main_pivot", "shock_frame", "front_axle"],
                   [("swingarm", ["main_pivot", "rear_axle", "shock_swingarm"])],
                   ["shock_frame", "shock_swingarm"], 50.0)
    return merge(data, overrides, drop)


def horst(drop=(), **overrides) -> dict:
    """Horst four-bar: chainstay and rocker pinned to the frame, the seatstay carries the axle.

    ~150 mm travel, leverage ratio 2.6 -> 2.5 -> 3.3, IC ahead of the BB.
    """
    points = {"main_pivot": (-20.0, 70.0), "horst_pivot": (-400.0, 15.0), "rear_axle": (-435.0, 30.0),
              "rocker_stay": (-165.0, 465.0), "rocker_pivot": (-40.0, 420.0), "shock_rocker": (-5.0, 475.0),
              "shock_frame": (170.0, 320.0), "front_axle": (800.0, 30.0)}
    data = _common("test horst", points, ["main_pivot", "rocker_pivot", "shock_frame", "front_axle"],
                   [("seatstay", ["horst_pivot", "rear_axle", "rocker_stay"]),
                    ("chainstay", ["main_pivot", "horst_pivot"]),
                    ("rocker", ["rocker_pivot", "rocker_stay", "shock_rocker"])],
                   ["shock_frame", "shock_rocker"], 57.5, brake="seatstay")
    return merge(data, overrides, drop)


def parallel_four_bar(drop=(), **overrides) -> dict:
    """A Horst-type four-bar whose chainstay and rocker are exactly parallel at top-out.

    Chainstay vector (-380, -55), rocker vector (-190, -27.5) = half of it
    (cross product exactly 0 in floating point): the IC is at infinity at
    s = 0 and finite after.
    """
    points = {"main_pivot": (-20.0, 70.0), "horst_pivot": (-400.0, 15.0), "rear_axle": (-435.0, 30.0),
              "rocker_stay": (-230.0, 392.5), "rocker_pivot": (-40.0, 420.0), "shock_rocker": (12.0, 472.0),
              "shock_frame": (175.0, 309.0), "front_axle": (800.0, 30.0)}
    data = _common("test parallel four-bar", points, ["main_pivot", "rocker_pivot", "shock_frame", "front_axle"],
                   [("seatstay", ["horst_pivot", "rear_axle", "rocker_stay"]),
                    ("chainstay", ["main_pivot", "horst_pivot"]),
                    ("rocker", ["rocker_pivot", "rocker_stay", "shock_rocker"])],
                   ["shock_frame", "shock_rocker"], 45.0)
    return merge(data, overrides, drop)


def split_pivot(drop=(), **overrides) -> dict:
    """Split pivot: the rear axle is the joint of chainstay and seatstay; caliper on the seatstay."""
    points = {"main_pivot": (-20.0, 70.0), "rear_axle": (-435.0, 30.0), "rocker_stay": (-165.0, 465.0),
              "rocker_pivot": (-40.0, 420.0), "shock_rocker": (7.0, 467.0), "shock_frame": (170.0, 304.0),
              "front_axle": (800.0, 30.0)}
    data = _common("test split pivot", points, ["main_pivot", "rocker_pivot", "shock_frame", "front_axle"],
                   [("chainstay", ["main_pivot", "rear_axle"]),
                    ("seatstay", ["rear_axle", "rocker_stay"]),
                    ("rocker", ["rocker_pivot", "rocker_stay", "shock_rocker"])],
                   ["shock_frame", "shock_rocker"], 50.0, brake="seatstay")
    return merge(data, overrides, drop)


def floating_shock(drop=(), **overrides) -> dict:
    """Horst four-bar with the shock between the rocker and a chainstay yoke (both moving).

    No dyad can be driven by the shock: the plan turns the chainstay and
    finds the stroke by iteration.  ~150 mm travel, LR 2.8 -> 2.5 -> 2.7.
    """
    points = {"main_pivot": (-20.0, 70.0), "horst_pivot": (-400.0, 15.0), "rear_axle": (-435.0, 30.0),
              "rocker_stay": (-165.0, 465.0), "rocker_pivot": (-40.0, 420.0), "shock_rocker": (13.0, 458.0),
              "shock_yoke": (-27.0, 213.0), "front_axle": (800.0, 30.0)}
    data = _common("test floating shock", points, ["main_pivot", "rocker_pivot", "front_axle"],
                   [("seatstay", ["horst_pivot", "rear_axle", "rocker_stay"]),
                    ("chainstay", ["main_pivot", "horst_pivot", "shock_yoke"]),
                    ("rocker", ["rocker_pivot", "rocker_stay", "shock_rocker"])],
                   ["shock_yoke", "shock_rocker"], 57.5, brake="seatstay")
    return merge(data, overrides, drop)


# ----------------------------------------------------------------- bad bikes
def cannot_assemble(drop=(), **overrides) -> dict:
    """The Horst bike with a 75 mm stroke: rocker and shock stop closing near 66 mm."""
    return horst(drop, **merge({"shock": {"stroke": 75.0}, "bike": {"name": "test cannot assemble"}}, overrides))


def toggle(drop=(), **overrides) -> dict:
    """Floating shock whose length passes a minimum (dead centre) near 23 mm of its 57.5 mm stroke."""
    base = floating_shock(points={"shock_rocker": [20.0, 420.0], "shock_yoke": [20.0, 160.0]},
                          bike={"name": "test toggle"})
    return merge(base, overrides, drop)


def straightens_between_samples(drop=(), **overrides) -> dict:
    """A Horst four-bar whose chainstay and seatstay straighten only between two of 1001 uniform strokes.

    The chainstay's frame pivot is moved ahead of and below the rocker pivot,
    so the distance from it to the rocker's seatstay pivot peaks inside the
    stroke (where the rocker points straight away from it); the Horst pivot
    is redrawn so that chainstay + seatstay is a hair shorter than that peak,
    with the window where they cannot reach centred between two samples of
    the uniform grid.  Computed here from the rocker's rotation alone; see
    :func:`straightening_stroke`.
    """
    data = horst(bike={"name": "test straightens between samples"})
    pts = {k: np.array(v, dtype=float) for k, v in data["points"].items()}
    O, S0 = pts["rocker_pivot"], pts["rocker_stay"]
    C = O + 350.0 * np.array([math.cos(math.radians(-60.0)), math.sin(math.radians(-60.0))])
    s_star, d_max, curvature = straightening_stroke(data, C)
    full = data["shock"]["stroke"]
    spacing = full / 1000
    gap = spacing * (0.5 - abs((s_star / spacing) % 1.0 - 0.5))  # to the nearest grid sample
    eps = 0.5 * curvature * (0.4 * gap) ** 2  # the window is 0.8 x the gap wide
    # the Horst pivot on the ellipse |H - C| + |H - S0| = d_max - eps, towards the drawn one
    centre = 0.5 * (C + S0)
    ray = (pts["horst_pivot"] - centre) / np.linalg.norm(pts["horst_pivot"] - centre)
    lo, hi = 0.0, d_max
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        H = centre + mid * ray
        lo, hi = (mid, hi) if np.linalg.norm(H - C) + np.linalg.norm(H - S0) < d_max - eps else (lo, mid)
    H = centre + lo * ray
    points = {"main_pivot": C.tolist(), "horst_pivot": H.tolist()}
    return merge(data, merge({"points": points}, overrides), drop)


def straightening_stroke(data: dict, C) -> tuple[float, float, float]:
    """Stroke (mm) where the rocker's seatstay pivot is farthest from ``C``, that distance, and its curvature.

    From the rocker's rotation alone, in closed form: the distance is largest
    where the rocker's arm to the seatstay pivot points straight away from
    ``C``, which fixes the rocker's turn, then the shock dyad's law of cosines
    gives the stroke (agrees with a 50-digit mpmath root of the distance's
    derivative to 1e-14 mm; a golden-section search on this flat maximum
    cannot get closer than about 1e-6 mm).  The curvature, which only sizes
    the fixture's window, is a central difference.
    """
    pts = {k: np.array(v, dtype=float) for k, v in data["points"].items()}
    O, S0, X0, E = pts["rocker_pivot"], pts["rocker_stay"], pts["shock_rocker"], pts["shock_frame"]
    e2e = float(np.linalg.norm(X0 - E))
    r, d = np.linalg.norm(X0 - O), np.linalg.norm(E - O)

    def dist(s):
        phi0 = math.acos((d * d + r * r - e2e ** 2) / (2 * d * r))
        phi = math.acos((d * d + r * r - (e2e - s) ** 2) / (2 * d * r))
        side = (E - O)[0] * (X0 - O)[1] - (E - O)[1] * (X0 - O)[0]  # the rocker eye's side of pivot -> eye
        turn = (phi - phi0) * np.sign(side)
        c, s_ = math.cos(turn), math.sin(turn)
        S = O + np.array([[c, -s_], [s_, c]]) @ (S0 - O)
        return float(np.linalg.norm(S - C))

    side = (E - O)[0] * (X0 - O)[1] - (E - O)[1] * (X0 - O)[0]
    away, arm = O - C, S0 - O
    turn = math.remainder(math.atan2(away[1], away[0]) - math.atan2(arm[1], arm[0]), 2 * math.pi)
    phi = math.acos((d * d + r * r - e2e ** 2) / (2 * d * r)) + turn * np.sign(side)
    s_star = e2e - math.sqrt(d * d + r * r - 2 * d * r * math.cos(phi))
    full = data["shock"]["stroke"]
    assert 0.0 < s_star < full and 0.0 < phi < math.pi, "the fixture's extreme must lie inside the stroke"
    h = 1e-2
    curvature = -(dist(s_star + h) - 2 * dist(s_star) + dist(s_star - h)) / (h * h)
    return s_star, dist(s_star), curvature


def two_dof(drop=(), **overrides) -> dict:
    """A single pivot whose swingarm is two links pinned together: 2 degrees of freedom."""
    base = single_pivot(points={"arm_joint": [-200.0, 90.0]}, bike={"name": "test two dof"},
                        links=[{"name": "front_arm", "points": ["main_pivot", "arm_joint"]},
                               {"name": "rear_arm", "points": ["arm_joint", "rear_axle", "shock_swingarm"]}])
    return merge(base, overrides, drop)


def zero_dof(drop=(), **overrides) -> dict:
    """A swingarm braced to the frame by a strut: a triangle, 0 degrees of freedom."""
    base = single_pivot(points={"strut_frame": [150.0, 50.0]}, bike={"name": "test zero dof"},
                        frame={"points": ["main_pivot", "shock_frame", "front_axle", "strut_frame"]},
                        links=[{"name": "swingarm", "points": ["main_pivot", "rear_axle", "shock_swingarm"]},
                               {"name": "strut", "points": ["strut_frame", "rear_axle"]}])
    return merge(base, overrides, drop)


def non_dyad(drop=(), **overrides) -> dict:
    """One degree of freedom, but no RRR-dyad solving order from any driver.

    Two ternary links T1 (pinned to the frame) and T2 joined by two binary
    links form a closed four-link loop (a class IV Assur group) whose other
    outer pin is on a crank pinned to the frame; the shock drives the crank.
    Grübler: 3*5 - 2*7 = 1.  Driving the shock, the crank or T1, every
    remaining joint has only one located neighbour.
    """
    points = {"t1_frame": (-20.0, 70.0), "t1_upper": (-200.0, 100.0), "t1_lower": (-200.0, 20.0),
              "t2_upper": (-400.0, 120.0), "t2_lower": (-400.0, 0.0), "rear_axle": (-435.0, 30.0),
              "crank_joint": (-300.0, 350.0), "crank_pivot": (-40.0, 420.0), "shock_crank": (0.0, 440.0),
              "shock_frame": (160.0, 280.0), "front_axle": (800.0, 30.0)}
    data = _common("test non-dyad", points, ["t1_frame", "crank_pivot", "shock_frame", "front_axle"],
                   [("t2", ["t2_upper", "t2_lower", "rear_axle", "crank_joint"]),
                    ("t1", ["t1_frame", "t1_upper", "t1_lower"]),
                    ("upper_link", ["t1_upper", "t2_upper"]),
                    ("lower_link", ["t1_lower", "t2_lower"]),
                    ("crank", ["crank_pivot", "crank_joint", "shock_crank"])],
                   ["shock_frame", "shock_crank"], 50.0)
    return merge(data, overrides, drop)


def eyes_on_one_body(drop=(), **overrides) -> dict:
    """Both shock eyes on the swingarm."""
    base = single_pivot(points={"shock_swingarm_2": [-100.0, 200.0]},
                        links=[{"name": "swingarm",
                                "points": ["main_pivot", "rear_axle", "shock_swingarm", "shock_swingarm_2"]}],
                        shock={"eyes": ["shock_swingarm_2", "shock_swingarm"], "stroke": 20.0})
    return merge(base, overrides, drop)


def point_in_no_body(drop=(), **overrides) -> dict:
    """A point ``bottle_boss`` that no body lists."""
    return single_pivot(drop, **merge({"points": {"bottle_boss": [100.0, 300.0]}}, overrides))


def one_point_body(drop=(), **overrides) -> dict:
    """A link ``fender`` with one point."""
    base = single_pivot(links=[{"name": "swingarm", "points": ["main_pivot", "rear_axle", "shock_swingarm"]},
                               {"name": "fender", "points": ["rear_axle"]}])
    return merge(base, overrides, drop)


# ----------------------------------------------------------- chain routing
def with_idlers(data: dict, idlers, *, frame=(), links=None, points=None, **drivetrain) -> dict:
    """``data`` with ``[[drivetrain.idlers]]`` ``idlers`` = [(point, teeth, side), ...].

    ``points`` adds points, ``frame`` lists extra frame points, ``links``
    maps a body name to extra points; ``drivetrain`` sets more keys
    (``output``, ``gearbox_ratios``, ``chainrings``).
    """
    data = copy.deepcopy(data)
    data["points"].update({k: [float(x), float(y)] for k, (x, y) in (points or {}).items()})
    data["frame"]["points"] += [p for p in frame if p not in data["frame"]["points"]]
    for body in data["links"]:
        body["points"] += [p for p in (links or {}).get(body["name"], ()) if p not in body["points"]]
    if idlers:
        data["drivetrain"]["idlers"] = [{"point": p, "teeth": t, "side": side} for p, t, side in idlers]
    data["drivetrain"].update(copy.deepcopy(drivetrain))
    return data


def high_pivot_idler(drop=(), **overrides) -> dict:
    """A high single pivot (direct shock) with an ``over`` idler on the frame just ahead of the pivot."""
    points = {"main_pivot": (-45.0, 300.0), "rear_axle": (-435.0, 30.0), "shock_swingarm": (15.0, 470.0),
              "shock_frame": (192.6, 323.9), "front_axle": (808.0, 30.0)}
    data = _common("test high pivot", points, ["main_pivot", "shock_frame", "front_axle"],
                   [("swingarm", ["main_pivot", "rear_axle", "shock_swingarm"])],
                   ["shock_frame", "shock_swingarm"], 62.5)
    data = with_idlers(data, [("idler", 16, "over")], points={"idler": (-25.0, 300.0)}, frame=["idler"])
    return merge(data, overrides, drop)


def swingarm_idler(drop=(), **overrides) -> dict:
    """The same high pivot with the idler on the swingarm, behind and above the pivot."""
    data = high_pivot_idler()
    data["points"]["idler"] = [-70.0, 325.0]
    data["frame"]["points"].remove("idler")
    data["links"][0]["points"].append("idler")
    return merge(data, overrides, drop)


def under_idler(drop=(), **overrides) -> dict:
    """The single pivot with a top roller: an ``under`` idler on the frame pressing the run down, and a
    second ``over`` idler on the swingarm."""
    data = with_idlers(single_pivot(), [("roller", 14, "under"), ("arm_idler", 12, "over")],
                       points={"roller": (-160.0, 85.0), "arm_idler": (-300.0, 100.0)}, frame=["roller"],
                       links={"swingarm": ["arm_idler"]})
    return merge(data, overrides, drop)


def link_idler(drop=(), **overrides) -> dict:
    """The Horst four-bar with an ``over`` idler on its chainstay: a moving link that does not carry the axle."""
    data = with_idlers(horst(), [("idler", 16, "over")], points={"idler": (-150.0, 80.0)},
                       links={"chainstay": ["idler"]})
    return merge(data, overrides, drop)


def gearbox_single_pivot(drop=(), **overrides) -> dict:
    """The single pivot driven by a gearbox output sprocket behind the BB, three ratios."""
    data = with_idlers(single_pivot(), [], points={"output": (-40.0, 25.0)}, frame=["output"],
                       output="output", gearbox_ratios=[1.82, 1.0, 0.55], chainrings=[30])
    return merge(data, overrides, drop)


def gearbox_at_bb(drop=(), **overrides) -> dict:
    """The single pivot with a gearbox whose output sprocket is at the BB (a plain chain), three ratios."""
    data = merge(single_pivot(), {"drivetrain": {"gearbox_ratios": [1.82, 1.0, 0.55], "chainrings": [30]}})
    return merge(data, overrides, drop)


# ------------------------------------- bikes that assemble but are no suspension
def rigid_axle(drop=(), **overrides) -> dict:
    """The axle on a swingarm braced to the frame by a strut; the shock turns a separate rocker."""
    base = zero_dof(points={"rocker_pivot": [100.0, 300.0], "shock_rocker": [0.0, 350.0]},
                    bike={"name": "test rigid axle"},
                    frame={"points": ["main_pivot", "shock_frame", "front_axle", "strut_frame", "rocker_pivot"]},
                    links=[{"name": "swingarm", "points": ["main_pivot", "rear_axle", "shock_swingarm"]},
                           {"name": "strut", "points": ["strut_frame", "rear_axle"]},
                           {"name": "rocker", "points": ["rocker_pivot", "shock_rocker"]}],
                    shock={"eyes": ["shock_frame", "shock_rocker"]})
    return merge(base, overrides, drop)


def zero_length_rocker(drop=(), **overrides) -> dict:
    """The Horst bike with the seatstay pinned 1 um from the rocker's own pivot: the rocker cannot move it."""
    return horst(drop, **merge({"points": {"rocker_stay": [-40.0, 420.001]},
                                "bike": {"name": "test zero-length rocker"}}, overrides))


def inverted_shock(drop=(), **overrides) -> dict:
    """A single pivot whose shock eye is below the main pivot: compressing the shock drops the axle."""
    return single_pivot(drop, **merge({"points": {"shock_swingarm": [-15.0, -10.0], "shock_frame": [185.0, -40.0]},
                                       "bike": {"name": "test inverted shock"}}, overrides))


def front_behind(drop=(), **overrides) -> dict:
    """The front axle drawn behind the rear axle."""
    return single_pivot(drop, **merge({"points": {"front_axle": [-900.0, 30.0]}}, overrides))


def wheels_overlap(drop=(), **overrides) -> dict:
    """Axles 732 mm apart with 372 mm wheels."""
    return single_pivot(drop, **merge({"points": {"front_axle": [300.0, 30.0]}}, overrides))


def mass_underground(drop=(), **overrides) -> dict:
    """The mass centre below the ground line (rear axle 8 mm up, 372 mm wheel: ground at y = -364)."""
    return single_pivot(drop, **merge({"mass": {"centre": [330.0, -400.0]}}, overrides))


def near_toggle(margin: float, drop=(), **overrides) -> dict:
    """The Horst bike whose stroke ends ``margin`` mm before rocker and shock reach dead centre (66.37 mm)."""
    limit = _toggle_stroke()
    return horst(drop, **merge({"shock": {"stroke": limit - margin}, "bike": {"name": "test near toggle"}},
                               overrides))


def _toggle_stroke() -> float:
    from linkage.kinematics.solver import solve

    try:
        solve(Bike.from_dict(cannot_assemble()), [0.0])
    except AssemblyError as exc:
        return float(exc.stroke)
    raise AssertionError("the cannot_assemble fixture assembles")  # pragma: no cover


IMPLAUSIBLE = ("rigid_axle", "zero_length_rocker", "inverted_shock", "front_behind", "wheels_overlap",
               "mass_underground")


# ---------------------------------------------------------------- front ends
def front_end_points(front_axle, *, head_angle=65.0, offset=44.0, stack=630.0, head_tube=110.0,
                     seat_angle=76.0, saddle_height=720.0) -> dict:
    """Head tube top and bottom and saddle, by hand from magazine numbers.

    The steering axis leans back at ``head_angle`` (deg from the frame's x
    axis); the line parallel to it ``offset`` mm ahead passes through
    ``front_axle``; its top point is ``stack`` above the BB and the bottom
    ``head_tube`` below it along the axis; the saddle is ``saddle_height``
    above the BB on the line at ``seat_angle`` behind it.
    """
    a = math.radians(head_angle)
    up = np.array([-math.cos(a), math.sin(a)])      # along the axis, bottom -> top
    ahead = np.array([math.sin(a), math.cos(a)])    # perpendicular to it, forwards
    axle = np.asarray(front_axle, dtype=float)
    lam = (stack - axle[1] + offset * ahead[1]) / up[1]
    top = axle - offset * ahead + lam * up
    bottom = top - head_tube * up
    saddle = (-saddle_height / math.tan(math.radians(seat_angle)), saddle_height)
    return {"head_top": tuple(top), "head_bottom": tuple(bottom), "saddle": saddle}


def with_front_end(data: dict, *, travel=160.0, sag=0.20, fork=True, **geometry) -> dict:
    """``data`` with a steering axis and saddle on the frame, ``[geometry]`` and (``fork``) ``[fork]``."""
    data = copy.deepcopy(data)
    pts = front_end_points(data["points"]["front_axle"], **geometry)
    data["points"].update({k: [float(v[0]), float(v[1])] for k, v in pts.items()})
    data["frame"]["points"] = [*data["frame"]["points"], *pts]
    data["geometry"] = {"head_tube": ["head_top", "head_bottom"], "saddle": "saddle"}
    if fork:
        data["fork"] = {"travel": float(travel), "sag": float(sag)}
    return data


def level_axles(drop=(), **overrides) -> dict:
    """A single pivot with equal wheels and both axles drawn at y = 30, head angle 65 deg, a 160 mm fork."""
    data = with_front_end(single_pivot(points={"rear_axle": [-432.0, 30.0]}))
    data["bike"]["name"] = "test level axles"
    return merge(data, overrides, drop)


#: A published geometry chart: Liteville 301 MK15.3 (2022), size L, as listed by geometrics.mtb-news.de.
LITEVILLE_301_L = {"reach": 462.0, "stack": 619.68, "head_angle": 64.5, "seat_angle": 75.24, "offset": 44.0,
                   "bb_drop": 25.0, "chainstay": 438.0, "bb_height": 349.0, "wheelbase": 1232.0,
                   "trail": 129.64}


def chart_bike(chart: dict, drop=(), **overrides) -> dict:
    """A single pivot drawn from a chart's reach, stack, head angle, offset, BB drop and height, chainstay.

    Both wheels have the radius BB height + BB drop, both axles are drawn at
    y = BB drop (static geometry, fork at top-out); the chainstay is the
    straight BB-axle distance.  The other numbers of the chart are left for
    the tests to reproduce.
    """
    drop_ = chart["bb_drop"]
    rear = (-math.sqrt(chart["chainstay"] ** 2 - drop_ ** 2), drop_)
    a = math.radians(chart["head_angle"])
    # the front axle: on y = drop, offset ahead of the axis through the head tube's top (reach, stack)
    up, ahead = np.array([-math.cos(a), math.sin(a)]), np.array([math.sin(a), math.cos(a)])
    top = np.array([chart["reach"], chart["stack"]])
    lam = (drop_ - top[1] - chart["offset"] * ahead[1]) / up[1]
    front = top + lam * up + chart["offset"] * ahead
    data = single_pivot(points={"rear_axle": list(rear), "front_axle": [float(front[0]), float(front[1])]})
    radius = chart["bb_height"] + drop_
    data["wheels"].update(rear_radius=radius, front_radius=radius)
    data = with_front_end(data, head_angle=chart["head_angle"], offset=chart["offset"], stack=chart["stack"],
                          seat_angle=chart["seat_angle"], fork=False)
    data["bike"]["name"] = "test chart bike"
    return merge(data, overrides, drop)


GOOD = ("single_pivot", "horst", "parallel_four_bar", "split_pivot", "floating_shock", "level_axles")
ROUTED = ("high_pivot_idler", "swingarm_idler", "under_idler", "link_idler", "gearbox_single_pivot")
BAD = ("cannot_assemble", "toggle", "two_dof", "zero_dof", "non_dyad", "eyes_on_one_body",
       "point_in_no_body", "one_point_body")
FIXTURES = {name: globals()[name] for name in GOOD + ROUTED + BAD + IMPLAUSIBLE}


def data(name: str, drop=(), **overrides) -> dict:
    """The dict of fixture ``name`` with overrides."""
    return FIXTURES[name](drop, **overrides)


def bike(name: str, drop=(), **overrides) -> Bike:
    """The validated :class:`Bike` of fixture ``name`` (with overrides)."""
    return Bike.from_dict(data(name, drop, **overrides))


def redrawn(name: str, base: Bike, coords, eye_to_eye: float) -> Bike:
    """Fixture ``name`` drawn at ``coords`` (``base.point_names`` order) with top-out ``eye_to_eye``."""
    points = {n: list(map(float, xy)) for n, xy in zip(base.point_names, coords)}
    return Bike.from_dict(data(name, points=points, shock={"eye_to_eye": float(eye_to_eye)}))


# ------------------------------------------------------------------ writing
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(data: dict) -> str:
    """TOML text of bike ``data`` (tables, arrays of tables, scalars and arrays only)."""
    lines = []
    for table, body in data.items():
        if isinstance(body, list) and body and all(isinstance(x, dict) for x in body):
            for entry in body:
                lines.append(f"[[{table}]]")
                lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
                lines.append("")
        elif isinstance(body, dict):
            nested = {k: v for k, v in body.items()
                      if isinstance(v, list) and v and all(isinstance(x, dict) for x in v)}
            lines.append(f"[{table}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in body.items() if k not in nested]
            lines.append("")
            for key, entries in nested.items():
                for entry in entries:
                    lines.append(f"[[{table}.{key}]]")
                    lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
                    lines.append("")
        else:
            raise TypeError(f"top-level {table!r} must be a table")
    return "\n".join(lines)


# ------------------------------------------------- independent references
class ClosureFailed(AssertionError):
    """The brute-force closure found no configuration with every constraint met."""


def body_pairs(bike: Bike) -> list[tuple[int, int, float]]:
    """(i, j, drawn distance) for every pair of points within every body."""
    out = []
    for body in bike.bodies:
        idx = [bike.index(p) for p in body.points]
        for a in range(len(idx)):
            for b in range(a + 1, len(idx)):
                i, j = idx[a], idx[b]
                out.append((i, j, float(np.hypot(*(bike.coords[i] - bike.coords[j])))))
    return out


def brute_force(bike: Bike, strokes, *, step: float = 2.0) -> np.ndarray:
    """Positions by brute-force numeric closure, shape (N, n, 2).

    Every pairwise distance inside every body and the shock length
    ``eye_to_eye - s`` are imposed by :func:`scipy.optimize.least_squares`
    (Levenberg-Marquardt, analytic Jacobian) on the coordinates of every
    point not fixed to the frame.  Continuation from the drawn
    configuration in steps of at most ``step`` mm keeps the assembly branch.
    Knows nothing of dyads, plans or velocities.
    """
    from scipy.optimize import least_squares

    ref = np.asarray(bike.coords, dtype=float)
    frame = set(bike.frame.points)
    free = np.array([i for i, nm in enumerate(bike.point_names) if nm not in frame])
    slot = {int(p): k for k, p in enumerate(free)}
    pairs = body_pairs(bike)
    e1, e2 = (bike.index(e) for e in bike.shock.eyes)
    pairs.append((e1, e2, None))
    ii = np.array([p[0] for p in pairs])
    jj = np.array([p[1] for p in pairs])
    d0 = np.array([p[2] if p[2] is not None else np.nan for p in pairs])

    def full(x):
        pts = ref.copy()
        pts[free] = x.reshape(-1, 2)
        return pts

    def residual(x, length):
        pts = full(x)
        d = np.hypot(*(pts[ii] - pts[jj]).T)
        target = np.where(np.isnan(d0), length, d0)
        return d - target

    def jacobian(x, length):
        pts = full(x)
        diff = pts[ii] - pts[jj]
        u = diff / np.hypot(*diff.T)[:, None]
        jac = np.zeros((len(pairs), 2 * len(free)))
        for r, (i, j) in enumerate(zip(ii, jj)):
            if int(i) in slot:
                jac[r, 2 * slot[int(i)]:2 * slot[int(i)] + 2] += u[r]
            if int(j) in slot:
                jac[r, 2 * slot[int(j)]:2 * slot[int(j)] + 2] -= u[r]
        return jac

    e2e = bike.shock.eye_to_eye
    drawn_s = e2e - float(np.hypot(*(ref[e1] - ref[e2])))
    strokes = np.asarray(strokes, dtype=float)
    out = np.empty(strokes.shape + ref.shape)

    def close(x, s):
        res = least_squares(residual, x, jac=jacobian, args=(e2e - s,), method="lm",
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        x, fun = res.x, res.fun
        # Gauss-Newton polish to round-off: where LM stops depends on the machine's LAPACK kernels; the
        # finite differences of these positions (steps of 1e-3 mm) need them to ~1e-13 mm on any CPU
        for _ in range(8):
            step = np.linalg.lstsq(jacobian(x, e2e - s), -fun, rcond=None)[0]
            new = residual(x + step, e2e - s)
            if not np.max(np.abs(new)) < np.max(np.abs(fun)):
                break
            x, fun = x + step, new
        if not np.max(np.abs(fun)) < 1e-9:
            raise ClosureFailed(f"brute force does not close at stroke {s} mm (residual {np.max(np.abs(fun)):.3g})")
        return x

    for direction in (1, -1):
        sel = np.flatnonzero((strokes - drawn_s) * direction >= 0)
        sel = sel[np.argsort(strokes[sel] * direction)]
        x, s = ref[free].ravel(), drawn_s
        for k in sel:
            n = max(1, int(np.ceil(abs(strokes[k] - s) / step)))
            for t in np.linspace(s, strokes[k], n + 1)[1:]:
                x = close(x, t)
            s = strokes[k]
            out[k] = full(x)
    return out


# -------------------------------------------------------- hypothesis bikes
def _largest_stroke(data: dict, wanted: float) -> float:
    """A stroke up to ``wanted`` with margin.

    The bike must assemble over ``wanted / 0.7``, else 0.7 x its failure stroke;
    0 (the draw is rejected) where it assembles but is not a plausible suspension.
    """
    from linkage.kinematics.solver import solve

    try:
        solve(Bike.from_dict(merge(data, {"shock": {"stroke": wanted / 0.7}})), [0.0])
        return wanted
    except AssemblyError as exc:
        if exc.stroke is None:
            return 0.0
        return min(wanted, 0.7 * exc.stroke)
    except ImplausibleError:  # assembles, but is not a suspension over that stroke (e.g. a near-toggle leverage)
        return 0.0


@st.composite
def random_single_pivot(draw) -> Bike:
    """A valid random single pivot drawn at top-out (hypothesis strategy)."""
    c = st.floats
    pivot = (draw(c(-60.0, 80.0)), draw(c(50.0, 260.0)))
    axle = (draw(c(-460.0, -410.0)), draw(c(-20.0, 60.0)))
    eye_arm = draw(c(120.0, 260.0))
    eye_angle = draw(c(math.radians(60.0), math.radians(150.0)))  # from the pivot, up and back
    eye = (pivot[0] + eye_arm * math.cos(eye_angle), pivot[1] + eye_arm * math.sin(eye_angle))
    # frame eye: ahead of the swingarm eye, at shock length along a direction
    # roughly against the eye's motion
    length = draw(c(190.0, 260.0))
    shock_angle = draw(c(math.radians(-60.0), math.radians(10.0)))
    frame_eye = (eye[0] + length * math.cos(shock_angle), eye[1] + length * math.sin(shock_angle))
    d = math.dist(pivot, frame_eye)
    assume(abs(d - eye_arm) + 15.0 < length < d + eye_arm - 15.0)  # not drawn near a toggle
    # compressing the shock must turn the swingarm clockwise (axle behind the pivot rises)
    turn = (eye[0] - pivot[0]) * (frame_eye[1] - eye[1]) - (eye[1] - pivot[1]) * (frame_eye[0] - eye[0])
    assume(turn < -0.05 * eye_arm * length)
    # compressing the shock by s turns the arm until the toggle at |d - r|
    stroke = min(draw(c(30.0, 70.0)), 0.7 * (length - abs(d - eye_arm)))
    assume(stroke > 10.0)
    points = {"main_pivot": pivot, "rear_axle": axle, "shock_swingarm": eye, "shock_frame": frame_eye,
              "front_axle": (800.0, 30.0)}
    data = single_pivot(points={k: list(v) for k, v in points.items()}, shock={"stroke": stroke},
                        bike={"name": "random single pivot"})
    return Bike.from_dict(data)


@st.composite
def random_four_bar(draw) -> Bike:
    """A valid random Horst four-bar near the :func:`horst` fixture (hypothesis strategy)."""
    base = horst()
    moved = {}
    for name in ("main_pivot", "horst_pivot", "rear_axle", "rocker_stay", "rocker_pivot", "shock_rocker",
                 "shock_frame"):
        x, y = base["points"][name]
        moved[name] = [x + draw(st.floats(-25.0, 25.0)), y + draw(st.floats(-25.0, 25.0))]
    data = merge(base, {"points": moved, "bike": {"name": "random four-bar"}})
    stroke = _largest_stroke(data, draw(st.floats(30.0, 60.0)))
    assume(stroke > 10.0)
    return Bike.from_dict(merge(data, {"shock": {"stroke": stroke}}))


def packaging(bike: Bike, P, *, band: float = 1.0):
    """Where a new frame pivot may go, by hand: (clear, maybe) masks over ``P`` (..., 2).

    Not inside the rear tyre's swept circle anywhere on the axle path (101
    strokes) and not within 25 mm of a point of the bike.  ``clear`` keeps
    ``band`` mm outside the tyre, ``maybe`` allows ``band`` mm inside it (the
    library's envelope is a polygon).
    """
    from linkage.kinematics.solver import solve

    P = np.asarray(P, dtype=float)
    path = solve(bike, np.linspace(0, bike.shock.stroke, 101))[bike.wheels.rear_axle]
    to_path = np.min(np.linalg.norm(P[..., None, :] - path, axis=-1), axis=-1)
    spaced = np.min(np.linalg.norm(P[..., None, :] - bike.coords, axis=-1), axis=-1) >= 25.0
    r = bike.wheels.rear_radius
    return (to_path > r + band) & spaced, (to_path > r - band) & spaced
