"""Fuzz: mutated bike files and odd options give a valid result or one error line, never a traceback or a hang.

Bounded: a few dozen examples each, run in-process through :func:`linkage.cli.main`
with standard output and error captured, every example under a 30 s alarm.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import signal
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bikes
import linkage.cli
from linkage import examples

EXAMPLES = {name: tomllib.loads(examples.path(name).read_text()) for name in examples.names()}
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                           HealthCheck.function_scoped_fixture])


class Hang(AssertionError):
    pass


def _alarm(signum, frame):
    raise Hang("a fuzz example ran for more than 30 s")


def run_cli(argv):
    """(status, stdout, stderr) of ``linkage ARGV`` in-process; a traceback fails the test."""
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(30)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = linkage.cli.main(argv)
            except SystemExit as exc:  # argparse
                status = exc.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return status, out.getvalue(), err.getvalue()


def check_outcome(status, out, err, argv):
    lines = err.splitlines()
    assert "Traceback" not in err and "Warning:" not in err, (argv, err)
    assert all(line.startswith(("linkage: warning: ", "linkage: note: ", "linkage: error: ",
                                "linkage ")) for line in lines), (argv, err)
    if status == 2:
        errors = [line for line in lines if "error: " in line]
        assert len(errors) == 1 and lines[-1] == errors[0], (argv, err)
        assert len(lines) == 1 or all("error: " in x or x.startswith(("linkage: warning", "linkage: note"))
                                      for x in lines), (argv, err)
        return None
    assert status == 0, (argv, status, err)
    assert not any("error" in line for line in lines), (argv, err)
    return out


def finite_or_null(values):
    return all(v is None or (isinstance(v, (int, float)) and math.isfinite(v)) for v in values)


def check_analysis(doc):
    s = doc["summary"]
    assert s["wheel_travel"] > 0 and math.isfinite(s["wheel_travel"])
    lr = doc["curves"]["leverage_ratio"]
    assert all(v is not None and 0 < v <= 50 for v in lr)
    travel = doc["curves"]["wheel_travel"]
    assert travel[0] == 0 and all(b >= a - 1e-9 for a, b in zip(travel, travel[1:]))  # rises with the stroke
    for name, values in doc["curves"].items():
        assert finite_or_null(values), name


# ---------------------------------------------------------------- bike files
_NUMBERS = st.one_of(st.floats(-2000.0, 2000.0), st.sampled_from([0.0, -0.0, 1e-9, 1e9, 1e12, -1e12, 1e300]),
                     st.integers(-10**6, 10**6))


@st.composite
def mutated_bike(draw):
    name = draw(st.sampled_from(sorted(EXAMPLES)))
    data = json.loads(json.dumps(EXAMPLES[name]))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["move", "move", "nudge", "scalar", "drop_key", "drop_table", "rename"]))
        if kind in ("move", "nudge"):
            point = draw(st.sampled_from(sorted(data.get("points") or {"none": 0})))
            if point in data.get("points", {}):
                x, y = data["points"][point]
                if kind == "nudge":
                    data["points"][point] = [x + draw(st.floats(-40, 40)), y + draw(st.floats(-40, 40))]
                else:
                    data["points"][point] = [draw(_NUMBERS), draw(_NUMBERS)]
        elif kind == "scalar":
            table, key = draw(st.sampled_from([("shock", "stroke"), ("shock", "sag"), ("shock", "eye_to_eye"),
                                               ("wheels", "rear_radius"), ("wheels", "front_radius"),
                                               ("drivetrain", "pitch")]))
            if isinstance(data.get(table), dict):
                data[table][key] = draw(_NUMBERS)
        elif kind == "drop_key":
            table = draw(st.sampled_from(sorted(k for k, v in data.items() if isinstance(v, dict))))
            if data[table]:
                data[table].pop(draw(st.sampled_from(sorted(data[table]))))
        elif kind == "drop_table":
            data.pop(draw(st.sampled_from(sorted(data))))
        else:  # rename a point where it is defined only: every use of it dangles
            points = data.get("points") or {}
            if points:
                old = draw(st.sampled_from(sorted(points)))
                points["renamed_" + old] = points.pop(old)
    text = bikes.to_toml(data)
    if draw(st.booleans()) and draw(st.booleans()):  # sometimes: break the TOML itself
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.sampled_from(["", "= =", "[points", "\"", "x = 1e999\n", "\x00"])) + text[cut:]
    return text


@SETTINGS
@given(text=mutated_bike(), fmt=st.sampled_from(["json", "table", "csv"]),
       attitude=st.sampled_from(["level", "pitch"]))
def test_fuzz_analyze_mutated_bikes(tmp_path_factory, text, fmt, attitude):
    path = tmp_path_factory.mktemp("fuzz") / "bike.toml"
    path.write_text(text)
    argv = ["analyze", str(path), "--steps", "21", "--attitude", attitude, "--format", "json"]
    status, out, err = run_cli(argv)
    out = check_outcome(status, out, err, argv)
    if out is None:
        assert str(path) in err, (argv, err)  # every error about a bike file names it
        return
    check_analysis(json.loads(out))
    if fmt != "json":  # the other formats of an accepted bike succeed too
        status, out, err = run_cli(argv[:-1] + [fmt])
        assert status == 0 and out, err


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(text=mutated_bike())
def test_fuzz_spring_and_pivots_on_mutated_bikes(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "bike.toml"
    path.write_text(text)
    for argv in (["spring", str(path), "--rider-mass", "80", "--format", "json"],
                 ["pivots", str(path), "--grid", "-200", "300", "-100", "400", "6", "6"]):
        status, out, err = run_cli(argv)
        out = check_outcome(status, out, err, argv)
        if out is None:
            continue
        doc = json.loads(out)
        if argv[0] == "spring":
            assert doc["spring_rate_N_per_mm"] > 0 and math.isfinite(doc["spring_rate_N_per_mm"])
            assert 0 < doc["rear_natural_frequency_Hz"] < 100
        else:
            assert all(finite_or_null(row) for row in doc["torque"])


# ------------------------------------------------------------------ options
_VALUE = st.one_of(st.sampled_from(["0", "-0", "1", "-1", "-1e6", "1e6", "1e300", "-1e300", "1e400", "nan",
                                    "inf", "-inf", "1e-300", "0.5", "2", "abc", "", "3x", "1_000"]),
                   st.floats(-1e6, 1e6).map(repr), st.integers(-10**30, 10**30).map(str))

_OPTIONS = {
    "analyze": ["--steps", "--gear"],
    "spring": ["--rider-mass", "--sag", "--air", "--piston-diameter", "--spacers", "--polytropic",
               "--damping-ratio"],
    "pivots": ["--stroke", "--crank-torque", "--target", "--max-kickback", "--tyre-clearance", "--steps"],
    "ride": ["--speed", "--duration", "--sample-rate", "--rider-mass", "--sag", "--damping-ratio"],
}


@st.composite
def command_line(draw):
    cmd = draw(st.sampled_from(sorted(_OPTIONS)))
    argv = [cmd, str(examples.path(draw(st.sampled_from(["horst", "single_pivot", "floating_shock"]))))]
    for option in draw(st.lists(st.sampled_from(_OPTIONS[cmd]), min_size=1, max_size=2, unique=True)):
        argv += [option, draw(_VALUE)]
    if cmd == "pivots":
        argv += ["--grid"] + [draw(_VALUE) for _ in range(4)] + [draw(st.sampled_from(["2", "5", "1", "0",
                                                                                        "1001", "-3"]))] * 2
        if draw(st.booleans()):
            argv += ["--move", "horst_pivot" if "horst" in argv[1] else "main_pivot"]
    if cmd == "ride":
        if "--duration" not in argv:
            argv += ["--duration", "0.5"]
        argv += ["--road", draw(st.sampled_from(["sine:amplitude=25,wavelength=500", "bump:height=50,length=300",
                                                 "iso8608:C,seed=3", "iso8608:C,seed=nan", "iso8608:Z",
                                                 "sine:amplitude=-5", "bump:height=1e300"]))]
        argv += ["--linear"] if draw(st.booleans()) else []
    return argv


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(argv=command_line())
def test_fuzz_command_line_options(argv):
    if argv[0] == "ride" and "--duration" in argv:
        k = argv.index("--duration") + 1
        try:  # keep the accepted rides short: the fuzz is about the edges, not long runs
            if float(argv[k]) > 2.0:
                argv[k] = "2"
        except ValueError:
            pass
    status, out, err = run_cli(argv)
    out = check_outcome(status, out, err, argv)
    if out is None or argv[0] == "ride" or "--format" in argv:
        return
    if argv[0] == "analyze":
        return  # a table; the json path is checked above
    doc = json.loads(out)
    for key, value in doc.items():
        if isinstance(value, list) and value and isinstance(value[0], list):
            assert all(finite_or_null(row) for row in value if row and not isinstance(row[0], list)), key
