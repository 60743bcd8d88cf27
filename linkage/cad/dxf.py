"""DXF files through ezdxf (the ``cad`` extra): a drawing's writer and a sketch's reader.

:func:`write_dxf` writes a :class:`~linkage.cad.drawing.Drawing`; :func:`read_sketch` reads a sketch's
named points.

A sketch names a point in one of three ways, each read in world coordinates
(an entity's own coordinate system is turned into the world's):

- a ``POINT`` entity on a layer named after the point;
- a ``CIRCLE`` or ``ARC`` on such a layer: its centre (circles on layers that
  name no point, such as a tyre or a bearing outline, are drawing, not points);
- a block reference (``INSERT``) with a ``NAME`` (or ``POINT``, ``LABEL``)
  attribute: its insertion point; this is what :func:`write_dxf` writes.

A ``POINT`` on the default layer ``0`` (or ``Defpoints``) names nothing and is
refused, as is a block reference whose name attribute is empty.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..fileio import atomic_write_text, check_regular
from .drawing import Drawing

__all__ = ["write_dxf", "dxf_text", "read_sketch", "Sketch", "SketchPoint", "MAX_SKETCH_BYTES", "INSUNITS_MM",
           "NAME_TAGS", "POINT_BLOCK"]

#: Largest DXF file read (bytes): a frame sketch is kilobytes; 64 MiB is far past any real one.
MAX_SKETCH_BYTES = 64 << 20
#: The DXF header's code for millimetres (``$INSUNITS``).
INSUNITS_MM = 4
#: The block the writer uses for named points, and the attribute tags a reader takes as a point's name.
POINT_BLOCK = "LINKAGE_POINT"
NAME_TAGS = ("NAME", "POINT", "LABEL")
#: Layers that name nothing.
UNNAMED_LAYERS = ("0", "defpoints")
#: AutoCAD colour index of each kind of layer (the body layers cycle through the rest).
_COLOURS = {"points": 7, "shock": 8, "wheels": 9, "chain": 250, "axle_path": 1, "ic_trace": 3}


def _ezdxf(what: str):
    try:
        import ezdxf
    except ModuleNotFoundError:
        raise UsageError(f"{what} needs ezdxf, the cad extra: pip install 'linkage-kinematics[cad]'") from None
    return ezdxf


def dxf_text(d: Drawing) -> str:
    """The DXF (R2010, units mm) of drawing ``d``, as text."""
    ezdxf = _ezdxf("DXF export")
    doc = ezdxf.new("R2010", setup=False)
    doc.header["$INSUNITS"] = INSUNITS_MM
    doc.header["$MEASUREMENT"] = 1  # metric
    block = doc.blocks.new(POINT_BLOCK)
    block.add_point((0.0, 0.0))
    block.add_attdef(NAME_TAGS[0], (0.0, 0.0), dxfattribs={"height": 4.0})
    bodies = 0
    for layer in d.layers:
        kind = layer.split("@", 1)[0]
        colour = _COLOURS.get(kind)
        if colour is None:
            colour, bodies = 10 * (1 + bodies % 24), bodies + 1
        doc.layers.add(layer, color=colour)
    msp = doc.modelspace()
    for p in d.points:
        ref = msp.add_blockref(POINT_BLOCK, (float(p.xy[0]), float(p.xy[1])), dxfattribs={"layer": p.layer})
        ref.add_auto_attribs({NAME_TAGS[0]: p.name})
    for c in d.circles:
        msp.add_circle((float(c.centre[0]), float(c.centre[1])), float(c.radius), dxfattribs={"layer": c.layer})
    for line in d.polylines:
        msp.add_lwpolyline([(float(x), float(y)) for x, y in line.points], close=line.closed,
                           dxfattribs={"layer": line.layer})
    out = io.StringIO()
    doc.write(out)
    return out.getvalue()


def write_dxf(d: Drawing, path: str | Path) -> Path:
    """Write drawing ``d`` to ``path`` as DXF, atomically."""
    return atomic_write_text(Path(path), dxf_text(d))


# ------------------------------------------------------------------ reading
@dataclass(frozen=True)
class SketchPoint:
    """A named point of a sketch: its name, world coordinates in the sketch's units, and where it came from.

    ``kind`` is ``"point"`` (a POINT entity), ``"block"`` (a named block reference) or ``"circle"`` (the
    centre of a circle or arc, named by its layer): points and blocks declare a point, a circle is one only
    when its layer names a point of the bike.
    """

    name: str
    xy: np.ndarray
    what: str
    kind: str


@dataclass(frozen=True)
class Sketch:
    """The named points of a DXF sketch.

    Attributes
    ----------
    path : Path
    points : tuple of SketchPoint
        Every named point, in file order (a name may appear more than once:
        :func:`linkage.cad.import_points` checks duplicates).
    insunits : int
        The header's ``$INSUNITS`` (0 when missing: no units).
    """

    path: Path
    points: tuple[SketchPoint, ...]
    insunits: int


def _check_file(path: Path) -> None:
    check_regular(path, what="sketch", limit=MAX_SKETCH_BYTES)


def _xy(v) -> np.ndarray:
    """The x and y of an ezdxf vector (the sketch is planar: z is not read)."""
    return np.array([float(v[0]), float(v[1])])


def _where(e) -> str:
    return f"{e.dxftype()} #{e.dxf.handle} on layer {e.dxf.layer!r}"


def read_sketch(path: str | Path) -> Sketch:
    """The named points of the DXF sketch ``path`` (circles and arcs on every named layer as candidates).

    Raises
    ------
    UsageError
        A missing, special or over-large file, one that is not DXF, a ``POINT``
        on no named layer, or a block reference with an empty name.
    """
    path = Path(path)
    _check_file(path)
    ezdxf = _ezdxf("DXF import")
    try:
        doc = ezdxf.readfile(str(path))
    except Exception as exc:  # ezdxf raises DXFStructureError, DXFVersionError, OSError, UnicodeError, ...
        detail = " ".join(str(exc).split())[:120] or type(exc).__name__
        raise UsageError(f"{path}: not a readable DXF file ({detail})") from None
    found: list[SketchPoint] = []
    for e in doc.modelspace():
        kind = e.dxftype()
        layer = str(e.dxf.get("layer", "0"))
        if kind == "POINT":
            if layer.lower() in UNNAMED_LAYERS:
                xy = e.dxf.location
                raise UsageError(f"{path}: {_where(e)} at ({xy[0]:g}, {xy[1]:g}) is on no named layer: put it "
                                 f"on a layer named after the point")
            found.append(SketchPoint(layer, _xy(e.dxf.location), _where(e), "point"))
        elif kind in ("CIRCLE", "ARC") and layer.lower() not in UNNAMED_LAYERS:
            centre = e.ocs().to_wcs(e.dxf.center)
            found.append(SketchPoint(layer, _xy(centre), _where(e), "circle"))
        elif kind == "INSERT":
            names = [a for a in e.attribs if str(a.dxf.tag).upper() in NAME_TAGS]
            if not names:
                continue
            name = str(names[0].dxf.text).strip()
            if not name:
                raise UsageError(f"{path}: {_where(e)} has an empty {names[0].dxf.tag} attribute")
            insert = e.ocs().to_wcs(e.dxf.insert)
            found.append(SketchPoint(name, _xy(insert), _where(e), "block"))
    insunits = int(doc.header.get("$INSUNITS", 0) or 0)
    return Sketch(path, tuple(found), insunits)

