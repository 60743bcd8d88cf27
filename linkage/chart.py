"""The front end from a geometry chart, and frame sizes.

A bike file may give, in a ``[chart]`` table, the numbers a manufacturer's
geometry chart prints instead of the front points; :func:`resolve` builds
the front axle, the head tube's top and bottom and the saddle from them,
exactly, so that ``linkage geometry --fork top`` reproduces every number
(see docs/definitions.md, "Geometry charts and a level drawing").  The rear
end (axle, pivots) is the file's own: the chart's ``chainstay``,
``rear_centre``, ``wheelbase`` and ``front_centre`` are *checked* against
the drawn rear axle, never used to move it.

The construction, in the ground frame (x along the ground, forwards, y up,
the BB at the origin; head angle ``HA``, effective seat angle ``SA``):

* the head tube's top ``T = (reach, stack)``; the steering axis ``u = (-cos
  HA, sin HA)`` (bottom to top); its bottom ``T - head_tube u``;
* the fork: the crown ``lower_stack`` below the bottom along the axis, the
  foot of the offset perpendicular ``axle_to_crown`` below the crown, the
  front axle ``offset`` ahead of it along ``p = (sin HA, cos HA)``: ``A = T -
  (head_tube + lower_stack + axle_to_crown) u + offset p``.  Instead of the
  fork's length the chart may give ``bb_drop`` or ``bb_height``, which fix
  the axle's height (the ground lies ``front_radius`` below it): ``A_y =
  bb_drop + (front_radius - rear_radius) / 2 = front_radius - bb_height``;
  instead of ``offset`` it may give ``trail = (front_radius cos HA -
  offset) / sin HA``;
* the saddle ``D (-cos SA, sin SA)``, ``D`` the ``saddle_height`` (or
  ``seat_tube`` length) along the effective seat line;
* the drawn rear axle at top-out ``P`` stands on the same ground: its
  height ``A_y - front_radius + rear_radius``; it lies ``|P|`` from the BB,
  which fixes its ground-frame position and so the angle between the file's
  axes and the ground frame; the front points are rotated by that angle into
  the file.  A rear end drawn level gives a level drawing.

Quantities given twice (``axle_to_crown`` and ``bb_drop``, ``offset`` and
``trail``, a ``chainstay`` and the drawn axle, ...) must agree within
``[chart] tolerance`` (mm); otherwise a one-line error names both and the
mismatch.  Alternatives that say the same thing (``bb_drop`` and
``bb_height``, ``chainstay`` and ``rear_centre``, ``saddle_height`` and
``seat_tube``) are over-determined: give one.

Sizes: ``[sizes.NAME]`` tables override chart numbers (and, in
``[sizes.NAME.points]``, drawn points) for one size; the rear end is shared.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from . import schema as _schema
from .errors import BikeFileError, LinkageError
from .kinematics.solver import solve
from .schema import SourceLines

__all__ = ["RIMS", "INCH", "tyre_radius", "ChartFront", "front_from_chart", "resolve", "size_names", "CHART_KEYS"]

#: ETRTO bead-seat diameters (mm) of the common mountain-bike rims, by the names charts use.
RIMS = {"29": 622.0, "700c": 622.0, "27.5": 584.0, "650b": 584.0, "26": 559.0, "24": 507.0, "20": 406.0}

#: One inch (mm): tyre widths are printed in inches.
INCH = 25.4

#: The numbers a ``[chart]`` table (and a ``[sizes.NAME]`` table) may give.
CHART_KEYS = ("reach", "stack", "head_angle", "seat_angle", "saddle_height", "seat_tube", "head_tube",
              "lower_stack", "axle_to_crown", "offset", "trail", "bb_drop", "bb_height", "chainstay",
              "rear_centre", "wheelbase", "front_centre", "fork_travel", "front_wheel", "rear_wheel",
              "front_tyre", "rear_tyre", "front_tyre_height", "rear_tyre_height", "tolerance")

#: The default ``[chart] tolerance`` (mm): how far a quantity given twice may disagree.
DEFAULT_TOLERANCE = 1.0

#: The head tube's length (mm) when a chart gives none (the fork then hangs by bb_drop or bb_height,
#: and no geometry number depends on it).
DEFAULT_HEAD_TUBE = 100.0

#: Pairs of keys that say the same thing (give one of each).
_ALTERNATIVES = (("bb_drop", "bb_height"), ("chainstay", "rear_centre"), ("saddle_height", "seat_tube"))


def tyre_radius(rim: str | float, width_in: float, height_mm: float | None = None) -> float:
    """A wheel's radius (mm) from its rim and tyre.

    The approximation: half the rim's ETRTO bead-seat diameter plus the
    tyre's height, the height taken equal to the tyre's width (a round
    mountain-bike casing) unless given.  29 x 2.4 gives 311 + 60.96 = 371.96 mm.

    Parameters
    ----------
    rim : str or float
        A name of :data:`RIMS` (``"29"``, ``"27.5"``, ...) or a bead-seat diameter (mm).
    width_in : float
        The tyre's width (inches).
    height_mm : float, optional
        The tyre's height above the bead seat (mm); default the width.

    Examples
    --------
    >>> round(tyre_radius("29", 2.4), 6)
    371.96
    >>> tyre_radius("27.5", 2.5, 60.0)
    352.0
    """
    bsd = RIMS[rim] if isinstance(rim, str) else float(rim)
    return 0.5 * bsd + (float(height_mm) if height_mm is not None else float(width_in) * INCH)


@dataclass(frozen=True)
class ChartFront:
    """The front points a chart builds, in the ground frame (mm, BB origin).

    Attributes
    ----------
    head_top, head_bottom, front_axle, saddle : tuple of 2 floats
    offset : float
        The fork offset the chart gives or implies (mm).
    axle_to_crown : float
        The fork's axle-to-crown length it gives or implies (mm).
    """

    head_top: tuple[float, float]
    head_bottom: tuple[float, float]
    front_axle: tuple[float, float]
    saddle: tuple[float, float]
    offset: float
    axle_to_crown: float


class _Fail:
    """Raises one-line errors naming the file and line of a chart key."""

    def __init__(self, source, text, path=("chart",)):
        self.source = source
        self.lines = SourceLines(text)
        self.path = path

    def __call__(self, message: str, key: str | None = None) -> BikeFileError:
        line = self.lines.find(self.path, key) if self.lines.lines else None
        where = f"{self.source}:{line}: " if self.source and line else f"{self.source}: " if self.source else ""
        return BikeFileError(f"{where}{message}")


def _mm(x: float) -> str:
    return f"{x:.3f}".rstrip("0").rstrip(".")


def front_from_chart(chart: Mapping[str, Any], rear_radius: float, front_radius: float, *,
                     fail=None) -> ChartFront:
    """Build the front points from chart numbers (see the module docstring), in the ground frame.

    Parameters
    ----------
    chart : mapping
        The ``[chart]`` numbers (the schema has checked their types and ranges).
    rear_radius, front_radius : float
        Tyre radii (mm).
    fail : callable, optional
        ``fail(message, key) -> Exception`` for one-line errors.

    Raises
    ------
    BikeFileError
        A missing number, alternatives given together, or two quantities
        that disagree by more than ``tolerance``.
    """
    fail = fail or (lambda message, key=None: BikeFileError(message))
    c = dict(chart)
    tol = float(c.get("tolerance", DEFAULT_TOLERANCE))
    for a, b in _ALTERNATIVES:
        if a in c and b in c:
            raise fail(f"[chart] gives both {a} and {b}: they say the same thing, give one", b)
    for k in ("reach", "stack", "head_angle", "seat_angle"):
        if k not in c:
            raise fail(f"[chart] {k} is missing (a number): the chart builds the front points from it")
    if "saddle_height" not in c and "seat_tube" not in c:
        raise fail("[chart] needs saddle_height or seat_tube (mm): where the saddle lies on the effective "
                   "seat line")
    if "offset" not in c and "trail" not in c:
        raise fail("[chart] needs offset or trail (mm): where the front axle lies ahead of the steering axis")
    if not any(k in c for k in ("axle_to_crown", "bb_drop", "bb_height")):
        raise fail("[chart] needs axle_to_crown, bb_drop or bb_height (mm): how low the front axle sits")
    ha, sa = math.radians(float(c["head_angle"])), math.radians(float(c["seat_angle"]))
    ch, sh = math.cos(ha), math.sin(ha)
    reach, stack = float(c["reach"]), float(c["stack"])
    if "head_tube" not in c and "axle_to_crown" in c:
        raise fail("[chart] axle_to_crown needs head_tube (mm): the fork hangs from the head tube's bottom",
                   "axle_to_crown")
    ht = float(c.get("head_tube", DEFAULT_HEAD_TUBE))
    ls = float(c.get("lower_stack", 0.0))
    # the offset, from itself or from the trail
    trail_offset = front_radius * ch - float(c["trail"]) * sh if "trail" in c else None
    if "offset" in c:
        off = float(c["offset"])
        if trail_offset is not None and abs(trail_offset - off) > tol:
            implied = (front_radius * ch - off) / sh
            raise fail(f"[chart] trail {_mm(float(c['trail']))} mm and offset {_mm(off)} mm disagree: that "
                       f"offset gives a trail of {_mm(implied)} mm (mismatch {_mm(abs(implied - float(c['trail'])))} "
                       f"mm, tolerance {_mm(tol)} mm)", "trail")
    else:
        assert trail_offset is not None
        off = trail_offset
    # the fork's length along the axis from the head tube's top to the offset's foot
    heights = {}
    if "bb_drop" in c:
        heights["bb_drop"] = float(c["bb_drop"]) + 0.5 * (front_radius - rear_radius)
    if "bb_height" in c:
        heights["bb_height"] = front_radius - float(c["bb_height"])
    lengths = {k: (stack + off * ch - y) / sh for k, y in heights.items()}
    if "axle_to_crown" in c:
        lengths = {"axle_to_crown": ht + ls + float(c["axle_to_crown"]), **lengths}
    (first, s), *others = lengths.items()
    for k, s2 in others:
        if abs(s2 - s) * sh > tol:
            ay = stack - s * sh + off * ch
            have = {"bb_drop": ay - 0.5 * (front_radius - rear_radius), "bb_height": front_radius - ay}[k]
            raise fail(f"[chart] {k} {_mm(float(c[k]))} mm and {first} {_mm(float(c[first]))} mm disagree: "
                       f"{first} gives {k} {_mm(have)} mm (mismatch {_mm(abs(have - float(c[k])))} mm, "
                       f"tolerance {_mm(tol)} mm)", k)
    top = (reach, stack)
    u = (-ch, sh)
    bottom = (reach - ht * u[0], stack - ht * u[1])
    axle = (reach - s * u[0] + off * sh, stack - s * u[1] + off * ch)
    d = float(c.get("saddle_height", c.get("seat_tube", 0.0)))
    saddle = (-d * math.cos(sa), d * math.sin(sa))
    a2c = s - ht - ls
    if a2c <= 0:
        raise fail(f"[chart] the front axle would sit {_mm(-a2c)} mm above the fork crown (axle-to-crown "
                   f"{_mm(a2c)} mm): check stack, head_tube and {first}", first)
    return ChartFront(top, bottom, axle, saddle, off, a2c)


def _rotate(p, c, s):
    return [c * p[0] - s * p[1], s * p[0] + c * p[1]]


def size_names(data: Mapping) -> list[str]:
    """The names of a bike file's ``[sizes]`` tables, in file order (empty without any)."""
    sizes = data.get("sizes")
    return list(sizes) if isinstance(sizes, Mapping) else []


def resolve(data: Mapping, *, size: str | None = None, source=None, text: str | None = None,
            build: Callable[[Mapping], Any]) -> Mapping:
    """Bike-file data with its chart and size resolved into plain points (see the module docstring).

    Data without ``[chart]`` and ``[sizes]`` (and no ``size`` asked for) is
    returned as it is.  Otherwise: a copy with the size's overrides applied,
    the front points built from the chart and rotated into the file's frame,
    the tyre radii and fork travel filled in where the file leaves them, and
    the ``[chart]`` and ``[sizes]`` tables removed.

    Parameters
    ----------
    data : mapping
        Parsed TOML.
    size : str, optional
        A name of :func:`size_names`; None: the file's own numbers.
    source, text : optional
        The file and its text, for error messages.
    build : callable
        Builds a validated bike from resolved data, unjudged for plausibility
        (:meth:`Bike.from_dict <linkage.bike.Bike.from_dict>` passes its own):
        the drawn rear axle is put on the chart's ground by solving such a probe.

    Raises
    ------
    BikeFileError
        An unknown size, chart errors (see :func:`front_from_chart`), a
        chart-built point also drawn in ``[points]``, or a drawn rear axle
        the chart's numbers cannot stand on the same ground.
    """
    if not isinstance(data, Mapping) or ("chart" not in data and "sizes" not in data and size is None):
        return data
    where = f"{source}: " if source else ""
    for name in ("chart", "sizes"):
        if name in data:
            _schema.validate_table(data, name, source=source, text=text)
    names = size_names(data)
    if size is not None and size not in names:
        listed = f"choose from {', '.join(names)}" if names else "the file has no [sizes] tables"
        raise BikeFileError(f"{where}unknown size {size!r} ({listed})")
    out = copy.deepcopy(dict(data))
    sizes = out.pop("sizes", {})
    if size is not None and isinstance(out.get("bike"), dict) and isinstance(out["bike"].get("name"), str):
        out["bike"]["name"] = f"{out['bike']['name']}, size {size}"
    chart = out.pop("chart", None)
    fail = _Fail(source, text)
    if size is not None:
        over = dict(sizes[size])
        moved = over.pop("points", {})
        if over:
            if chart is None:
                raise _Fail(source, text, ("sizes", size))(f"[sizes.{size}] overrides chart numbers "
                                                           f"({', '.join(over)}) but the file has no [chart]")
            chart = {**chart, **over}
            fail = _Fail(source, text, ("sizes", size))
        points = out.get("points")
        for name, xy in moved.items():
            if not isinstance(points, dict) or name not in points:
                raise _Fail(source, text, ("sizes", size, "points"))(
                    f"[sizes.{size}.points] moves point {name!r}, which [points] does not draw", name)
            points[name] = xy
    if chart is None:
        return out
    _build_front(out, chart, fail, where, build)
    return out


def _build_front(out: dict, chart: Mapping, fail, where: str, build) -> None:
    """Fill ``out`` (a copy of the data) with the chart's front points, radii and fork travel."""
    wheels = out.setdefault("wheels", {})
    radii = {}
    for end in ("rear", "front"):
        key = f"{end}_radius"
        if key in wheels:
            radii[end] = float(wheels[key])
        elif f"{end}_wheel" in chart and f"{end}_tyre" in chart:
            radii[end] = tyre_radius(chart[f"{end}_wheel"], chart[f"{end}_tyre"], chart.get(f"{end}_tyre_height"))
            wheels[key] = radii[end]
        else:
            raise fail(f"no {end} tyre radius: give [wheels] {key}, or [chart] {end}_wheel and {end}_tyre",
                       f"{end}_wheel")
    front = front_from_chart(chart, radii["rear"], radii["front"], fail=fail)
    geo = out.setdefault("geometry", {"head_tube": ["head_top", "head_bottom"], "saddle": "saddle"})
    head = geo.get("head_tube")
    if not (isinstance(head, list) and len(head) == 2 and all(isinstance(h, str) for h in head)) \
            or not isinstance(geo.get("saddle"), str) or not isinstance(wheels.get("front_axle"), str):
        return  # the schema reports the malformed table
    built = {head[0]: front.head_top, head[1]: front.head_bottom, geo["saddle"]: front.saddle,
             wheels["front_axle"]: front.front_axle}
    points = out.setdefault("points", {})
    if not isinstance(points, dict):
        return
    for name in built:
        if name in points:
            raise fail(f"point {name!r} is built by [chart]: remove it from [points] (or the [chart] table)")
    # the drawn rear axle, at top-out, stands on the chart's ground
    rear_name = wheels.get("rear_axle")
    if not isinstance(rear_name, str) or rear_name not in points:
        return  # the validator reports it
    try:
        rx, ry = (float(v) for v in points[rear_name])
    except (TypeError, ValueError):
        return
    rx, ry = _top_out_axle(out, rear_name, (rx, ry), build)
    dist = math.hypot(rx, ry)
    height = front.front_axle[1] - radii["front"] + radii["rear"]  # its y in the ground frame
    tol = float(chart.get("tolerance", DEFAULT_TOLERANCE))
    if dist <= abs(height):
        raise fail(f"the drawn rear axle {rear_name!r} is {_mm(dist)} mm from the BB, too close to stand "
                   f"{_mm(height)} mm above the BB on the chart's ground: check the chart's front end and the "
                   "tyre radii")
    gx = -math.sqrt(dist * dist - height * height)
    checks = {"chainstay": dist, "rear_centre": -gx, "front_centre": front.front_axle[0],
              "wheelbase": front.front_axle[0] - gx}
    for k, have in checks.items():
        if k in chart and abs(float(chart[k]) - have) > tol:
            whence = f"the drawn rear axle {rear_name!r}" if k != "front_centre" else \
                "reach, stack, head_angle and the fork"
            raise fail(f"[chart] {k} {_mm(float(chart[k]))} mm does not match {whence}: it gives {_mm(have)} mm "
                       f"(mismatch {_mm(abs(have - float(chart[k])))} mm, tolerance {_mm(tol)} mm)", k)
    angle = math.atan2(ry, rx) - math.atan2(height, gx)
    c, s = math.cos(angle), math.sin(angle)
    for name, p in built.items():
        points[name] = _rotate(p, c, s)
    frame = out.get("frame")
    if isinstance(frame, dict) and isinstance(frame.get("points"), list):
        frame["points"] = [*frame["points"], *(n for n in built if n not in frame["points"])]
    if "fork_travel" in chart:
        fork = out.setdefault("fork", {})
        travel = float(chart["fork_travel"])
        if "travel" in fork and abs(float(fork["travel"]) - travel) > 1e-9:
            raise fail(f"[chart] fork_travel {_mm(travel)} mm and [fork] travel {_mm(float(fork['travel']))} mm "
                       "disagree: give one", "fork_travel")
        fork["travel"] = travel


def _top_out_axle(out: Mapping, rear_name: str, drawn: tuple[float, float], build) -> tuple[float, float]:
    """The rear axle at top-out: as drawn, unless the shock is drawn inside its stroke (then solved)."""
    shock = out.get("shock", {})
    points = out["points"]
    try:
        e2e = float(shock["eye_to_eye"])
        a, b = (points[e] for e in shock["eyes"])
        if abs(math.dist(a, b) - e2e) <= 1e-9:
            return drawn
    except (KeyError, TypeError, ValueError):
        return drawn
    # the front end does not move the rear end: solve a copy whose front points are placeholders
    probe = copy.deepcopy(dict(out))
    probe.pop("fork", None)
    probe.pop("geometry", None)
    probe["wheels"] = dict(probe["wheels"])
    front = probe["wheels"].get("front_axle")
    probe["points"] = dict(points)
    if isinstance(front, str) and front not in probe["points"]:
        probe["points"][front] = [drawn[0] + 1200.0, drawn[1]]
    frame = probe.get("frame")
    if isinstance(frame, Mapping) and isinstance(frame.get("points"), list):
        kept = [p for p in frame["points"] if p in probe["points"] and p != front]
        probe["frame"] = {**frame, "points": [*kept, front]}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the bike itself is checked when it is built
            bike = build(probe)  # the placeholder front: no plausibility
        p = solve(bike, [0.0]).points[0, bike.index(rear_name)]
    except LinkageError:  # the full validation reports what is wrong
        return drawn
    return float(p[0]), float(p[1])
