"""Synthesis II: shocks as parts, designs that remember, explanations, packaging, curve targets, tolerances.

Every check is independent of the optimizer: the written files are read back
with ``tomllib`` and measured with ``linkage.solve``/``linkage.analyze``, keep-outs
are rebuilt with shapely, conflicts are confirmed by brute force.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from linkage import examples, load_bike, solve
from linkage.analysis import analyze


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "linkage", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def _eye_length(bike, strokes):
    sol = solve(bike, strokes)
    a, b = (sol[e] for e in bike.shock.eyes)
    return np.hypot(*(a - b).T)


# ------------------------------------------------------------------ (1) shocks as parts
@pytest.mark.parametrize("extra, want", [((), (210.0, 55.0)), (("--shock", "230x60"), (230.0, 60.0))])
def test_a_moved_shock_eye_keeps_the_shock_size_exactly_in_the_written_file(tmp_path, extra, want):
    bike = examples.load("horst")
    out = tmp_path / "best.toml"
    r = cli("optimize", str(bike.source), "--move", "shock_frame", "--target", "progression=5:40",
            "--popsize", "5", "--maxiter", "3", "--out", str(out), "--format", "json", *extra)
    assert r.returncode == 0, r.stderr
    data = tomllib.loads(out.read_text())
    assert (data["shock"]["eye_to_eye"], data["shock"]["stroke"]) == want  # exact, not 196.118...
    written = load_bike(out)
    # independent: the solved shock is the part's length at top-out and at full stroke
    np.testing.assert_allclose(_eye_length(written, [0.0, want[1]]), [want[0], want[0] - want[1]], atol=1e-6)
    design = json.loads(r.stdout)["designs"][0]
    assert design["shock"] == [want[0], want[1]]
    ref = analyze(written)
    lr = ref.curves.leverage_ratio
    assert design["values"]["progression"] == pytest.approx(100 * (lr[0] - lr[-1]) / lr[0], abs=1e-9)


def test_shock_sizes_choose_a_size_of_the_shipped_table(tmp_path):
    from linkage.synthesis.shocks import SIZES_FILE

    table = {tuple(p) for p in tomllib.loads(SIZES_FILE.read_text())["metric"]["sizes"]}
    assert (210.0, 55.0) in table and len(table) == 16
    bike = examples.load("horst")
    out = tmp_path / "best.toml"
    r = cli("optimize", str(bike.source), "--move", "shock_frame", "--target", "travel=128:136",
            "--shock-sizes", "metric", "--popsize", "6", "--maxiter", "6", "--out", str(out))
    assert r.returncode == 0, r.stderr
    data = tomllib.loads(out.read_text())
    size = (data["shock"]["eye_to_eye"], data["shock"]["stroke"])
    assert size in table
    written = load_bike(out)
    np.testing.assert_allclose(_eye_length(written, [0.0, size[1]]), [size[0], size[0] - size[1]], atol=1e-6)
    assert 128 <= analyze(written).curves.wheel_travel[-1] <= 136


@pytest.mark.parametrize("args, msg", [(["--shock", "210"], "EYE_TO_EYExSTROKE"),
                                       (["--shock", "50x60"], "stroke < eye-to-eye"),
                                       (["--shock-sizes", "nowhere.toml"], "neither metric nor trunnion")])
def test_bad_shock_options_are_one_line_errors(args, msg, tmp_path):
    r = cli("optimize", "--move", "shock_frame", "--target", "travel=1:200", *args, cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and msg in r.stderr, r.stderr


# ------------------------------------------------------------------ (4) designs that remember
def test_the_written_design_remembers_and_check_detects_a_broken_band(tmp_path):
    bike = examples.load("horst")
    ref = analyze(bike, attitude="pitch", gear="32x45")
    s = ref.at_sag["anti_squat"]
    band = f"anti_squat@sag={s - 4:.1f}:{s + 4:.1f}"
    out = tmp_path / "best.toml"
    r = cli("optimize", str(bike.source), "--move", "horst_pivot", "--target", band, "--attitude", "pitch",
            "--gear", "32x45", "--seed", "3", "--popsize", "5", "--maxiter", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    design = tomllib.loads(out.read_text())["design"]
    assert design["targets"] == [band] and design["attitude"] == "pitch" and design["gear"] == "32x45"
    assert design["seed"] == 3 and design["shock"] == "210x55" and design["moves"] == ["horst_pivot"]
    assert design["fork"] == "sag" and design["version"]
    ok = cli("check", str(out), "--format", "json")
    assert ok.returncode == 0, ok.stderr + ok.stdout
    doc = json.loads(ok.stdout)
    # independent: analyze the written file in the recorded attitude and gear
    want = analyze(load_bike(out), attitude="pitch", gear="32x45").at_sag["anti_squat"]
    assert doc["bands"][0]["value"] == pytest.approx(want, abs=1e-9) and doc["holds"]
    # move the Horst pivot 25 mm down by editing the file: anti-squat leaves the band, check says so
    text = out.read_text()
    hp = [float(v) for v in load_bike(out).point("horst_pivot")]
    edited = re.sub(r"(?m)^horst_pivot = \[[^\]]*\]", f"horst_pivot = [{hp[0]!r}, {hp[1] - 25.0!r}]", text)
    assert edited != text
    out.write_text(edited)
    moved = analyze(load_bike(out), attitude="pitch", gear="32x45").at_sag["anti_squat"]
    assert not s - 4 <= moved <= s + 4  # the edit really breaks the band
    bad = cli("check", str(out))
    assert bad.returncode == 1, bad.stderr
    assert "BROKEN" in bad.stdout and band in bad.stdout
    none = cli("check", str(bike.source))
    assert none.returncode == 2 and "no [design] table" in none.stderr


def test_islands_find_at_least_the_seed_alone_and_the_written_design_records_them(tmp_path):
    """Three islands: the first is the search of --seed alone, so the best kickback is no worse than that search's;
    the design written records them; a bad count is a one-line error."""
    from linkage.synthesis import optimize

    bike = examples.load("horst")
    kw = dict(moves=["horst_pivot"], targets=["anti_squat@sag=95:130"], minimize="kickback_end", seed=4, popsize=5,
              maxiter=8, polish=False, progress=False)
    alone = optimize(bike, **kw)
    three = optimize(bike, islands=3, **kw)
    assert three.evaluations == 3 * alone.evaluations
    assert three.best.meets and three.best.score <= alone.best.score
    # independent: the written design's kickback, from analyze
    out = tmp_path / "best.toml"
    r = cli("optimize", str(bike.source), "--move", "horst_pivot", "--target", "anti_squat@sag=95:130",
            "--minimize", "kickback_end", "--seed", "4", "--popsize", "5", "--maxiter", "8", "--no-polish",
            "--islands", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert tomllib.loads(out.read_text())["design"]["islands"] == 3
    kick = analyze(load_bike(out)).curves.pedal_kickback[-1]
    assert kick == pytest.approx(three.best.values["kickback_end"], abs=0.05)  # rounded to 0.01 mm as written
    bad = cli("optimize", str(bike.source), "--move", "horst_pivot", "--target", "travel=1:200", "--islands", "0")
    assert bad.returncode == 2 and "--islands" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_a_second_design_replaces_the_first_without_stale_keys():
    """Writing a ``[design]`` over a file that has one: the old table's keys the new one lacks are gone,
    its comments stay."""
    from linkage.tomledit import edited_text

    bike = examples.load("horst")
    text = bike.source.read_text() + ('\n[design]  # what optimize found\n# the first run\n'
                                      'targets = ["anti_squat@sag=90:110"]\n'
                                      'target_curves = ["leverage_ratio=lr.csv:0.05"]\nseed = 1\n')
    new = edited_text(text, bike, tables={"design": {"targets": ["anti_squat@sag=95:105"], "seed": 2}})
    assert tomllib.loads(new)["design"] == {"targets": ["anti_squat@sag=95:105"], "seed": 2}
    assert "# what optimize found" in new and "# the first run" in new


# ------------------------------------------------------------------ (5) discoverable
def test_list_metrics_and_help_list_every_metric_and_qualifier_with_its_unit():
    from linkage.curves import CURVE_NAMES, UNITS
    from linkage.synthesis.metrics import WHOLE_STROKE

    listed = cli("optimize", "--list-metrics")
    helped = cli("optimize", "--help")
    assert listed.returncode == 0 and helped.returncode == 0
    for text in (listed.stdout, helped.stdout):
        rows = {line.split()[0]: line.split()[1] for line in text.splitlines() if line.startswith("  ")
                and len(line.split()) > 1 and line.split()[1].startswith("[")}
        for name in [c for c in CURVE_NAMES if c != "shock_stroke"]:
            assert rows[name] == f"[{UNITS[name] or 'ratio'}]", name
        for name, unit in WHOLE_STROKE.items():
            assert rows[name] == f"[{unit or 'ratio'}]", name
        for q in ("@sag", "@top", "@end", "@gear=RINGxCOG", ":all_gears"):
            assert f"  {q} " in text


@pytest.mark.parametrize("args, want", [
    (["--target", "kickback=:12"], "did you mean 'kickback_end'?"),
    (["--target", "anti_sqat@sag=90:100"], "did you mean 'anti_squat'?"),
    (["--target", "travel=1:2", "--move", "horst_pivto"], "did you mean 'horst_pivot'?")])
def test_did_you_mean_for_metrics_and_points(args, want, tmp_path):
    bike = examples.load("horst")
    r = cli("optimize", str(bike.source), "--move", "main_pivot", *args, cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and want in r.stderr, r.stderr
    if "pivto" in args[-1]:
        assert all(n in r.stderr for n in bike.point_names)  # an unknown point lists the points


def test_values_are_shown_to_the_precision_that_tells_them_from_the_band_edge():
    from linkage.synthesis.search import shown

    for v, edge in [(148.0205, 148.0), (147.9999, 148.0), (110.035, 110.0), (2.5001, 2.5), (12.0, 12.0)]:
        text = shown(v, edge)
        assert abs(float(text) - v) <= 0.5 * 10 ** -len(text.partition(".")[2])  # rounded, not truncated
        assert (float(text) == edge) == (v == edge), (v, text)  # only the edge itself reads as the edge


def test_table_has_units_start_and_result_values_and_moves_in_mm():
    from linkage.synthesis import optimize

    bike = examples.load("horst")
    res = optimize(bike, moves=["horst_pivot"], targets=["anti_squat@sag=105:115"], seed=2, popsize=6,
                   maxiter=4, progress=False)
    table = res.to_table()
    start = analyze(bike).at_sag["anti_squat"]
    row = next(line for line in table.splitlines() if line.strip().startswith("anti_squat@sag=105:115"))
    cells = row.split()
    assert cells[1] == "%" and float(cells[2]) == pytest.approx(start, abs=0.05)
    got = analyze(res.best.bike(res.problem)).at_sag["anti_squat"]
    assert float(cells[3]) == pytest.approx(got, abs=5e-3) and float(cells[4]) == pytest.approx(
        min(got - 105, 115 - got), abs=5e-3)
    x, y = res.best.points["horst_pivot"]
    x0, y0 = bike.point("horst_pivot")
    assert f"moved {np.hypot(x - x0, y - y0):.2f} mm" in table


def test_the_progress_bar_names_the_worst_missed_band(capsys):
    from linkage.synthesis import InfeasibleError, optimize

    with pytest.raises(InfeasibleError):
        optimize(examples.load("horst"), moves=["horst_pivot"], targets=["anti_squat@sag=300:310", "travel=100:200"],
                 seed=1, popsize=4, maxiter=2, progress=True)
    err = capsys.readouterr().err
    assert "anti_squat@sag=300:310 missed by" in err and "best 1e" not in err


# ------------------------------------------------------------------ (3) explained failures
CONFLICT = ["anti_squat@sag=125:160", "kickback_end=:17", "travel=140:152"]


def test_a_conflicting_pair_of_bands_is_named_with_the_best_compromise():
    from linkage.synthesis import InfeasibleError, optimize, sweep

    bike = examples.load("horst")
    hp = bike.point("horst_pivot")
    # brute force over the same +-40 mm square: each band alone and with the third is met, the pair never
    axis = np.linspace(-40, 40, 81)
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2) + hp
    g = sweep(bike, ["horst_pivot"], {"horst_pivot": grid}, ["anti_squat@sag", "kickback_end", "travel"])
    a, k, t = (g.values[m] for m in ("anti_squat@sag", "kickback_end", "travel"))
    A, B, C = g.feasible & (a >= 125) & (a <= 160), g.feasible & (k <= 17), g.feasible & (t >= 140) & (t <= 152)
    assert (A & C).any() and (B & C).any() and not (A & B).any()
    with pytest.raises(InfeasibleError) as info:
        optimize(bike, moves=["horst_pivot"], targets=CONFLICT, seed=0, popsize=6, maxiter=8, progress=False)
    err = info.value
    assert sorted(str(b) for b in err.conflict) == sorted(CONFLICT[:2])
    msg = str(err)
    assert "anti_squat@sag=125:160 and kickback_end=:17 conflict" in msg and len(msg.splitlines()) == 1
    # the compromise's misses, in their units, measured again on its bike
    got = analyze(err.compromise.bike(_problem(bike))).at_sag["anti_squat"]
    miss = msg.split("anti_squat@sag=125:160 missed by ")[1].split(" %")[0]
    assert float(miss) == pytest.approx(125 - got, abs=0.6 * 10 ** -len(miss.partition(".")[2]))


def _problem(bike):
    from linkage.synthesis import make_problem

    return make_problem(bike, ["horst_pivot"], ["travel"])


# ------------------------------------------------------------------ (2) packaging by default
def _violations(bike, design_bike, moved, *, ring_margin=5.0, chain_margin=5.0):
    """Keep-out violations of ``design_bike``, rebuilt with shapely from independent solves (no synthesis code)."""
    import shapely
    from shapely.geometry import LineString, Point

    from linkage.chain import chain_line, sprocket_radius

    d = bike.drivetrain
    ring = float(sprocket_radius(max(d.chainrings), d.pitch))

    def approach(b):
        sol = solve(b, np.linspace(0.0, b.shock.stroke, 101))
        axle = sol[b.wheels.rear_axle]
        runs = [chain_line(axle, ring, float(sprocket_radius(c, d.pitch))) for c in (min(d.cogs), max(d.cogs))]
        out = {}
        for n in moved:
            path = sol[n]
            to_ring = min(Point(p).distance(Point(0.0, 0.0)) for p in path)
            to_chain = min(LineString([r.ring_point[i], r.cog_point[i]]).distance(Point(path[i]))
                           for r in runs for i in range(len(path)))
            out[n] = (to_ring, to_chain)
        return out, sol

    drawn, _ = approach(bike)
    got, sol = approach(design_bike)
    bad = []
    for n in moved:
        if got[n][0] < min(ring + ring_margin, drawn[n][0]) - 1e-6:
            bad.append(f"{n} inside the chainring keep-out")
        if got[n][1] < min(chain_margin, drawn[n][1]) - 1e-6:
            bad.append(f"{n} on the chain run")
    tyre = shapely.buffer(LineString(sol[design_bike.wheels.rear_axle]), design_bike.wheels.rear_radius, quad_segs=64)
    for n in moved:
        if n in design_bike.frame.points and tyre.contains(Point(design_bike.point(n))):
            bad.append(f"{n} inside the tyre envelope")
    return bad


def test_no_design_violates_a_default_keep_out():
    from linkage.synthesis import optimize

    bike = examples.load("horst")
    kw = dict(moves=["main_pivot", "horst_pivot"], targets=["anti_squat@sag=90:100"], minimize="kickback_end",
              seed=0, popsize=8, maxiter=10, progress=False, top=3)
    res = optimize(bike, **kw)
    assert len(res.designs) == 3
    for d in res.designs:
        assert _violations(bike, d.bike(res.problem), ["main_pivot", "horst_pivot"]) == []
    # the check bites: without the keep-outs the same search puts the main pivot inside the chainring
    free = optimize(bike, default_keep_out=False, **kw)
    assert any(_violations(bike, d.bike(free.problem), ["main_pivot", "horst_pivot"]) for d in free.designs)


@pytest.mark.parametrize("name", ["horst", "high_pivot_idler"])
def test_both_kernels_judge_every_candidate_alike(name):
    """The numba kernel's checks (compiled keep-outs reading held frame points from the design, compiled tyre and
    mask, compiled curves) give every candidate the numpy kernel's verdict and metrics: a plain chain and an idler,
    frame pivots and a link pivot moved, designs inside and outside every keep-out."""
    pytest.importorskip("numba")
    from linkage import options
    from linkage.synthesis import make_problem
    from linkage.synthesis.designs import evaluate_designs

    bike = examples.load(name)
    links = {p for b in bike.links for p in b.points}
    moves = [p for p in bike.point_names if p in links and p not in (bike.wheels.rear_axle, bike.wheels.front_axle)]
    assert any(m in bike.frame.points for m in moves) and any(m not in bike.frame.points for m in moves)
    problem = make_problem(bike, moves, ["travel", "anti_squat@sag", "kickback_end", "progression"], span=80.0)
    rng = np.random.default_rng(5)
    xy = np.stack([bike.point(m) for m in moves]) + rng.uniform(-80.0, 80.0, (600, len(moves), 2))
    got = {}
    for kernel in ("numpy", "numba"):
        with options.using(kernel=kernel):
            got[kernel] = evaluate_designs(problem, xy)
    a, b = got["numpy"], got["numba"]
    np.testing.assert_array_equal(a.reason, b.reason)
    assert {0, 4, 5, 6, 7, 8}.issubset(set(a.reason.tolist())), np.unique(a.reason)  # every check bites
    for key in a.values:
        np.testing.assert_allclose(b.values[key], a.values[key], rtol=1e-9, atol=1e-9, err_msg=key)


def test_regions_in_the_file_are_used_unless_ignored(tmp_path):
    import shapely
    from shapely.geometry import Point

    from linkage.synthesis import make_problem

    text = examples.load("horst").source.read_text()
    text += "\n[regions.horst_pivot]\npolygon = [[-420.0, -20.0], [-395.0, -20.0], [-395.0, 0.0], [-420.0, 0.0]]\n"
    f = tmp_path / "regions.toml"
    f.write_text(text)
    bike = load_bike(f)
    region = shapely.Polygon([(-420, -20), (-395, -20), (-395, 0), (-420, 0)])
    assert make_problem(bike, ["horst_pivot"], ["travel"]).regions[0].equals(region)
    assert not make_problem(bike, ["horst_pivot"], ["travel"], ignore_regions=True).regions[0].equals(region)
    out = tmp_path / "best.toml"
    r = cli("optimize", str(f), "--move", "horst_pivot", "--target", "anti_squat@sag=100:140", "--popsize", "5",
            "--maxiter", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert region.covers(Point(load_bike(out).point("horst_pivot")))


# ------------------------------------------------------------------ (6) curve targets
def test_a_target_curve_from_another_bundled_bike_is_met(tmp_path):
    src = analyze(examples.load("high_pivot_four_bar")).curves
    pick = np.linspace(0, len(src.wheel_travel) - 1, 16).astype(int)
    travel, target = src.wheel_travel[pick], src.leverage_ratio[pick]
    csv = tmp_path / "lr.csv"
    rows = "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(travel, target))
    csv.write_text("wheel_travel,leverage_ratio\n" + rows)
    bike = examples.load("linkage_single_pivot")
    before = analyze(bike).curves
    assert np.max(np.abs(np.interp(travel, before.wheel_travel, before.leverage_ratio) - target)) > 0.1  # not met
    out = tmp_path / "best.toml"
    r = cli("optimize", str(bike.source), "--move", "shock_frame", "--target-curve", f"leverage_ratio={csv}:0.05",
            "--popsize", "6", "--maxiter", "8", "--out", str(out))
    assert r.returncode == 0, r.stderr
    after = analyze(load_bike(out)).curves  # independent: the written file's own analysis
    assert after.wheel_travel[-1] >= travel[-1]
    assert np.max(np.abs(np.interp(travel, after.wheel_travel, after.leverage_ratio) - target)) <= 0.05
    assert tomllib.loads(out.read_text())["design"]["target_curves"] == [f"leverage_ratio={csv.resolve()}:0.05"]
    assert cli("check", str(out)).returncode == 0


# ------------------------------------------------------------------ (8) ride comfort as a target
def test_minimised_comfort_agrees_with_a_brute_force_grid_of_independent_rides():
    import warnings

    from linkage.ride import from_bike, parse_road, ride
    from linkage.synthesis import optimize

    bike = examples.load("single_pivot")
    mp = bike.point("main_pivot")
    road, speed, duration = "iso8608:C", 5.0, 1.0
    axis = np.linspace(-8.0, 8.0, 5)
    grid = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for dx in axis:  # brute force: each design ridden on its own, as linkage ride does
            for dy in axis:
                b = bike.with_points({"main_pivot": mp + (dx, dy)})
                grid[(dx, dy)] = ride(from_bike(b), parse_road(road), speed=speed, duration=duration,
                                      fs=500.0).comfort.saddle.total
    best = min(grid, key=grid.get)
    res = optimize(bike, moves=["main_pivot"], targets=["travel=0:1000"], minimize="comfort_av", span=8.0,
                   road="C", speed=speed, ride_duration=duration, seed=0, popsize=4, maxiter=4,
                   progress=False, top=1, default_keep_out=False)
    got = res.best.values["comfort_av"]
    x, y = res.best.points["main_pivot"]
    # agreement to the grid's resolution: within one cell (4 mm) of the grid's best, and no worse than the
    # grid's values one cell around it (far better than the grid's spread)
    near = [v for (dx, dy), v in grid.items() if max(abs(dx - best[0]), abs(dy - best[1])) <= 4.0]
    assert max(abs(x - mp[0] - best[0]), abs(y - mp[1] - best[1])) <= 4.0
    assert got <= max(near) and max(grid.values()) - got > 5 * (got - grid[best])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = ride(from_bike(res.best.bike(res.problem)), parse_road(road), speed=speed, duration=duration,
                     fs=500.0).comfort.saddle.total
    assert got == pytest.approx(again, rel=1e-9)  # the reported value is the written design's own ride


def test_a_comfort_band_is_recorded_and_checked(tmp_path):
    import warnings

    from linkage.ride import from_bike, parse_road, ride

    bike = examples.load("single_pivot")
    out = tmp_path / "best.toml"
    r = cli("optimize", str(bike.source), "--move", "main_pivot", "--target", "comfort_av=0:100", "--road", "C",
            "--speed", "6", "--ride-duration", "0.5", "--span", "5", "--popsize", "4", "--maxiter", "1",
            "--no-polish", "--out", str(out))
    assert r.returncode == 0, r.stderr
    design = tomllib.loads(out.read_text())["design"]
    assert (design["road"], design["speed"], design["ride_duration"]) == ("iso8608:C", 6.0, 0.5)
    ok = cli("check", str(out), "--format", "json")
    assert ok.returncode == 0, ok.stderr + ok.stdout
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = ride(from_bike(load_bike(out)), parse_road("iso8608:C"), speed=6.0, duration=0.5,
                    fs=500.0).comfort.saddle.total
    assert json.loads(ok.stdout)["bands"][0]["value"] == pytest.approx(want, rel=1e-9)
