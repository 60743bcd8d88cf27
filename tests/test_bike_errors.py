"""Every bad input: one clear line naming the offending thing, exit status 2.

Each case is a bike file written to a temporary folder and run through
``linkage.cli.main(["analyze", FILE])``; the library error (from
:func:`linkage.bikefile.load_bike` / :meth:`Bike.from_dict` / :func:`solve`) is
checked too.  Where the file has a line for the offending key, the message
must carry it as ``FILE:LINE:``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import bikes
from linkage.analysis import analyze
from linkage.bike import Bike
from linkage.bikefile import load_bike
from linkage.cli import main
from linkage.errors import AssemblyError, BikeFileError, GeometryError, LinkageError, UsageError
from linkage.kinematics.solver import solve


def run_cli(capsys, *argv):
    """(status, stdout, stderr) of ``linkage`` run in process."""
    try:
        status = main(list(argv))
    except SystemExit as exc:  # argparse
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(status, out, err, *fragments):
    assert status == 2, (status, err)
    assert out == ""
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, repr(err)
    assert re.match(r"^linkage( analyze)?: error: ", err), err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def replace_line(text, startswith, new):
    """``text`` with the line starting with ``startswith`` replaced; also its 1-based line number."""
    lines = text.splitlines()
    hits = [i for i, line in enumerate(lines) if line.startswith(startswith)]
    assert len(hits) == 1, (startswith, hits)
    lines[hits[0]] = new
    return "\n".join(lines) + "\n", hits[0] + 1


def line_of(text, startswith, after=None):
    lines = text.splitlines()
    start = 0 if after is None else next(i for i, line in enumerate(lines) if line.startswith(after))
    return next(i for i in range(start, len(lines)) if lines[i].startswith(startswith)) + 1


SP = bikes.to_toml(bikes.single_pivot())

# (id, file text, fragments the message must contain, line expected in the message or None)
TEXT_CASES = []


def case(id, text, fragments, line=None):
    TEXT_CASES.append(pytest.param(text, fragments, line, id=id))


# malformed TOML, with its line
for i, bad in enumerate(["rear_axle = -432.0, 8.0]", "rear_axle = [-432.0 8.0]", "rear_axle [-432.0, 8.0]"]):
    text, line = replace_line(SP, "rear_axle = [", bad)
    case(f"malformed-toml-{i}", text, ["malformed TOML"], line)
case("malformed-toml-table", SP.replace("[shock]", "[shock"), ["malformed TOML"], line_of(SP, "[shock]"))

# missing or unknown point names
text, line = replace_line(SP, 'points = ["main_pivot", "rear_axle"', 'points = ["main_pivot", "rear_axle", "ghost"]')
case("unknown-point-in-body", text, ["unknown point 'ghost'", "[links]"], line)
text, line = replace_line(SP, "eyes = [", 'eyes = ["shock_frame", "shock_swingarn"]')
case("unknown-shock-eye", text, ["unknown point 'shock_swingarn'", "[shock]"], line)
text, line = replace_line(SP, "rear_axle = \"", 'rear_axle = "axle"')
case("unknown-rear-axle", text, ["unknown point 'axle'", "rear_axle"], line)
text, line = replace_line(SP, "rear_axle = \"", "")
case("missing-rear-axle", text, ["[wheels] rear_axle", "point name"])
text, line = replace_line(SP, "eyes = [", "")
case("missing-shock-eyes", text, ["[shock] eyes"])
case("missing-points-table", bikes.to_toml(bikes.single_pivot(drop=("points",))), ["[points]"])
case("missing-shock-table", bikes.to_toml(bikes.single_pivot(drop=("shock",))), ["missing [shock]"])
case("frame-unknown-point", bikes.to_toml(bikes.single_pivot(frame={"points": ["main_pivot", "bb", "front_axle"]})),
     ["unknown point 'bb'", "[frame]"])

# a point in no body, a body with fewer than two points
text = bikes.to_toml(bikes.point_in_no_body())
case("point-in-no-body", text, ["'bottle_boss'", "in no body"], line_of(text, "bottle_boss"))
case("one-point-body", bikes.to_toml(bikes.one_point_body()), ["'fender'", "fewer than two points"])
case("empty-body", bikes.to_toml(bikes.single_pivot(links=[
    {"name": "swingarm", "points": ["main_pivot", "rear_axle", "shock_swingarm"]},
    {"name": "ghost_link", "points": []}])), ["'ghost_link'", "fewer than two points"])

# both shock eyes on one body
text = bikes.to_toml(bikes.eyes_on_one_body())
case("eyes-on-one-body", text, ["both shock eyes", "'swingarm'"], line_of(text, "eyes = ["))

# a stroke the shock cannot make
text, line = replace_line(SP, "stroke = ", "stroke = 300.0")
case("stroke-longer-than-shock", text, ["[shock] stroke 300", "eye-to-eye"], line)
text, line = replace_line(SP, "stroke = ", "stroke = -5.0")
case("negative-stroke", text, ["[shock] stroke", "positive"], line)
text, line = replace_line(SP, "stroke = ", "stroke = 50.0\neye_to_eye = 200.0")
case("drawn-longer-than-eye-to-eye", text, ["drawn eye-to-eye", "outside the stroke"], line + 1)
text, line = replace_line(SP, "stroke = ", "stroke = 20.0\neye_to_eye = 280.0")
case("drawn-shorter-than-full-stroke", text, ["drawn eye-to-eye", "outside the stroke"], line + 1)

# degrees of freedom, decomposition
case("two-dof", bikes.to_toml(bikes.two_dof()), ["2 degrees of freedom", "'front_arm'", "'rear_arm'",
                                                  "exactly 1"])
case("zero-dof", bikes.to_toml(bikes.zero_dof()), ["0 degrees of freedom", "'strut'"])
case("non-dyad", bikes.to_toml(bikes.non_dyad()), ["does not decompose into RRR dyads"])

# cannot assemble or toggles inside the stroke: names the bodies and the stroke
case("cannot-assemble", bikes.to_toml(bikes.cannot_assemble()), ["'rocker'", "'shock'", "cannot assemble",
                                                                  "at stroke 66."])
case("toggle", bikes.to_toml(bikes.toggle()), ["toggle", "'chainstay'", "at stroke 22."])

# non-numeric, NaN or infinite coordinates and numbers
for i, bad in enumerate(['main_pivot = ["x", 160.0]', 'main_pivot = "here"', "main_pivot = [40.0]",
                         "main_pivot = [true, 160.0]", "main_pivot = [40.0, 160.0, 0.0]"]):
    text, line = replace_line(SP, "main_pivot = [", bad)
    case(f"non-numeric-{i}", text, ["point 'main_pivot'"], line)
for i, bad in enumerate(["main_pivot = [nan, 160.0]", "main_pivot = [40.0, inf]", "main_pivot = [-inf, 160.0]",
                         "main_pivot = [40.0, -nan]"]):
    text, line = replace_line(SP, "main_pivot = [", bad)
    case(f"non-finite-point-{i}", text, ["point 'main_pivot'", "must be finite"], line)
text, line = replace_line(SP, "stroke = ", "stroke = nan")
case("nan-stroke", text, ["[shock] stroke", "finite"], line)
text, line = replace_line(SP, "rear_radius = ", "rear_radius = inf")
case("infinite-radius", text, ["[wheels] rear_radius", "finite"], line)
text, line = replace_line(SP, "centre = ", "centre = [330.0, nan]")
case("nan-mass-centre", text, ["[mass] centre", "finite"], line)
text, line = replace_line(SP, "stroke = ", 'stroke = "fifty"')
case("string-stroke", text, ["[shock] stroke", "number"], line)
text, line = replace_line(SP, "cogs = ", 'cogs = [10, "x"]')
case("bad-cogs", text, ["[drivetrain] cogs"], line)


@pytest.mark.parametrize("text, fragments, line", TEXT_CASES)
def test_bad_bike_file(tmp_path, capsys, text, fragments, line):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    status, out, err = run_cli(capsys, "analyze", str(path))
    prefix = f"{path}:{line}: " if line is not None else f"{path}"
    assert_one_line_error(status, out, err, *fragments, prefix)
    # the library raises the same one-line LinkageError
    with pytest.raises(LinkageError) as info:
        solve(load_bike(path), steps=3)
    assert "\n" not in str(info.value)
    assert str(info.value) in err


# ------------------------------------------------------------------ from_dict
@pytest.mark.parametrize("name, error, fragments", [
    ("two_dof", BikeFileError, ["2 degrees of freedom"]),
    ("zero_dof", BikeFileError, ["0 degrees of freedom"]),
    ("non_dyad", BikeFileError, ["does not decompose"]),
    ("cannot_assemble", AssemblyError, ["'rocker'", "'shock'", "cannot assemble"]),
    ("toggle", AssemblyError, ["toggle", "'chainstay'"]),
])
def test_kinematic_errors_from_code(name, error, fragments):
    with pytest.raises(error) as info:
        analyze(bikes.bike(name), steps=5)
    for fragment in fragments:
        assert fragment in str(info.value)


@pytest.mark.parametrize("name, match", [("eyes_on_one_body", "both shock eyes are on body 'swingarm'"),
                                         ("point_in_no_body", "'bottle_boss' is in no body"),
                                         ("one_point_body", "'fender' has fewer than two points")])
def test_topology_errors_from_code(name, match):
    with pytest.raises(BikeFileError, match=re.escape(match)):
        bikes.bike(name)


def test_non_finite_coordinates_from_code():
    for value in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(BikeFileError, match="point 'rear_axle' x must be finite"):
            bikes.bike("single_pivot", points={"rear_axle": [value, 8.0]})
    with pytest.raises(BikeFileError, match="must be finite"):
        bikes.bike("single_pivot").with_points({"rear_axle": (np.nan, 0.0)})
    with pytest.raises(BikeFileError, match="must be a number"):
        bikes.bike("single_pivot", points={"rear_axle": [None, 8.0]})


@pytest.mark.parametrize("name, lo", [("cannot_assemble", 0.3), ("toggle", 0.3)])
def test_assembly_error_names_bodies_and_the_true_stroke(name, lo):
    """The reported stroke is where the brute-force closure really stops closing."""
    bike = bikes.bike(name)
    with pytest.raises(AssemblyError) as info:
        solve(bike, steps=5)
    exc = info.value
    assert exc.bodies and all(b in str(exc) for b in exc.bodies)
    assert f"{exc.stroke:.2f}" in str(exc) or f"{exc.stroke:.3f}" in str(exc)
    bikes.brute_force(bike, [exc.stroke - lo])  # still closes just before
    with pytest.raises(bikes.ClosureFailed):
        bikes.brute_force(bike, [exc.stroke + lo])  # and cannot just after


def test_drawn_at_a_toggle_is_an_error():
    """A Horst four-bar drawn with its Horst pivot on the line main pivot - rocker stay: branch ambiguous."""
    good = bikes.bike("horst")
    main_p, stay = good.point("main_pivot"), good.point("rocker_stay")
    with pytest.raises(AssemblyError, match="toggle") as info:
        solve(good.with_points({"horst_pivot": tuple(main_p + 0.9 * (stay - main_p))}), steps=3)
    assert "'seatstay'" in str(info.value) and "'chainstay'" in str(info.value)


# ------------------------------------------------------------------ options
def test_gear_not_in_the_file(capsys, tmp_path):
    path = tmp_path / "sp.toml"
    path.write_text(SP)
    assert_one_line_error(*run_cli(capsys, "analyze", str(path), "--gear", "36x24"), "36", "chainring",
                          "[32, 34]")
    assert_one_line_error(*run_cli(capsys, "analyze", str(path), "--gear", "32x13"), "13", "cog")
    assert_one_line_error(*run_cli(capsys, "analyze", str(path), "--gear", "thirty"), "'thirty'", "CHAINRINGxCOG")
    with pytest.raises(BikeFileError, match="no 36-tooth chainring"):
        analyze(bikes.bike("single_pivot"), gear="36x24")
    with pytest.raises(BikeFileError, match="no 13-tooth cog"):
        analyze(bikes.bike("single_pivot"), gear=(32, 13))


def test_unknown_attitude(capsys):
    assert_one_line_error(*run_cli(capsys, "analyze", "--attitude", "uphill"), "--attitude", "uphill")
    with pytest.raises(UsageError, match="unknown attitude 'uphill'"):
        analyze(bikes.bike("single_pivot"), attitude="uphill")


@pytest.mark.parametrize("steps", ["1", "0", "-3"])
def test_too_few_steps(capsys, steps):
    assert_one_line_error(*run_cli(capsys, "analyze", "--steps", steps), "steps", steps)


def test_steps_not_an_integer(capsys):
    assert_one_line_error(*run_cli(capsys, "analyze", "--steps", "many"), "--steps", "many")


@pytest.mark.parametrize("steps", [1, 0, 2.5, True])
def test_too_few_steps_in_the_library(steps):
    with pytest.raises(UsageError, match="steps"):
        analyze(bikes.bike("single_pivot"), steps=steps)
    if steps is not True:
        with pytest.raises(GeometryError, match="steps"):
            solve(bikes.bike("single_pivot"), steps=steps)


def test_missing_file(capsys, tmp_path):
    assert_one_line_error(*run_cli(capsys, "analyze", str(tmp_path / "nope.toml")), "nope.toml",
                          "no such bike file")


def test_strokes_outside_the_range_in_the_library():
    bike = bikes.bike("single_pivot")
    for bad in ([-1.0], [bike.shock.stroke + 1.0], [np.nan]):
        with pytest.raises(GeometryError):
            solve(bike, bad)


def test_every_good_bike_gives_finite_curves():
    """Never silent NaN: only the IC may be undefined (at infinity), and only for the parallel four-bar."""
    for name in bikes.GOOD:
        c = analyze(bikes.bike(name), steps=11).curves
        for key, values in c.as_dict().items():
            finite = np.isfinite(values)
            if name == "parallel_four_bar" and key in ("ic_x", "ic_y"):
                assert finite.tolist() == [False] + [True] * 10
            else:
                assert finite.all(), (name, key)


def test_bike_round_trips_through_to_dict():
    for name in bikes.GOOD:
        b = bikes.bike(name)
        again = Bike.from_dict(b.to_dict())
        np.testing.assert_array_equal(again.coords, b.coords)
        assert again.shock == b.shock and again.links == b.links and again.brake_link == b.brake_link
