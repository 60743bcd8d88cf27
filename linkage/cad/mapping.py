"""From a sketch's named points to a bike's points: the mapping file, units, origin and rotation (pure).

A mapping file is a small TOML file (every key optional)::

    units = "in"              # the sketch's units (mm, cm, m, in, ft), over its header's; --units over both
    [reference]
    bb = "BB"                 # the sketch name of the bottom-bracket centre: the origin (default "bb")
    point = "front_axle"      # a bike point whose direction from the BB fixes the sketch's rotation
    direction = 2.13          # that direction (degrees, counter-clockwise from +x); default: the template's
    mirror = false            # true for a sketch drawn from the non-drive side (its x runs rearward)
    [points]                  # bike point = sketch name (a layer, or a block's NAME attribute)
    main_pivot = "MAIN PIVOT"

Without ``[points]`` a sketch name is the bike point of the same name
(compared case-insensitively, as CAD programs compare layer names).  A bike
point is in mm, in frame coordinates:
``p = scale * R(theta) * M * (q - q_bb)`` for a sketch point ``q``, with ``M``
the mirror (if any) and ``theta`` the angle that turns the reference point's
direction in the sketch onto its direction in the bike.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..fileio import read_text
from ..options import SketchUnit
from .drawing import BB_NAME

__all__ = ["SketchUnit", "Mapping", "read_mapping", "Placement", "place", "MAX_MAP_BYTES", "INSUNITS"]

#: Largest mapping file read (bytes).
MAX_MAP_BYTES = 1 << 20


#: The DXF header's ``$INSUNITS`` codes that are lengths a frame is drawn in.
INSUNITS = {1: SketchUnit.IN, 2: SketchUnit.FT, 4: SketchUnit.MM, 5: SketchUnit.CM, 6: SketchUnit.M}


@dataclass(frozen=True)
class Mapping:
    """A mapping file, read and checked.

    Attributes
    ----------
    points : dict
        Bike point name -> sketch name (empty: names match).
    units : SketchUnit or None
    bb : str
        The sketch name of the BB.
    reference : str or None
        The bike point fixing the rotation.
    direction : float or None
        Its direction in the bike (degrees).
    mirror : bool
    source : str
        Named in error messages.
    """

    points: dict
    units: SketchUnit | None = None
    bb: str = BB_NAME
    reference: str | None = None
    direction: float | None = None
    mirror: bool = False
    source: str = "mapping"


_KEYS = {"": ("units", "reference", "points"), "reference": ("bb", "point", "direction", "mirror")}


def _unknown(key: str, where: str, allowed, source: str) -> UsageError:
    close = difflib.get_close_matches(key, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else f" (allowed: {', '.join(allowed)})"
    return UsageError(f"{source}: unknown key {key!r}{where}{hint}")


def _text(value, what: str, source: str) -> str:
    if not isinstance(value, str) or not value.strip() or len(value) > 255:
        raise UsageError(f"{source}: {what} must be a non-empty name of at most 255 characters, not {value!r:.60}")
    return value.strip()


def read_mapping(path: str | Path | None, *, units: str | None = None) -> Mapping:
    """The mapping file ``path`` (None: names match, no rotation), with ``units`` (``--units``) overriding its own."""
    override = SketchUnit.parse(units, what="--units") if units is not None else None
    if path is None:
        return Mapping({}, units=override)
    source = str(path)
    text = read_text(path, what="mapping file", limit=MAX_MAP_BYTES)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{source}: malformed TOML: {exc}") from None
    except RecursionError:
        raise UsageError(f"{source}: nested too deeply") from None
    for key in data:
        if key not in _KEYS[""]:
            raise _unknown(key, "", _KEYS[""], source)
    ref = data.get("reference", {})
    pts = data.get("points", {})
    if not isinstance(ref, dict) or not isinstance(pts, dict):
        raise UsageError(f"{source}: [reference] and [points] must be tables")
    for key in ref:
        if key not in _KEYS["reference"]:
            raise _unknown(key, " in [reference]", _KEYS["reference"], source)
    points = {_text(k, "a [points] key", source): _text(v, f"[points] {k}", source) for k, v in pts.items()}
    seen: dict[str, str] = {}
    for bike_name, sketch_name in points.items():
        other = seen.setdefault(sketch_name.lower(), bike_name)
        if other != bike_name:
            raise UsageError(f"{source}: [points] maps both {other!r} and {bike_name!r} to sketch name {sketch_name!r}")
    own = SketchUnit.parse(data["units"], what=f"{source}: units") if "units" in data else None
    direction = ref.get("direction")
    if direction is not None and (isinstance(direction, bool) or not isinstance(direction, (int, float))
                                  or not math.isfinite(direction)):
        raise UsageError(f"{source}: [reference] direction must be a finite number of degrees, not {direction!r}")
    mirror = ref.get("mirror", False)
    if not isinstance(mirror, bool):
        raise UsageError(f"{source}: [reference] mirror must be true or false, not {mirror!r}")
    return Mapping(points, units=override or own, bb=_text(ref.get("bb", BB_NAME), "[reference] bb", source),
                   reference=_text(ref["point"], "[reference] point", source) if "point" in ref else None,
                   direction=None if direction is None else float(direction), mirror=mirror, source=source)


@dataclass(frozen=True)
class Placement:
    """Where a sketch puts the bike's points.

    Attributes
    ----------
    moved : dict
        Bike point name -> its new coordinates (mm, frame), shape (2,).
    kept : tuple of str
        Bike points the sketch does not name (kept as they are).
    unit : SketchUnit
    rotation : float
        The sketch's rotation onto the bike (degrees).
    mirrored : bool
    """

    moved: dict
    kept: tuple[str, ...]
    unit: SketchUnit
    rotation: float
    mirrored: bool


def _unit(sketch, mapping: Mapping) -> SketchUnit:
    if mapping.units is not None:
        return mapping.units
    if sketch.insunits in INSUNITS:
        return INSUNITS[sketch.insunits]
    if sketch.insunits:
        raise UsageError(f"{sketch.path}: header units $INSUNITS = {sketch.insunits} are not a length linkage "
                         f"reads (mm, cm, m, in, ft): give --units")
    raise UsageError(f"{sketch.path}: the sketch has no units ($INSUNITS missing or 0): give --units mm|cm|m|in|ft")


def _declarations(sketch, mapping: Mapping, bike_points) -> tuple[dict, dict]:
    """Bike point -> (sketch xy, where) of every named point; the BB's; duplicates and unmapped names refused."""
    by_sketch = {v.lower(): k for k, v in mapping.points.items()}
    lower_bike = {n.lower(): n for n in bike_points}
    bb_key = mapping.bb.lower()
    found: dict[str, tuple[np.ndarray, str]] = {}
    for p in sketch.points:
        key = p.name.lower()
        target: str | None
        if key == bb_key:
            target = "\0bb"
        elif mapping.points:
            target = by_sketch.get(key)
        else:
            target = lower_bike.get(key)
        if target is None:
            if p.kind == "circle":
                continue  # a circle on a layer that names no point is drawing
            hint = difflib.get_close_matches(p.name, list(bike_points), n=1)
            what = "is not in the mapping's [points]" if mapping.points else "names no point of the bike"
            raise UsageError(f"{sketch.path}: {p.what}: sketch name {p.name!r} {what}"
                             + (f" (did you mean {hint[0]!r}?)" if hint else ""))
        if target in found:
            first, where = found[target]
            if np.max(np.abs(first - p.xy)) > 1e-9 * max(1.0, float(np.max(np.abs(p.xy)))):
                shown = mapping.bb if target == "\0bb" else target
                raise UsageError(f"{sketch.path}: point {shown!r} is named twice at different places: {where} and "
                                 f"{p.what}")
            continue
        found[target] = (p.xy, p.what)
    for bike_name, sketch_name in mapping.points.items():
        if bike_name not in bike_points:
            hint = difflib.get_close_matches(bike_name, list(bike_points), n=1)
            raise UsageError(f"{mapping.source}: [points] {bike_name!r} is not a point of the bike"
                             + (f" (did you mean {hint[0]!r}?)" if hint else ""))
        if bike_name not in found:
            raise UsageError(f"{sketch.path}: no point named {sketch_name!r} (mapped to {bike_name!r}) in the sketch")
    bb = found.pop("\0bb", None)
    if bb is None:
        raise UsageError(f"{sketch.path}: no point named {mapping.bb!r}, the BB: name the bottom-bracket centre, "
                         f"or set [reference] bb in a mapping file")
    return found, {"bb": bb}


def place(sketch, mapping: Mapping, bike) -> Placement:
    """The bike coordinates of every point ``sketch`` names, by ``mapping``, relative to ``bike`` (the template).

    Raises
    ------
    UsageError
        Missing units, a duplicate, unmapped or missing point, a missing BB or
        reference point, or a reference point at the BB.
    """
    unit = _unit(sketch, mapping)
    found, extra = _declarations(sketch, mapping, bike.point_names)
    origin = extra["bb"][0]
    flip = np.array([-1.0, 1.0]) if mapping.mirror else np.ones(2)
    local = {name: (xy - origin) * flip for name, (xy, _) in found.items()}
    theta = 0.0
    if mapping.reference is not None:
        ref = mapping.reference
        if ref not in bike.point_names:
            raise UsageError(f"{mapping.source}: [reference] point {ref!r} is not a point of the bike")
        if ref not in local:
            raise UsageError(f"{sketch.path}: the reference point {ref!r} is not in the sketch")
        q = local[ref]
        if np.hypot(*q) == 0.0:
            raise UsageError(f"{sketch.path}: the reference point {ref!r} is at the BB: it fixes no direction")
        if mapping.direction is not None:
            want = math.radians(mapping.direction)
        else:
            p = bike.point(ref)
            if np.hypot(*p) == 0.0:
                raise UsageError(f"{mapping.source}: the template's {ref!r} is at the BB: give [reference] direction")
            want = math.atan2(p[1], p[0])
        theta = want - math.atan2(q[1], q[0])
    c, s = math.cos(theta), math.sin(theta)
    moved = {}
    for name in bike.point_names:
        if name in local:
            x, y = local[name]
            moved[name] = np.array([c * x - s * y, s * x + c * y]) * unit.mm
    kept = tuple(n for n in bike.point_names if n not in moved)
    return Placement(moved, kept, unit, math.degrees(theta), mapping.mirror)
