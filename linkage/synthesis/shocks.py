"""Shocks as parts: sizes a search holds or chooses from.

A real shock comes in a few standard sizes (eye-to-eye length x stroke).
A search keeps the shock a part: its eye-to-eye length and stroke are never
free variables.  When a moved point is a shock eye (or the search picks
another size), the *other* eye slides along the shock's axis so that the
drawn shock keeps its drawn stroke, and the design's ``[shock]`` carries the
size exactly (see :meth:`linkage.synthesis.designs.Problem.design_coords`).

:func:`parse_size` reads ``210x55``; :func:`load_sizes` reads the shipped
table (``metric``, ``trunnion``: ``shock_sizes.toml`` next to this module,
with its source) or a file of one's own.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

from ..errors import UsageError
from ..fileio import loads_nested, read_text

__all__ = ["parse_size", "load_sizes", "SIZES_FILE", "STANDARDS", "format_size"]

#: The shipped table of standard sizes.
SIZES_FILE = Path(__file__).with_name("shock_sizes.toml")
#: Names of the shipped standards.
STANDARDS = ("metric", "trunnion")


def format_size(e2e: float, stroke: float) -> str:
    """``210x55``, ``210x52.5``."""
    return f"{e2e:g}x{stroke:g}"


def parse_size(text: str) -> tuple[float, float]:
    """``"210x55"`` -> ``(210.0, 55.0)`` (eye-to-eye, stroke; mm); one-line error if malformed."""
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*[xX]\s*([0-9]+(?:\.[0-9]*)?)\s*", str(text))
    if not m:
        raise UsageError(f"shock size {text!r} must be EYE_TO_EYExSTROKE in mm, e.g. 210x55")
    return _checked(float(m.group(1)), float(m.group(2)), f"shock size {text!r}")


def _checked(e2e: float, stroke: float, what: str) -> tuple[float, float]:
    if not (math.isfinite(e2e) and math.isfinite(stroke) and 0 < stroke < e2e <= 1e4):
        raise UsageError(f"{what}: need 0 < stroke < eye-to-eye <= 10000 mm")
    return e2e, stroke


def load_sizes(spec: str) -> tuple[tuple[float, float], ...]:
    """Sizes of a shipped standard (``metric``, ``trunnion``) or of a TOML file.

    A file holds one or more tables each with ``sizes = [[eye_to_eye, stroke], ...]``
    (mm), as the shipped ``shock_sizes.toml`` does; every table's sizes are used.
    """
    path = SIZES_FILE if spec in STANDARDS else Path(spec)
    if not path.exists() and not path.is_symlink():
        raise UsageError(f"--shock-sizes {spec}: neither {' nor '.join(STANDARDS)} nor a file")
    text = read_text(path, what="shock-sizes file")  # a regular file only (a FIFO is refused at once), 1 MiB
    try:
        data = loads_nested(tomllib.loads, text, where=path)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: cannot read shock sizes ({exc})") from None
    tables = [data[spec]] if spec in STANDARDS else [t for t in data.values() if isinstance(t, dict)]
    out: list[tuple[float, float]] = []
    for t in tables:
        for k, pair in enumerate(t.get("sizes", []), 1):
            if not (isinstance(pair, list) and len(pair) == 2
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)):
                raise UsageError(f"{path}: size {k} must be [eye_to_eye, stroke] in mm, not {pair!r}")
            out.append(_checked(float(pair[0]), float(pair[1]), f"{path}: size {k}"))
    if not out:
        raise UsageError(f"{path}: no shock sizes (a table with sizes = [[eye_to_eye, stroke], ...])")
    return tuple(dict.fromkeys(out))
