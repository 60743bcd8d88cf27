"""Torque and sensitivity maps as JSON, CSV and a readable table (the edge of the pivot maps).

The maps' ``to_json``/``to_csv``/``to_table`` methods call these.  A
:class:`~linkage.pivots.candidates.Choice` (the best candidate asked for, and
the answer) adds a ``best`` entry to the JSON and a section to the table.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from ..fileio import json_safe
from ..jsonio import dumps

#: Units of the fields of a torque map.
TORQUE_FIELDS = {"torque": "N*m", "anti_squat": "%", "anti_rise": "%", "chain_growth_end": "mm",
                 "kickback_end": "deg"}

__all__ = ["TORQUE_FIELDS", "UNITS", "json_dict", "to_json", "to_csv", "to_table", "zero_segment"]

#: Units of every field of either map.
UNITS = {"torque": "N*m", "anti_squat": "%", "anti_rise": "%", "chain_growth_end": "mm", "kickback_end": "deg",
         "leverage_ratio": "", "progression": "%", "travel": "mm"}


def _is_torque(m) -> bool:
    return hasattr(m, "zero_line")


def zero_segment(m) -> np.ndarray:
    """Where a torque map's zero line crosses the grid's box grown to hold the axle: shape (2, 2), mm."""
    st = m.state
    x0, x1, y0, y1 = m.grid.bounds
    ax_, ay_ = st.axle
    seg = m.zero_line.segment(min(x0, ax_) - 1.0, max(x1, ax_) + 1.0, min(y0, ay_) - 1.0, max(y1, ay_) + 1.0)
    if seg is None:  # pragma: no cover - the line runs through the axle, inside that box
        seg = np.array([st.axle, st.axle + 1000.0 * m.zero_line.direction])
    return seg


def _document(m, choice, plain: bool) -> dict:
    """The document of map ``m``; ``plain``: arrays as lists (else numpy arrays, for :func:`linkage.jsonio.dumps`)."""
    def arr(a):
        return a.tolist() if plain else a

    name = getattr(m.bike, "name", None)
    if _is_torque(m):
        st = m.state
        doc = {"bike": name, "kind": "torque", "stroke": st.stroke, "gear": list(st.gear),
               "crank_torque": st.crank_torque, "attitude": st.attitude,
               "units": {"x": "mm", "y": "mm", **TORQUE_FIELDS, "zero_line": "mm", "forces": "N"},
               "x": m.x.tolist(), "y": m.y.tolist()}
        for k in TORQUE_FIELDS:
            doc[k] = arr(getattr(m, k))
        doc["zero_line"] = zero_segment(m).tolist()
        doc["zero_line_point"] = m.zero_line.point.tolist()
        doc["zero_line_direction"] = m.zero_line.direction.tolist()
        doc["axle"] = st.axle.tolist()
        doc["forces"] = {"chain_tension": st.chain_tension, "traction": st.traction,
                         "load_transfer": st.load_transfer, "resultant": st.resultant.tolist()}
        d = getattr(m.bike, "drivetrain", None)
        if d is not None and d.gearbox_ratios:
            doc["gearbox_ratio"] = st.gearbox_ratio
        if d is not None and d.idlers:  # chain force on each idler at its centre; swingarm ones act on candidates
            doc["forces"]["idlers"] = [{"point": i.point, "force": f.tolist(), "on_swingarm": bool(on)}
                                       for i, f, on in zip(d.idlers, st.idler_forces, st.swingarm_idlers)]
        if m.grid.region is not None:
            doc["inside"] = arr(m.grid.inside)
    else:
        doc = {"bike": name, "kind": "sensitivity", "point": m.point, "metric": m.metric,
               "stroke": m.stroke, "steps": m.steps, "gear": list(m.gear), "attitude": m.attitude,
               "units": {"x": "mm", "y": "mm", **m.units}, "x": m.x.tolist(), "y": m.y.tolist()}
        for k in m.units:
            doc[k] = arr(m.metrics[k])
        doc["valid"] = arr(m.valid)
        doc["failed"] = m.failed
        doc["outside"] = m.outside
        px, py = (m.bike.point(m.point) if m.bike is not None else (math.nan, math.nan))
        doc["current"] = {"x": float(px), "y": float(py), **m.current}
    if choice is not None:
        doc["best"] = None if choice.candidate is None else choice.candidate.to_dict()
    return doc


def json_dict(m, choice=None) -> dict:
    """The JSON document of ``linkage pivots`` for map ``m`` (NaN as None)."""
    return json_safe(_document(m, choice, True))


def to_json(m, choice=None) -> str:
    """:func:`json_dict` as one line of JSON (written by :func:`linkage.jsonio.dumps`)."""
    return dumps(_document(m, choice, False), indent=False)


def to_csv(m) -> str:
    """One row per grid node: x, y and every field (units in the header); undefined values empty."""
    if _is_torque(m):
        columns, units = {k: getattr(m, k) for k in TORQUE_FIELDS}, TORQUE_FIELDS
    else:
        columns, units = {"valid": m.valid, **m.metrics}, m.units
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["x (mm)", "y (mm)"] + [f"{c} ({units[c]})" if units.get(c) else c for c in columns])
    xx, yy = np.meshgrid(m.x, m.y)
    cols = [np.asarray(v).ravel() for v in columns.values()]
    for k, (px, py) in enumerate(zip(xx.ravel(), yy.ravel())):
        row = [repr(float(px)), repr(float(py))]
        for c in cols:
            v = c[k]
            if isinstance(v, (bool, np.bool_)):
                row.append("1" if v else "0")
            else:
                row.append(repr(float(v)) if math.isfinite(v) else "")
        w.writerow(row)
    return buf.getvalue()


# --------------------------------------------------------------------- table
def _f(v, spec=".1f") -> str:
    return "n/a" if v is None or not math.isfinite(v) else format(v, spec)


def _xy(p) -> str:
    return f"({_f(p[0])}, {_f(p[1])}) mm"


def _axis(v: np.ndarray, name: str) -> str:
    step = (v[-1] - v[0]) / (v.size - 1)
    return f"{name} {v[0]:.1f} .. {v[-1]:.1f} mm ({v.size} nodes, every {step:.3g} mm)"


def _unit(name: str, units: dict | None = None) -> str:
    """The unit of field ``name``: from the map's own ``units`` (geometry fields too), else :data:`UNITS`."""
    if units is not None and name in units:
        return units[name]
    return UNITS.get(name, "")


def _ranges(fields: dict, current: dict | None = None, units: dict | None = None) -> list[str]:
    head = f"  {'field':<18}{'min':>10}{'max':>10}" + (f"{'drawn':>10}" if current else "") + "  unit"
    lines = [head]
    for k, v in fields.items():
        v = np.asarray(v, dtype=float)
        fin = v[np.isfinite(v)]
        lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (math.nan, math.nan)
        row = f"  {k:<18}{_f(lo, '.2f'):>10}{_f(hi, '.2f'):>10}"
        if current:
            row += f"{_f(current.get(k, math.nan), '.2f'):>10}"
        lines.append(row + f"  {_unit(k, units) or '-'}")
    return lines


def _best(choice, fields, units: dict | None = None) -> list[str]:
    if choice is None:
        return ["  best candidate: give --target VALUE (and --metric) to choose one"]
    limit = f", |kickback_end| <= {choice.max_kickback:g} deg" if choice.max_kickback is not None else ""
    unit = _unit(choice.metric, units)
    lines = [f"  best candidate: {choice.metric} closest to {choice.target:g}{' ' + unit if unit else ''}{limit}"]
    c = choice.candidate
    if c is None:
        return lines + ["    none: no candidate meets the conditions"]
    lines.append(f"    at {_xy(c.point)}   (grid node x[{c.index[-1]}], y[{c.index[0]}]; "
                 f"{c.considered} candidates considered)")
    for k in fields:
        lines.append(f"    {k:<18}{_f(c.values.get(k, math.nan), '.2f'):>10} {_unit(k, units)}".rstrip())
    return lines


def to_table(m, choice=None) -> str:
    """A readable summary of map ``m``: state, grid, zero line (torque map), field ranges, best candidate."""
    name = getattr(m.bike, "name", "bike")
    g = m.grid
    inside = int(np.count_nonzero(g.inside))
    grid = [f"  grid            {_axis(m.x, 'x')}",
            f"                  {_axis(m.y, 'y')}",
            f"                  {g.inside.size} nodes" + (f", {inside} inside the region" if g.region is not None
                                                          else "")]
    if _is_torque(m):
        st = m.state
        ring, cog = st.gear
        seg = zero_segment(m)
        d = m.zero_line.direction
        lines = [f"{name}: torque of the pedalling forces about candidate pivots", "",
                 f"  state           stroke {st.stroke:.1f} mm, {ring}x{cog}, {st.crank_torque:g} N*m crank torque, "
                 f"{st.attitude} attitude",
                 f"  forces          chain tension {st.chain_tension:.1f} N, traction {st.traction:.1f} N, "
                 f"load transfer {st.load_transfer:.1f} N",
                 f"  rear axle       {_xy(st.axle)}",
                 *grid,
                 f"  zero line       M = 0 N*m (100 % anti-squat): through the rear axle, direction "
                 f"({d[0]:.4f}, {d[1]:.4f}), {math.degrees(math.atan2(d[1], d[0])):.1f} deg from +x",
                 f"                  from {_xy(seg[0])} to {_xy(seg[1])}",
                 "                  M > 0 compresses a swingarm pivoted there (anti-squat below 100 %)", ""]
        lines += _ranges({k: getattr(m, k) for k in TORQUE_FIELDS}, units=m.units)
        lines += [""] + _best(choice, TORQUE_FIELDS, m.units)
    else:
        ring, cog = m.gear
        p = m.bike.point(m.point) if m.bike is not None else (math.nan, math.nan)
        lines = [f"{name}: {m.metric} as {m.point!r} moves (sensitivity map)", "",
                 f"  state           stroke {m.stroke:.1f} mm, {ring}x{cog}, {m.attitude} attitude; "
                 f"assembly checked on {m.steps} strokes",
                 f"  {m.point:<15} drawn at {_xy(p)}",
                 *grid,
                 f"  masked          {m.failed} candidates do not assemble over the stroke", ""]
        lines += _ranges(dict(m.metrics), current=m.current, units=m.units)
        lines += [""] + _best(choice, m.units, m.units)
    return "\n".join(lines) + "\n"
