"""Design metrics: named, qualified by where they are taken, and evaluated over batches of designs.

A metric is written ``NAME[@WHERE][:all_gears]``:

* ``NAME`` is any curve of :data:`linkage.curves.CURVE_NAMES` or, for a bike
  with ``[geometry]``, of :data:`linkage.geometry.GEOMETRY_NAMES`
  (``bb_height``, ``head_angle``, ``reach``, ...; taken at a stroke), or a
  whole-stroke metric: ``travel`` (total wheel travel, mm),
  ``progression`` (``100 (LR0 - LRend) / LR0``, %), ``progression_end_ref``
  (``100 (LR0 - LRend) / LRend``, %), ``kickback_end`` (pedal kickback at
  full stroke, deg), ``leverage_ratio_min`` / ``leverage_ratio_max`` (over
  the stroke samples).
* ``WHERE`` is ``sag`` (default), ``top`` (top-out), ``end`` (full stroke),
  or ``gear=RINGxCOG`` for a state metric at sag in that gear; the two
  combine as ``anti_squat@end,gear=32x51``.
* ``:all_gears`` takes the metric in every cog with the chosen chainring;
  a band must then hold in every cog, and a minimised metric is its worst
  cog.

:func:`evaluate` computes metrics for G candidate geometries at once: one
:func:`~linkage.kinematics.solver.solve_batch` over the stroke grid and one
pass of the curve pipeline (:func:`linkage.curves.rear_curves`) per gear.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass

import numpy as np

from ..curves import CURVE_NAMES, UNITS, Curves, rear_curves, rear_state
from ..errors import UsageError
from ..geometry import GEOMETRY_NAMES, compressed_front_axle
from ..kinematics import evaluators
from ..kinematics.kernel import backend

__all__ = ["Metric", "parse_metric", "evaluate", "deviation", "WHOLE_STROKE", "metric_unit", "metrics_help",
           "did_you_mean", "QUALIFIERS"]

#: Whole-stroke metrics and their units.
WHOLE_STROKE = {"travel": "mm", "progression": "%", "progression_end_ref": "%", "kickback_end": "deg",
                "leverage_ratio_min": "", "leverage_ratio_max": "", "comfort_av": "m/s^2"}
#: Metrics of a ride over a road (``linkage ride``), one simulation per design, not of the batch solution.
RIDE_METRICS = ("comfort_av",)
#: Curves that can be taken at a stroke (the stroke itself is not a design metric).
STATE_CURVES = tuple(c for c in CURVE_NAMES if c != "shock_stroke") + GEOMETRY_NAMES
_WHERE = {"top": 0, "end": 1, "sag": 2}  # index into the samples [top-out, full stroke, state]


@dataclass(frozen=True)
class Metric:
    """A parsed metric.

    Attributes
    ----------
    text : str
        As written (``anti_squat@sag:all_gears``).
    name : str
        Curve or whole-stroke metric.
    where : str
        ``top``, ``end`` or ``sag`` (state metrics only).
    gear : (int, int) or None
        A gear of its own (default: the run's gear).
    all_gears : bool
    target : tuple of (tuple of float, tuple of float)
        A curve target (``where == "curve"``): wheel travel (mm) and the
        target values; the metric is then the design's curve minus the
        target, at each target travel (see :mod:`linkage.synthesis.targets`).
    """

    text: str
    name: str
    where: str = "sag"
    gear: tuple[int, int] | None = None
    all_gears: bool = False
    target: tuple = ()

    @property
    def unit(self) -> str:
        """Unit of the metric ("" for a ratio)."""
        return metric_unit(self.name)


#: The qualifiers of a metric, with what they mean.
QUALIFIERS = {"@sag": "at sag (the default)", "@top": "at top-out", "@end": "at full stroke",
              "@gear=RINGxCOG": "at sag in this gear (combines: @end,gear=32x51)",
              ":all_gears": "in every cog of the chainring; a band holds in all, a minimised metric is the worst"}

#: What each whole-stroke metric is.
_WHOLE_TEXT = {"travel": "total wheel travel", "progression": "100 (LR0 - LRend) / LR0",
               "progression_end_ref": "100 (LR0 - LRend) / LRend", "kickback_end": "pedal kickback at full stroke",
               "leverage_ratio_min": "smallest leverage ratio over the stroke",
               "leverage_ratio_max": "largest leverage ratio over the stroke",
               "comfort_av": "ISO 2631-1 weighted acceleration at the saddle over --road at --speed (linkage ride)"}


def metrics_help() -> str:
    """Every metric and qualifier with its unit, as text for ``--help`` and ``--list-metrics``."""
    def unit(name):
        u = metric_unit(name)
        return f"[{u}]" if u else "[ratio]"

    lines = ["metrics at a stroke (NAME[@WHERE][:all_gears]):"]
    for name in STATE_CURVES:
        extra = "  (needs [geometry])" if name in GEOMETRY_NAMES else ""
        lines.append(f"  {name:<22} {unit(name)}{extra}")
    lines.append("whole-stroke metrics (no @WHERE):")
    for name in WHOLE_STROKE:
        lines.append(f"  {name:<22} {unit(name):<8} {_WHOLE_TEXT[name]}")
    lines.append("qualifiers:")
    for q, text in QUALIFIERS.items():
        lines.append(f"  {q:<22} {text}")
    return "\n".join(lines)


def did_you_mean(name: str, options) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``options``, or ""."""
    options = list(options)
    close = difflib.get_close_matches(name, options, n=1, cutoff=0.5)
    if not close:
        close = [o for o in options if o.startswith(name) or name.startswith(o)][:1]
    return f" (did you mean {close[0]!r}?)" if close else ""


def metric_unit(name: str) -> str:
    """Unit of a curve or whole-stroke metric."""
    return WHOLE_STROKE.get(name, UNITS.get(name, ""))


def parse_metric(text: str, bike=None) -> Metric:
    """Parse ``NAME[@WHERE][:all_gears]`` (see the module docstring); one-line error if malformed."""
    raw = str(text).strip()
    body, all_gears = raw, False
    if body.endswith(":all_gears"):
        body, all_gears = body[: -len(":all_gears")], True
    name, _, quals = body.partition("@")
    if name not in STATE_CURVES and name not in WHOLE_STROKE:
        raise UsageError(f"unknown metric {name!r} in {raw!r}{did_you_mean(name, (*STATE_CURVES, *WHOLE_STROKE))} "
                         f"(choose from {', '.join((*STATE_CURVES, *WHOLE_STROKE))}; see --list-metrics)")
    where, gear, placed = "sag", None, False
    for q in filter(None, (part.strip() for part in quals.split(","))):
        if q in _WHERE:
            where, placed = q, True
        elif q.startswith("gear="):
            m = re.fullmatch(r"gear=(\d+)x(\d+)", q)
            if not m:
                raise UsageError(f"metric {raw!r}: a gear is written gear=RINGxCOG, e.g. gear=32x51")
            gear = (int(m.group(1)), int(m.group(2)))
            if bike is not None:
                bike.gear(gear)
        else:
            raise UsageError(f"metric {raw!r}: unknown qualifier {q!r} (use @sag, @top, @end, @gear=RxC)")
    if name in GEOMETRY_NAMES and bike is not None and bike.geometry is None:
        where = f"{bike.source}: " if bike.source else ""
        raise UsageError(f"{where}metric {raw!r} needs a [geometry] table in the bike file")
    if name in WHOLE_STROKE and placed:
        raise UsageError(f"metric {raw!r}: {name} is a whole-stroke metric; it takes no @{where}")
    if all_gears and gear is not None:
        raise UsageError(f"metric {raw!r}: give either gear=RxC or :all_gears, not both")
    return Metric(raw, name, where, gear, all_gears)


def evaluate(bike, sol, metrics, *, gear, attitude: str = "level", front=None, fork: str | None = None,
             front_points=None) -> dict[str, np.ndarray]:
    """Every metric for a batch solution.

    Parameters
    ----------
    bike : Bike
    sol : BatchSolution
        Shape (G, N, k, 2) with strokes ``[0 .. full stroke, state]`` (the
        state last, full stroke second to last) and the rear axle among its
        points.
    metrics : sequence of Metric
    gear : (int, int)
        The run's gear.
    attitude : {"level", "pitch"}
    front : ndarray, shape (G, 2), optional
        Front axle of each geometry (default: from ``sol`` or as drawn).
    fork : {"top", "sag", "follow"}, optional
        Fork mode of the pitch attitude (default: ``sag`` with ``[fork]``, else ``top``).
    front_points : ndarray, shape (G, 3, 2), optional
        Head tube top, bottom and saddle of each geometry (default: as drawn).

    Returns
    -------
    dict of str -> ndarray
        ``metric.text`` -> values of shape (G,), or (G, ncogs) for
        ``:all_gears``; NaN where a geometry does not assemble.
    """
    front = None if front is None else np.asarray(front)[:, None, :]
    state = rear_state(bike, sol, index=[0, -2, -1], front=front, fork=fork, front_points=front_points)
    geometry = any(m.name in GEOMETRY_NAMES for m in metrics)  # the geometry curves only when a metric is one
    placed = [m for m in metrics if m.where != "curve" and m.name not in RIDE_METRICS]
    # compiled curves go parallel where the batch's solve did (a few samples each, but costlier ones)
    parallel = sol.points.shape[0] * sol.points.shape[1] >= evaluators.SERIAL_SAMPLES
    cache = _per_gear(bike, state, [g for m in placed for g in _gears(m, bike, gear)], attitude=attitude,
                      geometry=geometry, parallel=parallel)

    def curves(g):
        return cache[tuple(g)]

    ia = sol.point_names.index(bike.wheels.rear_axle)
    out = {}
    whole: dict = {}
    for m in [m for m in metrics if m.where == "curve"]:  # curve targets: every stroke sample but the state
        g = m.gear or gear
        if g not in whole:
            every = rear_state(bike, sol, index=slice(0, -1), front=front, fork=fork, front_points=front_points)
            whole[g] = rear_curves(bike, every, gear=g, attitude=attitude, invalid="nan", geometry=geometry)
        out[m.text] = deviation(m, whole[g])
    for m in placed:
        cols = [_one(m, curves(g), sol, ia) for g in _gears(m, bike, gear)]
        out[m.text] = cols[0] if not m.all_gears else np.stack(cols, axis=-1)
    return out


def _gears(m: Metric, bike, gear) -> list:
    """The gears metric ``m`` is measured in: its own, the run's, or (``:all_gears``) every cog with the run's ring."""
    return [m.gear or gear] if not m.all_gears else [(gear[0], c) for c in bike.drivetrain.cogs]


def _per_gear(bike, state, gears, *, attitude: str, geometry: bool, parallel: bool | None = None) -> dict:
    """The curves of ``state`` in each of ``gears``, composed at once (one gear table along a leading axis).

    A dict gear -> mapping of curve name -> array of the state's batch shape.
    With the numba kernel, a plain chain's curves (no geometry curves) are
    composed compiled (:func:`linkage.synthesis._fast.state_curves`), the
    same numbers (``parallel``: see :func:`~linkage.synthesis._fast.state_curves`).
    """
    gears = list(dict.fromkeys(tuple(g) for g in gears))
    if not gears:
        return {}
    if not geometry and not bike.drivetrain.routed and backend() == "numba":  # the same curves compiled
        from ._fast import state_curves

        drawn, compression, points = state.front_end(state.axle.shape[:-1])
        # the ground stands on the drawn front axle level, and on the one at the fork's compression pitched
        front = compressed_front_axle(bike, drawn, compression, points) if attitude == "pitch" else drawn
        return state_curves(bike, state, gears, attitude=attitude, front=front, parallel=parallel)
    if len(gears) == 1:
        return {gears[0]: rear_curves(bike, state, gear=gears[0], attitude=attitude, invalid="nan",
                                      geometry=geometry)}
    lead = (len(gears),) + (1,) * state.axle.ndim
    table = tuple(np.array([g[k] for g in gears]).reshape(lead[:-1]) for k in (0, 1))
    every = rear_curves(bike, state, gear=table, attitude=attitude, invalid="nan", geometry=geometry)

    def part(obj, j):
        return type(obj)(**{k: v[j] for k, v in vars(obj).items()})

    return {g: Curves({name: v[j] for name, v in every.data.items()}, part(every.chain, j), part(every.ground, j))
            for j, g in enumerate(gears)}


def _one(m: Metric, c, sol, ia) -> np.ndarray:
    lr = c["leverage_ratio"]
    with np.errstate(invalid="ignore", divide="ignore"):
        if m.name == "travel":
            return c["wheel_travel"][:, 1]
        if m.name == "progression":
            return 100.0 * (lr[:, 0] - lr[:, 1]) / lr[:, 0]
        if m.name == "progression_end_ref":
            return 100.0 * (lr[:, 0] - lr[:, 1]) / lr[:, 1]
        if m.name == "kickback_end":
            return c["pedal_kickback"][:, 1]
        if m.name in ("leverage_ratio_min", "leverage_ratio_max"):
            whole = sol.velocities[:, :-1, ia, 1]  # every stroke sample but the state
            return whole.min(axis=1) if m.name.endswith("min") else whole.max(axis=1)
    return np.asarray(c[m.name])[:, _WHERE[m.where]]


def deviation(m: Metric, curves) -> np.ndarray:
    """The design's curve minus the target at each target travel, shape (G, M); NaN past the design's travel."""
    wt = np.asarray(curves.wheel_travel)  # (G, N), increasing along the stroke
    v = np.asarray(curves[m.name])
    travel, target = (np.asarray(a) for a in m.target)
    G, N = wt.shape
    out = np.full((G, travel.size), np.nan)
    rows = np.arange(G)
    for j, t in enumerate(travel):
        k = np.clip(np.sum(wt < t, axis=1), 1, N - 1)  # the sample pair (k - 1, k) around t
        w0, w1 = wt[rows, k - 1], wt[rows, k]
        with np.errstate(invalid="ignore", divide="ignore"):
            f = (t - w0) / (w1 - w0)
            val = v[rows, k - 1] + f * (v[rows, k] - v[rows, k - 1])
        inside = (t >= wt[:, 0] - 1e-9) & (t <= wt[:, -1] + 1e-9)
        out[:, j] = np.where(inside, val - target[j], np.nan)
    return out
