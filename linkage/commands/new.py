"""``linkage new``: write a commented bike file for a layout, from a geometry chart and a few rear-end numbers."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..bike import Bike
from ..errors import UsageError
from ..fileio import atomic_write_text
from ..levelling import warn_if_inclined
from ..newbike import LAYOUTS, RearEnd, new_bike_text, parse_shock
from .analyze import finite_float

#: The chart options: (option, [chart] key, kind); kind "number" or "string".
_CHART_OPTIONS = (
    ("reach", "reach"), ("stack", "stack"), ("head-angle", "head_angle"), ("seat-angle", "seat_angle"),
    ("saddle-height", "saddle_height"), ("seat-tube", "seat_tube"), ("head-tube", "head_tube"),
    ("lower-stack", "lower_stack"), ("axle-to-crown", "axle_to_crown"), ("offset", "offset"), ("trail", "trail"),
    ("bb-drop", "bb_drop"), ("bb-height", "bb_height"), ("wheelbase", "wheelbase"),
    ("front-centre", "front_centre"), ("fork-travel", "fork_travel"), ("front-wheel", "front_wheel"),
    ("rear-wheel", "rear_wheel"), ("front-tyre", "front_tyre"), ("rear-tyre", "rear_tyre"),
)
_STRINGS = {"front_wheel", "rear_wheel"}


def register(sub) -> None:
    p = sub.add_parser("new", help="write a commented bike file for a layout, from a geometry chart",
                       description="Write a new bike file: the rear end of a layout (the bundled example of that "
                                   "name, rotated level, with the chainstay, shock and travel asked for) and a "
                                   "[chart] table of the geometry-chart numbers given (the rest from the layout's own "
                                   "front end, 29 x 2.4 wheels), from which the front end is built. Layouts: "
                                   + "; ".join(f"{k} ({v})" for k, v in LAYOUTS.items()) + ".")
    p.add_argument("layout", choices=tuple(LAYOUTS), metavar="LAYOUT", help="one of: " + ", ".join(LAYOUTS))
    p.add_argument("out", metavar="OUT.toml", help="the bike file to write (atomically; an existing file is kept "
                                                   "unless --force)")
    p.add_argument("--name", help="the bike's name")
    p.add_argument("--travel", type=finite_float, metavar="MM", help="rear wheel travel (default: the layout's)")
    p.add_argument("--shock", metavar="E2ExSTROKE", help="shock size in mm, e.g. 210x55 (default: the layout's)")
    p.add_argument("--chainstay", type=finite_float, metavar="MM",
                   help="direct BB-to-rear-axle distance (default: the layout's)")
    chart = p.add_argument_group("geometry chart ([chart] numbers; mm and degrees)")
    for option, key in _CHART_OPTIONS:
        if key in _STRINGS:
            chart.add_argument(f"--{option}", dest=f"chart_{key}", metavar="RIM",
                               help=f"{key.replace('_', ' ')} rim: 29, 27.5, 26, ...")
        else:
            chart.add_argument(f"--{option}", dest=f"chart_{key}", type=finite_float, metavar="X")
    p.add_argument("--force", action="store_true", help="overwrite OUT.toml if it exists")
    p.set_defaults(func=run)


def run(args) -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".toml":
        raise UsageError(f"{out}: a bike file must end in .toml")
    if out.exists() and not args.force:
        raise UsageError(f"{out} exists: give --force to overwrite it")
    chart = {key: getattr(args, f"chart_{key}") for _, key in _CHART_OPTIONS
             if getattr(args, f"chart_{key}") is not None}
    e2e, stroke = parse_shock(args.shock) if args.shock else (None, None)
    text = new_bike_text(args.layout, chart, RearEnd(travel=args.travel, eye_to_eye=e2e, stroke=stroke,
                                                     chainstay=args.chainstay), name=args.name)
    warn_if_inclined(Bike.from_dict(tomllib.loads(text), source=out, text=text))  # it loads before it is written
    atomic_write_text(out, text)
    print(f"wrote {out}: layout {args.layout}; next: linkage geometry {out} --fork top, linkage analyze {out}")
    return 0
