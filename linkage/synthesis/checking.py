"""Designs that remember: re-evaluating a written design's ``[design]`` table band by band.

``linkage optimize --out`` writes, with each design, a ``[design]`` table of
what the search was asked (targets, gear, attitude, fork, steps, shock size,
seed, the version of linkage).  :func:`check_design` measures the bike file
as it is now under those same conditions and says, for every band, whether
it still holds and by how much (the margin, in the band's unit: positive
inside, negative outside).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass

import numpy as np

from ..errors import BikeFileError
from ..fileio import json_safe
from . import make_problem
from .designs import REASONS, evaluate_designs
from .search import parse_band, shown
from .shocks import format_size
from .targets import parse_curve_target

__all__ = ["BandCheck", "CheckResult", "check_design", "read_design_table"]


@dataclass(frozen=True)
class BandCheck:
    """One band of a checked design.

    Attributes
    ----------
    band : str
    value : float
        The metric (its worst cog for ``:all_gears``; the worst travel sample of a curve target).
    lo, hi : float
    unit : str
    margin : float
        To the nearer edge, in ``unit``: positive inside, negative outside.
    """

    band: str
    value: float
    lo: float
    hi: float
    unit: str
    margin: float

    @property
    def holds(self) -> bool:
        """Whether the band holds."""
        return self.margin >= 0


@dataclass(frozen=True)
class CheckResult:
    """A design re-evaluated: each band, feasibility, and whether the shock is still the recorded one."""

    name: str
    bands: tuple
    reason: str
    shock: str
    recorded_shock: str

    @property
    def holds(self) -> bool:
        """Every band holds, the design is feasible and the shock is the recorded one."""
        return (all(b.holds for b in self.bands) and self.reason == "feasible"
                and (not self.recorded_shock or self.shock == self.recorded_shock))

    def to_table(self) -> str:
        """Band by band, as aligned text."""
        lines = [f"{self.name}: {'every band holds' if self.holds else 'BROKEN'}"]
        for b in self.bands:
            unit = f" {b.unit}" if b.unit else ""
            lines.append(f"  {'ok    ' if b.holds else 'BROKEN'} {b.band:<36} {shown(b.value, b.lo, b.hi):>10}{unit}"
                         f"  (margin {shown(b.margin, 0.0)}{unit})")
        if self.reason != "feasible":
            lines.append(f"  BROKEN packaging: {self.reason}")
        if self.recorded_shock and self.shock != self.recorded_shock:
            lines.append(f"  BROKEN shock: the file has {self.shock}, the design was {self.recorded_shock}")
        return "\n".join(lines) + "\n"

    def to_json_dict(self) -> dict:
        """Plain data."""
        return json_safe({"bike": self.name, "holds": self.holds, "reason": self.reason, "shock": self.shock,
                          "recorded_shock": self.recorded_shock,
                          "bands": [{"band": b.band, "value": b.value, "lo": b.lo, "hi": b.hi, "unit": b.unit,
                                     "margin": b.margin, "holds": b.holds} for b in self.bands]})


def read_design_table(bike) -> dict:
    """The ``[design]`` table of ``bike``'s file (a one-line error when it has none)."""
    if bike.source is None:
        raise BikeFileError("this bike was not read from a file: no [design] table to check")
    try:
        data = tomllib.loads(bike.source.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise BikeFileError(f"{bike.source}: cannot read ({exc})") from None
    table = data.get("design")
    if not isinstance(table, dict) or not (table.get("targets") or table.get("target_curves")):
        raise BikeFileError(f"{bike.source}: no [design] table with targets to check "
                            "(linkage optimize --out writes one)")
    return table


def check_design(bike, table: dict | None = None) -> CheckResult:
    """Re-evaluate ``bike`` against the bands of its ``[design]`` table (read from its file by default)."""
    table = read_design_table(bike) if table is None else table
    bands = [parse_band(t, bike) for t in table.get("targets", [])]
    if table.get("target_curves"):
        bands += [parse_curve_target(t, bike, base=bike.source.parent if bike.source else None)
                  for t in table["target_curves"]]
    moves = [m for m in table.get("moves", []) if m in bike.point_names] or [bike.shock.eyes[0]]
    metrics = list(dict.fromkeys(b.metric for b in bands))
    problem = make_problem(bike, moves, metrics, gear=table.get("gear"), attitude=table.get("attitude", "level"),
                           fork=table.get("fork"), steps=int(table.get("steps", 101)), span=1e5,
                           shock=(bike.shock.eye_to_eye, bike.shock.stroke), road=table.get("road"),
                           speed=table.get("speed"), ride_duration=table.get("ride_duration"))
    xy = bike.coords[[bike.index(m) for m in moves]][None]
    ev = evaluate_designs(problem, xy, coords=bike.coords[None])
    rows = []
    for b in bands:
        v = np.asarray(ev.values[b.metric.text][0], dtype=float)
        m = b.margins(v)
        worst = int(np.argmin(m)) if m.ndim and m.size else 0
        value = float(np.ravel(b.shown_values(v))[worst])
        lo, hi = b.edges_at(worst)
        rows.append(BandCheck(str(b), value, lo, hi, b.metric.unit, float(np.ravel(m)[worst])))
    shock = format_size(bike.shock.eye_to_eye, bike.shock.stroke)
    return CheckResult(bike.name, tuple(rows), REASONS[int(ev.reason[0])], shock, str(table.get("shock", "")))
