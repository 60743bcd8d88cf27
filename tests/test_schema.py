"""The bike-file schema: unknown names refused with a did-you-mean, numbers bounded, the reference page.

Every table and key of :data:`linkage.schema.SCHEMA` is covered by the
parametrised tests, so a table added to the schema is tested without
touching this file.
"""

from __future__ import annotations

import copy
import dataclasses
import re

import numpy as np
import pytest
import tomlkit

import bikes
import linkage
from linkage import examples, schema
from linkage.bike import TOPOUT_TOLERANCE, Bike
from linkage.bikefile import load_bike
from linkage.cli import main
from linkage.errors import BikeFileError
from linkage.kinematics.solver import solve
from linkage.ride.params import DEFAULTS, SPRING_KEYS, RideParameters

HORST = examples.path("horst").read_text()


def run_file(tmp_path, capsys, text):
    """(status, stderr) of ``linkage analyze FILE`` on ``text``; also the file's path."""
    path = tmp_path / "bike.toml"
    path.write_text(text)
    try:
        status = main(["analyze", str(path), "--steps", "5"])
    except SystemExit as exc:
        status = exc.code
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err and err.count("\n") == 1, err
    return status, err, path


def line_no(text, startswith):
    hits = [i for i, line in enumerate(text.splitlines(), 1) if line.startswith(startswith)]
    assert len(hits) == 1, (startswith, hits)
    return hits[0]


# ------------------------------------------------------- the reported typos
TYPOS = [
    ("sagg", HORST.replace("sag = 0.30", "sagg = 0.25"), "sagg = ",
     "unknown key 'sagg' in [shock] (did you mean 'sag'?)"),
    ("brakes-table", HORST.replace("[brake]", "[brakes]"), "[brakes]",
     "unknown table [brakes] (did you mean [brake]?)"),
    ("eye-to-eye", HORST.replace("stroke = 55.0", "stroke = 55.0\neye-to-eye = 225"), "eye-to-eye",
     "unknown key 'eye-to-eye' in [shock] (did you mean 'eye_to_eye'?)"),
    ("rear_raduis", HORST.replace("rear_radius = ", "rear_raduis = "), "rear_raduis",
     "unknown key 'rear_raduis' in [wheels] (did you mean 'rear_radius'?)"),
    ("units-top-level", 'units = "inch"\n' + HORST, "units",
     "unknown key 'units' at the top level of the bike file"),
    ("key-in-links-entry", HORST.replace('name = "chainstay"', 'name = "chainstay"\npoits = ["main_pivot"]'),
     "poits", "unknown key 'poits' in [[links]] entry 2 ('chainstay') (did you mean 'points'?)"),
    ("inline-table", "mass = { centre = [50.0, 900.0], centr = [0, 0] }\n" + HORST[:HORST.index("[mass]")],
     "mass = {", "unknown key 'centr' in [mass] (did you mean 'centre'?)"),
    ("inline-region-table", HORST + "\n[regions]\nhorst_pivot = { polygon = [[0, 0], [1, 0], [1, 1]], "
     "polygn = [[0, 0], [1, 0], [1, 1]] }\n", "horst_pivot = {",
     "unknown key 'polygn' in [regions.horst_pivot] (did you mean 'polygon'?)"),
    ("ride-key", HORST + "\n[ride]\nrider_mas = 80\n", "rider_mas",
     "unknown key 'rider_mas' in [ride] (did you mean 'rider_mass'?)"),
    ("after-multi-line-arrays", HORST + "\n[regions.horst_pivot]\npolygon = [\n  [0, 0],\n  [1, 0],  # ] [\n"
     "  [1, 1]\n]\npolygn = 1\n", "polygn", "unknown key 'polygn' in [regions.horst_pivot] (did you mean 'polygon'?)"),
    ("sub-table", HORST.replace("[brake]", "[shock.extra]\nx = 1\n[brake]"), "[shock.extra]",
     "unknown key 'extra' in [shock]"),
]


@pytest.mark.parametrize("text, startswith, message", [pytest.param(*c[1:], id=c[0]) for c in TYPOS])
def test_typos_are_errors_with_file_line_and_did_you_mean(tmp_path, capsys, text, startswith, message):
    status, err, path = run_file(tmp_path, capsys, text)
    assert status == 2
    assert err.startswith(f"linkage: error: {path}:{line_no(text, startswith)}: {message}"), err


def test_brakes_typo_no_longer_moves_the_caliper(tmp_path):
    """The reported case: with the caliper on the chainstay, ``[brakes]`` silently used the seatstay."""
    text = HORST.replace('link = "seatstay"', 'link = "chainstay"')
    (tmp_path / "ok.toml").write_text(text)
    assert load_bike(tmp_path / "ok.toml").brake_link == "chainstay"
    (tmp_path / "typo.toml").write_text(text.replace("[brake]", "[brakes]"))
    with pytest.raises(BikeFileError, match=r"did you mean \[brake\]"):
        load_bike(tmp_path / "typo.toml")


# -------------------------------------------- every key of every table, misspelt
def _container(data: dict, path: str) -> dict:
    """The (new) table at dotted schema ``path`` inside ``data``, creating parents; arrays get a new entry."""
    node, done = data, []
    for part in path.split("."):
        done.append(part)
        name = "a_name" if part == "*" else part
        spec = schema.table(".".join(done))
        if spec.array:
            node.setdefault(name, [])
            node[name].append({})
            node = node[name][-1]
        else:
            node = node.setdefault(name, {})
    return node


def _misspelt(name: str) -> str:
    return name + name[-1]


KEYS = [pytest.param(t.path, k.name, id=f"{t.header}-{k.name}") for t in schema.SCHEMA for k in t.keys]


def test_every_table_has_a_key_test():
    """Each table with fixed keys is exercised below (tables of free names or sub-tables only have none)."""
    with_keys = {t.path for t in schema.SCHEMA if t.keys}
    assert with_keys == {p.values[0] for p in KEYS}
    assert {t.path for t in schema.SCHEMA if not t.keys} <= {"points", "regions", "sizes", "sizes.*.points"}


@pytest.mark.parametrize("path, key", KEYS)
def test_a_misspelt_key_of_every_table_is_refused(tmp_path, path, key):
    data = copy.deepcopy(bikes.data("horst"))
    bad = _misspelt(key)
    _container(data, path)[bad] = 1.0
    table = schema.table(path)
    with pytest.raises(BikeFileError) as info:
        Bike.from_dict(data)
    msg = str(info.value)
    assert f"unknown key {bad!r} in [" in msg and f"(did you mean {key!r}?)" in msg, msg
    # and from a file, with the line of the misspelt key
    text = tomlkit.dumps(data)
    f = tmp_path / "bike.toml"
    f.write_text(text)
    with pytest.raises(BikeFileError) as info:
        load_bike(f)
    line = [i for i, s in enumerate(text.splitlines(), 1) if re.match(rf"\s*{re.escape(bad)}\s*=", s)]
    assert str(info.value).startswith(f"{f}:{line[-1]}: unknown key {bad!r}"), (str(info.value), table.header)


def test_a_misspelt_table_is_refused():
    for t in schema.SCHEMA:
        if "." in t.path:
            continue
        data = copy.deepcopy(bikes.data("horst"))
        data[_misspelt(t.path)] = [{}] if t.array else {"x": 1}
        with pytest.raises(BikeFileError, match=re.escape(f"unknown table [{_misspelt(t.path)}] "
                                                          f"(did you mean [{t.path}]?)")):
            Bike.from_dict(data)


@pytest.mark.parametrize("path, key", KEYS)
def test_every_key_is_type_checked(path, key):
    """A value of the wrong kind is refused naming the table and key."""
    k = schema.key(path, key)
    data = copy.deepcopy(bikes.data("horst"))
    wrong = 1.0 if k.type in (schema.STRING, schema.POINT_NAME, schema.BODY_NAME) else {"nested": "table"} \
        if k.type != schema.RANGES else [1, 2]
    _container(data, path)[key] = wrong
    with pytest.raises(BikeFileError, match=re.escape(f" {key} must ")):
        Bike.from_dict(data)


# ------------------------------------------------------------------ numbers
NUMBER_CASES = [
    ("400-digit integer", "stroke = 55.0", "stroke = 1" + "0" * 400, "[shock] stroke must satisfy",
     "an integer of 401 digits"),
    ("5000-digit integer", "stroke = 55.0", "stroke = 1" + "0" * 4999, "key 'stroke'", "5000 digits"),
    ("5000-digit integer in a point", "main_pivot = [-14.8, 69.8]", "main_pivot = [1" + "0" * 4999 + ", 0]",
     "key 'main_pivot'", "5000 digits"),
    ("400-digit coordinate", "main_pivot = [-14.8, 69.8]", "main_pivot = [-1" + "0" * 400 + ", 69.8]",
     "point 'main_pivot' x must satisfy -100000 <= x <= 100000", "401 digits"),
    ("nan", "stroke = 55.0", "stroke = nan", "[shock] stroke must be finite", "nan"),
    ("inf coordinate", "front_axle = [805.0, 30.0]", "front_axle = [805.0, inf]", "point 'front_axle' y",
     "must be finite"),
    ("coordinate too far", "rear_axle = [-435.0, 30.0]", "rear_axle = [-100000.5, 30.0]",
     "point 'rear_axle' x must satisfy -100000 <= x <= 100000", "-100000"),
    ("mass centre too far", "centre = [50.0, 900.0]", "centre = [50.0, 2e5]",
     "[mass] centre y must satisfy", "200000"),
    ("sag out of range", "sag = 0.30", "sag = 1.5", "[shock] sag must satisfy 0 < sag < 1", "1.5"),
    ("negative radius", "rear_radius = 372.0", "rear_radius = -372.0", "[wheels] rear_radius must be positive",
     "-372"),
    ("float teeth", "chainrings = [30, 32, 34]", "chainrings = [30, 32.5]", "[drivetrain] chainrings entry 2",
     "integer"),
    ("boolean number", "stroke = 55.0", "stroke = true", "[shock] stroke must be a number", "True"),
]


@pytest.mark.parametrize("old, new, fragment, detail", [pytest.param(*c[1:], id=c[0]) for c in NUMBER_CASES])
def test_bad_numbers_are_one_line_errors(tmp_path, capsys, old, new, fragment, detail):
    text = HORST.replace(old, new)
    assert text != HORST
    status, err, path = run_file(tmp_path, capsys, text)
    assert status == 2
    assert err.startswith(f"linkage: error: {path}:{line_no(text, new)}: "), err
    assert fragment in err and detail in err
    assert len(err) < 300


def test_coordinate_limit_is_inclusive():
    b = bikes.bike("horst", mass={"centre": [0.0, schema.COORDINATE_LIMIT]})
    assert b.mass_centre[1] == schema.COORDINATE_LIMIT
    with pytest.raises(BikeFileError, match="centre y must satisfy"):
        bikes.bike("horst", mass={"centre": [0.0, np.nextafter(schema.COORDINATE_LIMIT, np.inf)]})


# ----------------------------------------------------------------- reference
def test_reference_page_lists_every_table_and_key():
    page = schema.reference_markdown()
    for t in schema.SCHEMA:
        assert f"## `{t.header}`" in page
        for k in t.keys:
            row = next(line for line in page.splitlines() if line.startswith(f"| `{k.name}` |")
                       and k.description in line)
            assert (k.unit or "—") in row
            if k.default is not None:
                assert f"`{k.default!r}`" in row
    assert "±100000 mm" in page


def test_ride_table_matches_the_ride_parameters():
    """The schema's [ride] keys, defaults and ranges agree with the ride model's own definition."""
    ride = schema.table("ride")
    assert {k.name for k in ride.keys} == {f.name for f in dataclasses.fields(RideParameters)} | SPRING_KEYS
    for f in dataclasses.fields(RideParameters):
        k = ride.key(f.name)
        assert k.default == getattr(DEFAULTS, f.name)
        if k.min == 0:  # the schema refuses exactly what the model refuses
            bad = -1.0 if not k.min_open else 0.0
            with pytest.raises(linkage.LinkageError):
                dataclasses.replace(DEFAULTS, **{f.name: bad})


# ------------------------------------------------------------- honest objects
def test_eye_to_eye_given_is_recorded():
    assert examples.load("horst").shock.eye_to_eye_given is False
    assert examples.load("short_link").shock.eye_to_eye_given is True
    for name in examples.names():
        b = examples.load(name)
        again = Bike.from_dict(b.to_dict())
        assert again.shock == b.shock


def test_with_points_revalidates():
    bike = examples.load("short_link")  # eye_to_eye given, drawn at sag
    eye = bike.shock.eyes[1]
    far = bike.point(eye) + 100.0 * (bike.point(eye) - bike.point(bike.shock.eyes[0])) / 200.0
    with pytest.raises(BikeFileError, match="outside the stroke"):
        bike.with_points({eye: far})  # drawn 50 mm longer than the top-out length: refused
    with pytest.raises(BikeFileError, match="unknown point 'ghost'"):
        bike.with_points({"ghost": (0.0, 0.0)})
    with pytest.raises(BikeFileError, match="must satisfy"):
        bike.with_points({"rear_axle": (-2e5, 0.0)})
    with pytest.raises(BikeFileError, match="has all its points at one place"):
        bike.with_points({"lower_rear": bike.point("lower_pivot")})
    moved = bike.with_points({"rear_axle": np.array([-440.0, 80.0])})
    data = bike.to_dict()
    data["points"]["rear_axle"] = [-440.0, 80.0]
    ref = Bike.from_dict(data)
    np.testing.assert_array_equal(moved.coords, ref.coords)
    assert moved.shock == ref.shock == bike.shock


def test_with_points_follows_the_drawing_when_eye_to_eye_is_not_given():
    bike = examples.load("horst")
    eye = bike.shock.eyes[1]
    new = bike.point(eye) + np.array([3.0, 4.0])
    moved = bike.with_points({eye: new})
    assert not moved.shock.eye_to_eye_given
    assert moved.shock.eye_to_eye == pytest.approx(np.hypot(*(new - bike.point(bike.shock.eyes[0]))), abs=1e-12)


def test_short_repr():
    for name in examples.names():
        r = repr(examples.load(name))
        assert len(r) < 200 and r.startswith("Bike(") and "\n" not in r


# ------------------------------------------------------- top-out tolerance
@pytest.mark.parametrize("name", ["horst", "floating_shock"])
def test_a_drawn_length_within_tolerance_of_eye_to_eye_is_top_out(name):
    bike = examples.load(name)
    drawn = bike.shock.eye_to_eye
    ok = bike.with_shock(eye_to_eye=drawn - 0.9 * TOPOUT_TOLERANCE)  # drawn 0.045 mm longer
    sol = solve(ok, [0.0, ok.shock.stroke])
    e1, e2 = (sol[e] for e in ok.shock.eyes)
    lengths = np.hypot(*(e1 - e2).T)
    # top-out is at the given eye-to-eye length, full stroke is stroke shorter
    np.testing.assert_allclose(lengths, [ok.shock.eye_to_eye, ok.shock.eye_to_eye - ok.shock.stroke], atol=1e-9)
    with pytest.raises(BikeFileError, match=r"drawn eye-to-eye .* outside the stroke .*0.05 mm longer"):
        bike.with_shock(eye_to_eye=drawn - 1.2 * TOPOUT_TOLERANCE)
