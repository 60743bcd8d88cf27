"""``linkage spring`` and ``linkage ride`` on the command line."""

import json
import subprocess
import sys

import pytest

from linkage.cli import main


def run(capsys, *argv):
    status = main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


def test_spring_table_and_json(capsys):
    status, out, _ = run(capsys, "spring", "--rider-mass", "80", "--sag", "0.3")
    assert status == 0 and "N/mm" in out and "lb/in" in out
    status, out, _ = run(capsys, "spring", "--rider-mass", "80", "--air", "300", "--format", "json")
    d = json.loads(out)
    assert status == 0 and d["spring"] == "air" and d["air_pressure_bar"] > 0


def test_ride_json_and_plot(capsys, tmp_path):
    png = tmp_path / "ride.png"
    status, out, _ = run(capsys, "ride", "--rider-mass", "75", "--speed", "5", "--road",
                         "sine:amplitude=25,wavelength=500", "--duration", "3", "--format", "json",
                         "--plot", str(png))
    assert status == 0
    d = json.loads(out)
    assert d["excitation_frequency_Hz"] == pytest.approx(10.0)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*tmp"))  # the atomic write left no temporary file


def test_ride_iso_road_linear(capsys, tmp_path):
    out_file = tmp_path / "r.txt"
    status, out, _ = run(capsys, "ride", "--road", "iso8608:B", "--duration", "2", "--linear", "--out",
                         str(out_file))
    assert status == 0 and out == ""
    assert "a_w vertical" in out_file.read_text()


@pytest.mark.parametrize("argv, fragment", [
    (["spring", "--rider-mass", "-5"], "--rider-mass must be 10 to 300 kg, not -5"),
    (["spring", "--sag", "0"], "--sag must be 0.05 to 0.7 of the stroke, not 0"),
    (["spring", "--sag", "1"], "not 1"),
    (["spring", "--air", "20"], "air volume 20 cm^3 is too small"),
    (["ride", "--speed", "0"], "--speed must be 0.1 to 100 m/s, not 0"),
    (["ride", "--road", "iso8608:Q"], "unknown ISO 8608 road class 'Q'"),
    (["ride", "--road", "cobbles"], "unknown road 'cobbles'"),
])
def test_bad_input_is_one_line_and_status_2(capsys, argv, fragment):
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert err.startswith("linkage: error: ") and err.count("\n") == 1
    assert fragment in err


def test_subprocess_exit_status():
    p = subprocess.run([sys.executable, "-m", "linkage", "ride", "--road", "iso8608:Z"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == ["linkage: error: unknown ISO 8608 road class 'Z' (use A to G)"]


def test_commands_import_no_heavy_engine():
    """Importing the two command modules loads none of scipy, sympy and matplotlib (they are imported when a
    command needs them)."""
    code = ("import sys; import linkage.cli; before = set(sys.modules); "
            "import linkage.commands.spring, linkage.commands.ride; "
            "new = sorted(m for m in set(sys.modules) - before if m.split('.')[0] in "
            "('scipy', 'sympy', 'matplotlib')); print(new)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.stdout.strip() == "[]", p.stdout + p.stderr
