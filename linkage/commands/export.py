"""``linkage export``: the linkage as CAD geometry (DXF, with the ``cad`` extra) or SVG."""

from __future__ import annotations

import sys

from ..cad import export_drawing
from ..options import CadFormat
from .analyze import about, add_bike_argument, load_bike_argument


def register(sub) -> None:
    p = sub.add_parser("export", help="the linkage as DXF or SVG drawings at chosen strokes",
                       description="Write the linkage as CAD geometry in mm: each body's pivots as circles and "
                                   "its centre lines on a layer named BODY@STATE, the shock, the wheels and "
                                   "tyres, the chain's run over its sprockets, the axle path and the IC trace, "
                                   "and every named point of the file (the layer 'points'), which "
                                   "'linkage import' reads back exactly.")
    add_bike_argument(p)
    p.add_argument("--out", required=True, metavar="FILE", help="the file to write (atomically): .dxf or .svg")
    p.add_argument("--format", choices=CadFormat.values(), default=None,
                   help="dxf (needs the cad extra) or svg (default: from the --out file's suffix)")
    p.add_argument("--strokes", default="0,sag,full", metavar="LIST",
                   help="comma-separated states to draw: 0 (top-out), sag, full, or shock strokes in mm "
                        "(default 0,sag,full)")
    p.add_argument("--gear", help="CHAINRINGxCOG of the chain run drawn (default: the bike's default gear)")
    p.set_defaults(func=run)


def run(args) -> int:
    bike = load_bike_argument(args.bike, size=args.size)
    with about(bike):
        d = export_drawing(bike, args.out, strokes=args.strokes, format=args.format, gear=args.gear)
    print(f"{args.out}: {len(d.layers)} layers, states {', '.join(s.label for s in d.states)}", file=sys.stderr)
    return 0
