"""``linkage import``: pivot points from a DXF sketch into a bike file (comments kept)."""

from __future__ import annotations

import sys
from pathlib import Path

from .. import examples
from ..cad import import_sketch
from ..errors import UsageError
from ..options import SketchUnit
from ..bikefile import load_bike
from ..tomledit import read_raw_text, write_bike
from .analyze import about


def register(sub) -> None:
    p = sub.add_parser("import", help="pivot points from a DXF sketch into a bike file",
                       description="Read the named points of a DXF sketch (POINT entities on named layers, "
                                   "circles on layers named after points, or blocks with a NAME attribute), "
                                   "convert its units to mm, put its BB at the origin and turn it by a reference "
                                   "point, and write them into a bike file. Into an existing --out file only "
                                   "the named points move (comments kept); a new --out file starts from "
                                   "--template. Needs the cad extra (ezdxf).")
    p.add_argument("sketch", metavar="SKETCH.dxf", help="the DXF sketch")
    p.add_argument("--out", required=True, metavar="BIKE.toml",
                   help="the bike file to write: an existing one is edited in place, a new one is made "
                        "from --template")
    p.add_argument("--template", metavar="BIKE",
                   help="the bike file (or bundled example name) a new --out file starts from; with an existing "
                        "--out, needs --force (its points are replaced by the template's)")
    p.add_argument("--map", metavar="MAP.toml", dest="mapping",
                   help="mapping file: sketch names to bike points, units, BB and reference point "
                        "(default: the sketch's names are the bike's, no rotation)")
    p.add_argument("--units", choices=SketchUnit.values(), default=None,
                   help="the sketch's length unit (default: its $INSUNITS header; an error without either)")
    p.add_argument("--force", action="store_true", help="with --template, replace an existing --out file")
    p.set_defaults(func=run)


def _template_path(name: str):
    path = Path(name)
    if path.suffix == ".toml" or path.exists():
        return path
    return examples.path(name)


def run(args) -> int:
    out = Path(args.out)
    if out.suffix != ".toml":
        raise UsageError(f"--out {out}: a bike file ends in .toml")
    if args.template is None and not out.exists():
        raise UsageError(f"--out {out} does not exist: give --template BIKE (a bike file or a bundled example) "
                         f"to start it from")
    if args.template is not None and out.exists() and not args.force:
        raise UsageError(f"--out {out} exists: leave out --template to move its points, or add --force to "
                         f"replace it with the template's")
    source = _template_path(args.template) if args.template is not None else out
    template = load_bike(source)
    with about(template, args.sketch):
        imported = import_sketch(args.sketch, template, mapping=args.mapping, units=args.units)
        write_bike(imported.bike, read_raw_text(source), out, source=str(source))
    print(f"{out}: {imported.summary()}", file=sys.stderr)
    return 0
