"""SVG of a :class:`~linkage.cad.drawing.Drawing`, for documents: one group per layer, in mm.

Each layer is a ``<g>`` with the layer's name as its ``id`` (made safe for
XML) and as an Inkscape layer label, so drawing programs show the same layers
as the DXF.  The frame's y axis points up; SVG's points down, so the drawing
sits in a group that flips it (``scale(1,-1)``): coordinates in the file are
the bike's own, in mm.
"""

from __future__ import annotations

import re
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from ..fileio import atomic_write_text
from .drawing import Drawing

__all__ = ["svg_text", "write_svg", "layer_id"]

#: Margin around the drawing (mm).
MARGIN = 20.0


def layer_id(layer: str) -> str:
    """An XML id for ``layer``: letters, digits, ``-`` and ``_`` kept, ``@`` as ``--``, anything else ``_``."""
    safe = re.sub(r"[^A-Za-z0-9_-]", "_", layer.replace("@", "--"))
    return safe if re.match(r"[A-Za-z_]", safe) else f"_{safe}"


def _f(v) -> str:
    return repr(float(v))


def svg_text(d: Drawing) -> str:
    """The SVG of drawing ``d``, as text."""
    xy = [c.centre for c in d.circles] + [p.xy for p in d.points] + [v for p in d.polylines for v in p.points]
    pts = np.array(xy, dtype=float).reshape(-1, 2)
    r = max([c.radius for c in d.circles], default=0.0)
    lo, hi = pts.min(axis=0) - r - MARGIN, pts.max(axis=0) + r + MARGIN
    w, h = hi - lo
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
           f'width="{w:.3f}mm" height="{h:.3f}mm" viewBox="{lo[0]:.3f} {-hi[1]:.3f} {w:.3f} {h:.3f}">',
           f"<title>{escape(d.name)}</title>",
           '<g transform="scale(1,-1)" fill="none" stroke="black" stroke-width="1">']
    ids: set[str] = set()
    for layer in d.layers:
        circles, lines, points = d.on(layer)
        gid = layer_id(layer)
        while gid in ids:  # two layer names that differ only in characters XML ids cannot hold
            gid += "_"
        ids.add(gid)
        out.append(f'<g id="{gid}" inkscape:groupmode="layer" inkscape:label={quoteattr(layer)}>')
        for c in circles:
            out.append(f'<circle cx="{_f(c.centre[0])}" cy="{_f(c.centre[1])}" r="{_f(c.radius)}"/>')
        for line in lines:
            tag = "polygon" if line.closed else "polyline"
            coords = " ".join(f"{_f(x)},{_f(y)}" for x, y in line.points)
            out.append(f'<{tag} points="{coords}"/>')
        for p in points:
            out.append(f'<circle cx="{_f(p.xy[0])}" cy="{_f(p.xy[1])}" r="2" fill="black" '
                       f'data-name={quoteattr(p.name)}><title>{escape(p.name)}</title></circle>')
        out.append("</g>")
    out += ["</g>", "</svg>", ""]
    return "\n".join(out)


def write_svg(d: Drawing, path: str | Path) -> Path:
    """Write drawing ``d`` to ``path`` as SVG, atomically."""
    return atomic_write_text(Path(path), svg_text(d))
