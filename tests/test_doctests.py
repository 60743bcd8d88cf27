"""The ``Examples`` sections of the library's docstrings run and print what they show.

Every module of the package is collected (new examples are picked up
without listing them); the main public functions must have one.
"""

import doctest
import importlib
import pkgutil

import pytest

import linkage

#: Modules that run a command when imported.
_SKIP = {"__main__"}
#: Modules of an optional extra, and the package they need (skipped without it).
_OPTIONAL = {"linkage._jit": "numba", "linkage.kinematics._numba": "numba", "linkage.ride._fast": "numba"}


def _modules():
    names = ["linkage"]
    for info in pkgutil.walk_packages(linkage.__path__, "linkage."):
        if info.name.rsplit(".", 1)[-1] not in _SKIP:
            names.append(info.name)
    return sorted(names)


MODULES = _modules()


@pytest.mark.parametrize("name", MODULES)
def test_module_examples(name, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    if name in _OPTIONAL:
        pytest.importorskip(_OPTIONAL[name])
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False,
                             report=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (run: python -m " \
                               f"pytest --doctest-modules {module.__file__})"


@pytest.mark.parametrize("function", [
    "linkage.load_bike", "linkage.analyze", "linkage.solve", "linkage.solve_batch", "linkage.pivots.pivot_torque",
    "linkage.pivots.sensitivity_map", "linkage.pivots.regions.make_grid", "linkage.symbolic.evaluate",
    "linkage.ride.from_bike",
])
def test_main_public_functions_have_examples(function):
    module, name = function.rsplit(".", 1)
    doc = getattr(importlib.import_module(module), name).__doc__
    assert "Examples\n    --------" in doc and ">>>" in doc, function
