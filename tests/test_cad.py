"""CAD round trip: DXF and SVG export, DXF import (linkage.cad, ``linkage export`` / ``linkage import``).

The exported files are read here with ezdxf and xml.etree directly, not with
the package's reader, and every centre is checked against ``linkage.solve``;
sketches for import are drawn here with ezdxf, in inches and rotated, and must
give back the bike's points to 1e-9 mm.
"""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import linkage
from linkage.cli import main

ezdxf = pytest.importorskip("ezdxf")

EXAMPLES = linkage.examples.names()
TOL = 1e-9


def _run(argv, capsys):
    status = main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


def _error(argv, capsys, fragment):
    status, _, err = _run(argv, capsys)
    assert status == 2, err
    assert fragment in err and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    return err


def _coords(path) -> dict:
    bike = linkage.load_bike(path)
    return dict(zip(bike.point_names, np.asarray(bike.coords, dtype=float)))


# ------------------------------------------------------------------ export
@pytest.mark.parametrize("name", EXAMPLES)
def test_round_trip_is_exact(name, tmp_path, capsys):
    """Export then import gives back every point of every bundled example to 1e-9 mm."""
    dxf, out = tmp_path / f"{name}.dxf", tmp_path / "back.toml"
    assert _run(["export", linkage.examples.path(name), "--out", dxf], capsys)[0] == 0
    status, _, err = _run(["import", dxf, "--template", name, "--out", out], capsys)
    assert status == 0, err
    before, after = _coords(linkage.examples.path(name)), _coords(out)
    assert before.keys() == after.keys()
    for point in before:
        assert np.max(np.abs(before[point] - after[point])) <= TOL, point
    linkage.analyze(linkage.load_bike(out), steps=11)  # it loads and analyses at once


def _circles(doc) -> dict:
    by_layer: dict[str, list] = {}
    for e in doc.modelspace().query("CIRCLE"):
        by_layer.setdefault(e.dxf.layer, []).append((e.dxf.center.x, e.dxf.center.y, e.dxf.radius))
    return by_layer


@pytest.mark.parametrize("name", ["horst", "stephenson_six_bar", "floating_shock", "downhill_idler"])
def test_every_exported_circle_is_where_the_solver_puts_it(name, tmp_path):
    bike = linkage.examples.load(name)
    path = tmp_path / "x.dxf"
    linkage.cad.export_drawing(bike, path, strokes="0,sag,full,12.5")
    doc = ezdxf.readfile(str(path))
    assert doc.header["$INSUNITS"] == 4  # mm
    circles = _circles(doc)
    strokes = {"0": 0.0, "sag": bike.shock.sag_stroke, "full": bike.shock.stroke, "12.5": 12.5}
    sol = linkage.solve(bike, list(strokes.values()))
    for k, label in enumerate(strokes):
        pose = dict(zip(bike.point_names, sol.points[k]))
        for body in bike.bodies:
            got = sorted((x, y) for x, y, _ in circles[f"{body.name}@{label}"])
            want = sorted(tuple(pose[p]) for p in body.points)
            assert np.allclose(got, want, rtol=0, atol=TOL), (body.name, label)
        w = bike.wheels
        tyres = sorted(circles[f"wheels@{label}"], key=lambda c: c[0])
        assert np.allclose(tyres[0], [*pose[w.rear_axle], w.rear_radius], atol=TOL)
        assert np.allclose(tyres[1], [*pose[w.front_axle], w.front_radius], atol=TOL)
        shock = doc.modelspace().query(f'LWPOLYLINE[layer=="shock@{label}"]').first
        ends = np.array([(v[0], v[1]) for v in shock.get_points()])
        assert np.allclose(ends, [pose[e] for e in bike.shock.eyes], atol=TOL)
    # the axle path over the whole stroke: the solver's axle at 201 strokes
    path_line = doc.modelspace().query('LWPOLYLINE[layer=="axle_path"]').first
    verts = np.array([(v[0], v[1]) for v in path_line.get_points()])
    axle = linkage.solve(bike, np.linspace(0.0, bike.shock.stroke, verts.shape[0]))[bike.wheels.rear_axle]
    assert np.allclose(verts, axle, atol=1e-9)


def test_chain_layer_holds_the_sprockets_and_spans(tmp_path):
    bike = linkage.examples.load("high_pivot_idler")
    path = tmp_path / "x.dxf"
    linkage.cad.export_drawing(bike, path, strokes="0")
    doc = ezdxf.readfile(str(path))
    ring, cog = bike.gear()
    radii = sorted(r for _, _, r in _circles(doc)["chain@0"])
    want = sorted(float(bike.drivetrain.radius(t)) for t in (ring, cog, *(i.teeth for i in bike.drivetrain.idlers)))
    assert np.allclose(radii, want, atol=TOL)
    spans = list(doc.modelspace().query('LWPOLYLINE[layer=="chain@0"]'))
    assert len(spans) == 1 + len(bike.drivetrain.idlers)
    centres = {(round(x, 6), round(y, 6)): r for x, y, r in _circles(doc)["chain@0"]}
    for span in spans:  # every span is tangent to a sprocket at each end: its end lies on a circle
        for end in [tuple(v[:2]) for v in span.get_points()]:
            assert min(abs(math.dist(end, c) - r) for c, r in centres.items()) < 1e-6


def test_svg_has_the_same_layers_as_groups(tmp_path):
    bike = linkage.examples.load("horst")
    path = tmp_path / "x.svg"
    d = linkage.cad.export_drawing(bike, path, strokes="0,sag")
    ns = {"svg": "http://www.w3.org/2000/svg"}
    root = ET.parse(path).getroot()
    label = "{http://www.inkscape.org/namespaces/inkscape}label"
    groups = {g.get(label): g for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get(label)}
    assert list(groups) == list(d.layers)
    pose = dict(zip(bike.point_names, linkage.solve(bike, [bike.shock.sag_stroke]).points[0]))
    for body in bike.bodies:
        got = sorted((float(c.get("cx")), float(c.get("cy"))) for c in groups[f"{body.name}@sag"].findall("svg:circle",
                                                                                                        ns))
        assert np.allclose(got, sorted(tuple(pose[p]) for p in body.points), atol=TOL)
    assert root.get("width").endswith("mm")


def test_bad_strokes_and_formats(tmp_path, capsys):
    _error(["export", "--out", tmp_path / "x.dxf", "--strokes", "0,fullish"], capsys, "'fullish'")
    _error(["export", "--out", tmp_path / "x.dxf", "--strokes", "99"], capsys, "from 0 to 55 mm")
    _error(["export", "--out", tmp_path / "x.png"], capsys, "export format")
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ import
def _rotation(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s], [s, c]])


def _sketch(path, points: dict, *, insunits=1, how=None, extra=None):
    """A DXF sketch drawn here: each point as a POINT, a circle or a named block, by ``how``."""
    doc = ezdxf.new("R2010")
    if insunits is not None:
        doc.header["$INSUNITS"] = insunits
    block = doc.blocks.new("PIVOT")
    block.add_circle((0, 0), 0.3)
    block.add_attdef("NAME", (0, 0))
    msp = doc.modelspace()
    for k, (name, xy) in enumerate(points.items()):
        kind = (how or {}).get(name, ("point", "circle", "block")[k % 3])
        if kind == "point":
            msp.add_point(tuple(xy), dxfattribs={"layer": name})
        elif kind == "circle":
            msp.add_circle(tuple(xy), 0.4, dxfattribs={"layer": name})
        else:
            msp.add_blockref("PIVOT", tuple(xy), dxfattribs={"layer": "pivots"}).add_auto_attribs({"NAME": name})
    msp.add_circle((0, 0), 14.5, dxfattribs={"layer": "TYRE OUTLINE"})  # drawing, not a point
    for fn in extra or ():
        fn(msp)
    doc.saveas(path)
    return path


def _inch_sketch(bike, deg, offset, *, mirror=False, names=None):
    q = {}
    flip = np.array([-1.0, 1.0]) if mirror else np.ones(2)
    for name, p in zip(bike.point_names, np.asarray(bike.coords, dtype=float)):
        q[(names or {}).get(name, name)] = _rotation(deg) @ (p * flip) / 25.4 + offset
    q["BB"] = np.asarray(offset, dtype=float)
    return q


def test_inch_sketch_rotated_5_degrees_imports_to_the_same_bike(tmp_path, capsys):
    bike = linkage.examples.load("horst")
    sketch = _sketch(tmp_path / "s.dxf", _inch_sketch(bike, 5.0, np.array([40.0, -12.5])))
    mapping = tmp_path / "map.toml"
    mapping.write_text('[reference]\nbb = "BB"\npoint = "front_axle"\n')
    out = tmp_path / "bike.toml"
    status, _, err = _run(["import", sketch, "--map", mapping, "--template", "horst", "--out", out], capsys)
    assert status == 0, err
    assert "(in, rotated -5 deg)" in err
    before, after = _coords(linkage.examples.path("horst")), _coords(out)
    for point in before:
        assert np.max(np.abs(before[point] - after[point])) <= TOL, point


def test_units_override_a_mapping_given_as_an_object(tmp_path):
    """``import_sketch(..., mapping=Mapping(...), units="in")``: the units given win over the mapping's own."""
    import linkage.cad

    bike = linkage.examples.load("horst")
    sketch = _sketch(tmp_path / "s.dxf", _inch_sketch(bike, 0.0, np.zeros(2)), insunits=0)  # no header units
    mapping = linkage.cad.read_mapping(None, units="mm")
    got = linkage.cad.import_sketch(sketch, bike, mapping=mapping, units="in").bike
    assert np.max(np.abs(np.asarray(got.coords) - np.asarray(bike.coords))) <= TOL


def test_mapped_names_and_a_mirrored_sketch(tmp_path, capsys):
    bike = linkage.examples.load("single_pivot")
    names = {n: f"PIVOT {k}" for k, n in enumerate(bike.point_names)}
    sketch = _sketch(tmp_path / "s.dxf", _inch_sketch(bike, -20.0, np.array([3.0, 4.0]), mirror=True, names=names),
                     insunits=4, how={v: "block" for v in names.values()})
    mapping = tmp_path / "map.toml"
    lines = ['units = "in"', "[reference]", 'bb = "BB"', 'point = "rear_axle"', "mirror = true", "[points]"]
    lines += [f'{n} = "{v}"' for n, v in names.items()]
    mapping.write_text("\n".join(lines) + "\n")
    out = tmp_path / "bike.toml"
    status, _, err = _run(["import", sketch, "--map", mapping, "--template", "single_pivot", "--out", out], capsys)
    assert status == 0, err
    before, after = _coords(linkage.examples.path("single_pivot")), _coords(out)
    for point in before:
        assert np.max(np.abs(before[point] - after[point])) <= TOL, point


def test_import_into_an_existing_file_moves_only_the_named_points(tmp_path, capsys):
    text = linkage.examples.path("horst").read_text(encoding="utf-8")
    target = tmp_path / "mine.toml"
    target.write_text("# my Horst, drawn from the CAD model\n" + text, encoding="utf-8")
    bike = linkage.load_bike(target)
    moved = bike.point("main_pivot") + [3.0, -2.0]
    sketch = _sketch(tmp_path / "s.dxf", {"bb": [0.0, 0.0], "main_pivot": moved}, insunits=4,
                     how={"bb": "point", "main_pivot": "circle"})
    status, _, err = _run(["import", sketch, "--out", target], capsys)
    assert status == 0, err
    assert "kept from the template: " in err and "rear_axle" in err
    new = target.read_text(encoding="utf-8")
    changed = [(a, b) for a, b in zip(("# my Horst, drawn from the CAD model\n" + text).splitlines(),
                                      new.splitlines()) if a != b]
    assert len(changed) == 1 and changed[0][1].startswith("main_pivot"), changed
    assert new.startswith("# my Horst, drawn from the CAD model\n")
    assert np.allclose(linkage.load_bike(target).point("main_pivot"), moved, atol=TOL)


@pytest.mark.parametrize("case, fragment", [
    ("no_units", "has no units"),
    ("duplicate", "named twice at different places"),
    ("layer_0", "is on no named layer"),
    ("unmapped", "'main_pivto' names no point of the bike (did you mean 'main_pivot'?)"),
    ("no_bb", "no point named 'bb'"),
])
def test_bad_sketches_get_one_line_errors(case, fragment, tmp_path, capsys):
    bike = linkage.examples.load("horst")
    points = {"bb": [0.0, 0.0], "main_pivot": bike.point("main_pivot")}
    kw = {"insunits": 4, "how": {"bb": "point", "main_pivot": "point"}}
    if case == "no_units":
        kw["insunits"] = 0
    elif case == "duplicate":
        kw["extra"] = [lambda msp: msp.add_point((1.0, 2.0), dxfattribs={"layer": "main_pivot"})]
    elif case == "layer_0":
        kw["extra"] = [lambda msp: msp.add_point((1.0, 2.0))]
    elif case == "unmapped":
        points["main_pivto"] = points.pop("main_pivot")
        kw["how"] = {"bb": "point", "main_pivto": "point"}
    elif case == "no_bb":
        points.pop("bb")
    sketch = _sketch(tmp_path / "s.dxf", points, **kw)
    err = _error(["import", sketch, "--template", "horst", "--out", tmp_path / "o.toml"], capsys, fragment)
    assert err.startswith(f"linkage: error: {sketch}: ")  # the sketch's own error: named once, the template not
    assert str(bike.source) not in err
    assert not (tmp_path / "o.toml").exists()


def test_units_option_supplies_missing_units(tmp_path, capsys):
    bike = linkage.examples.load("horst")
    p = bike.point("main_pivot")
    sketch = _sketch(tmp_path / "s.dxf", {"bb": [0.0, 0.0], "main_pivot": p / 10.0}, insunits=0,
                     how={"bb": "point", "main_pivot": "point"})
    out = tmp_path / "o.toml"
    assert _run(["import", sketch, "--units", "cm", "--template", "horst", "--out", out], capsys)[0] == 0
    assert np.allclose(linkage.load_bike(out).point("main_pivot"), p, atol=TOL)


def test_files_that_are_not_sketches(tmp_path, capsys):
    big = tmp_path / "big.dxf"
    with open(big, "wb") as f:
        f.truncate(100 << 20)  # a sparse 100 MB file: refused from its size, never read
    _error(["import", big, "--template", "horst", "--out", tmp_path / "o.toml"], capsys, "sketch is larger than 64 MiB")
    junk = tmp_path / "junk.dxf"
    junk.write_text("this is not a DXF file\n")
    _error(["import", junk, "--template", "horst", "--out", tmp_path / "o.toml"], capsys, "not a readable DXF")
    _error(["import", tmp_path / "none.dxf", "--template", "horst", "--out", tmp_path / "o.toml"], capsys,
           "no such sketch")
    _error(["import", junk, "--out", tmp_path / "o.toml"], capsys, "give --template")
    existing = tmp_path / "e.toml"
    existing.write_text(linkage.examples.path("horst").read_text())
    _error(["import", junk, "--template", "horst", "--out", existing], capsys, "add --force")


def test_bad_mapping_files(tmp_path, capsys):
    sketch = _sketch(tmp_path / "s.dxf", {"bb": [0, 0]}, insunits=4, how={"bb": "point"})
    cases = {'[refrence]\nbb = "x"\n': "did you mean 'reference'",
             '[points]\nmain_pivto = "MAIN"\n': "'main_pivto' is not a point of the bike",
             '[points]\nmain_pivot = "MAIN"\n': "no point named 'MAIN'",
             'units = "furlong"\n': "unknown",
             '[reference]\ndirection = "up"\n': "finite number of degrees",
             "[[[": "malformed TOML"}
    for text, fragment in cases.items():
        mapping = tmp_path / "map.toml"
        mapping.write_text(text)
        _error(["import", sketch, "--map", mapping, "--template", "horst", "--out", tmp_path / "o.toml"], capsys,
               fragment)


def test_the_cli_does_not_import_ezdxf_for_other_commands():
    code = "import sys; from linkage.cli import main; main(['analyze', '--steps', '5']); print('ezdxf' in sys.modules)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip().splitlines()[-1] == "False"


def test_optimize_writes_its_best_designs_as_dxf(tmp_path, capsys):
    """--out BEST.dxf draws the same designs --out BEST.toml writes (same seed), point for point."""
    argv = ["optimize", "--move", "horst_pivot", "--target", "anti_squat@sag=100:130", "--top", "2",
            "--popsize", "6", "--maxiter", "4", "--seed", "3", "--no-polish"]
    assert _run([*argv, "--out", tmp_path / "best.toml"], capsys)[0] == 0
    assert _run([*argv, "--out", tmp_path / "best.dxf"], capsys)[0] == 0
    for toml, dxf in (("best.toml", "best.dxf"), ("best-2.toml", "best-2.dxf")):
        want = _coords(tmp_path / toml)
        named = {}
        for e in ezdxf.readfile(str(tmp_path / dxf)).modelspace().query("INSERT"):
            name = next(a.dxf.text for a in e.attribs if a.dxf.tag == "NAME")
            named[name] = np.array([e.dxf.insert.x, e.dxf.insert.y])
        for point, xy in want.items():
            assert np.max(np.abs(named[point] - xy)) <= TOL, (dxf, point)
