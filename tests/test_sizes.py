"""Frame sizes: ``[sizes.NAME]`` overrides sharing the rear end, ``--size`` on every command, ``--sizes``."""

from __future__ import annotations

import argparse
import contextlib
import io
import json

import numpy as np
import pytest
import tomlkit

from linkage.bikefile import load_bike
from linkage.cli import build_parser, main
from linkage.geometry_report import geometry_table
from linkage.bikefile import load_sizes
from test_chart import BASE_KEYS, chart_data, horst_data, measured_chart

#: Each size: what it overrides. A longer head tube raises the stack by head_tube sin(HA): the fork, the
#: ground and the BB drop stay those of the file, so every size's drawing is level.
OVERRIDES = {"S": {"reach": 440.0, "head_tube": 100.0}, "M": {}, "L": {"reach": 490.0, "head_tube": 125.0}}


def sized_file(tmp_path, points=None):
    data = horst_data()
    chart = {k: measured_chart(data)[k] for k in BASE_KEYS}
    d = chart_data(data, chart)
    d["sizes"] = {name: dict(o) for name, o in OVERRIDES.items()}
    for name, o in OVERRIDES.items():
        if "head_tube" in o:  # the head tube's top moves up the axis with its length
            d["sizes"][name]["stack"] = chart["stack"] + (o["head_tube"] - chart["head_tube"]) * \
                np.sin(np.radians(chart["head_angle"]))
    if points:
        d["sizes"]["L"]["points"] = points
    path = tmp_path / "sized.toml"
    path.write_text(tomlkit.dumps(d))
    return path, chart, d


def test_each_size_reproduces_its_chart_and_shares_the_rear_end(tmp_path):
    path, chart, d = sized_file(tmp_path)
    bikes = load_sizes(path)
    assert list(bikes) == ["S", "M", "L"]
    rear = [n for n in d["points"]]
    for name, bike in bikes.items():
        want = {**chart, **d["sizes"][name]}
        g = geometry_table(bike, fork="top").values
        for k in ("reach", "stack", "head_angle", "seat_angle"):
            assert g[k]["top_out"] == pytest.approx(want[k], abs=1e-9), (name, k)
        # the same fork, ground and rear end: the BB drop and the drawn rear points are the file's
        assert g["bb_drop"]["top_out"] == pytest.approx(30.0, abs=1e-9)
        for n in rear:
            np.testing.assert_array_equal(bike.point(n), d["points"][n])
        assert bike.name == f"Horst four-bar 145, size {name}"
        top, bottom = bike.point("head_top"), bike.point("head_bottom")
        assert np.linalg.norm(top - bottom) == pytest.approx(want["head_tube"], abs=1e-9)


def test_a_size_moves_a_drawn_point(tmp_path):
    path, _, d = sized_file(tmp_path, points={"shock_frame": [58.5, 178.5]})
    assert load_bike(path, size="L").point("shock_frame").tolist() == [58.5, 178.5]
    assert load_bike(path, size="S").point("shock_frame").tolist() == d["points"]["shock_frame"]


def test_geometry_sizes_prints_every_size_side_by_side(tmp_path, capsys):
    path, _, _ = sized_file(tmp_path)
    assert main(["geometry", str(path), "--sizes", "--fork", "top", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sizes"] == ["S", "M", "L"]
    for name in doc["sizes"]:  # each column is that size's own table (a separate run)
        assert main(["geometry", str(path), "--size", name, "--fork", "top", "--format", "json"]) == 0
        one = json.loads(capsys.readouterr().out)["geometry"]
        for row, cols in doc["geometry"].items():
            assert cols[name] == one[row]["top_out"], (name, row)
    assert main(["geometry", str(path), "--sizes", "--fork", "top"]) == 0
    text = capsys.readouterr().out
    assert "S         M         L" in text and "chainstay (direct)" in text
    assert main(["geometry", str(path), "--sizes", "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith("quantity,unit,S,M,L\n")


def test_plot_sizes_overlays_every_size(tmp_path, capsys, monkeypatch):
    path, _, _ = sized_file(tmp_path)
    import linkage.plot as plot

    seen = []
    real = plot.plot_analyses

    def spy(results, **kwargs):
        seen.append([r.bike.name for r in results])
        return real(results, **kwargs)

    monkeypatch.setattr(plot, "plot_analyses", spy)
    out = tmp_path / "sizes.png"
    assert main(["plot", str(path), "--sizes", "--steps", "21", "-o", str(out)]) == 0
    assert out.stat().st_size > 0
    assert seen == [[f"Horst four-bar 145, size {s}" for s in ("S", "M", "L")]]


@pytest.mark.parametrize("argv, message", [
    (["--size", "XL"], "unknown size 'XL' (choose from S, M, L)"),
    (["--sizes", "--size", "S"], "give --sizes (every size) or --size NAME (one), not both"),
])
def test_size_errors(tmp_path, capsys, argv, message):
    path, _, _ = sized_file(tmp_path)
    assert main(["geometry", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_size_errors_in_files(tmp_path, capsys):
    path, _, d = sized_file(tmp_path, points={"nowhere": [0.0, 1.0]})
    assert main(["analyze", str(path), "--size", "L"]) == 2
    assert "[sizes.L.points] moves point 'nowhere', which [points] does not draw" in capsys.readouterr().err
    plain = horst_data()
    plain["sizes"] = {"S": {"reach": 400.0}}
    path.write_text(tomlkit.dumps(plain))
    assert main(["analyze", str(path), "--size", "S"]) == 2
    assert "[sizes.S] overrides chart numbers (reach) but the file has no [chart]" in capsys.readouterr().err
    assert main(["geometry", "--sizes"]) == 2  # the bundled example has no sizes
    assert "no [sizes.NAME] tables" in capsys.readouterr().err


#: Arguments some commands need besides the bike.
EXTRA = {"optimize": ["--move", "main_pivot"]}


def test_every_command_that_takes_a_bike_takes_size(tmp_path):
    """An unknown size is refused by every such command: the size reaches the loader."""
    path, _, _ = sized_file(tmp_path)
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    checked = []
    for name, sp in sub.choices.items():
        if "bike" not in {a.dest for a in sp._actions}:
            continue
        argv = [name, str(path), "--size", "XX", *EXTRA.get(name, [])]
        for a in sp._actions:
            if a.required and a.option_strings:
                argv += [a.option_strings[-1], str(tmp_path / "out.png")]
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            status = main(argv)
        assert status == 2 and "unknown size 'XX' (choose from S, M, L)" in err.getvalue(), (name, err.getvalue())
        checked.append(name)
    assert {"analyze", "geometry", "plot", "pivots", "view", "spring", "ride", "level"} <= set(checked)
