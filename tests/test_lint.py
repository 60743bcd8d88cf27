"""The code stays clean: ``ruff check linkage tests benchmarks`` and ``mypy linkage`` (configured in pyproject.toml).

Both tools come with the ``dev`` extra; a failure shows their report.
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*args):
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_ruff_is_clean():
    proc = _run("ruff", "check", "linkage", "tests", "benchmarks")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_is_clean():
    proc = _run("mypy", "linkage")
    assert proc.returncode == 0, proc.stdout + proc.stderr
