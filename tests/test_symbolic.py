"""Symbolic single-pivot and four-bar kernels (``linkage.symbolic``).

Checked against independent computations: the generic dyad solver with its
velocity analysis (``linkage.analysis.analyze`` / ``solve_batch``), the
distance constraints themselves, an mpmath high-precision loop closure stored
in ``tests/data/symbolic_reference.json`` (regenerate with
``python tests/test_symbolic.py --write-reference``), and sympy's own
``diff`` of the fully substituted axle height.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import bikes
from linkage import examples
from linkage import symbolic as sym
from linkage.symbolic import batch, generate, runtime
from linkage.analysis import analyze
from linkage.bike import Bike
from linkage.errors import AssemblyError, GeneratedCodeError, UsageError
from linkage.kinematics.solver import solve, solve_batch

REFERENCE = Path(__file__).parent / "data" / "symbolic_reference.json"
TOL = 1e-9


def assert_agree(bike, *, steps=101):
    """Symbolic kernels vs the generic solver: positions (mm), IC, LR and anti-squat (relative)."""
    a = analyze(bike, steps=steps)
    c = a.curves
    r = sym.evaluate(bike, c.shock_stroke, gear=a.gear)
    np.testing.assert_allclose(r.axle[:, 0], c.axle_x, rtol=0, atol=TOL)
    np.testing.assert_allclose(r.axle[:, 1], c.axle_y, rtol=0, atol=TOL)
    np.testing.assert_allclose(r.wheel_travel, c.wheel_travel, rtol=0, atol=TOL)
    for name, xy in r.points.items():
        np.testing.assert_allclose(xy, a.solution[name], rtol=0, atol=TOL, err_msg=name)
    np.testing.assert_allclose(r.leverage_ratio, c.leverage_ratio, rtol=TOL, atol=0)
    ic = np.stack([c.ic_x, c.ic_y], axis=-1)
    np.testing.assert_array_equal(np.isnan(r.ic), np.isnan(ic))
    # the IC is a line intersection: compare relative to its distance from the axle (at least 1 mm)
    scale = np.maximum(1.0, np.hypot(*(ic - r.axle).T))
    ok = np.isfinite(ic[:, 0])
    assert np.all(np.hypot(*(r.ic - ic)[ok].T) <= TOL * scale[ok])
    np.testing.assert_array_equal(np.isnan(r.anti_squat), np.isnan(c.anti_squat))
    np.testing.assert_allclose(r.anti_squat, c.anti_squat, rtol=TOL, atol=TOL)
    return r


# ------------------------------------------------------------ generic vs symbolic
@pytest.mark.parametrize("name", ["single_pivot", "horst"])
def test_bundled_examples_agree_with_generic_solver(name):
    r = assert_agree(examples.load(name), steps=201)
    assert r.kind == {"single_pivot": "single_pivot", "horst": "four_bar"}[name]


@pytest.mark.parametrize("name", ["single_pivot", "horst", "parallel_four_bar", "split_pivot"])
def test_hand_built_bikes_agree_with_generic_solver(name):
    bike = bikes.bike(name)
    r = assert_agree(bike)
    if name == "parallel_four_bar":  # IC at infinity at top-out, finite after
        assert np.all(np.isnan(r.ic[0])) and np.all(np.isfinite(r.ic[1:]))
        assert np.isfinite(r.anti_squat[0])
    if name == "split_pivot":  # the axle body is the chainstay: IC at its frame pivot
        assert sym.topology(bike).ic_body_pivot is not None
        pivot = next(p for p in bike.axle_body.points if p in bike.frame.points)
        np.testing.assert_array_equal(r.ic, np.broadcast_to(bike.point(pivot), r.ic.shape))


def test_bike_drawn_part_way_into_its_stroke():
    base = bikes.bike("horst")
    sol = solve(base, [20.0])
    drawn = base.with_points({n: sol.points[0, i] for i, n in enumerate(base.point_names)})
    drawn = drawn.with_shock(eye_to_eye=base.shock.eye_to_eye)
    assert_agree(drawn)


def test_gear_and_other_stroke_samples():
    bike = bikes.bike("horst")
    a = analyze(bike, gear="34x51", steps=11)
    r = sym.evaluate(bike, a.curves.shock_stroke, gear="34x51")
    np.testing.assert_allclose(r.anti_squat, a.curves.anti_squat, rtol=TOL)
    assert r.gear == (34, 51)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bikes.random_four_bar())
def test_random_four_bars_agree(bike):
    assert_agree(bike, steps=21)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bikes.random_single_pivot())
def test_random_single_pivots_agree(bike):
    assert_agree(bike, steps=21)


def test_four_bar_batch_agrees_with_solve_batch():
    bike = bikes.bike("horst")
    rng = np.random.default_rng(7)
    coords = bike.coords[None] + rng.normal(0.0, 3.0, (40, *bike.coords.shape))
    coords[3, bike.index("rocker_stay")] += (400.0, 0.0)  # cannot assemble
    s = np.linspace(0.0, bike.shock.stroke, 57)
    e1, e2 = (bike.index(e) for e in bike.shock.eyes)
    e2e = np.hypot(*(coords[:, e1] - coords[:, e2]).T) + 2.0  # each drawn 2 mm into its stroke
    e2e[5] -= 3.0  # drawn beyond top-out: invalid for both
    res = sym.four_bar_batch(bike, coords, s, eye_to_eye=e2e)
    ref = solve_batch(bike, coords, s, eye_to_eye=e2e)
    np.testing.assert_array_equal(res.valid, ref.valid)
    assert not res.valid[3] and not res.valid[5] and res.valid.sum() > 30
    v = res.valid
    np.testing.assert_allclose(res.axle[v], ref[bike.wheels.rear_axle][v], rtol=0, atol=TOL)
    for name, xy in res.points.items():
        np.testing.assert_allclose(xy[v], ref[name][v], rtol=0, atol=TOL, err_msg=name)
    np.testing.assert_allclose(res.leverage_ratio[v], ref.velocity(bike.wheels.rear_axle)[v][..., 1], rtol=TOL)
    from linkage.kinematics.instant_centre import instant_centre

    ic = instant_centre(ref[bike.wheels.rear_axle], ref.velocity(bike.wheels.rear_axle),
                        ref.body_omega(bike.axle_body.name))
    dist = np.maximum(1.0, np.hypot(*np.moveaxis(ic - res.axle, -1, 0)))
    assert np.all(np.hypot(*np.moveaxis(res.ic - ic, -1, 0))[v] <= TOL * dist[v])
    assert np.all(np.isnan(res.leverage_ratio[~v]))


def test_batch_blocks_and_threads_do_not_change_results(monkeypatch):
    bike = bikes.bike("horst")
    rng = np.random.default_rng(3)
    coords = bike.coords[None] + rng.normal(0.0, 2.0, (9, *bike.coords.shape))
    s = np.linspace(0.0, bike.shock.stroke, 13)
    whole = sym.four_bar_batch(bike, coords, s)
    monkeypatch.setattr(batch, "_BLOCK", 5)
    monkeypatch.setattr(batch, "_THREADS", 2)
    blocked = sym.four_bar_batch(bike, coords, s)
    np.testing.assert_array_equal(whole.leverage_ratio, blocked.leverage_ratio)
    np.testing.assert_array_equal(whole.ic, blocked.ic)


# ------------------------------------------------------------ constraints
@pytest.mark.parametrize("name", ["single_pivot", "horst"])
def test_loop_closure_residuals_vanish(name):
    bike = bikes.bike(name)
    topo = sym.topology(bike)
    s = np.linspace(0.0, bike.shock.stroke, 41)
    r = sym.evaluate(bike, s)
    pos = {k: np.broadcast_to(bike.coords[i], (s.size, 2)) for k, i in topo.roles.items()}
    pos.update({k: r.points[bike.point_names[i]] for k, i in topo.roles.items() if bike.point_names[i] in r.points})
    ref = bike.coords
    # every body keeps every pairwise distance; the shock has length eye_to_eye - s
    for body in bike.links:
        idx = [bike.index(p) for p in body.points]
        for i in idx:
            for j in idx:
                role_i = [k for k, v in topo.roles.items() if v == i]
                role_j = [k for k, v in topo.roles.items() if v == j]
                if i < j and role_i and role_j:
                    d = np.hypot(*(pos[role_i[0]] - pos[role_j[0]]).T)
                    np.testing.assert_allclose(d, np.hypot(*(ref[i] - ref[j])), rtol=0, atol=TOL)
    shock = np.hypot(*(pos["E"] - pos["F"]).T)
    np.testing.assert_allclose(shock, bike.shock.eye_to_eye - s, rtol=0, atol=TOL)
    # and the model's own loop-closure equations hold
    import sympy as sp

    model = sym.single_pivot() if name == "single_pivot" else sym.four_bar()
    params = sym.parameters(topo, bike.coords, bike.shock.eye_to_eye)
    values = {model.symbols[k]: float(v) for k, v in params.items()}
    for k in range(0, s.size, 10):
        sub = dict(values)
        sub[model.s] = s[k]
        for u in model.unknowns:
            role = u.name[2:]
            sub[u] = float(pos[role][k][0 if u.name[0] == "x" else 1])
        for eq in model.equations:
            lhs, rhs = float(eq.lhs.xreplace(sub)), float(eq.rhs.xreplace(sub))
            assert abs(lhs - rhs) <= 1e-7 * max(1.0, abs(rhs)), (eq, lhs, rhs)
    assert isinstance(model.equations[0], sp.Eq)


# ------------------------------------------------------------ symbolic derivative
@pytest.mark.parametrize("model_name", ["single_pivot", "four_bar"])
def test_staged_leverage_ratio_equals_direct_diff(model_name):
    """The kernel's LR (chain rule / implicit differentiation) equals diff() of the substituted y_P."""
    import sympy as sp

    model = getattr(sym, model_name)()
    args = model.arguments("kinematics")
    direct = sp.lambdify(args, model.leverage_ratio_direct, modules="numpy")
    bike = bikes.bike("single_pivot" if model_name == "single_pivot" else "horst")
    params = sym.parameters(sym.topology(bike), bike.coords, bike.shock.eye_to_eye)
    s = np.linspace(0.0, bike.shock.stroke, 17)
    got = sym.kernels()[f"{model_name}_kinematics"](s, *(params[n] for n in sym.PARAMETERS[model_name]))
    lr = got[sym.KERNEL_OUTPUTS[f"{model_name}_kinematics"].index("leverage_ratio")]
    np.testing.assert_allclose(lr, direct(s, *(params[n] for n in sym.PARAMETERS[model_name])), rtol=1e-11)


# ------------------------------------------------------------ stored reference (mpmath)
def _mp_reference(data, strokes, dps=40):
    """Independent high-precision closure with mpmath (no dyads, no sympy, no kernels).

    Unknowns: every point not on the frame.  Equations: every pairwise
    distance within every link (as drawn) and the shock length
    ``eye_to_eye - s``; solved by ``mpmath.findroot`` (Newton) with
    continuation from the drawn configuration.  LR by ``mpmath.diff`` of the
    closed axle height; IC by intersecting the lines of the two frame-pinned
    links; the chain line by solving for its unit normal; anti-squat by the
    line construction of docs/definitions.md (level attitude).
    """
    import mpmath as mp

    mp.mp.dps = dps
    pts = {k: [mp.mpf(repr(v[0])), mp.mpf(repr(v[1]))] for k, v in data["points"].items()}
    frame = set(data["frame"]["points"])
    free = [k for k in pts if k not in frame]
    pairs = []
    for link in data["links"]:
        ps = link["points"]
        for i in range(len(ps)):
            for j in range(i + 1, len(ps)):
                a, b = pts[ps[i]], pts[ps[j]]
                pairs.append((ps[i], ps[j], mp.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2)))
    e1, e2 = data["shock"]["eyes"]
    e2e = mp.mpf(repr(data["shock"]["eye_to_eye"]))
    assert len(pairs) + 1 == 2 * len(free), "the reference closure needs a square system"

    def unpack(x):
        q = dict(pts)
        for k, name in enumerate(free):
            q[name] = [x[2 * k], x[2 * k + 1]]
        return q

    def residual(s):
        def f(*x):
            q = unpack(x)
            out = [(q[a][0] - q[b][0]) ** 2 + (q[a][1] - q[b][1]) ** 2 - d ** 2 for a, b, d in pairs]
            out.append((q[e1][0] - q[e2][0]) ** 2 + (q[e1][1] - q[e2][1]) ** 2 - (e2e - s) ** 2)
            return out
        return f

    x0 = [c for name in free for c in pts[name]]
    a0, b0 = pts[e1], pts[e2]
    drawn_s = e2e - mp.sqrt((a0[0] - b0[0]) ** 2 + (a0[1] - b0[1]) ** 2)

    def close(s):
        s = mp.mpf(s)
        x, t = list(x0), drawn_s
        n = int(mp.ceil(abs(s - t) / 2)) + 1
        for k in range(1, n + 1):
            x = list(mp.findroot(residual(t + (s - t) * k / n), x, tol=mp.mpf(10) ** (-2 * dps + 10)))
        return unpack(x)

    axle = data["wheels"]["rear_axle"]
    ring_r = lambda n: mp.mpf("12.7") / (2 * mp.sin(mp.pi / n))
    pinned = [ln["points"] for ln in data["links"] if any(p in frame for p in ln["points"])]
    results = []
    for s in strokes:
        q = close(s)
        P = q[axle]
        lr = mp.diff(lambda t: close(t)[axle][1], mp.mpf(s))
        # IC: lines of the two frame-pinned links (pivot -> other end)
        lines = []
        for ps in pinned:
            piv = next(p for p in ps if p in frame)
            oth = next(p for p in ps if p not in frame)
            lines.append((q[piv], [q[oth][0] - q[piv][0], q[oth][1] - q[piv][1]]))
        (p1, d1), (p2, d2) = lines
        t = mp.lu_solve(mp.matrix([[d1[0], -d2[0]], [d1[1], -d2[1]]]), mp.matrix([p2[0] - p1[0], p2[1] - p1[1]]))
        ic = [p1[0] + t[0] * d1[0], p1[1] + t[0] * d1[1]]
        # chain line: unit normal n (upwards) with n.X = r_ring tangent to the ring, n.P = r_ring - r_cog
        ring, cog = data["gear"]
        rr, rc = ring_r(ring), ring_r(cog)
        phi = mp.findroot(lambda f: mp.cos(f) * P[0] + mp.sin(f) * P[1] - (rr - rc), mp.pi / 2 + mp.mpf("0.1"))
        n = [mp.cos(phi), mp.sin(phi)]
        assert n[1] > 0
        # X: on the chain line and on the line axle-IC
        w = [ic[0] - P[0], ic[1] - P[1]]
        X = mp.lu_solve(mp.matrix([[n[0], n[1]], [-w[1], w[0]]]), mp.matrix([rr, -w[1] * P[0] + w[0] * P[1]]))
        R = mp.mpf(repr(data["wheels"]["rear_radius"]))
        contact = [P[0], P[1] - R]
        wb = mp.mpf(repr(data["points"][data["wheels"]["front_axle"]][0])) - contact[0]
        h = mp.mpf(repr(data["mass"]["centre"][1])) - contact[1]
        squat = 100 * (X[1] - contact[1]) / (X[0] - contact[0]) * wb / h
        results.append({"stroke": float(s), "axle": [float(P[0]), float(P[1])], "ic": [float(ic[0]), float(ic[1])],
                        "leverage_ratio": float(lr), "anti_squat": float(squat),
                        "points": {k: [float(q[k][0]), float(q[k][1])] for k in free}})
    return results


def write_reference():
    data = bikes.horst()
    data["bike"]["name"] = "symbolic reference four-bar"
    (x1, y1), (x2, y2) = (data["points"][e] for e in data["shock"]["eyes"])
    data["shock"]["eye_to_eye"] = round(float(np.hypot(x1 - x2, y1 - y2)), 3) + 4.0  # drawn ~4 mm into the stroke
    gear = [32, 21]
    strokes = [0.0, 5.0, 17.25, 30.0, 44.5, 57.5]
    doc = {
        "note": ("Reference values for tests/test_symbolic.py, computed independently of linkage: "
                 "mpmath (40 significant digits) Newton closure (mpmath.findroot) of every pairwise distance "
                 "within every link plus the shock length eye_to_eye - s, continued from the drawn "
                 "configuration; leverage ratio = mpmath.diff of the closed axle height; IC = intersection "
                 "of the lines of the two frame-pinned links (chainstay, rocker); chain line = tangent whose "
                 "upward unit normal n satisfies n.axle = r_ring - r_cog (pitch radii, 12.7 mm chain); "
                 "anti-squat = line construction of docs/definitions.md, level attitude. "
                 "Regenerate: python tests/test_symbolic.py --write-reference. Units: mm, %."),
        "bike": {k: v for k, v in data.items()},
        "gear": gear,
        "results": _mp_reference({**data, "gear": gear}, strokes),
    }
    from linkage.fileio import atomic_write_text

    atomic_write_text(REFERENCE, json.dumps(doc, indent=1) + "\n")


def test_stored_reference_values():
    doc = json.loads(REFERENCE.read_text())
    bike = Bike.from_dict(doc["bike"])
    s = np.array([row["stroke"] for row in doc["results"]])
    r = sym.evaluate(bike, s, gear=tuple(doc["gear"]))
    for k, row in enumerate(doc["results"]):
        np.testing.assert_allclose(r.axle[k], row["axle"], rtol=0, atol=TOL)
        for name, xy in row["points"].items():
            np.testing.assert_allclose(r.points[name][k], xy, rtol=0, atol=TOL, err_msg=name)
        np.testing.assert_allclose(r.ic[k], row["ic"], rtol=TOL, atol=TOL)
        np.testing.assert_allclose(r.leverage_ratio[k], row["leverage_ratio"], rtol=TOL)
        np.testing.assert_allclose(r.anti_squat[k], row["anti_squat"], rtol=TOL)


def test_stored_reference_matches_its_generator():
    """The JSON is what the mpmath generator gives (spot check of one stroke)."""
    doc = json.loads(REFERENCE.read_text())
    row = doc["results"][2]
    again = _mp_reference({**doc["bike"], "gear": doc["gear"]}, [row["stroke"]], dps=30)[0]
    for key in ("axle", "ic"):
        np.testing.assert_allclose(again[key], row[key], rtol=1e-13)
    for key in ("leverage_ratio", "anti_squat"):
        np.testing.assert_allclose(again[key], row[key], rtol=1e-13)


# ------------------------------------------------------------ expressions and LaTeX
@pytest.mark.parametrize("model_name", ["single_pivot", "four_bar"])
def test_latex_renders(model_name):
    model = getattr(sym, model_name)()
    tex = model.latex()
    assert set(tex) == {"loop_closure", "solution", "instant_centre", "leverage_ratio", "anti_squat"}
    for key, text in tex.items():
        assert text.startswith(r"\begin{aligned}") and text.endswith(r"\end{aligned}"), key
        assert text.count("{") == text.count("}"), key
        assert "&=" in text
    assert r"\sigma_{1}" in tex["solution"] and r"r_{AE}" in tex["solution"]
    assert r"\left(L_{0} - s\right)^{2}" in tex["loop_closure"]
    assert r"\frac{d y_{P}}{d s}" in tex["leverage_ratio"]
    assert r"ic_{w}" in tex["instant_centre"] and r"r_{cog}" in tex["anti_squat"]
    if model_name == "four_bar":
        assert r"\sigma_{2}" in tex["solution"] and r"{x_{C}}'" in tex["leverage_ratio"]
    # the strings are valid input for matplotlib's mathtext line by line (a renderer check)
    from matplotlib.mathtext import MathTextParser

    parser = MathTextParser("path")
    for line in tex["instant_centre"].removeprefix(r"\begin{aligned}").removesuffix(r"\end{aligned}").split(r" \\ "):
        parser.parse("$" + line.replace("&", "") + "$")


def test_expressions_are_sympy_in_s_and_parameters():
    model = sym.four_bar()
    free = set().union(*(e.free_symbols for k, e in model.expressions.items() if k != "anti_squat"))
    allowed = {model.s} | {model.symbols[n] for n in sym.PARAMETERS["four_bar"]}
    assert free <= allowed
    assert model.s in model.expressions["leverage_ratio"].free_symbols


# ------------------------------------------------------------ code generation
def test_generated_module_gives_the_numbers_of_the_derivation():
    fresh = generate.check()
    assert fresh.fresh, f"{fresh} -- run: python -m linkage.symbolic --regenerate"
    assert all(len(generate.reference_inputs(name)) >= 1 for name in sym.KERNEL_OUTPUTS)


def test_check_catches_a_changed_kernel_and_a_missing_module(tmp_path, capsys):
    text = generate.GENERATED.read_text(encoding="utf-8")
    start = text.index("def _four_bar_anti_squat_stroke(")
    line = text.index("    x0 = ", start)
    stale = tmp_path / "_generated_kernels.py"
    stale.write_text(text[:line] + "    x0 = 1.000001*" + text[line + len("    x0 = "):], encoding="utf-8")
    result = generate.check(stale)
    assert not result.fresh and "four_bar_anti_squat anti_squat" in str(result)
    assert generate.check(tmp_path / "missing.py").problems == ("it is missing",)
    renamed = tmp_path / "renamed.py"
    renamed.write_text(text.replace("'four_bar_anti_squat': ('anti_squat',)", "'four_bar_anti_squat': ('as',)"),
                       encoding="utf-8")
    assert "OUTPUTS" in str(generate.check(renamed))
    other_args = tmp_path / "other_args.py"
    other_args.write_text(text.replace("def four_bar_assembly(s, L_0,", "def four_bar_assembly(s,"), encoding="utf-8")
    result = generate.check(other_args)
    assert not result.fresh and "four_bar_assembly fails on the reference inputs (TypeError" in str(result)


def test_regeneration_is_fresh_and_does_not_depend_on_hash_seed(tmp_path):
    here = generate.generate_source()
    code = "import sys, linkage.symbolic as s; sys.stdout.write(s.generate_source())"
    env = dict(os.environ, PYTHONHASHSEED="12345")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == here
    out = sym.regenerate(tmp_path / "_generated_kernels.py")
    assert out.read_text(encoding="utf-8") == here and generate.check(out).fresh


def test_freshness_does_not_depend_on_the_text(tmp_path, monkeypatch):
    """Another printer (as another sympy version would give) writes other text, with the same numbers: fresh."""
    from linkage.codegen import numpy_printer

    text = generate.GENERATED.read_text(encoding="utf-8")
    monkeypatch.setattr(generate, "numpy_printer", lambda **_: numpy_printer(products=False))
    generate._lambdified_parts.cache_clear()
    try:
        other = generate.generate_source().replace("(sympy ", "(sympy 0.0 instead of ")
    finally:
        generate._lambdified_parts.cache_clear()
    assert other != text
    (tmp_path / "other.py").write_text(other, encoding="utf-8")
    assert generate.check(tmp_path / "other.py").fresh


def test_missing_generated_module_is_a_one_line_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "linkage.symbolic._generated_kernels", None)  # import fails
    runtime.kernels.cache_clear()
    try:
        with pytest.raises(GeneratedCodeError) as err:
            sym.evaluate(bikes.bike("horst"))
    finally:
        runtime.kernels.cache_clear()
    message = str(err.value)
    assert "\n" not in message and "_generated_kernels is missing" in message
    assert "python -m linkage.symbolic --regenerate" in message


def test_generated_module_for_other_kernels_is_an_error(monkeypatch):
    import types

    fake = types.ModuleType("linkage.symbolic._generated_kernels")
    fake.OUTPUTS = {"four_bar_kinematics": ("x_E",)}
    monkeypatch.setitem(sys.modules, "linkage.symbolic._generated_kernels", fake)
    monkeypatch.setattr(sys.modules["linkage.symbolic"], "_generated_kernels", fake, raising=False)
    with pytest.raises(GeneratedCodeError, match="stale"):
        runtime.kernels.__wrapped__()


def test_command_line_check(capsys, monkeypatch, tmp_path):
    assert sym.main(["--check"]) == 0
    assert "up to date" in capsys.readouterr().out
    monkeypatch.setattr(generate, "GENERATED", tmp_path / "_generated_kernels.py")
    assert sym.main(["--check"]) == 1
    assert capsys.readouterr().out.strip() == "_generated_kernels.py is stale: it is missing"


def test_lambdified_in_process_equals_generated():
    bike = bikes.bike("horst")
    params = sym.parameters(sym.topology(bike), bike.coords, bike.shock.eye_to_eye)
    args = [params[n] for n in sym.PARAMETERS["four_bar"]]
    s = np.linspace(0.0, 50.0, 7)
    for a, b in zip(sym.lambdified("four_bar_kinematics")(s, *args), sym.kernels()["four_bar_kinematics"](s, *args)):
        np.testing.assert_array_equal(a, b)


def test_using_the_kernels_does_not_import_sympy():
    code = ("import sys, linkage.symbolic as s, linkage.examples as e; r = s.evaluate(e.load('horst')); "
            "s.evaluate(e.load('single_pivot')); print('sympy' in sys.modules, r.leverage_ratio.shape)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[0] == "False"


def test_command_line_latex(capsys):
    assert sym.main(["--latex", "four_bar"]) == 0
    assert r"\frac{d y_{P}}{d s}" in capsys.readouterr().out


# ------------------------------------------------------------ errors
def test_other_topologies_raise_usage_error_naming_the_bike():
    with pytest.raises(UsageError, match="test floating"):
        sym.evaluate(bikes.bike("floating_shock", bike={"name": "test floating"}))
    shock_on_coupler = bikes.bike("horst", shock={"eyes": ["shock_frame", "rear_axle"]})
    with pytest.raises(UsageError, match="test horst"):
        sym.topology(shock_on_coupler)
    with pytest.raises(UsageError, match="not a four-bar"):
        sym.four_bar_batch(bikes.bike("single_pivot"), bikes.bike("single_pivot").coords[None])


def test_cannot_assemble_raises_like_the_solver():
    bike = bikes.bike("cannot_assemble")
    with pytest.raises(AssemblyError) as generic:
        solve(bike)
    with pytest.raises(AssemblyError) as mine:
        sym.evaluate(bike)
    assert set(mine.value.bodies) & set(generic.value.bodies)
    assert abs(mine.value.stroke - generic.value.stroke) < 0.2


if __name__ == "__main__":  # pragma: no cover
    if "--write-reference" in sys.argv:
        write_reference()
        print(REFERENCE)
