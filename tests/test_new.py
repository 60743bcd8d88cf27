"""``linkage new``: a bike file for every layout that loads and analyses without a warning, from a chart."""

from __future__ import annotations

import json
import math
import tomllib

import pytest

from linkage import examples
from linkage.bikefile import load_bike
from linkage.cli import main
from linkage.geometry_report import geometry_table
from linkage.kinematics.solver import solve
from linkage.newbike import LAYOUTS


def _run(argv, capsys):
    status = main(argv)
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_every_layout_gives_a_file_analyze_accepts_without_a_warning(tmp_path, capsys, layout):
    path = tmp_path / f"{layout}.toml"
    status, out, err = _run(["new", layout, str(path)], capsys)
    assert status == 0 and err == "" and f"wrote {path}" in out, err
    status, out, err = _run(["analyze", str(path), "--steps", "21"], capsys)
    assert status == 0 and err == "", err
    # the layout's own front end, read back as a chart: the bundled example's numbers (rounded to 0.1)
    status, out, err = _run(["geometry", str(path), "--fork", "top", "--format", "json"], capsys)
    got = {k: v["top_out"] for k, v in json.loads(out)["geometry"].items()}
    chart = tomllib.loads(path.read_text())["chart"]
    for k in ("reach", "stack", "head_angle", "seat_angle", "bb_drop"):
        assert got[k] == pytest.approx(chart[k], abs=1e-9), k
    ex = geometry_table(examples.load(layout), fork="top").values
    for k in ("reach", "stack", "head_angle", "wheelbase"):
        assert abs(got[k] - ex[k]["top_out"]) <= 0.5, k
    # the comments say what the file is
    text = path.read_text()
    assert text.startswith(f"# A new bike, layout {layout}") and "[chart]" in text


CUSTOM = ["--reach", "480", "--stack", "635", "--head-angle", "64", "--bb-drop", "32", "--chainstay", "440",
          "--travel", "150", "--shock", "230x62.5", "--fork-travel", "170"]


@pytest.mark.parametrize("layout", ["single_pivot", "horst", "short_link", "split_pivot"])
def test_the_rear_end_numbers_are_met(tmp_path, capsys, layout):
    path = tmp_path / "custom.toml"
    status, out, err = _run(["new", layout, str(path), *CUSTOM], capsys)
    assert status == 0 and err == "", err
    b = load_bike(path)
    assert (b.shock.eye_to_eye, b.shock.stroke, b.fork.travel) == (230.0, 62.5, 170.0)
    axle = solve(b, [0.0, b.shock.stroke]).points[:, b.index(b.wheels.rear_axle)]
    assert axle[1, 1] - axle[0, 1] == pytest.approx(150.0, abs=0.1)  # travel: the axle's rise
    assert math.hypot(*axle[0]) == pytest.approx(440.0, abs=2e-3)  # chainstay (coordinates to 1e-3 mm)
    status, out, err = _run(["geometry", str(path), "--fork", "top", "--format", "json"], capsys)
    got = {k: v["top_out"] for k, v in json.loads(out)["geometry"].items()}
    for k, v in (("reach", 480.0), ("stack", 635.0), ("head_angle", 64.0), ("bb_drop", 32.0)):
        assert got[k] == pytest.approx(v, abs=1e-9), k
    status, out, err = _run(["analyze", str(path), "--steps", "21"], capsys)
    assert status == 0 and "warning" not in err, err


@pytest.mark.parametrize("argv, message", [
    (["--shock", "230"], "shock size '230' is not EYE_TO_EYExSTROKE"),
    (["--shock", "60x230"], "the stroke must be positive and shorter"),
    (["--chainstay", "20"], "chainstay 20 mm is shorter than the rear axle's height"),
])
def test_bad_numbers_are_one_line_errors(tmp_path, capsys, argv, message):
    status, out, err = _run(["new", "horst", str(tmp_path / "x.toml"), *argv], capsys)
    assert status == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "x.toml").exists()


def test_an_existing_file_is_kept(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text("# mine\n")
    status, out, err = _run(["new", "horst", str(path)], capsys)
    assert status == 2 and "exists: give --force" in err
    assert path.read_text() == "# mine\n"
