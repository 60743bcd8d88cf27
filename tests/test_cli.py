"""``linkage analyze`` from the command line: the bundled example, formats, --out, errors in a real process."""

from __future__ import annotations

import csv
import io
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import bikes
import linkage.fileio
from linkage import examples
from linkage.analysis import CURVE_NAMES, analyze
from linkage.geometry import GEOMETRY_NAMES
from running import in_process


def cli(*args, cwd=None):
    """Run ``python -m linkage`` in a fresh process."""
    return subprocess.run([sys.executable, "-m", "linkage", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


def no_constants(token):
    raise AssertionError(f"non-JSON constant {token}")


# ------------------------------------------------------------------ processes
def test_analyze_without_arguments_uses_the_bundled_example():
    r = cli("analyze")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    bike = examples.load()
    assert bike.name in r.stdout
    ring, cog = bike.drivetrain.default_gear()
    assert f"{ring}x{cog}" in r.stdout
    assert "anti-squat" in r.stdout and "leverage ratio" in r.stdout


def test_analyze_json_in_a_process_matches_the_library(tmp_path):
    r = cli("analyze", "--format", "json", "--steps", "21")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout, parse_constant=no_constants)
    expected = analyze(examples.load(), steps=21).to_json_dict()
    assert list(doc) == ["bike", "gear", "attitude", "fork", "sprocket_radius", "summary", "curves"]
    assert doc["bike"] == expected["bike"] and doc["gear"] == expected["gear"]
    assert list(doc["curves"]) == list(CURVE_NAMES) + list(GEOMETRY_NAMES)  # the example has [geometry]
    for key in doc["curves"]:
        a = np.array([np.nan if v is None else v for v in doc["curves"][key]], dtype=float)
        b = np.array([np.nan if v is None else v for v in expected["curves"][key]], dtype=float)
        np.testing.assert_allclose(a, b, rtol=1e-12, equal_nan=True, err_msg=key)
        assert len(a) == 21


@pytest.mark.parametrize("text_change, fragment", [
    (("rear_axle = [", "rear_axle = [-432.0 8.0]"), ":6: malformed TOML"),
    (("main_pivot = [", "main_pivot = [nan, 160.0]"), "point 'main_pivot' x must be finite"),
    (("main_pivot = [", 'main_pivot = ["x", 160.0]'), "point 'main_pivot' x must be a number"),
])
def test_bad_file_in_a_process_exits_2_without_traceback(tmp_path, text_change, fragment):
    lines = bikes.to_toml(bikes.single_pivot()).splitlines()
    start, new = text_change
    lines = [new if line.startswith(start) else line for line in lines]
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    r = cli("analyze", str(path))
    assert r.returncode == 2
    assert r.stdout == ""
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1
    assert r.stderr.startswith(f"linkage: error: {path}")
    assert fragment in r.stderr


@pytest.mark.parametrize("name, fragment", [("non_dyad", "does not decompose into RRR dyads"),
                                            ("cannot_assemble", "cannot assemble at stroke"),
                                            ("two_dof", "2 degrees of freedom")])
def test_bad_mechanism_in_a_process_exits_2(tmp_path, name, fragment):
    path = tmp_path / f"{name}.toml"
    path.write_text(bikes.to_toml(bikes.data(name)))
    r = cli("analyze", str(path), "--format", "json")
    assert r.returncode == 2 and r.stdout == ""
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1
    assert fragment in r.stderr


def test_bad_option_in_a_process_exits_2():
    for args, fragment in ((["--attitude", "sideways"], "invalid choice"), (["--steps", "1"], "steps"),
                           (["--gear", "99x99"], "no 99-tooth chainring")):
        r = cli("analyze", *args)
        assert r.returncode == 2, args
        assert "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr
        assert fragment in r.stderr


# ------------------------------------------------------------------ formats
def test_formats(capsys, tmp_path):
    path = tmp_path / "horst.toml"
    path.write_text(bikes.to_toml(bikes.horst()))
    status, out, err = in_process(capsys, "analyze", str(path), "--format", "json", "--steps", "7",
                                  "--attitude", "pitch", "--gear", "34x45")
    assert status == 0 and err == ""
    doc = json.loads(out, parse_constant=no_constants)
    assert doc["bike"] == "test horst" and doc["gear"] == [34, 45] and doc["attitude"] == "pitch"
    assert all(len(v) == 7 for v in doc["curves"].values())
    ref = analyze(bikes.bike("horst"), steps=7, attitude="pitch", gear="34x45")
    np.testing.assert_allclose(doc["curves"]["anti_squat"], ref.curves.anti_squat, rtol=1e-12)

    status, out, err = in_process(capsys, "analyze", str(path), "--format", "csv", "--steps", "7")
    assert status == 0
    rows = list(csv.reader(io.StringIO(out)))
    assert len(rows) == 8 and all(len(r) == len(CURVE_NAMES) for r in rows)
    assert [h.split(" ")[0] for h in rows[0]] == list(CURVE_NAMES)

    status, out, err = in_process(capsys, "analyze", str(path), "--format", "table", "--steps", "7")
    assert status == 0 and "test horst" in out and "32x24" in out
    status, out_default, _ = in_process(capsys, "analyze", str(path), "--steps", "7")
    assert out_default == out  # table is the default


# ------------------------------------------------------------------ --out
def test_out_writes_the_same_text_atomically(capsys, tmp_path):
    target = tmp_path / "curves.json"
    target.write_text("old contents\n")
    os.chmod(target, 0o600)
    status, out, err = in_process(capsys, "analyze", "--format", "json", "--steps", "5", "--out", str(target))
    assert status == 0 and out == "" and err == ""
    status, printed, _ = in_process(capsys, "analyze", "--format", "json", "--steps", "5")
    assert target.read_text() == printed
    assert (target.stat().st_mode & 0o777) == 0o600  # replaced in place, mode kept
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curves.json"]  # no temporary left behind
    new = tmp_path / "new.csv"
    assert in_process(capsys, "analyze", "--format", "csv", "--steps", "5", "--out", str(new))[0] == 0
    assert new.read_text().count("\n") == 6


@pytest.mark.parametrize("command", [("analyze", "--steps", "5"), ("geometry",),
                                     ("pivots", "--grid", "-40", "40", "250", "330", "3", "3"),
                                     ("spring",)])
def test_the_out_suffix_picks_the_format_unless_format_is_given(capsys, tmp_path, command):
    formats = ("json", "table") if command[0] == "spring" else ("json", "csv", "table")
    for fmt in formats:
        _, printed, _ = in_process(capsys, *command, "--format", fmt)
        suffix = {"table": "txt"}.get(fmt, fmt)
        target = tmp_path / f"out.{suffix}"
        assert in_process(capsys, *command, "--out", str(target))[0] == 0
        assert target.read_text() == printed, (command, fmt)
    if command[0] != "spring":  # --format wins over the suffix
        target = tmp_path / "named.csv"
        assert in_process(capsys, *command, "--format", "json", "--out", str(target))[0] == 0
        json.loads(target.read_text())


def test_failing_write_leaves_the_existing_file_intact(capsys, tmp_path, monkeypatch):
    target = tmp_path / "curves.json"
    target.write_text("precious\n")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(linkage.fileio.os, "replace", broken_replace)
    status, out, err = in_process(capsys, "analyze", "--format", "json", "--steps", "5", "--out", str(target))
    assert status == 2
    assert "Traceback" not in err and err.count("\n") == 1 and str(target) in err
    assert target.read_text() == "precious\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curves.json"]


def test_failing_analysis_does_not_touch_the_out_file(capsys, tmp_path):
    target = tmp_path / "curves.json"
    target.write_text("precious\n")
    bad = tmp_path / "bad.toml"
    bad.write_text(bikes.to_toml(bikes.cannot_assemble()))
    status, out, err = in_process(capsys, "analyze", str(bad), "--out", str(target))
    assert status == 2 and "cannot assemble" in err
    assert target.read_text() == "precious\n"


@pytest.mark.parametrize("where", ["folder", "missing_folder"])
def test_out_to_an_impossible_place(capsys, tmp_path, where):
    target = tmp_path if where == "folder" else tmp_path / "no" / "such.json"
    status, out, err = in_process(capsys, "analyze", "--steps", "5", "--out", str(target))
    assert status == 2
    assert "Traceback" not in err and err.count("\n") == 1 and err.startswith("linkage: error: ")


def test_only_the_command_run_is_imported():
    """``linkage analyze`` imports no other command's module; ``linkage --help`` lists every command."""
    code = ("import sys, linkage.cli; linkage.cli.build_parser(['analyze', 'bike.toml']); "
            "print(sorted(m for m in sys.modules if m.startswith('linkage.commands.')))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.stdout.split() == ["['linkage.commands.analyze']"], run.stderr
    helped = subprocess.run([sys.executable, "-m", "linkage", "--help"], capture_output=True, text=True, timeout=120)
    listed = re.findall(r"^    (\w+)", helped.stdout, flags=re.M)
    assert listed == ["analyze", "geometry", "new", "level", "plot", "pivots", "loads", "optimize", "tolerance",
                      "check", "view", "spring", "ride", "import", "export"]


def test_analyze_imports_neither_sympy_nor_matplotlib():
    """The core command stays light: no sympy, matplotlib, scipy, shapely, viser, dask or numba on its path."""
    code = ("import sys, linkage.cli; status = linkage.cli.main(['analyze', '--format', 'json']); "
            "heavy = [m for m in ('sympy', 'matplotlib', 'scipy', 'shapely', 'viser', 'dask', 'distributed', 'numba') "
            "if m in sys.modules]; "
            "print(heavy, file=sys.stderr); sys.exit(status)")
    env = {k: v for k, v in os.environ.items() if k != "LINKAGE_KERNEL"}  # the default kernel's command
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stderr.strip() == "[]"
