"""The levelling maths (linkage.levelling) against independent constructions."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linkage.errors import LinkageError
from linkage.levelling import ground_inclination, levelling_angle, rotate_point, rotate_points


def _tangent_residuals(rear, front, rr, rf, angle):
    """Signed heights of the two axles above the line at ``angle`` touching the rear tyre from below."""
    t = (math.cos(angle), math.sin(angle))
    n = (-t[1], t[0])  # upward normal for a forward-pointing ground
    contact = (rear[0] - rr * n[0], rear[1] - rr * n[1])
    h_front = (front[0] - contact[0]) * n[0] + (front[1] - contact[1]) * n[1]
    return h_front - rf


def test_equal_wheels_is_the_axle_line():
    # equal radii: the ground is parallel to the axle-to-axle line (hand result)
    a = ground_inclination((-435.0, 30.0), (805.0, 95.0), 372.0, 372.0)
    assert a == pytest.approx(math.atan2(65.0, 1240.0), abs=1e-15)


def test_mullet_hand_case():
    # front tyre 30 mm bigger, axles level: the ground falls towards the front by asin(dr / d)
    a = ground_inclination((0.0, 0.0), (1000.0, 0.0), 350.0, 380.0)
    assert a == pytest.approx(-math.asin(30.0 / 1000.0), abs=1e-15)
    assert levelling_angle((0.0, 0.0), (1000.0, 0.0), 350.0, 380.0) == -a


@settings(max_examples=200, deadline=None)
@given(rx=st.floats(-600, -300), ry=st.floats(-100, 100), fx=st.floats(900, 1400), fy=st.floats(-150, 150),
       rr=st.floats(250, 400), rf=st.floats(250, 400))
def test_the_ground_touches_both_tyres_from_below(rx, ry, fx, fy, rr, rf):
    a = ground_inclination((rx, ry), (fx, fy), rr, rf)
    # the line at angle a touching the rear tyre from below also touches the front tyre
    assert _tangent_residuals((rx, ry), (fx, fy), rr, rf, a) == pytest.approx(0.0, abs=1e-8)
    # brute force: the angle at which the front tyre's lowest point relative to that line is zero,
    # found by bisection on the residual, which falls as the angle grows
    lo, hi = a - 0.5, a + 0.5
    assert _tangent_residuals((rx, ry), (fx, fy), rr, rf, lo) > 0 > _tangent_residuals((rx, ry), (fx, fy), rr, rf,
                                                                                         hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if _tangent_residuals((rx, ry), (fx, fy), rr, rf, mid) > 0:
            lo = mid
        else:
            hi = mid
    assert a == pytest.approx(lo, abs=1e-10)


@settings(max_examples=200, deadline=None)
@given(angle=st.floats(-0.5, 0.5), x=st.floats(-1000, 1000), y=st.floats(-1000, 1000))
def test_rotation_is_rigid_and_about_the_centre(angle, x, y):
    pts = {"a": (x, y), "bb": (0.0, 0.0), "b": (120.0, -40.0)}
    out = rotate_points(pts, angle)
    assert list(out) == ["a", "bb", "b"]
    assert out["bb"] == (0.0, 0.0)
    assert math.dist(out["a"], out["b"]) == pytest.approx(math.dist(pts["a"], pts["b"]), abs=1e-9)
    # the angle of each point about the BB grows by `angle` (complex-number reference)
    z = complex(x, y) * complex(math.cos(angle), math.sin(angle))
    assert out["a"][0] == pytest.approx(z.real, abs=1e-9) and out["a"][1] == pytest.approx(z.imag, abs=1e-9)
    c = (10.0, 20.0)
    zc = complex(c[0], c[1]) + (complex(x, y) - complex(c[0], c[1])) * complex(math.cos(angle), math.sin(angle))
    assert rotate_point((x, y), angle, c) == pytest.approx((zc.real, zc.imag), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(angle=st.floats(-0.3, 0.3), rr=st.floats(300, 380), rf=st.floats(300, 380))
def test_levelling_a_rotated_drawing_makes_it_level(angle, rr, rf):
    pts = {"rear_axle": (-435.0, 30.0), "front_axle": (805.0, 30.0)}
    base = ground_inclination(pts["rear_axle"], pts["front_axle"], rr, rf)
    tilted = rotate_points(pts, angle)
    a = ground_inclination(tilted["rear_axle"], tilted["front_axle"], rr, rf)
    assert a == pytest.approx(base + angle, abs=1e-12)
    level = rotate_points(tilted, levelling_angle(tilted["rear_axle"], tilted["front_axle"], rr, rf))
    assert ground_inclination(level["rear_axle"], level["front_axle"], rr, rf) == pytest.approx(0.0, abs=1e-12)


def test_no_tangent_is_an_error():
    with pytest.raises(LinkageError, match="no common tangent"):
        ground_inclination((0.0, 0.0), (10.0, 0.0), 300.0, 350.0)
    with pytest.raises(LinkageError, match="positive"):
        ground_inclination((0.0, 0.0), (1000.0, 0.0), 0.0, 350.0)


# ------------------------------------------------------ bikes and bike files
import tomllib  # noqa: E402

import numpy as np  # noqa: E402

from linkage import examples  # noqa: E402
from linkage.analysis import analyze  # noqa: E402
from linkage.bike import Bike  # noqa: E402
from linkage.bikefile import load_bike  # noqa: E402
from linkage.cli import main  # noqa: E402
from linkage.commands.level import levelled_text  # noqa: E402
from linkage.errors import InclinedDrawingWarning  # noqa: E402
from linkage.levelling import LEVEL_TOLERANCE_DEG, bike_inclination, level_drawing  # noqa: E402

_TODAY = {}


def _today(name):
    if name not in _TODAY:
        _TODAY[name] = analyze(examples.load(name), steps=21, attitude="pitch", fork="sag").curves
    return _TODAY[name]


def _moved(name, angle, shift):
    """Example ``name``'s data with every point and the mass centre rotated by ``angle`` and shifted."""
    data = tomllib.loads(examples.path(name).read_text())
    pts = {**data["points"], "__bb": [0.0, 0.0], "__mass": data["mass"]["centre"]}
    moved = {k: (p[0] + shift[0], p[1] + shift[1]) for k, p in rotate_points(pts, angle).items()}
    return data, moved


@settings(max_examples=8, deadline=None)
@given(name=st.sampled_from(["horst", "split_pivot", "ibis_ripmo_v2"]), angle=st.floats(-0.15, 0.15),
       dx=st.floats(-800, 800), dy=st.floats(-800, 800))
def test_a_moved_drawing_levelled_gives_the_level_numbers(name, angle, dx, dy):
    """Any rotation and translation of a level drawing, levelled, gives today's numbers (every curve)."""
    data, moved = _moved(name, angle, (dx, dy))
    w = data["wheels"]
    level = level_drawing(moved, w["rear_axle"], w["front_axle"], w["rear_radius"], w["front_radius"],
                          bb=moved["__bb"])
    assert level["__bb"] == pytest.approx((0.0, 0.0), abs=1e-9)
    data["mass"]["centre"] = list(level.pop("__mass"))
    level.pop("__bb")
    data["points"] = {k: list(v) for k, v in level.items()}
    got = analyze(Bike.from_dict(data), steps=21, attitude="pitch", fork="sag").curves
    want = _today(name)
    for key in want.keys():
        np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-8, err_msg=key)


def test_the_property_checks_the_curves_it_names():
    names = set(_today("horst").keys())
    assert {"wheel_travel", "anti_squat", "bb_height", "reach", "chainstay"} <= names


def test_the_bundled_examples_are_level():
    for name in examples.names():
        b = examples.load(name)
        assert abs(math.degrees(bike_inclination(b))) <= LEVEL_TOLERANCE_DEG, name


def test_an_inclined_file_warns_and_linkage_level_fixes_it(tmp_path, capsys):
    text = examples.path("horst").read_text()
    tilted, notes = levelled_text(text, math.radians(3.0))
    assert notes == []
    src = tmp_path / "tilted.toml"
    src.write_text(tilted)
    with pytest.warns(InclinedDrawingWarning, match=r"inclined \+3\.00 deg"):
        load_bike(src)
    # the rotated drawing's travel is measured along its own axes: not today's
    assert main(["analyze", str(src), "--steps", "5"]) == 0
    err = capsys.readouterr().err
    assert err.count("linkage: warning:") == 1 and f"linkage level {src} --out" in err, err
    out = tmp_path / "level.toml"
    assert main(["level", str(src), "--out", str(out)]) == 0
    assert "rotated -3.0000 deg" in capsys.readouterr().out
    # comments and layout kept: every comment of the tilted file is in the levelled one, line for line
    comments = [line.split("#", 1)[1] for line in tilted.splitlines() if "#" in line]
    assert comments == [line.split("#", 1)[1] for line in out.read_text().splitlines() if "#" in line]
    # and the numbers are those of the level drawing (the bundled file, rounded to 1e-6 mm)
    levelled = analyze(load_bike(out), steps=21, attitude="pitch", fork="sag").curves
    want = _today("horst")
    for key in want.keys():
        np.testing.assert_allclose(levelled[key], want[key], rtol=1e-6, atol=1e-5, err_msg=key)
    assert main(["analyze", str(out), "--steps", "5"]) == 0
    assert "warning" not in capsys.readouterr().err
