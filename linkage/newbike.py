"""A new bike file for a chosen layout, from a geometry chart and a few rear-end numbers (``linkage new``).

The rear end of each layout is the bundled example of that name
(:mod:`linkage.examples`), solved to top-out.  From it:

1. the front points are dropped and the chart's numbers written instead
   (``[chart]``; :mod:`linkage.chart` builds the front from them);
2. the rear end (every remaining point and the mass centre) is rotated
   about the BB so its rear axle stands on the chart's ground: the drawing
   is level (see :mod:`linkage.levelling`);
3. the rear axle is moved along the line from the BB to give the chainstay
   (the direct BB-to-axle distance) asked for;
4. the shock's frame eye is moved along the shock's line so the drawn
   eye-to-eye is the shock size asked for;
5. for a travel asked for, the shock's other eye is moved towards or away
   from the pivot of its body (a lever arm changes the leverage ratio) until
   the rear wheel travel is met to 0.05 mm.

The file keeps the example's comments on the points it keeps, and says
where every number came from.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from . import examples, schema
from .bike import Bike
from .chart import front_from_chart, tyre_radius
from .errors import GeometryError, UsageError
from .geometry_report import geometry_table
from .kinematics.solver import solve

__all__ = ["LAYOUTS", "DEFAULT_WHEELS", "RearEnd", "layout_chart", "new_bike_text", "parse_shock"]

#: The layouts ``linkage new`` offers (the bundled examples), with a line each.
LAYOUTS = {
    "single_pivot": "single pivot: the swingarm carries the axle and drives the shock",
    "linkage_single_pivot": "linkage-driven single pivot: the swingarm drives the shock through a rocker",
    "horst": "Horst four-bar: a chainstay pivot ahead of and below the axle",
    "short_link": "short-link four-bar (DW/VPP style): two short links carry the rear triangle",
    "split_pivot": "split pivot: the axle is the joint of chainstay and seatstay",
    "floating_shock": "floating shock: the shock between the rocker and the chainstay",
    "stephenson_six_bar": "Stephenson six-bar",
    "watt_six_bar": "Watt six-bar",
    "high_pivot_idler": "high single pivot with a frame idler",
    "high_pivot_four_bar": "high-pivot four-bar with an idler",
    "downhill_idler": "downhill high pivot with an idler",
    "gearbox": "single pivot with a gearbox",
}

#: The wheels of a new bike: 29 x 2.4 (the tyre 61 mm high: a 372 mm radius).
DEFAULT_WHEELS = {"front_wheel": "29", "rear_wheel": "29", "front_tyre": 2.4, "rear_tyre": 2.4,
                  "front_tyre_height": 61.0, "rear_tyre_height": 61.0}


def layout_chart(bike) -> dict:
    """The chart of a bundled layout's own front end (rounded to 0.1 mm and 0.1 deg), and 29 x 2.4 wheels.

    A new bike's numbers where the command line gives none: ``linkage new
    LAYOUT`` alone draws the bundled example again, level.
    """
    g = geometry_table(bike, fork="top").values
    geo = bike.geometry
    top, bottom, saddle = (bike.point(n) for n in (geo.head_top, geo.head_bottom, geo.saddle))
    u = (top - bottom) / np.linalg.norm(top - bottom)
    offset = float((bike.point(bike.wheels.front_axle) - top) @ np.array([u[1], -u[0]]))
    chart = {k: round(float(g[k]["top_out"]), 1) for k in ("reach", "stack", "head_angle", "seat_angle", "bb_drop")}
    chart.update(saddle_height=round(float(np.linalg.norm(saddle)), 1),
                 head_tube=round(float(np.linalg.norm(top - bottom)), 1), offset=round(offset, 1))
    if bike.fork is not None:
        chart["fork_travel"] = float(bike.fork.travel)
    return {**chart, **DEFAULT_WHEELS}


@dataclass(frozen=True)
class RearEnd:
    """The rear-end numbers of a new bike (None: the layout's own).

    Attributes
    ----------
    travel : float or None
        Rear wheel travel (mm).
    eye_to_eye, stroke : float or None
        Shock size (mm).
    chainstay : float or None
        Direct BB-to-rear-axle distance (mm); default the chart's, else the layout's.
    """

    travel: float | None = None
    eye_to_eye: float | None = None
    stroke: float | None = None
    chainstay: float | None = None


def parse_shock(text: str) -> tuple[float, float]:
    """``"210x55"`` -> ``(210.0, 55.0)`` (eye-to-eye and stroke, mm)."""
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*[xX]\s*(\d+(?:\.\d*)?)\s*", str(text))
    if not m:
        raise UsageError(f"shock size {text!r} is not EYE_TO_EYExSTROKE in mm, e.g. 210x55")
    e2e, stroke = float(m.group(1)), float(m.group(2))
    if not 0 < stroke < e2e:
        raise UsageError(f"shock size {text!r}: the stroke must be positive and shorter than the eye-to-eye")
    return e2e, stroke


def _rot(p, c, s):
    return np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]])


def _pivot_of(bike, body_name: str) -> np.ndarray | None:
    """The point a body shares with the frame (its pivot), or None."""
    body = bike.body(body_name)
    shared = [p for p in body.points if p in bike.frame.points]
    return bike.point(shared[0]) if shared else None


def new_bike_text(layout: str, chart: Mapping | None = None, rear: RearEnd | None = None, *,
                  name: str | None = None) -> str:
    """The text of a new, commented bike file (see the module docstring).

    Parameters
    ----------
    layout : str
        A key of :data:`LAYOUTS`.
    chart : mapping, optional
        Chart numbers (keys of ``[chart]``); missing ones from :func:`layout_chart`.
    rear : RearEnd, optional
    name : str, optional
        The bike's name.

    Raises
    ------
    UsageError
        An unknown layout, or a travel the layout's shock cannot be levered to.
    """
    import tomlkit

    if layout not in LAYOUTS:
        raise UsageError(f"unknown layout {layout!r} (choose from {', '.join(LAYOUTS)})")
    rear = rear or RearEnd()
    given = dict(chart or {})
    base = examples.load(layout)
    c = {**layout_chart(base), **given}
    for a, b in (("bb_drop", "bb_height"), ("offset", "trail"), ("saddle_height", "seat_tube")):
        if b in given and a not in given:
            c.pop(a, None)
    if "axle_to_crown" in given and "bb_drop" not in given and "bb_height" not in given:
        c.pop("bb_drop", None)
    doc = tomlkit.parse(examples.path(layout).read_text())
    # the drawing at top-out
    top = solve(base, [0.0]).points[0]
    pts = {n: np.array(top[i], dtype=float) for i, n in enumerate(base.point_names)}
    front_names = [base.wheels.front_axle]
    if base.geometry is not None:
        front_names += [base.geometry.head_top, base.geometry.head_bottom, base.geometry.saddle]
    rr = tyre_radius(c["rear_wheel"], c["rear_tyre"], c.get("rear_tyre_height"))
    rf = tyre_radius(c["front_wheel"], c["front_tyre"], c.get("front_tyre_height"))
    front = front_from_chart(c, rr, rf)
    height = front.front_axle[1] - rf + rr  # the rear axle's height over the BB on the chart's ground
    axle_name = base.wheels.rear_axle
    axle = pts[axle_name]
    cs = rear.chainstay if rear.chainstay is not None else c.get("chainstay", float(np.hypot(*axle)))
    if cs <= abs(height):
        raise UsageError(f"chainstay {cs:g} mm is shorter than the rear axle's height {height:.1f} mm above the BB")
    # rotate the rear end so the axle is at the chart's height, then move the axle to the chainstay
    want = np.array([-math.sqrt(cs * cs - height * height), height])
    angle = math.atan2(want[1], want[0]) - math.atan2(axle[1], axle[0])
    co, si = math.cos(angle), math.sin(angle)
    pts = {n: _rot(p, co, si) for n, p in pts.items() if n not in front_names}
    mass = _rot(base.mass_centre, co, si)
    pts[axle_name] = want
    # the shock size
    e1, e2 = base.shock.eyes
    on_frame = e1 if e1 in base.frame.points else e2 if e2 in base.frame.points else None
    e2e = rear.eye_to_eye if rear.eye_to_eye is not None else round(base.shock.eye_to_eye, 1)
    stroke = rear.stroke if rear.stroke is not None else base.shock.stroke
    if on_frame is None and (rear.eye_to_eye is not None or rear.travel is not None):
        raise UsageError(f"layout {layout!r}: neither shock eye is on the frame, so the shock size and travel "
                         "cannot be set here (edit the shock eyes in the file)")
    other = e2 if on_frame == e1 else e1

    def fit_shock(p):
        if on_frame is None:
            return p
        d = p[on_frame] - p[other]
        p[on_frame] = p[other] + d / np.linalg.norm(d) * e2e
        return p

    def build(p) -> Bike:
        data = base.to_dict()
        data["points"] = {n: [float(x), float(y)] for n, (x, y) in p.items()}
        data["frame"]["points"] = [q for q in data["frame"]["points"] if q not in front_names]
        data["mass"]["centre"] = [float(v) for v in mass]
        data["shock"].update(eye_to_eye=float(e2e), stroke=float(stroke))
        data.pop("geometry", None)
        data.pop("fork", None)
        data["chart"] = dict(c)
        data["geometry"] = {"head_tube": front_names[1:3], "saddle": front_names[3]} if len(front_names) == 4 \
            else {"head_tube": ["head_top", "head_bottom"], "saddle": "saddle"}
        data["wheels"] = {"rear_axle": axle_name, "front_axle": base.wheels.front_axle}
        data["fork"] = {"sag": base.fork.sag if base.fork is not None else 0.2}
        data.pop("photo", None)
        return Bike.from_dict(data)

    def travel_of(p) -> float:
        with warnings.catch_warnings():  # the file written is checked as a whole
            warnings.simplefilter("ignore")
            b = build(p)
        s = solve(b, [0.0, b.shock.stroke]).points[:, b.index(axle_name)]
        return float(s[1, 1] - s[0, 1])

    pts = fit_shock(pts)
    if rear.travel is not None:
        body = next(b.name for b in base.bodies if other in b.points)
        pivot = _pivot_of(base, body)
        if pivot is None:
            raise UsageError(f"layout {layout!r}: the shock's eye {other!r} is on {body!r}, which is not pinned "
                             "to the frame: set the travel with the shock stroke instead")
        pivot = _rot(pivot, co, si)
        arm0 = pts[other] - pivot
        k0, t0 = 1.0, travel_of(pts)
        k1 = t0 / rear.travel
        first, failures, reached = t0, 0, [t0]
        for _ in range(24):
            trial = dict(pts)
            trial[other] = pivot + k1 * arm0
            try:
                t1 = travel_of(fit_shock(trial))
            except GeometryError:  # a step too far: halve it
                failures += 1
                if failures > 8:
                    raise UsageError(f"layout {layout!r}: a travel of {rear.travel:g} mm needs a lever the "
                                     f"mechanism cannot assemble with (the layout gives {first:.1f} mm with "
                                     "this shock): try another stroke") from None
                k1 = 0.5 * (k0 + k1)
                continue
            reached.append(t1)
            if abs(t1 - rear.travel) < 0.05:
                pts = fit_shock(trial)
                break
            k0, t0, k1 = k1, t1, k1 + (rear.travel - t1) * (k1 - k0) / (t1 - t0) if t1 != t0 else k1 * 1.01
        else:
            target = rear.travel
            near = min(reached, key=lambda t: abs(t - target))
            raise UsageError(f"layout {layout!r}: the shock's lever does not reach a travel of {rear.travel:g} mm "
                             f"with a {e2e:g} x {stroke:g} shock (the nearest found: {near:.1f} mm): try another "
                             "stroke")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bike = build(pts)
    travel = travel_of(pts)
    return _write(doc, layout, bike, c, given, rear, travel, name=name, front_names=front_names)


def _write(doc, layout, bike, chart, given, rear, travel, *, name, front_names) -> str:
    """The tomlkit document of the example, edited into the new bike."""
    import tomlkit

    out = tomlkit.document()
    head = [f"A new bike, layout {layout}: {LAYOUTS[layout]}.",
            "Written by `linkage new`: the front end is built from the [chart] numbers (the manufacturer's",
            "geometry chart; `linkage geometry --fork top` prints them back); the rear end is the bundled",
            f"{layout} example's, rotated so the drawing is level and with the rear axle at chainstay",
            f"{float(np.hypot(*bike.point(bike.wheels.rear_axle))):.1f} mm, a {bike.shock.eye_to_eye:g} x "
            f"{bike.shock.stroke:g} shock and {travel:.1f} mm of rear wheel travel.",
            "Drawn at top-out. Coordinates in mm, BB at the origin, x forward, y up.",
            "Next: move the pivots (`linkage view`, `linkage optimize`), then check `linkage analyze`."]
    for line in head:
        out.add(tomlkit.comment(line))
    out.add(tomlkit.nl())
    bike_t = tomlkit.table()
    bike_t["name"] = name or f"New {layout.replace('_', ' ')}"
    out["bike"] = bike_t
    chart_t = tomlkit.table()
    for k in schema.table("chart").keys:
        if k.name in chart:
            v = chart[k.name]
            chart_t[k.name] = v
            unit = f"{k.unit}: " if k.unit else ""
            source = "" if k.name in given else " [default]"
            text = k.description.replace(" (required).", ".")
            chart_t[k.name].comment(f"{unit}{text}{source}")
    out["chart"] = chart_t
    for key, table in doc.items():
        if key in ("bike", "chart", "photo"):
            continue
        if key == "points":
            pts = table
            for n in list(pts):
                if n in front_names:
                    del pts[n]
                else:
                    x, y = bike.point(n)
                    pts[n][0] = round(float(x), 3) + 0.0
                    pts[n][1] = round(float(y), 3) + 0.0
                    if n == bike.wheels.rear_axle:
                        pts[n].comment(f"rear axle at top-out: chainstay {math.hypot(x, y):.1f} mm, standing on "
                                       "the chart's ground")
        elif key == "frame":
            table["points"] = [p for p in table["points"] if p not in front_names]
        elif key == "shock":
            table["eye_to_eye"] = float(bike.shock.eye_to_eye)
            table["stroke"] = float(bike.shock.stroke)
        elif key == "wheels":
            for radius in ("rear_radius", "front_radius"):
                if radius in table:
                    del table[radius]
        elif key == "fork":
            table = tomlkit.table()
            table["sag"] = float(bike.fork.sag) if bike.fork is not None else 0.2
            table["sag"].comment("fraction of the travel; the travel is [chart] fork_travel")
        elif key == "mass":
            table["centre"] = [round(float(v), 3) + 0.0 for v in bike.mass_centre]
            table["centre"].comment("bike + rider: move it with the saddle and bar of your design")
        out[key] = table
    return tomlkit.dumps(out)
