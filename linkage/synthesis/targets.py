"""Curve targets: a whole curve against wheel travel, with a tolerance, as a band over the travel.

``--target-curve leverage_ratio=FILE.csv:0.05`` asks that the design's
leverage ratio stay within 0.05 of the curve in ``FILE.csv`` at every
wheel travel the file gives.  The file has two columns, wheel travel (mm,
increasing) and the value (in the curve's unit: a ratio, %, deg); a first
line that is not numbers is a header.  Curves: ``leverage_ratio``,
``anti_squat``, ``anti_rise``, ``kickback`` (pedal kickback, deg) and any
other of :data:`linkage.curves.CURVE_NAMES` but the stroke and travel.

The metric is the design's curve, linearly interpolated at each target
travel, minus the target there; the band is ``-tol .. tol`` on every one
of those points (a design whose travel ends before the target's last
travel misses the band there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..curves import CURVE_NAMES, UNITS
from ..errors import UsageError
from ..fileio import read_text
from .metrics import Metric, deviation, did_you_mean
from .search import Band

__all__ = ["CurveBand", "parse_curve_target", "read_curve", "deviation", "CURVE_ALIASES"]

#: Short names of curves.
CURVE_ALIASES = {"kickback": "pedal_kickback"}


def read_curve(path) -> tuple[np.ndarray, np.ndarray]:
    """Wheel travel (mm) and values of a two-column CSV file; one-line errors naming the file and line."""
    path = Path(path)
    lines = read_text(path, what="curve file").splitlines()  # a regular file only: a FIFO is refused at once
    rows: list[list[float]] = []
    for k, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        cells = [c.strip() for c in text.replace(";", ",").split(",")]
        try:
            values = [float(c) for c in cells]
        except ValueError:
            if not rows and k == next(i for i, raw in enumerate(lines, 1) if raw.strip()):
                continue  # a header line
            raise UsageError(f"{path}:{k}: need two numbers, wheel travel and value, not {line.strip()!r}") from None
        if len(values) != 2 or not all(math.isfinite(v) for v in values):
            raise UsageError(f"{path}:{k}: need two finite numbers, wheel travel and value, not {line.strip()!r}")
        rows.append(values)
    if len(rows) < 2:
        raise UsageError(f"{path}: a curve needs at least two points")
    arr = np.array(rows)
    if not np.all(np.diff(arr[:, 0]) > 0):
        raise UsageError(f"{path}: wheel travel must increase down the file")
    return arr[:, 0], arr[:, 1]


@dataclass(frozen=True)
class CurveBand(Band):
    """A band around a target curve: the metric (design minus target at each target travel) in ``-tol .. tol``."""

    def shown_values(self, values: np.ndarray) -> np.ndarray:
        """The design's curve at the target travels (the deviation plus the target)."""
        return np.asarray(values, dtype=float) + np.asarray(self.metric.target[1])

    def edges_at(self, i: int) -> tuple[float, float]:
        """The target at its ``i``-th travel, plus and minus the tolerance."""
        t = float(self.metric.target[1][i])
        return t + self.lo, t + self.hi

    def __str__(self) -> str:
        return self.curve


def parse_curve_target(text: str, bike=None, *, base=None) -> CurveBand:
    """``CURVE=FILE.csv:TOL`` as a :class:`CurveBand` (``base``: the folder a relative FILE is read from)."""
    name, eq, rest = str(text).partition("=")
    file, colon, tol_s = rest.rpartition(":")
    if not eq or not colon or not file:
        raise UsageError(f"curve target {text!r} must be CURVE=FILE.csv:TOL, e.g. leverage_ratio=lr.csv:0.05")
    name = CURVE_ALIASES.get(name.strip(), name.strip())
    allowed = [c for c in CURVE_NAMES if c not in ("shock_stroke", "wheel_travel")]
    if name not in allowed:
        raise UsageError(f"curve target {text!r}: unknown curve {name!r}{did_you_mean(name, allowed)} "
                         f"(choose from {', '.join(allowed)}, kickback)")
    try:
        tol = float(tol_s)
    except ValueError:
        raise UsageError(f"curve target {text!r}: TOL must be a number, not {tol_s!r}") from None
    if not (math.isfinite(tol) and tol > 0):
        raise UsageError(f"curve target {text!r}: TOL must be positive")
    path = Path(file)
    if not path.is_absolute() and base is not None and not path.exists():
        path = Path(base) / path
    travel, values = read_curve(path)
    spec = f"{name}={path.resolve()}:{tol:g}"
    metric = Metric(f"curve:{spec}", name, "curve", target=(tuple(travel.tolist()), tuple(values.tolist())))
    assert UNITS.get(name) is not None
    return CurveBand(metric, -tol, tol, curve=spec)
