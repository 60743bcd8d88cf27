"""``linkage tolerance`` / :func:`linkage.tolerance`: the spread of the summary metrics from random pivot errors.

Every number is checked against an independent computation: a brute-force
Monte Carlo of separate :func:`linkage.analyze` calls (or single
:func:`linkage.solve` calls and :func:`linkage.analysis.curves_from_solution`)
on perturbed bikes built with :meth:`Bike.with_points`, with the same draws
regenerated from the documented formula; the contributions against
finite-difference gradients of independent analyses and against cases
argued by hand.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import linkage
from linkage import examples
from linkage.analysis import curves_from_solution
from linkage.bike import Bike
from running import in_process
from linkage.geometry import GEOMETRY_NAMES
from linkage.plot import joint_names


def redrawn_at_sag(bike) -> Bike:
    """The same bike drawn at sag, with its eye-to-eye length given (an independent drawing of one mechanism)."""
    sol = linkage.solve(bike, [bike.shock.sag_stroke])
    data = bike.to_dict()
    data["points"] = {n: [float(x), float(y)] for n, (x, y) in zip(bike.point_names, sol.points[0])}
    data["shock"]["eye_to_eye"] = float(bike.shock.eye_to_eye)
    return Bike.from_dict(data)


def oracle_from_analysis(a) -> dict:
    """The tolerance metrics, read off one :class:`linkage.Analysis`."""
    s, at, c = a.summary, a.at_sag, a.curves
    out = {"wheel_travel": s["wheel_travel"], "leverage_ratio_start": s["leverage_ratio_start"],
           "leverage_ratio_sag": s["leverage_ratio_sag"], "leverage_ratio_end": s["leverage_ratio_end"],
           "progression": s["progression"], "anti_squat_sag": at["anti_squat"], "anti_rise_sag": at["anti_rise"],
           "chain_growth_sag": at["chain_growth"], "chain_growth_end": float(c.chain_growth[-1]),
           "pedal_kickback_sag": at["pedal_kickback"], "pedal_kickback_end": float(c.pedal_kickback[-1])}
    if a.bike.geometry is not None:
        out.update({f"{g}_sag": at[g] for g in GEOMETRY_NAMES if g != "fork_compression"})
    return out


def moved(bike, pivots, err) -> dict:
    return {p: bike.point(p) + err[j] for j, p in enumerate(pivots)}


def documented_draws(seed, samples, k, t):
    """The draws as docs/definitions.md states them (normal, +-t = +-3 sigma)."""
    return np.random.default_rng(seed).standard_normal((samples, k, 2)) * (t / 3.0)


def assert_matches(res, oracle: list[dict]):
    for name in res.units:
        brute = np.array([o[name] for o in oracle])
        np.testing.assert_allclose(res.values[name], brute, rtol=1e-10, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(res.percentiles[name], np.percentile(brute, [5, 50, 95]), rtol=1e-10,
                                   atol=1e-9, err_msg=name)
        assert np.array_equal(res.percentiles[name], np.percentile(res.values[name], [5, 50, 95]))


@pytest.mark.parametrize("name", ["horst", "single_pivot"])
def test_spread_matches_brute_force_analyses(name):
    """Drawn at sag (every perturbed drawing a valid bike file): separate analyze calls on with_points bikes."""
    bike = redrawn_at_sag(examples.load(name))
    nominal = oracle_from_analysis(linkage.analyze(bike))
    for key, value in oracle_from_analysis(linkage.analyze(examples.load(name))).items():
        assert nominal[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key  # the same mechanism
    n, t = 24, 0.2
    res = linkage.tolerance(bike, pivot_tolerance=t, samples=n, seed=3)
    pivots = joint_names(bike)
    assert res.pivots == tuple(pivots) and res.failed == 0
    assert np.array_equal(res.errors, documented_draws(3, n, len(pivots), t))
    e2e = bike.shock.eye_to_eye
    oracle = [oracle_from_analysis(linkage.analyze(bike.with_points(moved(bike, pivots, err), eye_to_eye=e2e)))
              for err in res.errors]
    assert_matches(res, oracle)
    for key in res.units:
        assert res.nominal[key] == pytest.approx(nominal[key], rel=1e-10, abs=1e-9)


def test_pitch_attitude_and_following_fork_match_brute_force():
    """The pitch attitude with the fork following the rear (the fork's compression reads each sample's own
    travel), in another gear."""
    bike = redrawn_at_sag(examples.load("horst"))
    res = linkage.tolerance(bike, pivot_tolerance=0.5, samples=20, seed=9, attitude="pitch", fork="follow",
                            gear="34x51")
    pivots, e2e = joint_names(bike), bike.shock.eye_to_eye
    oracle = [oracle_from_analysis(linkage.analyze(bike.with_points(moved(bike, pivots, err), eye_to_eye=e2e),
                                                   attitude="pitch", fork="follow", gear="34x51"))
              for err in res.errors]
    assert_matches(res, oracle)


@settings(max_examples=15, deadline=None)
@given(t=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1), uniform=st.booleans())
def test_invariants(t, seed, uniform):
    """Percentiles in order and inside the sampled range, shares non-negative and summing to one, and the
    uniform reading's errors inside +-t."""
    bike = examples.load("single_pivot")
    res = linkage.tolerance(bike, pivot_tolerance=t, samples=20, seed=seed,
                            distribution="uniform" if uniform else "normal")
    if uniform:
        assert np.all(np.abs(res.errors) <= t)
    for name in res.units:
        p5, p50, p95 = res.percentiles[name]
        assert p5 <= p50 <= p95
        v = res.values[name]
        assert v.min() <= p5 and p95 <= v.max()
        if np.all(np.isfinite(res.shares[name])):
            assert res.shares[name].sum() == pytest.approx(1.0) and np.all(res.shares[name] >= 0)


def test_bundled_horst_drawn_at_topout_holds_the_shock():
    """The bundled Horst, drawn at top-out: a perturbed drawing may put the eyes beyond top-out.

    The oracle re-poses each perturbed bike with the public API: drawn longer
    than the held shock by ``d``, it is the bike with that drawn length and a
    stroke ``d`` longer, solved at ``s + d``; drawn shorter, the bike with
    the shock's eye-to-eye given.  One :func:`linkage.solve` per sample.
    """
    bike = examples.load("horst")
    n, t = 24, 0.3
    res = linkage.tolerance(bike, pivot_tolerance=t, samples=n, seed=11)
    pivots = joint_names(bike)
    e2e, full, sag = bike.shock.eye_to_eye, bike.shock.stroke, bike.shock.sag_stroke
    i0, i1 = (pivots.index(e) for e in bike.shock.eyes)
    oracle, longer = [], 0
    for err in res.errors:
        pb = bike.with_points(moved(bike, pivots, err))  # eye_to_eye follows the drawing
        d = pb.shock.eye_to_eye - e2e
        if d > 0:
            b2, off = pb.with_shock(stroke=full + d), d
            longer += 1
        else:
            b2, off = bike.with_points(moved(bike, pivots, err), eye_to_eye=e2e), 0.0
        sol = linkage.solve(b2, [off, off + full, off + sag])
        c = curves_from_solution(b2, sol, gear=bike.gear(None), topout=linkage.solve(b2, [off]))
        lr = c.leverage_ratio
        o = {"wheel_travel": c.wheel_travel[1], "leverage_ratio_start": lr[0], "leverage_ratio_sag": lr[2],
             "leverage_ratio_end": lr[1], "progression": 100 * (lr[0] - lr[1]) / lr[0]}
        for key in ("anti_squat", "anti_rise"):
            o[f"{key}_sag"] = c[key][2]
        for key in ("chain_growth", "pedal_kickback"):
            o[f"{key}_sag"], o[f"{key}_end"] = c[key][2], c[key][1]
        o.update({f"{g}_sag": c[g][2] for g in GEOMETRY_NAMES if g != "fork_compression"})
        oracle.append(o)
    assert longer >= 3 and longer <= n - 3  # both branches of the oracle are exercised
    assert np.all(np.abs(res.errors[:, [i0, i1]]) > 0)
    assert_matches(res, oracle)


@pytest.mark.parametrize("name", ["horst", "single_pivot"])
def test_zero_tolerance_is_the_nominal_exactly(name):
    bike = examples.load(name)
    res = linkage.tolerance(bike, pivot_tolerance=0.0, samples=20)
    a = oracle_from_analysis(linkage.analyze(bike))
    for key in res.units:
        assert np.all(res.values[key] == res.nominal[key]), key
        assert np.all(res.percentiles[key] == res.nominal[key]), key
        assert res.nominal[key] == pytest.approx(a[key], rel=1e-10, abs=1e-9), key
        assert np.all(np.isnan(res.shares[key])) and res.top(key) == []


def test_seed_repeats_and_changes_the_draws():
    bike = examples.load("single_pivot")
    r1, r2 = (linkage.tolerance(bike, samples=30, seed=5) for _ in range(2))
    r3 = linkage.tolerance(bike, samples=30, seed=6)
    assert np.array_equal(r1.errors, r2.errors) and r1.to_json() == r2.to_json()
    assert not np.array_equal(r1.errors, r3.errors)
    u = linkage.tolerance(bike, samples=30, seed=5, distribution="uniform", pivot_tolerance=0.5)
    assert np.array_equal(u.errors, np.random.default_rng(5).uniform(-0.5, 0.5, (30, 3, 2)))
    assert u.sigma == pytest.approx(0.5 / np.sqrt(3))


def test_front_axle_cannot_move_the_kinematics():
    """The front axle is a frame point that no link, shock or chain touches: travel, leverage, chain growth
    and kickback depend on the main pivot alone; both enter the level attitude's anti-squat through
    the wheelbase and the instant centre."""
    bike = examples.load("single_pivot")
    res = linkage.tolerance(bike, pivot_tolerance=0.3, samples=200, seed=2, pivots="main_pivot,front_axle")
    for key in ("wheel_travel", "leverage_ratio_start", "leverage_ratio_sag", "leverage_ratio_end", "progression",
                "chain_growth_sag", "chain_growth_end", "pedal_kickback_sag", "pedal_kickback_end"):
        assert res.shares[key][0] > 1 - 1e-6, key
        assert np.all(np.abs(res.gradients[key][1]) < 1e-3 * np.abs(res.gradients[key][0]).max()), key  # fit noise
        assert res.top(key, 1)[0][0] == "main_pivot"
    assert res.shares["anti_squat_sag"][1] > 1e-3  # the wheelbase (level attitude) does depend on it


def test_head_tube_and_saddle_by_hand():
    """Fork held at top-out: the ground is the tangent of the two tyres as drawn, so the seat angle depends on
    the saddle alone, and head angle, reach and stack on the head tube's top alone."""
    bike = examples.load("horst")
    res = linkage.tolerance(bike, pivot_tolerance=0.5, samples=100, seed=4, pivots=["saddle", "head_top"],
                            fork="top")
    assert res.top("seat_angle_sag", 1)[0][0] == "saddle" and res.shares["seat_angle_sag"][0] > 1 - 1e-6
    for key in ("head_angle_sag", "reach_sag", "stack_sag"):
        assert res.top(key, 1)[0][0] == "head_top" and res.shares[key][1] > 1 - 1e-6, key
    assert np.isnan(res.shares["wheel_travel"]).all()  # no spread: neither point is part of the mechanism


def test_shares_match_finite_difference_gradients():
    """Regression slopes against central differences of independent analyses (the shock held)."""
    bike = examples.load("single_pivot")
    res = linkage.tolerance(bike, pivot_tolerance=0.2, samples=400, seed=8)
    e2e, h = bike.shock.eye_to_eye, 0.01
    grads = {key: np.zeros((3, 2)) for key in res.units}
    for j, p in enumerate(res.pivots):
        for c in range(2):
            step = np.zeros(2)
            step[c] = h
            hi, lo = (oracle_from_analysis(linkage.analyze(bike.with_points({p: bike.point(p) + sgn * step},
                                                                           eye_to_eye=e2e))) for sgn in (1, -1))
            for key in res.units:
                grads[key][j, c] = (hi[key] - lo[key]) / (2 * h)
    for key in ("wheel_travel", "leverage_ratio_sag", "progression", "anti_squat_sag", "anti_rise_sag",
                "chain_growth_end", "pedal_kickback_end", "bb_height_sag", "head_angle_sag"):
        g = grads[key]
        scale = np.abs(g).max()
        np.testing.assert_allclose(res.gradients[key], g, atol=0.02 * scale, err_msg=key)
        fd_share = np.sum(g ** 2, axis=1) / np.sum(g ** 2)
        np.testing.assert_allclose(res.shares[key], fd_share, atol=0.02, err_msg=key)
        assert res.r2[key] > 0.99, key


def test_bad_input_is_one_line():
    bike = examples.load("horst")
    for kwargs, words in (({"pivot_tolerance": -0.1}, "pivot tolerance"), ({"pivot_tolerance": 50}, "10 mm"),
                          ({"pivot_tolerance": float("nan")}, "pivot tolerance"), ({"samples": 5}, "samples"),
                          ({"samples": 10_000_001}, "samples"), ({"pivots": ["main_pivit"]}, "main_pivot"),
                          ({"seed": -1}, "seed"), ({"distribution": "cauchy"}, "normal, uniform"),
                          ({"pivots": []}, "at least one")):
        with pytest.raises(linkage.UsageError, match=words) as info:
            linkage.tolerance(bike, **kwargs)
        assert "\n" not in str(info.value)
    with pytest.raises(linkage.UsageError, match="at least 22"):  # 10 pivots: 20 slopes and a mean to fit
        linkage.tolerance(bike, samples=20, pivots=[*joint_names(bike), "rear_axle", "saddle", "head_top",
                                                    "front_axle"])


def test_cli_table_json_csv_and_out(capsys, tmp_path):
    status, out, err = in_process(capsys, "tolerance", "--samples", "40", "--seed", "1")
    assert status == 0, err
    assert "p5" in out and "p95" in out and "nominal" in out and "wheel_travel" in out and "±0.2 mm" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("anti_squat_sag"))
    assert " % " in line and "%," in line  # unit and shares
    status, out, err = in_process(capsys, "tolerance", "--samples", "40", "--seed", "1", "--format", "json",
                                  "--pivot-tolerance", "0.1")
    assert status == 0, err
    doc = json.loads(out)
    res = linkage.tolerance(examples.load(), pivot_tolerance=0.1, samples=40, seed=1)
    assert doc["samples"] == 40 and doc["pivot_tolerance"] == 0.1 and doc["pivots"] == list(res.pivots)
    m = doc["metrics"]["wheel_travel"]
    assert m["unit"] == "mm" and [m["p5"], m["p50"], m["p95"]] == res.percentiles["wheel_travel"].tolist()
    assert sum(c["share"] for c in m["contributions"]) == pytest.approx(1.0)
    path = tmp_path / "tol.csv"
    status, out, err = in_process(capsys, "tolerance", "--samples", "40", "--out", str(path))
    assert status == 0 and out == ""
    rows = path.read_text().splitlines()
    assert rows[0].startswith("metric,unit,nominal,p5,p50,p95,std,r2,share_main_pivot")
    assert len(rows) == 1 + len(res.units)


@pytest.mark.parametrize("argv, words", [
    (["--pivot-tolerance", "-0.2"], "--pivot-tolerance must be from 0 to 10 mm, not -0.2"),
    (["--pivot-tolerance", "25"], "--pivot-tolerance must be from 0 to 10 mm, not 25.0"),
    (["--pivot-tolerance", "nan"], "--pivot-tolerance: must be a finite number"),
    (["--samples", "3"], "--samples must be an integer from 20 to 1000000, not 3"),
    (["--samples", "many"], "--samples: invalid int value"),
    (["--seed", "-4"], "seed must be an integer from 0"),
    (["--pivots", "main_pivot,nope"], "unknown pivot 'nope'"),
    (["--gear", "99x99"], "gear 99x99"),
])
def test_cli_errors(capsys, argv, words):
    status, out, err = in_process(capsys, "tolerance", *argv)
    assert status == 2 and out == ""
    assert words in err and err.count("\n") == 1 and "Traceback" not in err


def test_samples_that_do_not_assemble_are_the_ones_analyze_refuses():
    """A tolerance far beyond manufacturing (10 mm) on the short-link, drawn at sag: the samples left out are
    exactly those whose perturbed bike file :func:`linkage.analyze` refuses, and the statistics are those of
    the others."""
    bike = examples.load("short_link")
    with pytest.warns(linkage.errors.LinkageWarning, match="samples do not assemble"):
        res = linkage.tolerance(bike, pivot_tolerance=10.0, samples=40, seed=1)
    assert 0 < res.failed < 40
    pivots, e2e = joint_names(bike), bike.shock.eye_to_eye
    oracle, checked = [], 0
    for i, err in enumerate(res.errors):
        try:
            pb = bike.with_points(moved(bike, pivots, err), eye_to_eye=e2e)
        except linkage.BikeFileError:  # the drawing itself is outside the stroke: no file to compare with
            oracle.append(None)
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", linkage.errors.LinkageWarning)  # tyre clearance at 10 mm errors
                oracle.append(oracle_from_analysis(linkage.analyze(pb)))
        except linkage.errors.ImplausibleError:  # assembles, but analyze refuses its motion (not judged here)
            oracle.append(None)
            continue
        except linkage.AssemblyError:
            oracle.append(None)
        checked += 1
        assert res.valid[i] == (oracle[-1] is not None), i
    assert checked >= 30 and sum(o is None for o in oracle) >= res.failed
    for name in res.units:
        ok = [i for i, o in enumerate(oracle) if o is not None]
        np.testing.assert_allclose(res.values[name][ok], [oracle[i][name] for i in ok], rtol=1e-9, atol=1e-8)
        assert np.all(np.isnan(res.values[name][~res.valid]))
        fin = res.values[name][np.isfinite(res.values[name])]
        assert np.array_equal(res.percentiles[name], np.percentile(fin, [5, 50, 95]))


def test_the_commands_page_quotes_the_output(capsys):
    """The rows docs/commands.md quotes are those the first command of its section prints."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "commands.md").read_text(encoding="utf-8")
    section = text[text.index("## Manufacturing tolerances: `linkage tolerance`"):]
    quoted = section[section.index("```text\n") + 8:].split("```", 1)[0].splitlines()
    status, out, err = in_process(capsys, "tolerance", "--pivot-tolerance", "0.2", "--samples", "10000")
    assert status == 0, err
    assert len(quoted) >= 4 and all(line in out.splitlines() for line in quoted), quoted
