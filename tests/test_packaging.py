"""The extras of pyproject.toml match the users, and a command that needs a missing one says which."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from linkage import extras

PYPROJECT = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
OPTIONAL = PYPROJECT["project"]["optional-dependencies"]
USER_EXTRAS = ("viewer", "notebooks", "fast", "distributed", "cad", "docs", "test")


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[; ]", requirement, maxsplit=1)[0].lower()


def test_the_plain_install_is_the_cli_and_the_library():
    base = {_name(r) for r in PYPROJECT["project"]["dependencies"]}
    assert {"numpy", "scipy", "shapely", "matplotlib", "tomlkit", "orjson", "tqdm"} <= base
    assert not base & {"viser", "numba", "distributed", "ezdxf", "playwright", "sphinx", "pytest", "jupyterlab"}
    assert PYPROJECT["project"]["scripts"]["linkage"] == "linkage.cli:console"


def test_dev_is_the_union_of_the_extras():
    assert set(USER_EXTRAS) <= set(OPTIONAL)
    union = {r for extra in USER_EXTRAS for r in OPTIONAL[extra]}
    assert set(OPTIONAL["dev"]) == union
    for needed in ("playwright", "nbclient", "ipykernel", "hypothesis", "sphinx", "myst-nb", "furo", "distributed",
                   "ezdxf", "pytest", "ruff", "mypy"):
        assert needed in {_name(r) for r in OPTIONAL["dev"]}, needed


def test_viser_is_pinned_to_the_version_the_guard_is_tested_with():
    viser = [r for r in OPTIONAL["viewer"] if _name(r) == "viser"]
    assert len(viser) == 1 and re.fullmatch(r"viser==\d+\.\d+\.\d+", viser[0]), viser
    try:
        from importlib.metadata import version

        installed = version("viser")
    except Exception:  # pragma: no cover - the viewer extra is not installed
        pytest.skip("viser is not installed")
    assert viser[0] == f"viser=={installed}"


@pytest.mark.parametrize("extra", sorted(extras.EXTRAS))
def test_every_checked_extra_is_declared_and_brings_its_modules(extra):
    declared = {_name(r) for r in OPTIONAL[extra]}
    for module in extras.EXTRAS[extra]:
        assert module in declared, (extra, module)


@pytest.mark.parametrize("argv, extra", [(["view"], "viewer")])
def test_a_command_names_the_missing_extra_in_one_line(argv, extra, monkeypatch, capsys):
    from linkage.cli import main

    missing = set(extras.EXTRAS[extra])
    real = extras.importlib.util.find_spec
    monkeypatch.setattr(extras.importlib.util, "find_spec",
                        lambda name, *a: None if name in missing else real(name, *a))
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("linkage: error: linkage view needs the viewer extra")
    assert line.endswith("pip install 'linkage-kinematics[viewer]'")


def test_the_dask_option_names_the_distributed_extra(monkeypatch):
    import builtins

    from linkage.errors import UsageError
    from linkage.synthesis import connect

    real = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name.startswith(("dask", "distributed")):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(UsageError, match=r"needs the distributed extra .*linkage-kinematics\[distributed\]"):
        connect("local")
