"""``[chart]``: the front points from a geometry chart, round trips, published charts and one-line errors.

The reference of every round trip is the drawing itself: the bundled Horst
example's front points are measured here (with plain vector projections)
into chart numbers and the measuring code of ``linkage geometry``; the
chart built from those numbers must give back the drawn points and every
number to 1e-9.  The published charts are checked on what they print
beyond what builds the bike (wheelbase, trail, fork length).
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
import warnings

import numpy as np
import pytest
import tomlkit

import bikes
from linkage import examples
from linkage.bike import Bike
from linkage.bikefile import load_bike
from linkage.chart import RIMS, tyre_radius
from linkage.cli import main
from linkage.errors import BikeFileError, InclinedDrawingWarning
from linkage.geometry_report import geometry_table
from linkage.levelling import rotate_points

FRONT = ("head_top", "head_bottom", "front_axle", "saddle")


def horst_data() -> dict:
    return tomllib.loads(examples.path("horst").read_text())


def measured_chart(data: dict) -> dict:
    """Every chart number of a drawn (level) bike, measured from its points and by ``geometry_table``."""
    b = Bike.from_dict(data)
    g = geometry_table(b, fork="top").values
    P = {k: np.array(v, dtype=float) for k, v in data["points"].items()}
    T, B, A, S = P["head_top"], P["head_bottom"], P["front_axle"], P["saddle"]
    u = (T - B) / np.linalg.norm(T - B)
    p = np.array([u[1], -u[0]])  # perpendicular to the axis, forwards
    chart = {k: g[k]["top_out"] for k in ("reach", "stack", "head_angle", "seat_angle", "bb_drop", "bb_height",
                                          "wheelbase", "front_centre", "rear_centre", "trail", "chainstay")}
    chart.update(head_tube=float(np.linalg.norm(T - B)), saddle_height=float(np.linalg.norm(S)),
                 offset=float((A - T) @ p), axle_to_crown=float(-(A - T) @ u - np.linalg.norm(T - B)))
    return chart


def chart_data(data: dict, chart: dict) -> dict:
    """``data`` with its front points removed and ``chart`` in their place."""
    out = copy.deepcopy(data)
    for k in FRONT:
        del out["points"][k]
    out["chart"] = dict(chart)
    return out


BASE_KEYS = ("reach", "stack", "head_angle", "seat_angle", "head_tube", "saddle_height", "offset", "axle_to_crown")


def cli_geometry(tmp_path, data, *extra) -> dict:
    path = tmp_path / "chart.toml"
    path.write_text(tomlkit.dumps(data))
    out = tmp_path / "geometry.json"
    assert main(["geometry", str(path), "--fork", "top", "--out", str(out), *extra]) == 0
    return {k: v["top_out"] for k, v in json.loads(out.read_text())["geometry"].items()}


# ------------------------------------------------------------- round trips
#: Each quantity, and the chart (as keys of the measured chart) that gives it.
VARIANTS = {
    "reach": BASE_KEYS, "stack": BASE_KEYS, "head_angle": BASE_KEYS, "seat_angle": BASE_KEYS,
    "bb_drop": ("reach", "stack", "head_angle", "seat_angle", "head_tube", "saddle_height", "offset", "bb_drop"),
    "bb_height": ("reach", "stack", "head_angle", "seat_angle", "head_tube", "saddle_height", "offset", "bb_height"),
    "trail": ("reach", "stack", "head_angle", "seat_angle", "head_tube", "saddle_height", "trail", "bb_drop"),
    "chainstay": (*BASE_KEYS, "chainstay"), "rear_centre": (*BASE_KEYS, "rear_centre"),
    "wheelbase": (*BASE_KEYS, "wheelbase"), "front_centre": (*BASE_KEYS, "front_centre"),
}


@pytest.mark.parametrize("quantity", list(VARIANTS))
def test_geometry_reproduces_each_chart_number(tmp_path, quantity):
    data = horst_data()
    full = measured_chart(data)
    chart = {k: full[k] for k in VARIANTS[quantity]}
    # every quantity at once, with the redundant ones checked to a tight tolerance
    chart["tolerance"] = 1e-9
    got = cli_geometry(tmp_path, chart_data(data, chart))
    assert got[quantity] == pytest.approx(chart[quantity], abs=1e-9)
    for k in set(chart) & set(got):
        assert got[k] == pytest.approx(chart[k], abs=1e-9), k
    # and the built points are the drawn ones
    b = Bike.from_dict(chart_data(data, chart))
    for k in FRONT:
        np.testing.assert_allclose(b.point(k), data["points"][k], atol=1e-9, rtol=0)


def _axis(b):
    T, B = b.point("head_top"), b.point("head_bottom")
    u = (T - B) / np.linalg.norm(T - B)
    return T, B, u, np.array([u[1], -u[0]])


@pytest.mark.parametrize("quantity", ["offset", "axle_to_crown", "head_tube", "lower_stack", "saddle_height",
                                      "seat_tube"])
def test_the_fork_and_seat_numbers_are_in_the_points(quantity):
    """What the geometry table does not print, measured on the built points (projections on the axis)."""
    data = horst_data()
    full = measured_chart(data)
    chart = {k: full[k] for k in BASE_KEYS}
    chart.update(offset=40.0, axle_to_crown=560.0, head_tube=120.0, lower_stack=12.0)
    if quantity == "seat_tube":
        chart["seat_tube"] = chart.pop("saddle_height") - 200.0
    b = Bike.from_dict(chart_data(data, chart))
    T, B, u, p = _axis(b)
    A, S = b.point("front_axle"), b.point("saddle")
    measured = {"offset": (A - T) @ p, "head_tube": np.linalg.norm(T - B),
                "axle_to_crown": -(A - B) @ u - chart["lower_stack"], "lower_stack": -(A - B) @ u - 560.0,
                "saddle_height": np.linalg.norm(S), "seat_tube": np.linalg.norm(S)}
    assert measured[quantity] == pytest.approx(chart[quantity], abs=1e-9)
    # the angles do not depend on these
    g = geometry_table(b, fork="top").values
    assert g["head_angle"]["top_out"] == pytest.approx(chart["head_angle"], abs=1e-9)
    assert g["seat_angle"]["top_out"] == pytest.approx(chart["seat_angle"], abs=1e-9)


def test_fork_travel_and_tyres_come_from_the_chart(tmp_path):
    data = horst_data()
    full = measured_chart(data)
    chart = {k: full[k] for k in ("reach", "stack", "head_angle", "seat_angle", "saddle_height", "offset",
                                  "bb_drop")}
    chart.update(fork_travel=140.0, front_wheel="29", rear_wheel="27.5", front_tyre=2.5, rear_tyre=2.4,
                 rear_tyre_height=58.0)
    d = chart_data(data, chart)
    del d["fork"]["travel"]
    del d["wheels"]["rear_radius"], d["wheels"]["front_radius"]
    b = Bike.from_dict(d)
    assert b.fork.travel == 140.0
    assert b.wheels.front_radius == pytest.approx(622.0 / 2 + 2.5 * 25.4, abs=1e-12)
    assert b.wheels.rear_radius == pytest.approx(584.0 / 2 + 58.0, abs=1e-12)
    # the mullet's ground touches both tyres: BB drop is the mean axle height over it minus the BB's
    g = geometry_table(b, fork="top").values
    assert g["bb_drop"]["top_out"] == pytest.approx(chart["bb_drop"], abs=1e-9)
    # a radius in [wheels] overrides the chart's tyre
    d["wheels"]["front_radius"] = 380.0
    assert Bike.from_dict(d).wheels.front_radius == 380.0


def test_tyre_table():
    assert RIMS["29"] == 622.0 and RIMS["27.5"] == 584.0 and RIMS["26"] == 559.0
    assert tyre_radius("29", 2.4) == pytest.approx(311.0 + 60.96, abs=1e-12)
    assert tyre_radius(622.0, 2.4, 61.0) == 372.0


def test_an_inclined_rear_end_gets_the_chart_front_and_a_warning(tmp_path, capsys):
    """The rear end drawn rotated 3 deg: the chart's front stands on the same ground, and the file warns."""
    data = horst_data()
    full = measured_chart(data)
    chart = {k: full[k] for k in BASE_KEYS}
    d = chart_data(data, chart)
    d["points"] = {k: list(v) for k, v in rotate_points(d["points"], math.radians(3.0)).items()}
    d["mass"]["centre"] = list(rotate_points({"m": d["mass"]["centre"]}, math.radians(3.0))["m"])
    got = cli_geometry(tmp_path, d)
    err = capsys.readouterr().err
    assert "inclined +3.00 deg" in err and "linkage level" in err and err.count("\n") == 1, err
    for k in ("reach", "stack", "head_angle", "seat_angle"):
        assert got[k] == pytest.approx(chart[k], abs=1e-9), k
    b = Bike.from_dict(d)
    np.testing.assert_allclose(b.point("front_axle"),
                               rotate_points({"a": data["points"]["front_axle"]}, math.radians(3.0))["a"],
                               atol=1e-9)
    with pytest.warns(InclinedDrawingWarning):
        load_bike(tmp_path / "chart.toml")


def test_the_bundled_ripmo_prints_the_charts_chainstay(tmp_path):
    g = geometry_table(examples.load("ibis_ripmo_v2"), fork="top").values
    assert f"{g['chainstay']['top_out']:.1f}" == "435.0"
    assert g["chainstay"]["top_out"] == pytest.approx(math.hypot(433.964, 30.0), abs=1e-9)


# --------------------------------------------------------- published charts
#: Published manufacturer charts (size, model year, source). ``fork_length`` is the published fork
#: axle-to-crown, compared with what the chart's stack, head tube and BB drop leave for it.
PUBLISHED = {
    # Ibis Ripmo V2 (2021), size L, Ibis' published chart as listed by geometrics.mtb-news.de
    "ibis_ripmo_v2_L_2021": dict(chart=dict(reach=475.0, stack=628.0, head_angle=64.9, seat_angle=76.0,
                                            head_tube=110.0, offset=44.0, bb_drop=30.0),
                                 chainstay=435.0, bb_height=341.0, printed=dict(wheelbase=1238.0, trail=125.0)),
    # Liteville 301 MK15.3 (2022), size L, Liteville's published chart as listed by geometrics.mtb-news.de
    "liteville_301_L_2022": dict(chart=dict(reach=462.0, stack=619.68, head_angle=64.5, seat_angle=75.24,
                                            offset=44.0, bb_drop=25.0),
                                 chainstay=438.0, bb_height=349.0, printed=dict(wheelbase=1232.0, trail=129.64)),
    # Salsa Fargo (2017), sizes MD and XL, Salsa's published chart (as collected in the bikegeo data set,
    # github.com/smopucilowski/bikegeo, salsa/fargo/year_2017.py)
    "salsa_fargo_MD_2017": dict(chart=dict(reach=368.4, stack=643.1, head_angle=69.0, seat_angle=73.0,
                                           head_tube=140.0, offset=45.0, bb_drop=70.0),
                                chainstay=445.0, printed=dict(wheelbase=1077.0), fork_length=483.0,
                                radius=tyre_radius("29", 2.2)),
    "salsa_fargo_XL_2017": dict(chart=dict(reach=409.1, stack=689.7, head_angle=69.0, seat_angle=73.0,
                                           head_tube=190.0, offset=45.0, bb_drop=70.0, seat_tube=558.8),
                                chainstay=445.0, printed=dict(wheelbase=1136.0), fork_length=483.0,
                                radius=tyre_radius("29", 2.2)),
    # Kona Rove LTD (2018), size 52, Kona's published chart (bikegeo data set, kona/rove_ltd/year_2018.py)
    "kona_rove_ltd_52_2018": dict(chart=dict(reach=383.0, stack=570.0, head_angle=71.0, seat_angle=74.0,
                                             head_tube=144.5, offset=45.0, bb_drop=72.0, seat_tube=520.0),
                                  chainstay=435.0, bb_height=271.0, printed=dict(wheelbase=1031.0),
                                  fork_length=395.0),
}


def published_bike(case: dict) -> dict:
    """A single pivot whose rear axle the chart's chainstay and BB drop place (both wheels equal)."""
    chart = case["chart"]
    radius = case["radius"] if "radius" in case else case["bb_height"] + chart["bb_drop"]
    drop = chart["bb_drop"]
    rear = [-math.sqrt(case["chainstay"] ** 2 - drop ** 2), drop]
    data = bikes.single_pivot(points={"rear_axle": rear}, shock={"stroke": 20.0})  # ~65 mm: clears the seat tube
    del data["points"]["front_axle"]
    data["wheels"].update(rear_radius=radius, front_radius=radius)
    # a saddle height where the chart gives no seat-tube length (no chart number depends on it)
    data["chart"] = {"saddle_height": 700.0, **chart, "chainstay": case["chainstay"], "tolerance": 1e-9}
    if "seat_tube" in chart:
        del data["chart"]["saddle_height"]
    return data


@pytest.mark.parametrize("name", list(PUBLISHED))
def test_published_charts_reproduce_within_their_rounding(tmp_path, name):
    case = PUBLISHED[name]
    got = cli_geometry(tmp_path, published_bike(case))
    for k, v in {**case["chart"], "chainstay": case["chainstay"]}.items():
        if k in got:
            assert got[k] == pytest.approx(v, abs=1e-9), k
    if "bb_height" in case:
        assert got["bb_height"] == pytest.approx(case["bb_height"], abs=1e-9)
    # what the chart prints beyond what built the bike: within its rounding (1 mm, angles to 0.05 deg)
    for k, v in case["printed"].items():
        assert abs(got[k] - v) <= 1.5, (k, got[k], v)
    if "fork_length" in case:
        b = Bike.from_dict(published_bike(case))
        _, B, u, _ = _axis(b)
        below = -(b.point("front_axle") - B) @ u  # head tube bottom to the offset's foot
        lower_stack = below - case["fork_length"]
        assert 0.0 <= lower_stack <= 20.0, lower_stack  # a headset's lower stack


# ------------------------------------------------------------------ errors
ERRORS = [
    ("trail-offset", {"trail": 100.0}, "[chart] trail 100 mm and offset"),
    ("drop-crown", {"bb_drop": 20.0}, "[chart] bb_drop 20 mm and axle_to_crown"),
    ("wheelbase", {"wheelbase": 1230.0}, "[chart] wheelbase 1230 mm does not match"),
    ("chainstay", {"chainstay": 440.0}, "[chart] chainstay 440 mm does not match the drawn rear axle 'rear_axle'"),
    ("front-centre", {"front_centre": 790.0}, "[chart] front_centre 790 mm does not match reach"),
    ("both-drops", {"bb_drop": 30.0, "bb_height": 342.0}, "[chart] gives both bb_drop and bb_height"),
    ("both-stays", {"chainstay": 436.0, "rear_centre": 435.0}, "gives both chainstay and rear_centre"),
    ("no-reach", {"reach": None}, "[chart] reach is missing"),
    ("no-saddle", {"saddle_height": None}, "[chart] needs saddle_height or seat_tube"),
    ("no-fork", {"axle_to_crown": None}, "[chart] needs axle_to_crown, bb_drop or bb_height"),
    ("unknown-key", {"reech": 1.0}, "unknown key 'reech' in [chart] (did you mean 'reach'?)"),
    ("bad-angle", {"head_angle": 95.0}, "[chart] head_angle must satisfy"),
    ("bad-rim", {"front_wheel": "28"}, "[chart] front_wheel must be one of"),
]


@pytest.mark.parametrize("changes, message", [pytest.param(c, m, id=i) for i, c, m in ERRORS])
def test_contradictory_charts_are_one_line_errors(tmp_path, capsys, changes, message):
    data = horst_data()
    full = measured_chart(data)
    chart = {k: full[k] for k in BASE_KEYS}
    for k, v in changes.items():
        if v is None:
            chart.pop(k)
        else:
            chart[k] = v
    path = tmp_path / "bad.toml"
    path.write_text(tomlkit.dumps(chart_data(data, chart)))
    assert main(["analyze", str(path), "--steps", "5"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"linkage: error: {path}") and message in err, err


def test_a_point_drawn_and_built_is_an_error():
    data = horst_data()
    d = chart_data(data, {k: measured_chart(data)[k] for k in BASE_KEYS})
    d["points"]["saddle"] = [-160.0, 720.0]
    with pytest.raises(BikeFileError, match="point 'saddle' is built by \\[chart\\]"):
        Bike.from_dict(d)


def test_fork_travel_given_twice_must_agree():
    data = horst_data()
    d = chart_data(data, {**{k: measured_chart(data)[k] for k in BASE_KEYS}, "fork_travel": 160.0})
    with pytest.raises(BikeFileError, match="fork_travel 160 mm and \\[fork\\] travel 150 mm disagree"):
        Bike.from_dict(d)


def test_a_file_without_chart_is_read_as_before():
    data = horst_data()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = load_bike(examples.path("horst"))
    np.testing.assert_array_equal(b.coords, np.array(list(data["points"].values()), dtype=float))


def test_the_chainstay_curve_is_the_axle_distance_through_the_travel():
    from linkage.analysis import analyze
    from linkage.kinematics.solver import solve

    b = examples.load("horst")
    a = analyze(b, steps=11, attitude="pitch", fork="follow")
    axle = solve(b, a.curves["shock_stroke"]).points[:, b.index(b.wheels.rear_axle)]
    np.testing.assert_allclose(a.curves["chainstay"], np.hypot(axle[:, 0], axle[:, 1]), rtol=0, atol=1e-9)
    # and it is not the horizontal rear centre (the axle is 30 mm above the BB)
    assert a.curves["chainstay"][0] - a.curves["rear_centre"][0] == pytest.approx(
        math.hypot(435.0, 30.0) - 435.0, abs=1e-9)


def test_linkage_level_on_a_chart_file_turns_the_rear_end_only(tmp_path, capsys):
    """A chart file whose rear end is drawn 3 deg off: levelled, it is the level chart file, number for number."""
    from linkage.analysis import analyze

    data = horst_data()
    chart = {k: measured_chart(data)[k] for k in BASE_KEYS}
    level = chart_data(data, chart)
    tilted = copy.deepcopy(level)
    tilted["points"] = {k: list(v) for k, v in rotate_points(level["points"], math.radians(3.0)).items()}
    tilted["mass"]["centre"] = list(rotate_points({"m": level["mass"]["centre"]}, math.radians(3.0))["m"])
    src, out = tmp_path / "tilted.toml", tmp_path / "level.toml"
    src.write_text(tomlkit.dumps(tilted))
    assert main(["level", str(src), "--out", str(out)]) == 0
    capsys.readouterr()
    assert tomllib.loads(out.read_text())["chart"] == tomllib.loads(src.read_text())["chart"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", InclinedDrawingWarning)
        got = analyze(load_bike(out), steps=11, attitude="pitch", fork="sag").curves
    want = analyze(Bike.from_dict(level), steps=11, attitude="pitch", fork="sag").curves
    for key in want.keys():
        np.testing.assert_allclose(got[key], want[key], rtol=1e-6, atol=1e-5, err_msg=key)
