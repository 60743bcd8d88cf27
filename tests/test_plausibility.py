"""The plausibility table: absurd designs are refused or warned, real bikes pass, and the table is the docs' one."""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import bikes
import linkage.cli
from linkage import design_check, examples, plausibility
from linkage.bike import Bike
from linkage.errors import ImplausibleError, LinkageWarning

ROOT = Path(__file__).resolve().parents[1]


def example(name: str = "single_pivot") -> dict:
    return tomllib.loads(examples.path(name).read_text(encoding="utf-8"))


def moved(name: str = "single_pivot", **points) -> dict:
    data = example(name)
    data["points"].update({k: [float(v[0]), float(v[1])] for k, v in points.items()})
    return data


def _run(capsys, tmp_path, data, command="analyze"):
    path = tmp_path / "bike.toml"
    path.write_text(bikes.to_toml(data))
    status = linkage.cli.main([command, str(path)] + (["--steps", "21"] if command == "analyze" else []))
    out, err = capsys.readouterr()
    return status, out, err, path


def _head_top(angle_deg: float) -> list[float]:
    """A head tube top 110 mm up the steering axis from the example's bottom at ``angle_deg`` from the x axis."""
    bottom = example()["points"]["head_bottom"]
    a = math.radians(angle_deg)
    return [bottom[0] - 110.0 * math.cos(a), bottom[1] + 110.0 * math.sin(a)]


def _in_metres() -> dict:
    data = example()
    data["points"] = {k: [v[0] / 1000.0, v[1] / 1000.0] for k, v in data["points"].items()}
    data["shock"]["stroke"] /= 1000.0
    data["wheels"]["rear_radius"] /= 1000.0
    data["wheels"]["front_radius"] /= 1000.0
    data["mass"]["centre"] = [v / 1000.0 for v in data["mass"]["centre"]]
    if "fork" in data:
        data["fork"]["travel"] /= 1000.0
    return data


def _eye_next_to_pivot(stroke: float) -> dict:
    """The swingarm's shock eye 10 mm from the main pivot, square to the shock."""
    data = example()
    p, f = (np.array(data["points"][k]) for k in ("main_pivot", "shock_frame"))
    u = (f - p) / np.hypot(*(f - p))
    eye = p + 10.0 * np.array([-u[1], u[0]])
    data["points"]["shock_swingarm"] = [float(eye[0]), float(eye[1])]
    data["shock"]["stroke"] = stroke
    return data


def _with(data: dict, table: str, **values) -> dict:
    data.setdefault(table, {}).update(values)
    return data


#: The absurd designs of the issue: (bike data, what the message must name, refused?).
ABSURD = {
    "main pivot below the BB, axle moving forward": (lambda: moved(main_pivot=[-10.0, -150.0]),
                                                     "forward motion of the rear axle", False),
    "main pivot far below the BB": (lambda: moved(main_pivot=[-200.0, -200.0]),
                                    "rear tyre's clearance to the main pivot", True),
    "a pivot 2 m up": (lambda: moved(main_pivot=[-10.0, 2000.0], shock_swingarm=[-35.6, 2200.0],
                                     shock_frame=[167.2, 2100.0]), "height of a point above the ground", True),
    "a shock eye 10 mm from the pivot": (lambda: _eye_next_to_pivot(8.0), "mean leverage ratio", True),
    "the axle 150 mm behind the BB": (lambda: moved(rear_axle=[-150.0, 30.0]),
                                      "rear tyre's clearance to the BB", True),
    "20 mm wheel radii": (lambda: _with(example(), "wheels", rear_radius=20.0, front_radius=20.0),
                          "rear tyre radius ([wheels] rear_radius) is 20 mm, below the bound 100 mm", True),
    "a 20 degree head angle": (lambda: moved(head_top=_head_top(20.0)), "head angle", True),
    "the head tube drawn top-ahead-of-bottom": (lambda: moved(head_top=_head_top(180.0 - 66.0)), "head angle",
                                                True),
    "the saddle below the BB": (lambda: moved(saddle=[-166.2, -50.0]), "saddle above the BB", True),
    "a 10.4 m wheelbase": (lambda: moved(front_axle=[9965.0, 30.0], head_top=[9636.7, 630.0],
                                         head_bottom=[9683.2, 530.3]), "wheelbase", True),
    "stroke = 1e-9": (lambda: _with(example(), "shock", stroke=1e-9), "shock stroke", True),
    "pitch = 1e-9": (lambda: _with(example(), "drivetrain", pitch=1e-9), "chain pitch", True),
    "rear_radius = 5e-324": (lambda: _with(example(), "wheels", rear_radius=5e-324), "rear tyre radius", True),
    "a bike in metres": (_in_metres, "metres or inches", True),
    "gearbox_ratios = [1e6]": (lambda: _with(example("gearbox"), "drivetrain", gearbox_ratios=[1e6]),
                               "gearbox ratio ([drivetrain] gearbox_ratios) is 1e+06, above the bound 10", True),
    "rider_mass = 1e300": (lambda: _with(example(), "ride", rider_mass=1e300),
                           "[ride] rider_mass is 1e+300 kg, above the bound 400 kg", True),
    "saddle_damping = 1e308": (lambda: _with(example(), "ride", saddle_damping=1e308),
                               "[ride] damping ('saddle_damping') is 1e+308", True),
}


@pytest.mark.parametrize("case", sorted(ABSURD))
def test_each_absurd_design_is_refused_or_warned_with_the_quantity_named(capsys, tmp_path, case):
    build, named, refused = ABSURD[case]
    status, out, err, path = _run(capsys, tmp_path, build())
    assert "Traceback" not in err
    lines = err.splitlines()
    if refused:
        assert status == 2 and out == "", err
        assert lines[-1].startswith(f"linkage: error: {path}: ") and named in lines[-1], err
        assert re.search(r"(below|above) the bound [-+0-9.e]+", lines[-1]) or "cannot" not in lines[-1], err
    else:
        assert status == 0 and out
        assert any(line.startswith("linkage: warning: ") and named in line for line in lines), err


@pytest.mark.parametrize("command", ["geometry", "spring", "pivots"])
def test_every_command_refuses_through_the_same_table(capsys, tmp_path, command):
    status, out, err, path = _run(capsys, tmp_path, moved(saddle=[-166.2, -50.0]), command)
    assert status == 2 and err.count("\n") == 1 and "saddle above the BB" in err, err
    status, out, err, path = _run(capsys, tmp_path, moved(rear_axle=[-150.0, 30.0]), command)
    assert status == 2 and "rear tyre's clearance to the BB" in err.splitlines()[-1], err


def test_the_named_values_are_what_the_drawing_says():
    """Independent evidence for the values in the messages: the drawing by hand, and a brute-force closure."""
    # the head angles: the steering axis's angle from the frame's x axis, by hand
    for angle in (20.0, 114.0):
        with pytest.raises(ImplausibleError, match=rf"head angle \(as drawn, from the frame's x axis\) is "
                                                   rf"{angle:.4g} deg"):
            Bike.from_dict(moved(head_top=_head_top(angle)))
    # the wheelbase: the two drawn axles' distance
    data = ABSURD["a 10.4 m wheelbase"][0]()
    wb = math.dist(data["points"]["front_axle"], data["points"]["rear_axle"])
    with pytest.raises(ImplausibleError, match=re.escape(f"wheelbase (axle to axle, as drawn) is {wb:.4g} mm")):
        Bike.from_dict(data)
    # the tyre through the BB: the axle's least distance from the BB over a brute-force closure, less the radius
    data = moved(rear_axle=[-150.0, 30.0])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("linkage.kinematics.solver.check_motion", lambda *a, **k: None)
        mp.setattr("linkage.plausibility.check_static", lambda *a, **k: None)
        mp.setattr("linkage.bike.check_static", lambda *a, **k: None)
        bike = Bike.from_dict(data)
        pos = bikes.brute_force(bike, np.linspace(0.0, bike.shock.stroke, 66), step=0.5)
    k = bike.index("rear_axle")
    clearance = float(np.min(np.hypot(*pos[:, k].T))) - bike.wheels.rear_radius
    with pytest.raises(ImplausibleError, match="rear tyre's clearance to the BB over the stroke is") as exc:
        linkage.solve(Bike.from_dict(data))
    value = float(re.search(r"over the stroke is (-?[0-9.]+) mm", str(exc.value)).group(1))
    assert value == pytest.approx(clearance, abs=0.5)  # the solver's grid vs 66 brute-force strokes
    # the eye next to the pivot: the mean leverage is the brute-force travel over the stroke
    bike_data = _eye_next_to_pivot(8.0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("linkage.kinematics.solver.check_motion", lambda *a, **k: None)
        bike = Bike.from_dict(bike_data)
        pos = bikes.brute_force(bike, np.array([0.0, 8.0]), step=0.05)
    mean = (pos[1, k, 1] - pos[0, k, 1]) / 8.0
    assert mean > plausibility.bound("mean_leverage").refuse[1]
    with pytest.raises(ImplausibleError, match="mean leverage ratio") as exc:
        linkage.solve(Bike.from_dict(bike_data))
    value = float(re.search(r"over shock stroke\) is ([0-9.]+),", str(exc.value)).group(1))
    assert value == pytest.approx(mean, rel=1e-3)  # four digits in the message


def test_bundled_examples_and_canonical_bikes_pass_without_a_warning(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in examples.names():
            bike = examples.load(name)
            design_check.check_design(bike)
        for name in bikes.GOOD + bikes.ROUTED:
            bike = bikes.bike(name)
            linkage.solve(bike)
            design_check.check_design(bike)
    for name in ("horst", "gearbox", "downhill_idler"):
        status = linkage.cli.main(["analyze", str(examples.path(name)), "--steps", "11"])
        out, err = capsys.readouterr()
        assert status == 0 and err == "", err


def test_a_designer_attention_bound_warns_and_runs(capsys, tmp_path):
    status, out, err, path = _run(capsys, tmp_path, moved(head_top=_head_top(57.0)))
    assert status == 0 and out
    assert err.count("head angle at top-out is") == 1 and "below 60 deg" in err, err
    assert all(line.startswith("linkage: warning: ") for line in err.splitlines())


def test_the_optimizer_mask_agrees_with_the_checks_of_one_bike():
    """feasible() over a batch says what building and solving each candidate alone says."""
    from linkage.kinematics.solver import solve_batch, stroke_grid

    base = examples.load("single_pivot")
    k = base.index("main_pivot")
    xs, ys = np.meshgrid(np.linspace(-200.0, 100.0, 4), np.linspace(-250.0, 150.0, 4))
    coords = np.broadcast_to(base.coords, (xs.size,) + base.coords.shape).copy()
    coords[:, k] = np.stack([xs.ravel(), ys.ravel()], axis=-1)
    strokes = stroke_grid(base, 101)
    with np.errstate(invalid="ignore", divide="ignore"):
        sol = solve_batch(base, coords, strokes, points=(base.wheels.rear_axle,))
    mask = plausibility.feasible(base, coords, strokes, sol.points[:, :, 0], sol.velocities[:, :, 0, 1])
    single = []
    for g in range(xs.size):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LinkageWarning)
                linkage.solve(base.with_points({"main_pivot": coords[g, k]}), steps=101)
            single.append(True)
        except ImplausibleError:
            single.append(False)
        except linkage.errors.AssemblyError:
            single.append(None)
    assemble = sol.valid
    assert [s is not None for s in single] == assemble.tolist()
    assert mask[assemble].tolist() == [s for s in single if s is not None]
    assert 0 < mask[assemble].sum() < assemble.sum()  # the grid holds both verdicts


def test_the_table_is_consistent():
    for row in plausibility.TABLE:
        lo, hi = row.refuse
        wlo, whi = row.warn
        assert lo <= hi and wlo <= whi, row.quantity
        assert (wlo == -math.inf or wlo >= lo) and (whi == math.inf or whi <= hi), row.quantity  # warn inside refuse
        assert row.reason or row.caution, row.quantity
    assert len({row.quantity for row in plausibility.TABLE}) == len(plausibility.TABLE)


def test_the_definitions_page_shows_the_table():
    page = (ROOT / "docs/definitions.md").read_text(encoding="utf-8")
    assert plausibility.table_markdown() in page


def test_path_reductions_against_shapely_and_the_compiled_ones_bit_for_bit(monkeypatch):
    """The per-path motion quantities of the optimizer's mask: each distance against shapely's (the axle to the BB,
    to the main pivot, to the upper half of the seat tube), the extremes against Python's own, NaN propagated; the
    compiled reductions (the ``fast`` extra) give the same bits, serial and parallel."""
    import shapely

    rng = np.random.default_rng(7)
    G, N, r, mass_y = 40, 31, 370.0, 900.0
    x = -430.0 + np.cumsum(rng.normal(0.0, 3.0, (G, N)), axis=1)
    y = 20.0 + np.cumsum(np.abs(rng.normal(0.0, 3.0, (G, N))), axis=1)
    lr = rng.uniform(-0.5, 3.5, (G, N))
    x[3, 7] = np.nan  # a sample where the path is undefined
    lr[5, 2] = np.nan
    pivot = rng.normal(0.0, 40.0, (G, 2)) + [60.0, 70.0]
    saddle = rng.normal(0.0, 30.0, (G, 2)) + [-220.0, 700.0]
    got = plausibility.path_reductions(x, y, lr, r, mass_y, pivot, saddle)
    for g in range(G):
        if g == 3:
            assert all(math.isnan(got[k][g]) for k in ("axle_forward", "tyre_to_bb", "tyre_to_main_pivot",
                                                        "tyre_to_seat_tube"))
            assert got["mass_height_travel"][g] == min(mass_y - (y[g] - r))  # y is whole
            continue
        pts = shapely.points(x[g], y[g])
        half = shapely.LineString([0.5 * saddle[g], saddle[g]])
        assert got["tyre_to_bb"][g] == pytest.approx(float(shapely.distance(shapely.Point(0, 0), pts).min()) - r,
                                                      abs=1e-9)
        assert got["tyre_to_main_pivot"][g] == pytest.approx(
            float(shapely.distance(shapely.Point(*pivot[g]), pts).min()) - r, abs=1e-9)
        assert got["tyre_to_seat_tube"][g] == pytest.approx(float(shapely.distance(half, pts).min()) - r, abs=1e-9)
        assert got["axle_forward"][g] == max(x[g] - x[g, 0])
        assert got["mass_height_travel"][g] == min(mass_y - (y[g] - r))
        if g == 5:
            assert math.isnan(got["leverage_peak"][g]) and math.isnan(got["leverage_min"][g])
        else:
            assert got["leverage_peak"][g] == max(abs(lr[g])) and got["leverage_min"][g] == min(lr[g])
            assert got["leverage_max"][g] == max(lr[g])
    pytest.importorskip("numba")
    from linkage.kinematics import evaluators
    from linkage.synthesis import _fast

    for parallel in (False, True):
        if parallel:
            monkeypatch.setattr(evaluators, "SERIAL_SAMPLES", 1)
            monkeypatch.setattr(evaluators, "_threads", lambda: 2)
        fast = _fast.path_reductions(x, y, lr, r, mass_y, pivot, saddle)
        assert fast.keys() == got.keys()
        for k in got:
            np.testing.assert_array_equal(fast[k], got[k])
        assert _fast.path_reductions(x, y, lr, r, mass_y).keys() == plausibility.path_reductions(
            x, y, lr, r, mass_y).keys()
