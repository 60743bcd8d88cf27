"""CAD round trip: pivot points in from a DXF sketch, the linkage out as DXF or SVG drawings.

- :func:`export_drawing` writes a bike at chosen states (``0``, ``sag``,
  ``full`` or strokes in mm) as DXF or SVG: each body's pivots as circles and
  its centre lines on a layer named after the body, the shock, the wheels and
  tyres, the chain's run over its sprockets, the axle path and the IC trace,
  in mm (:mod:`.drawing` makes the geometry, :mod:`.dxf` and :mod:`.svg`
  write it).
- :func:`import_sketch` reads the named points of a DXF sketch and places
  them in a template bike: units from the header (or ``--units``), origin at
  the sketch's BB, rotation from a reference point (:mod:`.mapping`).  Only
  the points the sketch names move.

DXF needs ezdxf, the ``cad`` extra; SVG needs nothing more.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from ..options import CadFormat
from .drawing import Drawing, State, drawing, parse_states
from .dxf import read_sketch, write_dxf
from .mapping import Mapping, Placement, SketchUnit, place, read_mapping
from .svg import write_svg

if TYPE_CHECKING:
    from ..bike import Bike

__all__ = ["CadFormat", "export_drawing", "import_sketch", "Imported", "Drawing", "State", "drawing",
           "parse_states", "Mapping", "Placement", "SketchUnit", "read_mapping", "place"]


def export_drawing(bike, path, *, strokes: str = "0,sag,full", format: str | None = None, gear=None) -> Drawing:
    """Write ``bike`` at ``strokes`` to ``path`` as DXF or SVG (by ``format`` or the suffix); returns the drawing.

    Examples
    --------
    >>> import tempfile, pathlib, linkage
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "horst.svg"
    >>> d = export_drawing(linkage.examples.load("horst"), out, strokes="0,sag")
    >>> [s.label for s in d.states], out.read_text().count('inkscape:groupmode="layer"') == len(d.layers)
    (['0', 'sag'], True)
    """
    if format is not None:
        kind = CadFormat.parse(format, what="export format")
    else:
        kind = CadFormat.parse(Path(path).suffix.lower().lstrip("."),
                               what=f"{path}: export format (from the suffix; or give --format)")
    d = drawing(bike, parse_states(bike, strokes), gear=gear)
    if kind is CadFormat.DXF:
        write_dxf(d, path)
    else:
        write_svg(d, path)
    return d


@dataclass(frozen=True)
class Imported:
    """A bike placed from a sketch.

    Attributes
    ----------
    bike : Bike
        The template with the sketch's points moved (validated).
    placement : Placement
        Which points moved, which were kept, the units and the rotation.
    sketch : Path
    """

    bike: "Bike"
    placement: Placement
    sketch: Path

    def summary(self) -> str:
        """One line: how many points moved, the units and rotation, and the points kept from the template."""
        p = self.placement
        kept = ", ".join(p.kept) if p.kept else "none"
        mirrored = ", mirrored" if p.mirrored else ""
        return (f"{len(p.moved)} points from {self.sketch.name} ({p.unit.value}, rotated {p.rotation:.6g} deg"
                f"{mirrored}); kept from the template: {kept}")


def import_sketch(sketch_path, template, *, mapping=None, units: str | None = None) -> Imported:
    """Place the named points of the DXF sketch ``sketch_path`` in the bike ``template``.

    Parameters
    ----------
    sketch_path : str or Path
    template : Bike
        The bike whose points the sketch moves (its bodies, shock, wheels and
        drivetrain are kept).
    mapping : str, Path or Mapping, optional
        A mapping file (see :mod:`linkage.cad.mapping`); default: the
        sketch's names are the bike's point names, no rotation.
    units : str, optional
        The sketch's units (``mm``, ``cm``, ``m``, ``in``, ``ft``), overriding the header's and the mapping's.

    Raises
    ------
    UsageError, BikeFileError
        One line naming the sketch, mapping file or point.
    """
    if isinstance(mapping, Mapping):
        m = mapping if units is None else replace(mapping, units=SketchUnit.parse(units, what="units"))
    else:
        m = read_mapping(mapping, units=units)
    sketch = read_sketch(sketch_path)
    placement = place(sketch, m, template)
    bike = template.with_points(placement.moved)
    return Imported(bike, placement, Path(sketch_path))
