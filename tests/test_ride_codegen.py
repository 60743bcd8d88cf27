"""Generated numpy code of the ride model (linkage.ride._generated_model) against the sympy derivation."""

import os
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from linkage.ride import _generated_model as gen
from linkage.ride import generate
from linkage.ride import model as rm
from linkage.ride.model import RideGeometry, build_model
from linkage.errors import GeneratedCodeError
from linkage.ride.params import DEFAULTS

GENERATED = Path(rm.__file__).with_name("_generated_model.py")
RIDE_ARGS = ["ride", "--rider-mass", "75", "--speed", "1.78", "--road", "sine:amplitude=25,wavelength=500"]

# plausible ranges (SI) of the 21 parameters; arms in m either side of the frame mass centre
POSITIVE = st.floats(1e-3, 1e6, allow_nan=False, allow_infinity=False)
ARM = st.floats(-1.5, 1.5, allow_nan=False, allow_infinity=False)
PARAMETER_SETS = st.tuples(*(ARM if name.startswith("a_") else POSITIVE for name in rm.PARAMETERS))


# ------------------------------------------------------------ the committed file
def test_generated_module_gives_the_matrices_of_the_derivation():
    fresh = rm.check()
    assert fresh.fresh, f"{fresh} -- run: python -m linkage.ride --regenerate"


def test_regenerate_writes_a_fresh_module(tmp_path):
    out = rm.regenerate(tmp_path / "gen.py")
    assert out.read_text(encoding="utf-8") == rm.generate_source()
    assert rm.check(out).fresh
    import sympy

    if f"(sympy {sympy.__version__})" in GENERATED.read_text(encoding="utf-8").splitlines()[3]:
        assert out.read_bytes() == GENERATED.read_bytes()  # same sympy: the very same text


@pytest.mark.parametrize("seed", ["0", "12345"])
def test_regeneration_does_not_depend_on_hash_seed(seed):
    env = dict(os.environ, PYTHONHASHSEED=seed)
    code = "import sys; from linkage.ride import model; sys.stdout.write(model.generate_source())"
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == rm.generate_source()


def test_check_command_reports_up_to_date():
    proc = subprocess.run([sys.executable, "-m", "linkage.ride", "--check"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "up to date" in proc.stdout


def test_the_generated_path_is_the_run_time_module():
    assert generate.GENERATED == GENERATED
    assert Path(gen.__file__) == GENERATED


def test_header_says_generated_and_how_to_regenerate():
    head = GENERATED.read_text(encoding="utf-8").splitlines()[0]
    assert "Generated" in head and "python -m linkage.ride --regenerate" in head and "do not edit" in head


def test_check_reports_a_stale_module(tmp_path, monkeypatch, capsys):
    stale = tmp_path / "_generated_model.py"
    stale.write_text(GENERATED.read_text(encoding="utf-8").replace("= k_tf\n", "= 2*k_tf\n", 1), encoding="utf-8")
    monkeypatch.setattr(generate, "GENERATED", stale)
    assert rm.main(["--check"]) == 1
    assert "stale" in capsys.readouterr().out
    monkeypatch.setattr(generate, "GENERATED", tmp_path / "missing.py")
    assert rm.main(["--check"]) == 1


def test_print_shows_a_symbolic_matrix(capsys):
    assert rm.main(["--print", "Ku"]) == 0
    out = capsys.readouterr().out
    assert "k_tf" in out and "k_tr" in out


# ------------------------------------------------------------ generated == lambdified
def test_generated_module_names_match_the_model():
    assert gen.PARAMETERS == rm.PARAMETERS
    assert gen.OUTPUTS == rm.MATRICES
    sym = rm.symbolic()
    assert {k: tuple(sym[k].shape) for k in rm.MATRICES} == gen.SHAPES
    free = set().union(*(m.free_symbols for m in sym.values()))
    assert {s.name for s in free} <= set(rm.PARAMETERS)


@settings(max_examples=60, deadline=None)
@given(values=PARAMETER_SETS)
def test_generated_matrices_equal_lambdified(values):
    fresh = rm.derive_equations().numeric(*values)
    fast = gen.matrices(*values)
    assert len(fast) == len(fresh) == 5
    for name, a, b in zip(rm.MATRICES, fast, fresh):
        assert a.shape == b.shape == gen.SHAPES[name]
        assert a.dtype == np.float64
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()), err_msg=name)


@settings(max_examples=10, deadline=None)
@given(batch=st.lists(PARAMETER_SETS, min_size=1, max_size=6))
def test_generated_matrices_broadcast_over_parameter_arrays(batch):
    arrays = np.array(batch).T  # (21, G)
    stacked = gen.matrices(*arrays)
    fresh = [rm.derive_equations().numeric(*row) for row in batch]
    for k, name in enumerate(rm.MATRICES):
        assert stacked[k].shape == (len(batch),) + gen.SHAPES[name]
        expected = np.array([f[k] for f in fresh])
        np.testing.assert_allclose(stacked[k], expected, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(expected).max()))


def test_build_model_uses_the_generated_module():
    assert rm.numeric() is gen.matrices
    g = RideGeometry(rear_axle_x=-440, front_axle_x=760, saddle_x=-180, handlebar_x=430, frame_cg_x=40)
    m = build_model(DEFAULTS, g, rear_wheel_rate=9000, rear_wheel_damping=500)
    for name in rm.MATRICES:
        assert not getattr(m, name).flags.writeable


def test_stale_generated_module_is_an_error(monkeypatch):
    fake = types.ModuleType("linkage.ride._generated_model")
    fake.PARAMETERS = rm.PARAMETERS[:-1]
    fake.OUTPUTS = rm.MATRICES
    fake.matrices = None
    monkeypatch.setitem(sys.modules, "linkage.ride._generated_model", fake)
    monkeypatch.setattr(sys.modules["linkage.ride"], "_generated_model", fake)
    with pytest.raises(GeneratedCodeError, match="stale .*PARAMETERS.*python -m linkage.ride --regenerate"):
        rm.numeric.__wrapped__()


def test_missing_generated_module_is_a_one_line_command_error(monkeypatch, capsys):
    from linkage.cli import main

    monkeypatch.setitem(sys.modules, "linkage.ride._generated_model", None)  # import fails
    rm.numeric.cache_clear()
    try:
        status = main(RIDE_ARGS)
    finally:
        rm.numeric.cache_clear()
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("linkage: error: generated module linkage.ride._generated_model")
    assert "is missing: run python -m linkage.ride --regenerate" in err


# ------------------------------------------------------------ the run-time path never imports sympy
def _imported_modules(args):
    """Run ``python -X importtime -m linkage ARGS``; return (process, imported module names, wall seconds)."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "linkage", *args], capture_output=True,
                          text=True, timeout=300)
    wall = time.perf_counter() - t0
    names = {line.rsplit("|", 1)[1].strip() for line in proc.stderr.splitlines() if line.startswith("import time:")
             and "|" in line}
    return proc, names, wall


def test_ride_command_does_not_import_sympy():
    proc, names, wall = _imported_modules(RIDE_ARGS)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "VDV" in proc.stdout
    assert "linkage.ride._generated_model" in names  # the run-time path really went through the generated code
    assert not {n for n in names if n.split(".")[0] in ("sympy", "mpmath")}
    print(f"linkage {' '.join(RIDE_ARGS)}: {wall:.2f} s wall (with -X importtime)")


def test_spring_command_does_not_import_sympy():
    proc, names, _ = _imported_modules(["spring", "--rider-mass", "75"])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "sag" in proc.stdout
    assert not {n for n in names if n.split(".")[0] in ("sympy", "mpmath")}


def test_building_a_model_from_a_bike_does_not_import_sympy():
    code = ("import sys, linkage; from linkage.ride import from_bike; s = from_bike(linkage.examples.load('horst'), "
            "rider_mass=75); f = s.model.modes().frequencies; print('sympy' in sys.modules, len(f))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "5"]
