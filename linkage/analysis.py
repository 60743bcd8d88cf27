"""Kinematic curves over the stroke, and their summary.

:func:`analyze` is the library's main entry point: bike -> solved positions
over the stroke -> :class:`Curves` -> :class:`Analysis` (summary, gear
table, JSON/CSV writers, plotting).  Everything here is pure computation;
writing files and plotting are thin methods at the edge.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from . import anti_squat as _as
from .kinematics.axle import leverage_ratio, rearward_travel, wheel_travel
from .chain import chain_growth, chain_line, pedal_kickback, sprocket_radius
from .errors import UsageError
from .fileio import json_safe
from .kinematics.instant_centre import instant_centre
from .kinematics.solver import Solution, solve, stroke_grid

__all__ = ["CURVE_NAMES", "Curves", "Analysis", "analyze", "curves_from_solution"]

CURVE_NAMES = ("shock_stroke", "wheel_travel", "axle_x", "axle_y", "leverage_ratio", "ic_x", "ic_y",
               "chain_growth", "pedal_kickback", "anti_squat", "anti_rise")

UNITS = {"shock_stroke": "mm", "wheel_travel": "mm", "axle_x": "mm", "axle_y": "mm", "leverage_ratio": "",
         "ic_x": "mm", "ic_y": "mm", "chain_growth": "mm", "pedal_kickback": "deg", "anti_squat": "%",
         "anti_rise": "%"}


@dataclass(frozen=True)
class Curves:
    """Every kinematic curve as a function of shock stroke; each an ndarray of shape (N,).

    NaN marks an undefined value: ``ic_x``/``ic_y`` where the instant centre
    is at infinity, anti-squat/anti-rise where the axle moves along the
    ground (no load-transfer work).  JSON and CSV write them as null/empty.
    """

    shock_stroke: np.ndarray
    wheel_travel: np.ndarray
    axle_x: np.ndarray
    axle_y: np.ndarray
    leverage_ratio: np.ndarray
    ic_x: np.ndarray
    ic_y: np.ndarray
    chain_growth: np.ndarray
    pedal_kickback: np.ndarray
    anti_squat: np.ndarray
    anti_rise: np.ndarray

    def as_dict(self) -> dict[str, np.ndarray]:
        """Curves by name, in :data:`CURVE_NAMES` order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def at(self, k: int) -> dict[str, float]:
        """Values of every curve at sample ``k``."""
        return {name: float(v[k]) for name, v in self.as_dict().items()}


def curves_from_solution(bike, sol: Solution, *, gear: tuple[int, int], attitude: str = "level",
                         topout: Solution | None = None) -> Curves:
    """Compute every curve from solved positions.

    Parameters
    ----------
    bike : Bike
    sol : Solution
        Solved positions; when ``topout`` is not given, sample 0 must be s = 0.
    gear : (int, int)
        Chainring and cog teeth.
    attitude : {"level", "pitch"}
    topout : Solution, optional
        The solution at s = 0 (reference for travel, chain growth, kickback).
    """
    if attitude not in _as.ATTITUDES:
        raise UsageError(f"unknown attitude {attitude!r} (choose from {', '.join(_as.ATTITUDES)})")
    if topout is None:
        if sol.stroke[0] != 0.0:
            raise UsageError("the first stroke sample must be 0 (top-out) or a top-out solution given")
        topout = sol
    w = bike.wheels
    ring, cog = gear
    r_ring = sprocket_radius(ring, bike.drivetrain.pitch)
    r_cog = sprocket_radius(cog, bike.drivetrain.pitch)
    axle = sol[w.rear_axle]
    v = sol.velocity(w.rear_axle)
    axle0 = topout[w.rear_axle][0]
    ic = instant_centre(axle, v, sol.body_omega(bike.axle_body.name))
    line = chain_line(axle, r_ring, r_cog)
    line0 = chain_line(axle0, r_ring, r_cog)
    growth = chain_growth(line, line0, r_ring, r_cog)
    kick = pedal_kickback(growth, rearward_travel(axle, axle0), r_ring, r_cog, w.rear_radius)
    gr = _as.ground(axle, bike.point(w.front_axle), w.rear_radius, w.front_radius, bike.mass_centre,
                    attitude=attitude)
    squat = _as.anti_squat(v, line.direction, gr, r_cog, w.rear_radius)
    rise = _as.anti_rise(axle, v, sol.body_omega(bike.brake_link), gr)
    return Curves(shock_stroke=sol.stroke.copy(), wheel_travel=wheel_travel(axle, axle0), axle_x=axle[..., 0].copy(),
                  axle_y=axle[..., 1].copy(), leverage_ratio=leverage_ratio(v).copy(), ic_x=ic[..., 0], ic_y=ic[..., 1],
                  chain_growth=growth, pedal_kickback=kick, anti_squat=squat, anti_rise=rise)


@dataclass(frozen=True)
class Analysis:
    """The result of :func:`analyze`.

    Attributes
    ----------
    bike : Bike
    gear : (int, int)
    attitude : str
    solution : Solution
        Positions over the stroke grid, shape (N, n, 2).
    curves : Curves
        Every curve over the stroke grid, shape (N,).
    at_sag : dict
        Every curve's value at the sag stroke (computed there exactly).
    gear_table : list of dict
        ``{"gear": [ring, cog], "anti_squat": %, "pedal_kickback": deg}`` at sag
        for every chainring x cog.
    """

    bike: object
    gear: tuple[int, int]
    attitude: str
    solution: Solution
    curves: Curves
    at_sag: dict
    gear_table: list

    @property
    def summary(self) -> dict:
        """Travel, leverage ratio at start/sag/end, progression, values at sag, gear table."""
        lr = self.curves.leverage_ratio
        return {
            "wheel_travel": float(self.curves.wheel_travel[-1]),
            "shock_stroke": float(self.bike.shock.stroke),
            "sag": float(self.bike.shock.sag),
            "leverage_ratio_start": float(lr[0]),
            "leverage_ratio_sag": float(self.at_sag["leverage_ratio"]),
            "leverage_ratio_end": float(lr[-1]),
            "progression": float(100.0 * (lr[0] - lr[-1]) / lr[0]),
            "at_sag": dict(self.at_sag),
            "gears": [dict(row) for row in self.gear_table],
        }

    # -- outputs (edges)
    def to_json_dict(self) -> dict:
        """The JSON document of ``linkage analyze --format json`` (NaN as None)."""
        return json_safe({"bike": self.bike.name, "gear": list(self.gear), "attitude": self.attitude,
                             "summary": self.summary,
                             "curves": {k: v.tolist() for k, v in self.curves.as_dict().items()}})

    def to_json(self) -> str:
        """The JSON text of ``linkage analyze --format json`` (the same document as :meth:`to_json_dict`)."""
        from .jsonio import dumps

        return dumps({"bike": self.bike.name, "gear": list(self.gear), "attitude": self.attitude,
                      "summary": self.summary, "curves": self.curves.as_dict()})

    def to_csv(self) -> str:
        """One column per curve, one row per stroke sample; undefined values empty."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow([f"{n} ({UNITS[n]})" if UNITS[n] else n for n in CURVE_NAMES])
        cols = [self.curves.as_dict()[n] for n in CURVE_NAMES]
        for row in zip(*cols):
            writer.writerow(["" if not math.isfinite(x) else repr(float(x)) for x in row])
        return buf.getvalue()

    def to_table(self) -> str:
        """A human-readable summary table."""
        from .report import summary_table

        return summary_table(self)

    def write(self, path: str | Path, *, format: str = "json") -> Path:
        """Write JSON or CSV to ``path`` atomically."""
        from .fileio import atomic_write_text

        text = {"json": self.to_json, "csv": self.to_csv, "table": self.to_table}[format]()
        return atomic_write_text(path, text)

    def plot(self, *, axes=None, **kwargs):
        """Draw the publication figure (see :func:`linkage.plot.plot_analyses`); returns the axes."""
        from .plot import plot_analyses

        return plot_analyses([self], axes=axes, **kwargs)

    def plot_curve(self, name: str, *, ax=None, **kwargs):
        """Plot curve ``name`` against wheel travel on ``ax`` (new axes if None); returns the axes."""
        if name not in CURVE_NAMES:
            raise UsageError(f"unknown curve {name!r} (choose from {', '.join(CURVE_NAMES)})")
        from .plot import plot_curve

        return plot_curve(self, name, ax=ax, **kwargs)

    def draw(self, *, k: int = 0, ax=None, **kwargs):
        """Draw the linkage at stroke sample ``k`` on ``ax``; returns the axes."""
        from .plot import draw_bike

        return draw_bike(self.bike, self.solution.points[k], ax=ax, **kwargs)


def analyze(bike, *, gear=None, steps: int = 201, attitude: str = "level") -> Analysis:
    """Solve ``bike`` over its stroke and compute every curve.

    Parameters
    ----------
    bike : Bike
    gear : str or (int, int), optional
        ``"32x24"``; default: the first chainring with the middle cog.
    steps : int
        Stroke samples, uniform from 0 to the full stroke.
    attitude : {"level", "pitch"}

    Returns
    -------
    Analysis
    """
    if attitude not in _as.ATTITUDES:
        raise UsageError(f"unknown attitude {attitude!r} (choose from {', '.join(_as.ATTITUDES)})")
    if isinstance(steps, bool) or int(steps) != steps or not 2 <= int(steps) <= 1_000_000:
        raise UsageError(f"steps must be an integer from 2 to 1000000, not {steps}")
    gear = bike.gear(gear)
    grid = stroke_grid(bike, int(steps))
    sag = bike.shock.sag_stroke
    sol_all = solve(bike, np.append(grid, sag))
    curves_all = curves_from_solution(bike, sol_all, gear=gear, attitude=attitude)
    sol = _take(sol_all, slice(0, -1))
    sag_sol = _take(sol_all, slice(-1, None))
    curves = Curves(**{k: v[:-1] for k, v in curves_all.as_dict().items()})
    at_sag = curves_all.at(-1)
    table = _gear_table(bike, sag_sol, sol, attitude)
    return Analysis(bike, gear, attitude, sol, curves, at_sag, table)


def _gear_table(bike, sag_sol: Solution, top: Solution, attitude: str) -> list[dict]:
    """Anti-squat and kickback at sag for every chainring x cog, vectorised over gears."""
    w = bike.wheels
    rings, cogs = np.meshgrid(bike.drivetrain.chainrings, bike.drivetrain.cogs, indexing="ij")
    r_ring = sprocket_radius(rings.ravel(), bike.drivetrain.pitch)
    r_cog = sprocket_radius(cogs.ravel(), bike.drivetrain.pitch)
    axle, v = sag_sol[w.rear_axle][0], sag_sol.velocity(w.rear_axle)[0]
    axle0 = top[w.rear_axle][0]
    line = chain_line(axle, r_ring, r_cog)
    growth = chain_growth(line, chain_line(axle0, r_ring, r_cog), r_ring, r_cog)
    kick = pedal_kickback(growth, rearward_travel(axle, axle0), r_ring, r_cog, w.rear_radius)
    gr = _as.ground(axle, bike.point(w.front_axle), w.rear_radius, w.front_radius, bike.mass_centre,
                    attitude=attitude)
    squat = _as.anti_squat(v, line.direction, gr, r_cog, w.rear_radius)
    return [{"gear": [int(r), int(c)], "anti_squat": float(a), "pedal_kickback": float(k)}
            for r, c, a, k in zip(rings.ravel(), cogs.ravel(), squat, kick)]


def _take(sol: Solution, index) -> Solution:
    return Solution(sol.stroke[index], sol.points[index], sol.velocities[index], sol.omega[index],
                    sol.point_names, sol.body_names)
