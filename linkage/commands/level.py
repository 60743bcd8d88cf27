"""``linkage level``: rotate a bike file's drawing about the BB so its ground is horizontal.

The ground is the lower common tangent of the two tyres at top-out with the
fork at top-out (see :mod:`linkage.levelling`).  Every coordinate the file
draws turns by the same angle about the BB (the origin): ``[points]``, the
points of ``[sizes.NAME.points]``, ``[mass] centre``, the ``[ride]``
positions and the ``[regions]`` polygons; a ``[chart]`` is read in the
ground frame already and stays as it is.  Comments and layout are kept
(tomlkit); coordinates are written to 1e-6 mm; the file is written
atomically, and read back to check that it is level.
"""

from __future__ import annotations

import math
import sys
import tempfile
import warnings
from pathlib import Path

from ..errors import BikeFileError, InclinedDrawingWarning, UsageError
from ..fileio import atomic_write_text, read_text
from ..levelling import LEVEL_TOLERANCE_DEG, bike_inclination, rotate_point
from ..bikefile import load_bike
from .analyze import add_bike_argument

#: Decimals of the coordinates written (mm).
DIGITS = 6

#: ``[ride]`` coordinates that rotate as (x, y) pairs.
_RIDE_PAIRS = (("saddle_x", "saddle_y"), ("handlebar_x", "handlebar_y"), ("frame_cg_x", "frame_cg_y"))


def register(sub) -> None:
    p = sub.add_parser("level", help="rotate a bike file so its ground is horizontal (comments kept)",
                       description="Rotate every point of a bike file about the BB by the angle between its x "
                                   "axis and its ground (the line under both tyres at top-out, fork at top-out), "
                                   "so the drawing is level: wheel travel, anti-squat and the level attitude are "
                                   "then measured along the ground. Comments and layout are kept.")
    add_bike_argument(p, nargs=None)
    p.add_argument("--out", required=True, metavar="FILE", help="the levelled bike file (written atomically)")
    p.set_defaults(func=run)


def _set_pair(container, index_x, index_y, x: float, y: float) -> None:
    """Write a rotated pair in place (an array keeps its comment and layout)."""
    container[index_x] = round(x, DIGITS) + 0.0
    container[index_y] = round(y, DIGITS) + 0.0


def levelled_text(text: str, angle: float, *, source: str = "bike file") -> tuple[str, list[str]]:
    """``text`` (a bike file) with every drawn coordinate rotated by ``angle`` (rad) about the BB.

    Returns
    -------
    text : str
        The new file (comments and layout kept).
    notes : list of str
        What could not follow the rotation (a ``[photo]``), one line each.
    """
    import tomlkit

    try:
        doc = tomlkit.parse(text)
    except Exception as exc:  # tomlkit raises its own ParseError family
        raise BikeFileError(f"{source}: malformed TOML: {exc}") from None

    def turn(arr):
        x, y = rotate_point((float(arr[0]), float(arr[1])), angle)
        _set_pair(arr, 0, 1, x, y)

    for arr in doc.get("points", {}).values():
        turn(arr)
    for size in doc.get("sizes", {}).values():
        for arr in size.get("points", {}).values():
            turn(arr)
    if "mass" in doc and "centre" in doc["mass"]:
        turn(doc["mass"]["centre"])
    ride = doc.get("ride", {})
    for kx, ky in _RIDE_PAIRS:
        if (kx in ride) != (ky in ride):
            given, missing = (kx, ky) if kx in ride else (ky, kx)
            raise BikeFileError(f"{source}: [ride] gives {given} without {missing}: the position cannot be "
                                "rotated; give both")
        if kx in ride:
            x, y = rotate_point((float(ride[kx]), float(ride[ky])), angle)
            _set_pair(ride, kx, ky, x, y)
    for region in doc.get("regions", {}).values():
        for vertex in region.get("polygon", []):
            turn(vertex)
        for polygon in region.get("keep_out", []):
            for vertex in polygon:
                turn(vertex)
    notes = []
    if "photo" in doc:
        notes.append(f"{source}: [photo] is not rotated: the traced photo no longer lines up with the drawing "
                     "(trace it again in `linkage view`)")
    return tomlkit.dumps(doc), notes


def run(args) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InclinedDrawingWarning)  # this command is the fix
        bike = load_bike(args.bike, size=args.size)
    angle = bike_inclination(bike)
    text = read_text(args.bike, what="bike file", error=UsageError)
    new, notes = levelled_text(text, -angle, source=str(args.bike))
    # the new file must load and be level before it is written
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp) / Path(args.out).name
        probe.write_text(new, encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InclinedDrawingWarning)
            after = math.degrees(bike_inclination(load_bike(probe, size=args.size)))
    if abs(after) > 1e-4:
        raise UsageError(f"{args.bike}: levelling left the drawing inclined {after:+.6f} deg (the drawing is "
                         "not rigid under rotation: check the file)")
    atomic_write_text(args.out, new)
    for note in notes:
        print(f"linkage: warning: {note}", file=sys.stderr)
    tol = f" (more than the {LEVEL_TOLERANCE_DEG:g} deg that warns)" if abs(math.degrees(angle)) > \
        LEVEL_TOLERANCE_DEG else ""
    print(f"wrote {args.out}: rotated {math.degrees(-angle):+.4f} deg about the BB{tol}; the ground is now "
          "horizontal")
    return 0
