"""Bad chain routing: one line naming the file (and line), the idler and the stroke; exit status 2."""

from __future__ import annotations

import numpy as np
import pytest

import bikes
from linkage.analysis import analyze
from linkage.bike import Bike
from linkage.bikefile import load_bike
from linkage.chain import sprocket_radius
from linkage.errors import BikeFileError, GeometryError, LinkageError, UsageError
from linkage.routing import RoutingError
from test_bike_errors import assert_one_line_error, run_cli


def write(tmp_path, data):
    path = tmp_path / "bad.toml"
    text = bikes.to_toml(data)
    path.write_text(text)
    return path, text.splitlines()


def line_no(lines, startswith, after, nth=0):
    start = [i for i, t in enumerate(lines) if t == after][nth]
    return next(i for i in range(start, len(lines)) if lines[i].startswith(startswith)) + 1


def idler_bike(**idler):
    data = bikes.high_pivot_idler()
    data["drivetrain"]["idlers"][0].update(idler)
    return data


def chain_line_height(x, axle, r_ring, r_cog):
    """y of the straight upper run at x (the two-sprocket tangent, by hand)."""
    d = np.hypot(*axle)
    ca = (r_cog - r_ring) / d
    ang = np.arctan2(-axle[1], -axle[0]) + np.arccos(ca)  # normal of the line: rotate cog->ring by acos
    n = np.array([np.cos(ang), np.sin(ang)])
    # the line: n . p = r_ring (its distance from the BB, on the side of n)
    return (r_ring - n[0] * x) / n[1]


CASES = []


def case(cid, data, fragments, key, after="[[drivetrain.idlers]]", nth=0):
    CASES.append(pytest.param(data, fragments, key, after, nth, id=cid))


case("teeth-below-6", idler_bike(teeth=5), ["[[drivetrain.idlers]] entry 1", "idler 'idler'", "teeth", "not 5"],
     "teeth =")
case("side", idler_bike(side="top"), ["idler 'idler'", "side", "'over', 'under'", "'top'"], "side =")
case("unknown-point", idler_bike(point="nowhere"), ["idler 1", "unknown point 'nowhere'"], "point =")
_d = bikes.high_pivot_idler()
_d["frame"]["points"].remove("idler")
case("idler-in-no-body", _d, ["idler 'idler' is in no body"], "point =")
_d = bikes.gearbox_single_pivot()
_d["drivetrain"]["output"] = "rear_axle"
case("output-not-on-frame", _d, ["[drivetrain] output 'rear_axle'", "[frame] point"], "output =", "[drivetrain]")
_d = bikes.gearbox_single_pivot()
_d["drivetrain"]["output"] = "nothing"
case("output-unknown", _d, ["[drivetrain] output", "unknown point 'nothing'"], "output =", "[drivetrain]")
for bad in (0.0, -1.5):
    _d = bikes.gearbox_single_pivot()
    _d["drivetrain"]["gearbox_ratios"] = [1.82, bad]
    case(f"ratio-{bad}", _d, ["[drivetrain] gearbox_ratios entry 2", "must be positive"], "gearbox_ratios =",
         "[drivetrain]")
_d = bikes.high_pivot_idler()
_d["drivetrain"]["idlers"].append({"point": "idler", "teeth": 12, "side": "under"})
case("idler-twice", _d, ["idler 'idler' is listed twice"], "point =", nth=1)


@pytest.mark.parametrize("data, fragments, key, after, nth", CASES)
def test_bad_routing_in_the_file(tmp_path, capsys, data, fragments, key, after, nth):
    path, lines = write(tmp_path, data)
    status, out, err = run_cli(capsys, "analyze", str(path))
    line = line_no(lines, key, after, nth)
    assert_one_line_error(status, out, err, *fragments, f"{path}:{line}: ")
    with pytest.raises(BikeFileError):
        load_bike(path)


def test_no_tangent_names_the_span_and_the_stroke(tmp_path, capsys):
    """An idler on the swingarm overlapping the cog: no external tangent from it to the cog."""
    data = bikes.with_idlers(bikes.single_pivot(), [("arm", 16, "over")], points={"arm": (-420.0, 15.0)},
                             links={"swingarm": ["arm"]})
    path, _ = write(tmp_path, data)
    status, out, err = run_cli(capsys, "analyze", str(path))
    assert_one_line_error(status, out, err, "no chain span from idler 'arm' to the cog", "at stroke 0.00 mm",
                          "external common tangent")
    data["drivetrain"]["idlers"][0]["side"] = "under"  # an under idler: the internal tangent
    with pytest.raises(RoutingError, match="internal common tangent"):
        analyze(Bike.from_dict(data), steps=5)


def test_negative_wrap_names_the_idler_and_the_first_stroke(tmp_path, capsys):
    """An ``over`` idler on the frame 2 mm above the top-out chain line: the run rises with the axle and
    leaves it; the error gives the first sampled stroke where the wrap is negative."""
    base = bikes.bike("single_pivot")
    ring, cog = base.gear(None)
    r_ring, r_cog, r_idler = sprocket_radius(ring), sprocket_radius(cog), sprocket_radius(12)
    x = -200.0
    y = chain_line_height(x, base.point("rear_axle"), r_ring, r_cog) - r_idler + 2.0
    data = bikes.with_idlers(bikes.single_pivot(), [("roller", 12, "over")], points={"roller": (x, y)},
                             frame=["roller"])
    path, _ = write(tmp_path, data)
    status, out, err = run_cli(capsys, "analyze", str(path), "--steps", "51")
    assert_one_line_error(status, out, err, "the chain would not touch idler 'roller'", "negative wrap",
                          f"in gear {ring}x{cog}")
    stroke = float(err.split("at stroke ")[1].split(" mm")[0])
    # independent: the idler pokes above the straight run by 2 - (rise of the run at x); the first
    # sample where the hand-computed two-sprocket line clears the idler top
    from linkage.kinematics.solver import solve

    bike = Bike.from_dict(data)
    grid = np.linspace(0.0, bike.shock.stroke, 51)
    axles = solve(bike, grid)["rear_axle"]
    top = y + r_idler
    clears = [chain_line_height(x, a, r_ring, r_cog) > top for a in axles]
    assert 0.0 < stroke == pytest.approx(grid[clears.index(True)], abs=1e-9)


def test_gearbox_ratio_option(capsys):
    status, out, err = run_cli(capsys, "analyze", "linkage/examples/gearbox.toml", "--gearbox-ratio", "0.5")
    assert_one_line_error(status, out, err, "gearbox ratio 0.5", "1.82, 1, 0.55")
    status, out, err = run_cli(capsys, "analyze", "linkage/examples/horst.toml", "--gearbox-ratio", "1.8")
    assert_one_line_error(status, out, err, "the bike has no gearbox")
    with pytest.raises(UsageError):
        analyze(bikes.bike("horst"), gearbox_ratio="fast")
    status, out, err = run_cli(capsys, "analyze", "linkage/examples/gearbox.toml", "--gearbox-ratio", "1",
                               "--format", "json")
    assert status == 0 and '"gearbox_ratio": 1.0' in out


def test_unroutable_candidates_are_nan_in_batches():
    """Pivot-map candidates whose run cannot be routed are NaN (masked), never an error for the map."""
    from linkage.pivots import pivot_torque

    bike = Bike.from_dict(bikes.high_pivot_idler())
    res = pivot_torque(bike, np.array([[-45.0, 300.0], [-430.0, 60.0]]))
    assert np.isfinite(res.anti_squat[0])
    assert np.isnan(res.chain_growth_end[1])
    assert issubclass(RoutingError, GeometryError) and issubclass(RoutingError, LinkageError)


def test_a_gear_of_the_gear_table_that_cannot_be_routed_is_named():
    data = bikes.under_idler()
    data["points"]["arm_idler"] = [-330.0, 60.0]  # touched with small cogs, not with the 51
    with pytest.raises(RoutingError, match=r"idler 'arm_idler' at stroke [\d.]+ mm in gear 32x51 \(negative wrap\)"):
        analyze(Bike.from_dict(data), steps=11, gear="32x10")


def test_optimize_moves_an_idler(tmp_path, capsys):
    """Design synthesis solves the idler with the axle: its best design analyses to what it reports."""
    out = tmp_path / "best.toml"
    status, _, err = run_cli(capsys, "optimize", "linkage/examples/high_pivot_idler.toml", "--move", "idler",
                             "--target", "anti_squat@sag=100:105", "--minimize", "kickback_end", "--span", "40",
                             "--out", str(out))
    assert status == 0, err
    a = analyze(load_bike(out))
    assert 100.0 - 1e-6 <= a.at_sag["anti_squat"] <= 105.0 + 1e-6
