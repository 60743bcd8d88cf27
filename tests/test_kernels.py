"""The solver's one validity rule, and the numpy and compiled kernels against each other.

``solve`` and ``solve_batch`` must give the same verdict and the same numbers
for the same geometry, also for a sparse request whose failure lies between
the requested strokes; the numba kernel (``fast`` extra) must reproduce the
numpy kernel to 1e-9 with the same verdicts.  Positions are also checked
against the brute-force closure here, so neither kernel is only checked
against the other.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import bikes
from linkage.errors import AssemblyError, BikeFileError, GeometryError, ImplausibleError
from linkage.kinematics import heap, kernel
from linkage.kinematics.assembly import CHECK_STEPS, grid_strokes
from linkage.kinematics.solver import solve, solve_batch


def _batch(name, count, scale, seed):
    base = bikes.bike(name)
    rng = np.random.default_rng(seed)
    coords = base.coords[None] + rng.normal(0.0, scale, (count,) + base.coords.shape)
    coords[0] = base.coords
    e1, e2 = (base.index(e) for e in base.shock.eyes)
    e2e = np.hypot(*(coords[:, e1] - coords[:, e2]).T)  # each geometry drawn at top-out
    return base, coords, e2e


def test_a_failure_between_sparse_strokes_is_the_same_verdict_in_both():
    """Requested strokes 0 and 1 mm assemble; the mechanism fails further in: both refuse it."""
    bad = bikes.bike("cannot_assemble")
    s = np.array([0.0, 1.0])
    batch = solve_batch(bad, bad.coords[None], s)
    assert not batch.valid[0] and np.all(np.isnan(batch.points))
    with pytest.raises(AssemblyError) as info:
        solve(bad, s)
    assert info.value.stroke > 1.0  # the failure is beyond every requested stroke


@pytest.mark.parametrize("name, count", [("horst", 60), ("single_pivot", 40), ("parallel_four_bar", 30),
                                         ("split_pivot", 30), ("floating_shock", 10)])
@pytest.mark.parametrize("strokes", [3, 31, CHECK_STEPS])
def test_solve_and_solve_batch_give_the_same_verdict_and_numbers(name, count, strokes):
    base, coords, e2e = _batch(name, count, 25.0, seed=11)
    s = np.linspace(0.0, base.shock.stroke, strokes)
    batch = solve_batch(base, coords, s, eye_to_eye=e2e)
    for g in range(count):
        try:
            bike = bikes.redrawn(name, base, coords[g], e2e[g])
        except ImplausibleError:
            continue  # not a bicycle as drawn (linkage.plausibility): no verdict of the solvers to compare
        try:
            sol = solve(bike, s)
        except ImplausibleError:
            # solve assembled it over the stroke, then refused its motion as a suspension's: the batch,
            # which judges assembly only, must have assembled it too
            assert batch.valid[g], f"geometry {g}: solve assembles what solve_batch refuses"
            continue
        except (AssemblyError, BikeFileError):
            assert not batch.valid[g], f"geometry {g}: solve refuses what solve_batch accepts"
            continue
        assert batch.valid[g], f"geometry {g}: solve_batch refuses what solve accepts"
        np.testing.assert_array_equal(batch.points[g], sol.points)
        np.testing.assert_array_equal(batch.velocities[g], sol.velocities)
        np.testing.assert_array_equal(batch.omega[g], sol.omega)
    if name == "horst":
        assert 0 < batch.valid.sum() < count  # both outcomes are exercised


def test_the_check_grid_is_dropped_only_for_a_dense_request():
    assert grid_strokes(60.0, np.linspace(0.0, 60.0, 11)).size == CHECK_STEPS
    assert grid_strokes(60.0, np.linspace(0.0, 60.0, CHECK_STEPS - 1)).size == CHECK_STEPS
    assert grid_strokes(60.0, np.linspace(0.0, 60.0, CHECK_STEPS)).size == 0
    assert grid_strokes(60.0, np.linspace(1.0, 60.0, 5000)).size == CHECK_STEPS  # misses top-out


@pytest.mark.parametrize("name", bikes.GOOD)
def test_fused_instant_centre_and_pruned_points_match_the_full_solve(name):
    base, coords, e2e = _batch(name, 12, 5.0, seed=3)
    s = np.linspace(0.0, base.shock.stroke, 17)
    axle = base.wheels.rear_axle
    full = solve_batch(base, coords, s, eye_to_eye=e2e)
    small = solve_batch(base, coords, s, eye_to_eye=e2e, points=[axle], bodies=(), instant_centre=True)
    np.testing.assert_array_equal(small.valid, full.valid)
    v = full.velocity(axle)
    w = full.body_omega(base.axle_body.name)
    # the instant centre as the point of zero velocity, axle + z x v / omega, and
    # at infinity (NaN) where that lies farther than AT_INFINITY from the axle
    with np.errstate(divide="ignore", invalid="ignore"):
        ic = np.stack([full[axle][..., 0] - v[..., 1] / w, full[axle][..., 1] + v[..., 0] / w], axis=-1)
    far = ~(np.hypot(*np.moveaxis(ic - full[axle], -1, 0)) <= kernel.AT_INFINITY)
    ic[far] = np.nan
    ok = full.valid
    np.testing.assert_allclose(small.ic[ok], ic[ok], rtol=1e-12, atol=1e-9)
    if name == "parallel_four_bar":
        assert np.any(np.isnan(small.ic[ok]))  # the parallel links put it at infinity
    np.testing.assert_allclose(small.points[ok][..., 0, :], full[axle][ok], rtol=0, atol=1e-12)
    # the positions are the brute-force closure's
    g = int(np.flatnonzero(ok)[-1])
    ref = bikes.brute_force(bikes.redrawn(name, base, coords[g], e2e[g]), s)
    np.testing.assert_allclose(full.points[g], ref, atol=1e-7)


def test_kernel_choice_is_validated():
    env = dict(os.environ, LINKAGE_KERNEL="fortran")
    out = subprocess.run([sys.executable, "-m", "linkage", "analyze"], env=env, capture_output=True, text=True)
    assert out.returncode == 2
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("linkage: error: ")
    assert line.endswith("LINKAGE_KERNEL must be one of numpy, numba, not 'fortran'")


@pytest.mark.parametrize("name", bikes.GOOD + ("cannot_assemble",))
def test_numba_kernel_reproduces_the_numpy_kernel(name, monkeypatch, use_kernel):
    pytest.importorskip("numba")
    base, coords, e2e = _batch(name, 40, 20.0, seed=5)
    s = np.linspace(0.0, base.shock.stroke, 41)
    out = {}
    for which in ("numpy", "numba"):
        use_kernel(which)
        out[which] = solve_batch(base, coords, s, eye_to_eye=e2e, instant_centre=True)
    a, b = out["numpy"], out["numba"]
    np.testing.assert_array_equal(a.valid, b.valid)
    for field in ("points", "velocities", "omega", "ic"):
        np.testing.assert_allclose(getattr(b, field), getattr(a, field), rtol=0, atol=1e-9, equal_nan=True)


def test_numba_is_not_imported_unless_asked():
    code = ("import sys, linkage; b = linkage.examples.load('horst'); linkage.analyze(b); "
            "linkage.solve_batch(b, b.coords[None], [0.0, 1.0]); print('numba' in sys.modules)")
    env = {k: v for k, v in os.environ.items() if k != "LINKAGE_KERNEL"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    assert kernel.backend() in ("numpy", "numba")


def test_a_bike_drawn_a_hair_beyond_top_out_is_valid_in_both():
    """The drawn stroke may lie outside 0..stroke by the bike file's own tolerance."""
    base = bikes.bike("horst")
    e1, e2 = (base.index(e) for e in base.shock.eyes)
    drawn = float(np.hypot(*(base.coords[e1] - base.coords[e2])))
    bike = bikes.bike("horst", shock={"eye_to_eye": drawn - 0.04})  # drawn 0.04 mm longer than top-out
    s = np.linspace(0.0, bike.shock.stroke, 7)
    sol = solve(bike, s)
    batch = solve_batch(bike, bike.coords[None], s)
    assert batch.valid[0]
    np.testing.assert_array_equal(batch.points[0], sol.points)


@pytest.mark.parametrize("name", ["horst", "floating_shock"])
@pytest.mark.parametrize("stroke", [[], [0.0, float("nan")], [[0.0, 1.0]]])
def test_solve_batch_refuses_stroke_samples_it_cannot_solve(name, stroke):
    base = bikes.bike(name)
    with pytest.raises(GeometryError, match="stroke samples must be a finite, non-empty 1-d array"):
        solve_batch(base, base.coords[None], stroke)


@pytest.mark.parametrize("variable, kernel", [("LINKAGE_MALLOC", "numpy"), ("LINKAGE_MALLOC", "numba")])
def test_speed_switches_are_validated(variable, kernel):
    """A speed setting's switch takes ``default`` or nothing; anything else is a one-line error, exit status 2."""
    if kernel == "numba":
        pytest.importorskip("numba")
    env = dict(os.environ, LINKAGE_KERNEL=kernel, **{variable: "Off"})
    out = subprocess.run([sys.executable, "-m", "linkage", "analyze"], env=env, capture_output=True, text=True)
    assert out.returncode == 2, out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("linkage: error: ")
    assert line.endswith(f"{variable} must be 'default' or unset, not 'Off'")


def test_the_switches_read_default_and_unset():
    from linkage.options import wants_default

    for value, expected in ((None, False), ("", False), (" Default ", True), ("default", True)):
        env = {} if value is None else {"LINKAGE_MALLOC": value}
        assert wants_default("LINKAGE_MALLOC", env) is expected, value


_FAULTS = """
import hashlib, resource, sys
import numpy as np
from linkage import examples
from linkage.kinematics import heap
from linkage.kinematics.solver import solve_batch
tuned = heap.keep_freed_memory() if sys.argv[1] == "tune" else False
b = examples.load("stephenson_six_bar")
coords = b.coords[None] + np.random.default_rng(0).normal(0.0, 0.5, (400,) + b.coords.shape)
solve_batch(b, coords, steps=101)
r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(3):
    solve_batch(b, coords, steps=101)
faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0
sol = solve_batch(b, coords, steps=101)
digest = hashlib.sha256(np.ascontiguousarray(sol.points).tobytes() + sol.velocities.tobytes()).hexdigest()
print(tuned, faults, digest)
"""


def _faults(tune: bool):
    out = subprocess.run([sys.executable, "-c", _FAULTS, "tune" if tune else "leave"], capture_output=True,
                         text=True, check=True, env=dict(os.environ, LINKAGE_KERNEL="numpy"))
    tuned, faults, digest = out.stdout.split()
    return tuned == "True", int(faults), digest


@pytest.mark.skipif(not sys.platform.startswith("linux") or not heap._glibc(), reason="the heap is tuned on glibc only")
def test_batches_reuse_freed_memory_instead_of_faulting_it_in():
    """With the heap tuned, repeated batches take (almost) no page faults, and the numbers do not change."""
    tuned, faults, digest = _faults(True)
    untuned, faults_default, digest_default = _faults(False)
    assert tuned and not untuned
    assert faults < max(200, faults_default // 10), (faults, faults_default)
    assert digest == digest_default


def test_the_heap_is_tuned_once_per_process(monkeypatch):
    calls = []
    monkeypatch.setattr(heap, "_done", None)
    monkeypatch.setattr(heap, "_tune", lambda: calls.append(1) or True)
    assert heap.keep_freed_memory() and heap.keep_freed_memory()
    assert calls == [1]


@pytest.mark.parametrize("name", ["horst", "split_pivot", "floating_shock", "watt_six_bar", "stephenson_six_bar"])
@pytest.mark.parametrize("which", ["numpy", "numba"])
def test_checked_strokes_are_the_union_solved_and_cut(name, which, monkeypatch, use_kernel):
    """``checked`` gives the verdicts and numbers of solving them with the requested strokes, then keeping those."""
    if which == "numba":
        pytest.importorskip("numba")
    use_kernel(which)
    from linkage import examples

    base = bikes.bike(name) if name in bikes.FIXTURES else examples.load(name)
    rng = np.random.default_rng(17)
    coords = base.coords[None] + rng.normal(0.0, 12.0, (30,) + base.coords.shape)
    coords[0] = base.coords
    e1, e2 = (base.index(e) for e in base.shock.eyes)
    e2e = np.hypot(*(coords[:, e1] - coords[:, e2]).T)
    full = base.shock.stroke
    s = np.array([0.0, full, 0.3 * full])
    checked = np.linspace(0.0, full, 41)[1:-1]
    union = solve_batch(base, coords, np.concatenate([s, checked]), eye_to_eye=e2e, instant_centre=True)
    cut = solve_batch(base, coords, s, eye_to_eye=e2e, instant_centre=True, checked=checked)
    np.testing.assert_array_equal(cut.valid, union.valid)
    assert 0 < cut.valid.sum() < len(coords)  # both outcomes are exercised
    for field in ("points", "velocities", "omega", "ic"):
        np.testing.assert_array_equal(getattr(cut, field), getattr(union, field)[:, :3])


def test_a_checked_stroke_beyond_the_exact_rule_is_checked_as_a_requested_one():
    """The exact rule covers [0, full stroke]; a checked stroke beyond it that does not assemble refuses the bike."""
    from linkage import examples

    horst = examples.load("horst")
    full = horst.shock.stroke
    one = horst.coords[None]
    beyond = next(full + x for x in np.arange(1.0, 400.0, 1.0) if not solve_batch(horst, one, [full + x]).valid[0])
    assert solve_batch(horst, one, [0.0, full], checked=np.linspace(0.0, full, 11)).valid[0]
    assert not solve_batch(horst, one, [0.0, full], checked=[beyond]).valid[0]
    with pytest.raises(GeometryError, match="checked strokes must be a finite 1-d array"):
        solve_batch(horst, one, [0.0, 1.0], checked=[np.nan])


def test_the_compiled_pass_without_checks_gives_the_same_numbers():
    """Where the exact rule decides, the compiled pass leaves the checks out, as numpy's does: same numbers."""
    pytest.importorskip("numba")
    from linkage.kinematics import _numba
    from linkage.kinematics.kernel import constants, program
    from linkage.kinematics.topology import plan_for

    base, coords, e2e = _batch("horst", 80, 2.0, seed=23)
    plan = plan_for(base)
    ax = base.index(base.wheels.rear_axle)
    prog = program(plan, coords.shape[1], (ax,), (ax,), (), (ax, plan.body_names.index(base.axle_body.name)))
    q = np.linspace(0.0, base.shock.stroke, 57)[None, :]
    out = {}
    for check in (True, False):
        P, V, C = np.empty((2, 1, 80, 57)), np.empty((2, 1, 80, 57)), np.empty((2, 80, 57))
        ok = np.ones(80, dtype=bool)
        _numba.solve(prog, constants(prog, coords), coords, e2e, q, P, V, np.empty((0, 80, 57)), C, ok, check=check)
        out[check] = (P, V, C, ok)
    good = out[True][3]
    assert good.all() and out[False][3].all()  # the checks-free pass leaves ``ok`` alone
    for a, b in zip(out[True][:3], out[False][:3]):
        np.testing.assert_array_equal(a, b)


def test_the_checks_only_program_shares_the_passes_constants():
    """Where the checks-only program's operations open the pass's program, its constants are the pass's first rows."""
    from dataclasses import replace

    from linkage import examples
    from linkage.kinematics.kernel import constants, program, shares_constants
    from linkage.kinematics.topology import plan_for

    for name in examples.names():
        bike = examples.load(name)
        plan = plan_for(bike)
        n = len(bike.point_names)
        ref = bike.coords[None] + np.random.default_rng(5).normal(0.0, 2.0, (9,) + bike.coords.shape)
        checker = program(plan, n)
        ax = bike.index(bike.wheels.rear_axle)
        body = plan.body_names.index(bike.axle_body.name)
        # shock-driven, the pass of the maps and the 10^6 benchmark (the axle and its IC) opens with the
        # checks-only program (a rotation-driven one may order its steps otherwise: the Stephenson six-bar)
        axle = program(plan, n, (ax,), (ax,), (), (ax, body))
        assert shares_constants(checker, axle) or not plan.shock_driven, name
        for prog in (axle, program(plan, n, tuple(range(n)), (), ()),
                     program(plan, n, (0,), (), ())):
            own, theirs = constants(checker, ref), constants(prog, ref)
            if shares_constants(checker, prog):
                np.testing.assert_array_equal(theirs[:checker.n_consts], own)
            # reused where shared, computed where not: the same constants either way
            np.testing.assert_array_equal(constants(checker, ref, reuse=(prog, theirs)), own)
        assert shares_constants(checker, checker)
    horst = plan_for(examples.load("horst"))
    checker, prog = program(horst, 11), program(horst, 11, (5,), (5,), ())
    assert shares_constants(checker, prog)
    for row, col, value in ((0, 2, 9), (1, 5, 8), (0, 4, 0)):  # another anchor, constant row, or no fixed anchors
        table = checker.table.copy()
        table[row, col] = value
        assert not shares_constants(replace(checker, table=table), prog), (row, col)


@pytest.mark.parametrize("name", bikes.GOOD)
@pytest.mark.parametrize("count", [3, 80])  # below 64 geometries the kernel loops over samples, else geometries
def test_the_serial_compiled_pass_gives_the_parallel_ones_numbers(name, count):
    """The compiled kernel on one thread (small batches, one worker) and on numba's threads: the same bits."""
    pytest.importorskip("numba")
    from linkage.kinematics import _numba
    from linkage.kinematics.kernel import constants, program
    from linkage.kinematics.topology import plan_for

    base, coords, e2e = _batch(name, count, 2.0, seed=29)
    plan = plan_for(base)
    n = coords.shape[1]
    every = tuple(range(n))
    prog = program(plan, n, every, every, tuple(range(len(plan.body_names))))
    q = np.linspace(0.0, base.shock.stroke, 33)[None, :]
    if not plan.shock_driven:  # a rotation-driven plan's driver is an angle (rad)
        q = np.linspace(-0.2, 0.2, 33)[None, :]
    out = {}
    for parallel in (True, False):
        P, V = np.empty((2, n, count, 33)), np.empty((2, n, count, 33))
        W, ok = np.empty((len(plan.body_names), count, 33)), np.ones(count, dtype=bool)
        _numba.solve(prog, constants(prog, coords), coords, e2e, q, P, V, W, None, ok, parallel=parallel)
        out[parallel] = (P, V, W, ok)
    for a, b in zip(out[True], out[False]):
        np.testing.assert_array_equal(a, b)


def test_single_threaded_holds_for_its_thread_and_block_only(monkeypatch):
    """Inside ``single_threaded`` a solve uses one thread, and the compiled pass runs serially; outside and on
    other threads the machine's cores (and a large batch the parallel pass)."""
    import threading

    from linkage.kinematics import evaluators

    monkeypatch.setattr(evaluators.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    assert evaluators.kernel_threads() == 4
    seen = []
    with evaluators.single_threaded():
        assert evaluators.kernel_threads() == 1
        other = threading.Thread(target=lambda: seen.append(evaluators.kernel_threads()))
        other.start()
        other.join()
    assert seen == [4] and evaluators.kernel_threads() == 4
    calls: list = []

    class Fake:
        def solve(self, *args, parallel, **kw):
            calls.append(parallel)

    ev = object.__new__(evaluators.NumbaEvaluator)  # only the choice of pass is looked at
    ev.ref, ev._numba = np.zeros((evaluators.SERIAL_SAMPLES // 8, 1, 2)), Fake()
    ev.prog, ev.const, ev.e2e, ev.out = None, None, None, evaluators.Outputs(1, 1, 0, 0, 0, False, 1)
    ev.solve_pass(np.zeros((1, 8)), check=True)  # SERIAL_SAMPLES samples: numba's threads
    ev.solve_pass(np.zeros((1, 7)), check=True)  # fewer: one thread
    with evaluators.single_threaded():
        ev.solve_pass(np.zeros((1, 8)), check=True)
    assert calls == [True, False, False]
