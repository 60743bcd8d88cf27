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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TYPE_CHECKING

import numpy as np

from .curves import CURVE_NAMES, UNITS, Curves, RearState, rear_curves, rear_state
from .errors import UsageError
from .fileio import atomic_write_text, json_safe
from .geometry import fork_mode
from .jsonio import dumps
from .kinematics.solution import Solution
from .options import Attitude, SprocketRadius, check_count
from .kinematics.solver import solve, stroke_grid
from .plot import draw_bike, plot_analyses, plot_curve
from .report import summary_table

if TYPE_CHECKING:
    from .bike import Bike

__all__ = ["CURVE_NAMES", "Curves", "Analysis", "analyze", "curves_from_solution", "leverage_extremes"]


def curves_from_solution(bike, sol: Solution, *, gear: tuple[int, int], attitude: str = "level",
                         topout: Solution | None = None, radius: str = "exact", fork: str | None = None,
                         travel: float | None = None, gearbox_ratio=None) -> Curves:
    """Every curve from solved positions (the pipeline of :func:`linkage.curves.rear_curves`).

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
    radius : {"exact", "approx"}
        Sprocket pitch radius convention.
    fork : {"top", "sag", "follow"}, optional
        Fork mode (default: ``sag`` with a ``[fork]`` table, else ``top``).
    travel : float, optional
        Total rear wheel travel (mm), for ``follow`` when ``sol`` does not
        reach the full stroke.
    gearbox_ratio : float, optional
        One of the bike's gearbox ratios (default the first; see :func:`analyze`).

    Returns
    -------
    Curves
        Shape (N,) each.
    """
    Attitude.parse(attitude)
    if topout is None and sol.stroke[0] != 0.0:
        raise UsageError("the first stroke sample must be 0 (top-out) or a top-out solution given")
    state = rear_state(bike, sol, topout=topout, fork=fork, travel=travel)
    ratio = bike.drivetrain.gearbox_ratio(gearbox_ratio) if bike.drivetrain.gearbox_ratios else None
    return rear_curves(bike, state, gear=gear, attitude=attitude, radius=radius, gearbox_ratio=ratio)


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
        ``{"gear": [ring, cog], "anti_squat": %, "pedal_kickback": deg,
        "chain_growth": mm}`` at sag, and the same keys with ``_end`` at the
        end of travel (full stroke), for every chainring x cog (and, with a
        gearbox, ``"gearbox_ratio"`` for every ratio).
    radius : str
        Sprocket pitch radius convention.
    gearbox_ratio : float or None
        Crank turns per output-sprocket turn of the curves; None without a gearbox.
    fork : str
        Fork mode (``top``, ``sag`` or ``follow``).
    """

    bike: Bike
    gear: tuple[int, int]
    attitude: str
    solution: Solution
    curves: Curves
    at_sag: dict
    gear_table: list
    radius: str = "exact"
    gearbox_ratio: float | None = None
    fork: str = "top"

    def __repr__(self) -> str:
        return (f"Analysis({self.bike.name!r}, gear={self.gear[0]}x{self.gear[1]}, attitude={self.attitude!r}, "
                f"{self.curves.shock_stroke.size} strokes, travel {self.curves.wheel_travel[-1]:.1f} mm)")

    @property
    def summary(self) -> dict:
        """Travel, the shock, the leverage curve's shape, progression both ways, values at sag, gear table.

        ``progression = 100 (LR0 - LRend) / LR0`` (relative to the start
        value) and ``progression_end_ref = 100 (LR0 - LRend) / LRend``
        (relative to the end value).  ``leverage_ratio_min``/``_max`` and the
        wheel travel and shock stroke where they occur come from
        :func:`leverage_extremes`; ``leverage_ratio_monotonic`` says whether
        the ratio only falls or only rises over the stroke.
        """
        c = self.curves
        lr = c.leverage_ratio
        ext = leverage_extremes(c.shock_stroke, c.wheel_travel, lr)
        return {
            "wheel_travel": float(c.wheel_travel[-1]),
            "shock_stroke": float(self.bike.shock.stroke),
            "eye_to_eye": float(self.bike.shock.eye_to_eye),
            "sag": float(self.bike.shock.sag),
            "leverage_ratio_start": float(lr[0]),
            "leverage_ratio_sag": float(self.at_sag["leverage_ratio"]),
            "leverage_ratio_end": float(lr[-1]),
            **{f"leverage_ratio_{k}": v for k, v in ext.items()},
            "progression": float(100.0 * (lr[0] - lr[-1]) / lr[0]),
            "progression_end_ref": float(100.0 * (lr[0] - lr[-1]) / lr[-1]),
            "at_sag": dict(self.at_sag),
            "gears": [dict(row) for row in self.gear_table],
        }

    # -- outputs (edges)
    def _document(self) -> dict:
        doc: dict[str, Any] = {"bike": self.bike.name, "gear": list(self.gear), "attitude": self.attitude,
                               "fork": self.fork, "sprocket_radius": self.radius}
        if self.gearbox_ratio is not None:
            doc["gearbox_ratio"] = self.gearbox_ratio
        doc.update({"summary": self.summary, "curves": self.curves.as_dict()})
        return doc

    def to_json_dict(self) -> dict:
        """The JSON document of ``linkage analyze --format json`` (NaN as None, arrays as lists)."""
        doc = self._document()
        doc["curves"] = {k: v.tolist() for k, v in doc["curves"].items()}
        return json_safe(doc)

    def to_json(self) -> str:
        """The JSON text of :meth:`to_json_dict`, written by :func:`linkage.jsonio.dumps`."""
        return dumps(self._document())

    def to_csv(self) -> str:
        """One column per curve, one row per stroke sample; undefined values empty."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        names = list(self.curves.as_dict())  # CURVE_NAMES, then the geometry curves when present
        writer.writerow([f"{n} ({UNITS[n]})" if UNITS[n] else n for n in names])
        cols = [self.curves.as_dict()[n] for n in names]
        for row in zip(*cols):
            writer.writerow(["" if not math.isfinite(x) else repr(float(x)) for x in row])
        return buf.getvalue()

    def to_table(self) -> str:
        """A human-readable summary table."""
        return summary_table(self)

    def write(self, path: str | Path, *, format: str = "json") -> Path:
        """Write JSON or CSV to ``path`` atomically."""
        text = {"json": self.to_json, "csv": self.to_csv, "table": self.to_table}[format]()
        return atomic_write_text(path, text)

    def plot(self, *, axes=None, **kwargs):
        """Draw the publication figure (see :func:`linkage.plot.plot_analyses`); returns the axes."""
        return plot_analyses([self], axes=axes, **kwargs)

    def plot_curve(self, name: str, *, ax=None, **kwargs):
        """Plot curve ``name`` against wheel travel on ``ax`` (new axes if None); returns the axes."""
        if name not in self.curves:
            raise UsageError(f"unknown curve {name!r} (choose from {', '.join(self.curves)})")
        return plot_curve(self, name, ax=ax, **kwargs)

    def draw(self, *, k: int = 0, ax=None, **kwargs):
        """Draw the linkage at stroke sample ``k`` on ``ax``; returns the axes."""
        return draw_bike(self.bike, self.solution.points[k], ax=ax, **kwargs)


def analyze(bike, *, gear=None, steps: int = 201, attitude: str = "level", radius: str = "exact",
            gearbox_ratio=None, fork: str | None = None) -> Analysis:
    """Solve ``bike`` over its stroke and compute every curve.

    Parameters
    ----------
    bike : Bike
    gear : str or (int, int), optional
        ``"32x24"``; default: the first chainring with the middle cog.
    steps : int
        Stroke samples, uniform from 0 to the full stroke.
    attitude : {"level", "pitch"}
    radius : {"exact", "approx"}
        Sprocket pitch radius: ``p / (2 sin(pi/N))`` (default) or ``N p / (2 pi)``.
    gearbox_ratio : float, optional
        One of the bike's ``[drivetrain] gearbox_ratios`` (crank turns per
        output-sprocket turn; default the first); only pedal kickback depends on it.
    fork : {"top", "sag", "follow"}, optional
        Fork mode for the pitch attitude and the geometry curves (default:
        ``sag`` with a ``[fork]`` table, else ``top``); the level attitude
        ignores it.

    Returns
    -------
    Analysis
        With the geometry curves (``head_angle``, ``bb_height``, ...) when
        the bike has ``[geometry]``.

    Examples
    --------
    >>> import linkage
    >>> a = linkage.analyze(linkage.examples.load("horst"), gear="32x24")
    >>> a.gear
    (32, 24)
    >>> s = a.summary
    >>> print(f"travel {s['wheel_travel']:.1f} mm, leverage ratio at sag {s['leverage_ratio_sag']:.2f}")
    travel 146.1 mm, leverage ratio at sag 2.72
    """
    Attitude.parse(attitude)
    SprocketRadius.parse(radius)
    steps = check_count("steps", steps)
    gear = bike.gear(gear)
    ratio = bike.drivetrain.gearbox_ratio(gearbox_ratio)
    fork = fork_mode(bike, fork)
    grid = stroke_grid(bike, int(steps))
    sag = bike.shock.sag_stroke
    sol_all = solve(bike, np.append(grid, sag))
    state = rear_state(bike, sol_all, fork=fork)
    curves_all = rear_curves(bike, state, gear=gear, attitude=attitude, radius=radius, gearbox_ratio=ratio)
    sol = _take(sol_all, slice(0, -1))
    curves = curves_all.take(slice(0, -1))
    at_sag = curves_all.at(-1)
    table = _gear_table(bike, state, attitude, radius)
    return Analysis(bike, gear, attitude, sol, curves, at_sag, table, radius,
                    ratio if bike.drivetrain.gearbox_ratios else None, fork)


def _gear_table(bike, state, attitude: str, radius: str) -> list[dict]:
    """Anti-squat, kickback and chain growth for every gear (and gearbox ratio), vectorised.

    At sag (the state's last sample) and at the end of travel (the sample
    before it: the full stroke of the grid), keys ``anti_squat``,
    ``pedal_kickback``, ``chain_growth`` and the same with ``_end``.
    """
    two: dict = {k: (v if v is None else v[[-1, -2]]) for k, v in vars(state).items()}
    ends = RearState(**two)
    d = bike.drivetrain
    fields = ("anti_squat", "pedal_kickback", "chain_growth")

    def rows(c, k):
        return {**{f: float(getattr(c, f)[k, 0]) for f in fields},
                **{f"{f}_end": float(getattr(c, f)[k, 1]) for f in fields}}

    if d.gearbox_ratios:
        rings, cogs, ratios = (a.ravel() for a in np.meshgrid(d.chainrings, d.cogs, d.gearbox_ratios, indexing="ij"))
        c = rear_curves(bike, ends, gear=(rings[:, None], cogs[:, None]), attitude=attitude, radius=radius,
                        gearbox_ratio=ratios[:, None])
        return [{"gear": [int(r), int(g)], "gearbox_ratio": float(i), **rows(c, k)}
                for k, (r, g, i) in enumerate(zip(rings, cogs, ratios))]
    rings, cogs = (a.ravel() for a in np.meshgrid(d.chainrings, d.cogs, indexing="ij"))
    c = rear_curves(bike, ends, gear=(rings[:, None], cogs[:, None]), attitude=attitude, radius=radius)
    return [{"gear": [int(r), int(g)], **rows(c, k)} for k, (r, g) in enumerate(zip(rings, cogs))]


#: A leverage curve that turns back by less than this fraction of its range (max - min) is still monotonic.
MONOTONIC_TOLERANCE = 1e-3


def leverage_extremes(stroke, travel, lr) -> dict:
    """Minimum and maximum of a leverage curve, where they occur, and whether it is monotonic.

    Parameters
    ----------
    stroke, travel, lr : ndarray, shape (N,)
        Shock stroke (mm, increasing), wheel travel (mm) and leverage ratio
        (its exact derivative ``d travel / d stroke``) at the samples.

    Returns
    -------
    dict
        ``min``, ``min_travel``, ``min_stroke``, ``max``, ``max_travel``,
        ``max_stroke`` (ratio, mm, mm) and ``monotonic`` (bool).  An extreme
        at an end sample is that sample; an interior one is the vertex of the
        parabola through the extreme sample and its two neighbours, with the
        wheel travel there from the cubic Hermite interpolant of travel and
        its derivative.  Monotonic: the ratio only falls, or only rises,
        to within :data:`MONOTONIC_TOLERANCE` of its range (``max - min``):
        no sample lies more than that above the lowest sample before it (a
        falling curve), or below the highest (a rising one).  A smaller
        uptick is not a turn.
    """
    s, w, r = (np.asarray(a, dtype=float) for a in (stroke, travel, lr))
    out: dict = {}
    for name, k in (("min", int(np.argmin(r))), ("max", int(np.argmax(r)))):
        value, at_s, at_w = float(r[k]), float(s[k]), float(w[k])
        if 0 < k < r.size - 1:
            at_s, value = _vertex(s[k - 1:k + 2], r[k - 1:k + 2])
            j = k - 1 if at_s < s[k] else k
            at_w = _hermite(s[j], s[j + 1], w[j], w[j + 1], r[j], r[j + 1], at_s)
        out[name], out[f"{name}_travel"], out[f"{name}_stroke"] = value, at_w, at_s
    tol = MONOTONIC_TOLERANCE * float(np.max(r) - np.min(r))
    rise = float(np.max(r - np.minimum.accumulate(r)))  # the largest climb above a low point before it
    fall = float(np.max(np.maximum.accumulate(r) - r))  # the largest drop below a high point before it
    out["monotonic"] = bool(rise <= tol or fall <= tol)
    return out


def _vertex(x, y) -> tuple[float, float]:
    """Vertex (x, y) of the parabola through three points; the middle point if they are collinear."""
    (x0, x1, x2), (y0, y1, y2) = x, y
    d0, d1 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    a = (d1 - d0) / (x2 - x0)
    if a == 0.0:
        return float(x1), float(y1)
    b = d0 - a * (x0 + x1)
    xv = float(np.clip(-b / (2 * a), x0, x2))
    return xv, float(y0 + (xv - x0) * (d0 + a * (xv - x1)))


def _hermite(x0, x1, y0, y1, m0, m1, x) -> float:
    """Cubic Hermite interpolant of values y and slopes m at x0, x1, evaluated at x."""
    h = x1 - x0
    t = (x - x0) / h
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    return float(h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1)


def _take(sol: Solution, index) -> Solution:
    return Solution(sol.stroke[index], sol.points[index], sol.velocities[index], sol.omega[index],
                    sol.point_names, sol.body_names)
