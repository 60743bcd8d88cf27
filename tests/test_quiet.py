"""Ordinary runs are quiet: no numpy warning reaches the user, and limits are one-line errors."""

from __future__ import annotations

import contextlib
import io
import json
import warnings

import pytest

import linkage.cli
import linkage.sanity
from linkage import budget, examples

E = {name: str(examples.path(name)) for name in examples.names()}


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # any numpy floating-point warning fails the run
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = linkage.cli.main(list(argv))
            except SystemExit as exc:
                status = exc.code
    return status, out.getvalue(), err.getvalue()


ORDINARY = [
    ["pivots", E["floating_shock"], "--move", "rocker_pivot", "--grid", "-120", "-20", "330", "430", "21", "21",
     "--steps", "41"],
    ["pivots", E["floating_shock"], "--move", "shock_chainstay", "--metric", "progression", "--steps", "31",
     "--grid", "-60", "20", "180", "260", "15", "15"],
    ["pivots", E["stephenson_six_bar"], "--move", "yoke_pivot", "--metric", "travel", "--steps", "31",
     "--grid", "-100", "-30", "230", "300", "9", "9"],
    ["pivots", E["horst"], "--move", "horst_pivot", "--length", "main_pivot", "370", "400", "--length",
     "rear_axle", "30", "70", "--target", "100", "--steps", "31"],
    ["pivots", E["horst"], "--grid", "-200", "300", "-100", "400", "41", "41", "--attitude", "pitch"],
    ["pivots", E["single_pivot"], "--move", "main_pivot", "--length", "rear_axle", "430", "520",
     "--tyre-clearance", "10", "--metric", "kickback_end", "--target", "0", "--steps", "31"],
    *[["analyze", path, "--attitude", "pitch", "--format", "json"] for path in E.values()],
    ["spring", E["short_link"], "--rider-mass", "80", "--air", "60", "--spacers", "5"],
    ["ride", E["watt_six_bar"], "--duration", "2", "--road", "iso8608:C,seed=3"],
]


@pytest.mark.parametrize("argv", ORDINARY, ids=lambda a: " ".join(a[:1] + a[2:5]))
def test_ordinary_runs_print_no_numpy_warning(argv):
    status, out, err = run(*argv)
    assert status == 0, err
    assert all(line.startswith("linkage: note: ") for line in err.splitlines()), err


def test_negative_numbers_in_scientific_notation_are_values():
    status, out, err = run("pivots", E["horst"], "--grid", "-2e2", "3E2", "-1e+2", "4.0e2", "5", "5")
    assert status == 0, err
    assert json.loads(out)["x"] == [-200.0, -75.0, 50.0, 175.0, 300.0]
    status, out, err = run("pivots", E["horst"], "--stroke", "-1e-3")  # a value, refused as a value
    assert status == 2 and "stroke" in err and "unrecognized" not in err and "expected one argument" not in err


@pytest.mark.parametrize("argv, fragment", [
    (["ride", "--sample-rate", "1e9"], "--sample-rate must be 250 to 100000 Hz"),
    (["ride", "--duration", "1e9"], "--duration must be positive and at most"),
    (["ride", "--speed", "1e-9"], "--speed must be 0.1 to 100 m/s"),
    (["ride", "--road", "iso8608:C,seed=nan"], "seed must be finite"),
    (["ride", "--road", "iso8608:C,seed=-1"], "seed must be a whole number"),
    (["ride", "--road", "iso8608:C,seed=2.5"], "seed must be a whole number"),
    (["ride", "--plot", "r.txt"], "--plot r.txt: the figure must end in .png, .svg or .pdf"),
    (["ride", "--speed", "1e400"], "must be a finite number, not '1e400'"),
    (["pivots", "--crank-torque", "inf"], "must be a finite number"),
    (["pivots", "--region", "__far__"], "lies beyond the coordinate bound"),
    (["pivots", "__stephenson__", "--move", "main_pivot", "--grid", "-500", "0", "-200", "300", "1000", "1000",
      "--steps", "100000"], "would take about"),
    (["analyze", "--steps", "100000000"], "--steps must be an integer from 2 to 1000000"),
])
def test_limits_are_one_line_errors(tmp_path, argv, fragment):
    import time

    argv = [str(tmp_path / "far.json") if a == "__far__" else E["stephenson_six_bar"] if a == "__stephenson__" else a
            for a in argv]
    (tmp_path / "far.json").write_text("[[1e200, 0], [1e200, 1e200], [0, 1e200]]")
    t0 = time.monotonic()
    status, out, err = run(*argv)
    assert time.monotonic() - t0 < 10  # refused before the work
    assert status == 2 and err.count("\n") == 1 and fragment in err, err


def test_a_huge_length_range_is_the_whole_bounded_plane_not_empty():
    from linkage.pivots.regions import feasible_region

    bike = examples.load("horst")
    region = feasible_region(bike, {"main_pivot": (0.0, 1e300)})
    # it holds every point of the bounded square: its corners are within 3x the bound of the centre
    from shapely.geometry import Point

    b = 0.99 * linkage.sanity.COORDINATE_BOUND
    for corner in ((-b, -b), (b, -b), (b, b), (-b, b), (0.0, 0.0)):
        assert region.contains(Point(corner))
    status, out, err = run("pivots", E["horst"], "--move", "horst_pivot", "--length", "main_pivot", "0", "1e300",
                           "--steps", "21", "--grid", "-420", "-380", "-10", "30", "5", "5")
    assert status == 0, err


def test_yes_runs_work_over_the_estimate(monkeypatch):
    monkeypatch.setattr(budget, "CONFIRM_SECONDS", 1e-9)  # everything counts as long now
    status, out, err = run("analyze", "--steps", "11")
    assert status == 2 and "pass --yes" in err and "about" in err
    status, out, err = run("analyze", "--steps", "11", "--yes")
    assert status == 0 and err.startswith("linkage: note: 1 analysis at 11 steps: about")


def test_estimates_grow_with_the_work_and_match_a_timed_run():
    import time

    small = budget.sensitivity_map(11, 11, 51, shock_driven=True)
    big = budget.sensitivity_map(1000, 1000, 100000, shock_driven=True)
    assert big.seconds > 1e4 * small.seconds and big.seconds > budget.CONFIRM_SECONDS
    # a real map: the estimate is right to within a factor of 10 (30 on the slow side: a shared 2-core machine)
    from linkage.pivots import sensitivity_map
    from linkage.pivots.regions import make_grid

    from linkage.kinematics.assembly import exact_rule
    from linkage.kinematics.topology import plan_for

    for name, point, steps in (("horst", "horst_pivot", 301), ("watt_six_bar", "main_pivot", 101),
                               ("stephenson_six_bar", "main_pivot", 301)):
        bike = examples.load(name)
        p = bike.point(point)
        grid = make_grid(p[0] - 10, p[0] + 10, p[1] - 10, p[1] + 10, 30, 30)
        sensitivity_map(bike, point, grid, "anti_squat", steps=steps)  # warm
        t0 = time.perf_counter()
        sensitivity_map(bike, point, grid, "anti_squat", steps=steps)
        took = time.perf_counter() - t0
        plan = plan_for(bike)
        est = budget.sensitivity_map(30, 30, steps, shock_driven=plan.shock_driven,
                                     exact=exact_rule(plan) is not None).seconds
        assert est / 10 < took < est * 30, (name, est, took)

