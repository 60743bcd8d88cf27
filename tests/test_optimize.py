"""Synthesis: metrics of moved designs, packaging checks, the search, Pareto fronts, sweeps, the command."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import bikes
from linkage import examples
from linkage.analysis import analyze
from linkage.errors import LinkageError, UsageError
from linkage.pivots.regions import tyre_envelope
from linkage.synthesis import (InfeasibleError, make_problem, optimize, pareto_front, parse_band, parse_metric,
                               sweep)
from linkage.synthesis.cluster import local_cluster
from linkage.synthesis.designs import evaluate_designs
from linkage.synthesis.fronts import non_dominated

HORST_MOVE = {"horst_pivot": (12.0, -15.0)}  # a known design: the Horst pivot moved by this (mm)


def _known_design():
    bike = examples.load("horst")
    moved = {n: tuple(bike.point(n) + d) for n, d in HORST_MOVE.items()}
    return bike, moved, analyze(bike.with_points(moved))


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "linkage", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


# ------------------------------------------------------------------ metrics
def test_metrics_of_a_moved_design_match_the_analysis_of_that_bike():
    bike, moved, ref = _known_design()
    texts = ["anti_squat@sag", "anti_rise", "leverage_ratio@end", "leverage_ratio@top", "travel", "progression",
             "progression_end_ref", "kickback_end", "chain_growth@end", "anti_squat@sag:all_gears",
             "anti_squat@gear=32x51", "leverage_ratio_min", "leverage_ratio_max"]
    problem = make_problem(bike, list(moved), texts, steps=201)
    ev = evaluate_designs(problem, np.array([list(moved.values())]))
    assert ev.feasible[0]
    v = {k: val[0] for k, val in ev.values.items()}
    c, lr = ref.curves, ref.curves.leverage_ratio
    assert v["anti_squat@sag"] == pytest.approx(ref.at_sag["anti_squat"], abs=1e-9)
    assert v["anti_rise"] == pytest.approx(ref.at_sag["anti_rise"], abs=1e-9)
    assert v["leverage_ratio@end"] == pytest.approx(lr[-1], abs=1e-12)
    assert v["leverage_ratio@top"] == pytest.approx(lr[0], abs=1e-12)
    assert v["travel"] == pytest.approx(c.wheel_travel[-1], abs=1e-9)
    assert v["progression"] == pytest.approx(100 * (lr[0] - lr[-1]) / lr[0], abs=1e-9)
    assert v["progression_end_ref"] == pytest.approx(100 * (lr[0] - lr[-1]) / lr[-1], abs=1e-9)
    assert v["kickback_end"] == pytest.approx(c.pedal_kickback[-1], abs=1e-9)
    assert v["chain_growth@end"] == pytest.approx(c.chain_growth[-1], abs=1e-9)
    assert v["leverage_ratio_min"] == pytest.approx(lr.min(), abs=1e-12)
    assert v["leverage_ratio_max"] == pytest.approx(lr.max(), abs=1e-12)
    table = {tuple(r["gear"]): r["anti_squat"] for r in ref.gear_table}
    ring = bike.gear(None)[0]
    np.testing.assert_allclose(v["anti_squat@sag:all_gears"], [table[(ring, c)] for c in bike.drivetrain.cogs],
                               atol=1e-9)
    other = analyze(bike.with_points(moved), gear="32x51")
    assert v["anti_squat@gear=32x51"] == pytest.approx(other.at_sag["anti_squat"], abs=1e-9)


def test_geometry_metrics_of_a_moved_design_match_the_geometry_table():
    from linkage.geometry_report import geometry_table

    bike, moved, _ = _known_design()
    texts = ["bb_height@sag", "head_angle@sag", "bb_height@top", "wheelbase@end", "reach@sag"]
    ev = evaluate_designs(make_problem(bike, list(moved), texts), np.array([list(moved.values())]))
    g = geometry_table(bike.with_points(moved)).values
    for text, (name, col) in zip(texts, [("bb_height", "sag"), ("head_angle", "sag"), ("bb_height", "top_out"),
                                         ("wheelbase", "full"), ("reach", "sag")]):
        assert ev.values[text][0] == pytest.approx(g[name][col], abs=1e-9), text
    with pytest.raises(UsageError, match=r"needs a \[geometry\] table"):
        parse_metric("bb_height@sag", bikes.bike("horst"))


@pytest.mark.parametrize("text, msg", [
    ("anti_squash", "unknown metric"), ("anti_squat@middle", "unknown qualifier"), ("travel@end", "whole-stroke"),
    ("anti_squat@gear=32", "gear=RINGxCOG"), ("anti_squat@gear=33x51", "no 33-tooth chainring"),
    ("anti_squat@gear=32x51:all_gears", "not both")])
def test_bad_metrics_are_one_line_errors(text, msg):
    with pytest.raises(LinkageError, match=msg):
        parse_metric(text, examples.load("horst"))


@pytest.mark.parametrize("text, msg", [("anti_squat", "METRIC=LO:HI"), ("anti_squat=1:x", "numbers"),
                                       ("anti_squat=5:1", "LO must not exceed")])
def test_bad_bands(text, msg):
    with pytest.raises(UsageError, match=msg):
        parse_band(text)


def test_band_with_a_gear_keeps_its_equals_sign():
    b = parse_band("anti_squat@gear=32x51=90:120")
    assert b.metric.gear == (32, 51) and (b.lo, b.hi) == (90, 120)
    open_end = parse_band("kickback_end=:12")
    assert open_end.lo == -np.inf and open_end.hi == 12


# ---------------------------------------------------------- packaging checks
def test_tyre_keep_out_agrees_with_the_shapely_swept_envelope():
    """A moved frame point is refused exactly where shapely's buffered axle path holds it."""
    # a frame point no link uses (a mudguard mount): moving it leaves the kinematics alone
    bike = bikes.bike("single_pivot", points={"mount": (-200.0, 250.0)},
                      frame={"points": ["main_pivot", "shock_frame", "front_axle", "mount"]})
    # the tyre keep-out alone: the chainring and chain-run keep-outs are tested in test_optimize_design.py
    problem = make_problem(bike, ["mount"], ["travel"], span=450.0, min_spacing=0.0, steps=201,
                           chainring_clearance=None, chain_clearance=None)
    env = tyre_envelope(bike, steps=201)
    rng = np.random.default_rng(3)
    xy = bike.point("rear_axle") + rng.uniform(-450, 450, size=(600, 2))
    ev = evaluate_designs(problem, xy[:, None, :])
    inside = shapely.contains_xy(env, xy[:, 0], xy[:, 1])
    near = np.abs(shapely.distance(env.boundary, shapely.points(xy))) < 1.0  # polygonal buffer: 1 mm band
    tyre = ev.reason == 5
    checked = (ev.reason == 0) | tyre  # inside the search box, so the tyre check decided
    assert tyre.sum() > 50 and ev.feasible.sum() > 50
    assert np.array_equal(tyre[checked & ~near], inside[checked & ~near])


def test_spacing_keep_out_and_lengths():
    bike = examples.load("horst")
    hp = bike.point("horst_pivot")
    axle = bike.point("rear_axle")
    towards = axle + 15.0 * (hp - axle) / np.linalg.norm(hp - axle)  # 15 mm from the axle
    problem = make_problem(bike, ["horst_pivot"], ["travel"], span=80.0)
    assert evaluate_designs(problem, towards[None, None]).reason[0] == 3
    free = make_problem(bike, ["horst_pivot"], ["travel"], span=80.0, default_keep_out=False)
    assert evaluate_designs(free, towards[None, None]).reason[0] in (0, 4)
    d = float(np.linalg.norm(hp - bike.point("main_pivot")))
    ranged = make_problem(bike, ["horst_pivot"], ["travel"], lengths=[("horst_pivot", "main_pivot", d + 1, d + 5)])
    assert evaluate_designs(ranged, hp[None, None]).reason[0] == 2
    outside = hp + [90.0, 0.0]  # beyond the +-80 mm square
    assert evaluate_designs(problem, outside[None, None]).reason[0] == 1


# ------------------------------------------------------------------ search
def test_optimizer_meets_bands_a_known_design_meets_and_the_written_file_agrees(tmp_path):
    bike, moved, ref = _known_design()
    s, k = ref.at_sag["anti_squat"], ref.curves.pedal_kickback[-1]
    lr_end = ref.curves.leverage_ratio[-1]
    bands = [f"anti_squat@sag={s - 1.5}:{s + 1.5}", f"kickback_end={k - 0.5}:{k + 0.5}",
             f"leverage_ratio@end={lr_end - 0.02}:{lr_end + 0.02}"]
    out = tmp_path / "best.toml"
    r = cli("optimize", str(bike.source), "--move", "horst_pivot", "--move", "main_pivot",
            *itertools.chain.from_iterable(("--target", b) for b in bands), "--out", str(out), "--seed", "2",
            "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["designs"][0]["meets"]
    a = cli("analyze", str(out), "--format", "json")
    assert a.returncode == 0, a.stderr
    got = json.loads(a.stdout)
    assert s - 1.5 <= got["summary"]["at_sag"]["anti_squat"] <= s + 1.5
    assert k - 0.5 <= got["curves"]["pedal_kickback"][-1] <= k + 0.5
    assert lr_end - 0.02 <= got["curves"]["leverage_ratio"][-1] <= lr_end + 0.02
    text = out.read_text()
    assert "# chainstay to frame" in text  # the input's comments are kept
    body, _, design = text.partition("\n[design]\n")  # the search's record of what it was asked, appended
    assert "targets = [" in design
    changed = [line for line in body.splitlines() if line not in bike.source.read_text().splitlines()]
    assert all(line.startswith(("main_pivot", "horst_pivot")) for line in changed), changed


def test_minimize_ranks_designs_that_meet_the_bands():
    bike = examples.load("horst")
    r = optimize(bike, moves=["horst_pivot"], targets=["anti_squat@sag=110:140"], minimize="kickback_end",
                 seed=4, maxiter=25, progress=False, top=3)
    assert all(d.meets for d in r.designs)
    kicks = [d.values["kickback_end"] for d in r.designs]
    assert kicks == sorted(kicks)
    # no design in the archive that meets the band has less kickback than the best (within the polish)
    base = analyze(bike).curves.pedal_kickback[-1]
    assert kicks[0] < base


def test_infeasible_bands_name_the_band_and_the_closest_value():
    r = cli("optimize", "--move", "horst_pivot", "--target", "anti_squat@sag=400:410", "--maxiter", "5")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "anti_squat@sag=400:410" in lines[0] and "closest value found" in lines[0]
    with pytest.raises(InfeasibleError):
        optimize(examples.load("horst"), moves=["horst_pivot"], targets=["travel=1000:1100"], maxiter=3,
                 progress=False)


def test_same_seed_same_designs_on_one_two_workers_and_a_local_dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    bike = examples.load("horst")
    kw = dict(moves=["horst_pivot", "rocker_pivot"], targets=["anti_squat@sag=115:125", "progression=10:20"],
              seed=7, maxiter=8, popsize=10, progress=False, top=2)
    one = optimize(bike, workers=1, **kw)
    two = optimize(bike, workers=2, **kw)
    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        far = optimize(bike, client=client, **kw)
    for res in (two, far):
        assert [d.points for d in res.designs] == [d.points for d in one.designs]
        assert [d.score for d in res.designs] == [d.score for d in one.designs]


# ------------------------------------------------------------------ Pareto
@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 20), st.integers(0, 20)), min_size=1, max_size=40))
def test_non_dominated_matches_brute_force(rows):
    f = np.array(rows, dtype=float)
    keep = non_dominated(f)

    def dominated(i):
        return any(np.all(f[j] <= f[i]) and np.any(f[j] < f[i]) for j in range(len(f)))

    for i in range(len(f)):
        if keep[i]:
            assert not dominated(i)
    # every non-dominated value pair is represented (duplicates keep one)
    want = {tuple(f[i]) for i in range(len(f)) if not dominated(i)}
    assert {tuple(f[i]) for i in np.flatnonzero(keep)} == want


def test_pareto_front_is_non_dominated_and_feasible(tmp_path):
    bike = examples.load("single_pivot")
    res = pareto_front(bike, moves=["main_pivot"], axes=["kickback_end", "max:anti_squat@sag"],
                       targets=["anti_squat@sag=80:140"], samples=256, span=50.0)
    k, a = res.values["kickback_end"], res.values["anti_squat@sag"]
    assert np.all(np.diff(k) >= 0) and np.all(np.diff(a) > 0)  # trading one for the other
    assert np.all((a >= 80) & (a <= 140))
    r = cli("optimize", str(bike.source), "--move", "main_pivot", "--pareto", "kickback_end,max:anti_squat@sag",
            "--samples", "64", "--plot", str(tmp_path / "front.png"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "front.png").stat().st_size > 1000 and "non-dominated" in r.stdout


def test_a_pareto_front_holds_only_designs_linkage_analyze_takes_and_is_the_brute_force_front():
    """Maximising the head angle drives the samples past the design-stage bounds: the front is the non-dominated
    set of the samples ``linkage analyze`` takes, each built as a bike, checked and analysed on its own."""
    import warnings

    from scipy.stats import qmc

    from linkage.design_check import check_design
    from linkage.errors import ImplausibleError

    bike = examples.load("horst")
    samples, span = 64, 80.0
    res = pareto_front(bike, moves=["head_top"], axes=["max:head_angle@top", "kickback_end"], samples=samples,
                       span=span)
    # the same samples (the drawn design and a scrambled Sobol' sequence over the box), judged one by one
    drawn = bike.point("head_top")
    lo, hi = res.problem.bounds[0, :, 0], res.problem.bounds[0, :, 1]
    rows = np.concatenate([drawn[None], lo + qmc.Sobol(2, scramble=True, seed=0).random_base2(6) * (hi - lo)])
    taken, refused, values = [], 0, []
    for xy in rows:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                design = bike.with_points({"head_top": tuple(xy)})
                check_design(design)
                ref = analyze(design)
        except (ImplausibleError, LinkageError):
            refused += 1
            continue
        taken.append(xy)
        values.append((-ref.curves["head_angle"][0], ref.curves.pedal_kickback[-1]))
    assert refused > 0  # the case arises
    f = np.array(values)
    front = [i for i in range(len(f)) if not any(np.all(f[j] <= f[i]) and np.any(f[j] < f[i]) for j in range(len(f)))]
    want = sorted(tuple(np.round(taken[i], 9)) for i in front)
    got = sorted(tuple(np.round(p[0], 9)) for p in res.points)
    assert got == want


# ------------------------------------------------------------------ sweeps
def test_full_factorial_sweep_local_and_on_a_cluster():
    distributed = pytest.importorskip("dask.distributed")
    bike = examples.load("horst")
    hp, rp = bike.point("horst_pivot"), bike.point("rocker_pivot")
    grid = {"horst_pivot": hp + np.array([[0, 0], [5, 0], [0, 5]]), "rocker_pivot": rp + np.array([[0, 0], [4, -4]])}
    res = sweep(bike, ["horst_pivot", "rocker_pivot"], grid, ["anti_squat@sag", "travel"])
    assert res.points.shape == (6, 2, 2)
    for i in range(6):
        moved = {"horst_pivot": tuple(res.points[i, 0]), "rocker_pivot": tuple(res.points[i, 1])}
        ref = analyze(bike.with_points(moved))
        assert res.values["travel"][i] == pytest.approx(ref.curves.wheel_travel[-1], abs=1e-6)
    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        far = sweep(bike, ["horst_pivot", "rocker_pivot"], grid, ["anti_squat@sag", "travel"], client=client)
    np.testing.assert_array_equal(far.values["travel"], res.values["travel"])


def test_strided_shares_of_a_sweep_give_every_combination_its_own_numbers():
    """Several workers take strided shares of the grid; each combination's numbers are the ones it gets alone."""
    bike = examples.load("horst")
    offsets = np.array([[-30.0, 0.0], [0.0, 0.0], [12.0, -15.0], [25.0, 25.0], [0.0, -35.0]])
    grid = {"horst_pivot": bike.point("horst_pivot") + offsets, "rocker_pivot": bike.point("rocker_pivot") + offsets}
    metrics = ["anti_squat@sag", "travel", "kickback_end"]
    one = sweep(bike, ["horst_pivot", "rocker_pivot"], grid, metrics)
    three = sweep(bike, ["horst_pivot", "rocker_pivot"], grid, metrics, workers=3)  # 6 shares of 25
    np.testing.assert_array_equal(three.points, one.points)
    np.testing.assert_array_equal(three.evaluation.reason, one.evaluation.reason)
    for m in metrics:
        np.testing.assert_array_equal(three.values[m], one.values[m])
    assert 0 < one.feasible.sum() < 25  # a grid whose corners fail: shares of unequal cost
    for i in (0, 7, 24):  # each combination measured on its own
        alone = evaluate_designs(one.problem, one.points[i:i + 1])
        assert alone.reason[0] == one.evaluation.reason[i]
        np.testing.assert_array_equal(alone.values["travel"], one.values["travel"][i:i + 1])


def test_a_problem_sent_to_workers_is_rebuilt_once_per_process():
    """A dask worker gets the problem's pickle with every chunk and rebuilds it only the first time."""
    import pickle

    from linkage.synthesis.designs import Shipped

    problem = make_problem(examples.load("horst"), ["horst_pivot"], ["travel"])
    blob = pickle.dumps(Shipped(problem))
    assert len(blob) < 20_000
    first, again = pickle.loads(blob), pickle.loads(pickle.dumps(Shipped(problem)))
    assert first.obj is again.obj and first.obj is not problem
    xy = problem.bike.point("horst_pivot")[None, None] + np.array([[[0.0, 0.0]], [[5.0, -5.0]]])
    np.testing.assert_array_equal(evaluate_designs(first.obj, xy).values["travel"],
                                  evaluate_designs(problem, xy).values["travel"])


def test_each_worker_solves_on_its_own_thread():
    """A chunk on a thread of ``workers`` or on a dask worker solves on that thread alone, so that the workers,
    not the kernel, share the cores; the caller's own solves keep every core."""
    distributed = pytest.importorskip("dask.distributed")
    from linkage.kinematics.evaluators import kernel_threads
    from linkage.synthesis.designs import map_chunks

    cores = kernel_threads()
    assert map_chunks(lambda c: kernel_threads(), [0, 1, 2], workers=2) == [1, 1, 1]
    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        assert map_chunks(lambda c: kernel_threads(), [0, 1, 2], client=client) == [1, 1, 1]
    assert kernel_threads() == cores


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("args, msg", [
    (["--move", "nowhere", "--target", "travel=1:2"], "unknown point"),
    (["--move", "horst_pivot"], "at least one --target"),
    (["--move", "horst_pivot", "--target", "travel=1:2", "--seed", "-1"], "seed"),
    (["--move", "horst_pivot", "--target", "travel=1:2", "--region", "main_pivot=x.json"], "not moved"),
    (["--move", "horst_pivot", "--target", "travel=1:2", "--out", "best.txt"], ".toml"),
    (["--move", "horst_pivot", "--target", "travel=1:2", "--plot", "a.png"], "--pareto"),
    (["--move", "horst_pivot", "--pareto", "travel"], "exactly two"),
    (["--move", "horst_pivot", "--target", "travel=1:2", "--span", "-3"], "span"),
])
def test_command_bad_input_is_one_line(args, msg, tmp_path):
    r = cli("optimize", *args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and msg in r.stderr, r.stderr


def test_no_design_linkage_analyze_refuses_is_returned_or_written(tmp_path, monkeypatch):
    """The batch mask applies only the static and motion refuse bounds; maximising the head angle drives the search
    past the design-stage ones (head angle, trail at top-out).  Unchecked, refused designs come back (the case
    arises); checked, none is returned, and the written best design is taken by ``linkage analyze``."""
    import importlib
    import warnings

    from linkage.errors import ImplausibleError
    from linkage.design_check import check_design

    search_module = importlib.import_module("linkage.synthesis.search")
    bike = examples.load("horst")
    kw = dict(moves=["head_top"], targets=["head_angle@top=60:90"], maximize="head_angle@top", seed=0, popsize=8,
              maxiter=15, polish=False, progress=False, span=80)

    def refused(design, problem):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                check_design(design.bike(problem))
        except ImplausibleError:
            return True
        return False

    with monkeypatch.context() as m:
        m.setattr(search_module, "refusal", lambda problem, design: None)
        unchecked = optimize(bike, **kw)
    assert any(refused(d, unchecked.problem) for d in unchecked.designs)
    res = optimize(bike, **kw)
    assert res.designs and not any(refused(d, res.problem) for d in res.designs)
    assert all(d.values["head_angle@top"] <= 85.0 for d in res.designs)
    out = tmp_path / "best.toml"
    p = cli("optimize", str(bike.source), "--move", "head_top", "--target", "head_angle@top=60:90", "--maximize",
            "head_angle@top", "--popsize", "8", "--maxiter", "15", "--no-polish", "--span", "80", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert cli("analyze", str(out)).returncode == 0


@pytest.mark.parametrize("attitude", ["level", "pitch"])
def test_compiled_state_curves_are_the_numpy_composition_bit_for_bit(attitude, monkeypatch):
    """The batch metrics' curves composed compiled (numba kernel, a plain chain) against ``rear_curves`` (numpy):
    every bundled plain-chain bike and a gearbox at the BB, every fork mode, three gears, designs that do not
    assemble (NaN) and an axle inside the chainring (no chain line: NaN chain curves), serial and parallel, the
    same bits."""
    pytest.importorskip("numba")
    import dataclasses

    from linkage import options
    from linkage.curves import rear_state, state_bodies, state_points
    from linkage.kinematics import evaluators
    from linkage.kinematics.solver import solve_batch, stroke_grid
    from linkage.synthesis import _fast, metrics

    from linkage.bike import Bike

    # (a gearbox at the BB: a plain chain, the kickback times the box's ratio)
    plain = [(name, examples.load(name)) for name in examples.names()] + [
        ("gearbox_at_bb", Bike.from_dict(bikes.with_front_end(bikes.gearbox_at_bb())))]
    rng = np.random.default_rng(11)
    seen = 0
    for name, bike in plain:
        if bike.drivetrain.routed:
            continue
        G = 24
        coords = np.repeat(bike.coords[None], G, axis=0)
        frame = [bike.index(p) for p in bike.frame.points if p != bike.wheels.front_axle]
        coords[:, frame] += rng.normal(0.0, 4.0, (G, len(frame), 2))
        coords[0, frame] += 500.0  # does not assemble: NaN throughout
        strokes = np.append(stroke_grid(bike, 21), bike.shock.sag_stroke)
        sol = solve_batch(bike, coords, strokes, points=state_points(bike), bodies=state_bodies(bike))
        g = bike.geometry
        heads = None if g is None else coords[:, [bike.index(g.head_top), bike.index(g.head_bottom),
                                                  bike.index(g.saddle)]]
        gears = [(bike.drivetrain.chainrings[-1], c) for c in bike.drivetrain.cogs[:3]]
        for fork in ("top", "sag", "follow"):
            with np.errstate(invalid="ignore"):
                state = rear_state(bike, sol, index=[0, -2, -1], front=coords[:, None, bike.index(
                    bike.wheels.front_axle)], fork=fork, front_points=heads)
            axle = state.axle.copy()
            axle[1, 2] = [1.0, 0.5]  # inside the chainring: no chain line
            state = dataclasses.replace(state, axle=axle)
            with options.using(kernel="numpy"), np.errstate(invalid="ignore"):
                ref = metrics._per_gear(bike, state, gears, attitude=attitude, geometry=False)
            for parallel in (False, True):
                if parallel:
                    monkeypatch.setattr(evaluators, "SERIAL_SAMPLES", 1)
                    monkeypatch.setattr(evaluators, "_threads", lambda: 2)
                with options.using(kernel="numba"):
                    got = metrics._per_gear(bike, state, gears, attitude=attitude, geometry=False)
                monkeypatch.undo()
                for gear in gears:
                    assert set(got[gear]) == set(_fast.CURVES) | {"shock_stroke"}
                    for key, v in got[gear].items():
                        np.testing.assert_array_equal(v, ref[gear][key], err_msg=f"{name} {fork} {gear} {key}")
                    assert np.isnan(got[gear]["chain_growth"][1, 2]) and np.isnan(got[gear]["anti_squat"][0]).all()
        seen += 1
    assert seen >= 9


def test_compiled_keep_outs_give_the_numpy_verdicts_and_the_exact_distances(monkeypatch):
    """The numba keep-out and tyre checks (the fast path) against the numpy ones and against brute force: the exact
    point-to-span distances of ``keep_out_distances`` compared with the limits, and every tyre distance, on random
    paths with NaN samples, points on the limits and both cogs."""
    pytest.importorskip("numba")
    from linkage import options
    from linkage.synthesis import _fast
    from linkage.synthesis.packaging import keep_out_distances, plain_radii, ring_radius, too_close

    bike = examples.load("horst")
    rng = np.random.default_rng(3)
    G, N, P = 400, 17, 3
    axle = np.array([-430.0, 20.0]) + rng.normal(0.0, 15.0, (G, N, 2))
    paths = rng.uniform([-450.0, -120.0], [60.0, 120.0], (G, N, P, 2))
    paths[::37, 3] = np.nan  # a sample where the run or a point does not exist
    ring_limit = np.full(P, ring_radius(bike) + 5.0)
    chain_limit = np.array([5.0, 8.0, 3.0])
    with options.using(kernel="numpy"):
        ring_np, chain_np = too_close(bike, paths, axle, ring_limit, chain_limit)
    with options.using(kernel="numba"):
        ring_nb, chain_nb = too_close(bike, paths, axle, ring_limit, chain_limit)
    ring_d, chain_d = keep_out_distances(bike, paths, axle)
    with np.errstate(invalid="ignore"):
        ring_ref = np.any(ring_d < ring_limit, axis=1)
        chain_ref = np.any(~(chain_d >= chain_limit), axis=1)
    assert 0 < ring_ref.sum() < G and 0 < chain_ref.sum() < G  # both verdicts occur
    np.testing.assert_array_equal(ring_nb, ring_ref)
    np.testing.assert_array_equal(chain_nb, chain_ref)
    np.testing.assert_array_equal(ring_np, ring_nb)
    np.testing.assert_array_equal(chain_np, chain_nb)
    for kernel in ("numpy", "numba"):  # a search's form: the chain run judged only where the chainring is clear
        with options.using(kernel=kernel):
            ring_f, chain_f = too_close(bike, paths, axle, ring_limit, chain_limit, ring_first=True)
        np.testing.assert_array_equal(ring_f, ring_ref)
        np.testing.assert_array_equal(chain_f, chain_ref & ~ring_ref)
    points = rng.uniform([-500.0, -100.0], [0.0, 400.0], (G, 4, 2))
    reach = 370.0
    brute = np.array([any(np.hypot(*(axle[g, n] - points[g, j])) < reach for j in range(4) for n in range(N))
                      for g in range(G)])
    assert 0 < brute.sum() < G
    np.testing.assert_array_equal(_fast.tyre_hits(axle, points, reach), brute)
    # read in place from a solver-shaped array (point-major storage, a sag sample last), some rows, columns in any order
    solved = np.empty((P + 2, 2, G, N + 1)).transpose(2, 3, 0, 1)  # (G, N + 1, P + 2, 2), strided as solve_batch's
    cols, axle_col = [3, 0, 4], 1
    solved[:, :N, cols] = paths
    solved[:, :N, axle_col] = axle
    solved[:, N] = 1e6  # the sag sample: never checked
    solved[:, :, 2] = 0.0  # a point that is not checked (at the chainring's centre)
    rows = np.flatnonzero(rng.random(G) < 0.6)
    r_ring, cogs = plain_radii(bike)
    ring_in, chain_in = _fast.too_close_in(solved, solved, rows, cols, axle_col, N, ring_limit, chain_limit, r_ring,
                                           cogs, True, ring_first=True)
    np.testing.assert_array_equal(ring_in, ring_ref[rows])
    np.testing.assert_array_equal(chain_in, (chain_ref & ~ring_ref)[rows])
    from linkage.kinematics import evaluators

    monkeypatch.setattr(evaluators, "SERIAL_SAMPLES", 1)  # the parallel build, as a large batch runs it
    monkeypatch.setattr(evaluators, "_threads", lambda: 2)
    ring_par, chain_par = _fast.too_close_in(solved, solved, rows, cols, axle_col, N, ring_limit, chain_limit, r_ring,
                                             cogs, True, ring_first=True)
    np.testing.assert_array_equal(ring_par, ring_in)
    np.testing.assert_array_equal(chain_par, chain_in)
    # points fixed to the frame given once per candidate (``fixed``): the verdicts of the same points as constant paths
    monkeypatch.undo()
    frame = rng.uniform([-450.0, -120.0], [60.0, 120.0], (G, 2, 2))
    frame[::41, 1] = np.nan
    every = np.concatenate([paths, np.broadcast_to(frame[:, None], (G, N, 2, 2))], axis=2)
    # (the paths' chainring limits at 0, so that the frame points' decide the ring, and the chain run is judged)
    limits = np.append(np.zeros(P), [ring_radius(bike) + 12.0, ring_radius(bike)]), np.append(chain_limit, [6.0, 2.0])
    with options.using(kernel="numpy"):
        ring_all, chain_all = too_close(bike, every, axle, *limits, ring_first=True)
    assert 0 < ring_all.sum() < G and 0 < chain_all.sum() < G
    coords = np.concatenate([np.zeros((G, 1, 2)), frame[:, ::-1]], axis=1)  # columns in another order, one unused
    ring_fx, chain_fx = _fast.too_close_in(solved, solved, np.arange(G), cols, axle_col, N, *limits, r_ring, cogs,
                                           True, ring_first=True, fixed=coords, fixed_cols=[2, 1])
    np.testing.assert_array_equal(ring_fx, ring_all)
    np.testing.assert_array_equal(chain_fx, chain_all)

