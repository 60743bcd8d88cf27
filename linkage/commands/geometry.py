"""``linkage geometry``: the bike's geometry at top-out, at sag and at full travel."""

from __future__ import annotations

from ..errors import UsageError
from ..geometry_report import GeometryTable, SizesTable, geometry_table, sizes_table
from .analyze import (add_bike_argument, add_fork_argument, add_output_arguments, emit, load_bike_argument,
                      load_sizes_argument, output_format)


def register(sub) -> None:
    p = sub.add_parser("geometry", help="head and seat angles, BB height, reach, stack, ... through the travel",
                       description="The geometry table a bike magazine prints (head angle, effective seat "
                                   "angle, BB height and drop, wheelbase, reach, stack, trail, front and rear "
                                   "centre), measured on level ground with both tyres touching it, at rear "
                                   "top-out, at sag and at full travel, with the change per 10 mm of rear "
                                   "wheel travel. Needs a [geometry] table.")
    add_bike_argument(p)
    add_fork_argument(p)
    p.add_argument("--sizes", action="store_true",
                   help="every frame size of the file ([sizes.NAME]) side by side, at rear top-out")
    add_output_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    table: SizesTable | GeometryTable
    if args.sizes:
        if args.size is not None:
            raise UsageError("give --sizes (every size) or --size NAME (one), not both")
        table = sizes_table(load_sizes_argument(args.bike), fork=args.fork)
    else:
        table = geometry_table(load_bike_argument(args.bike, size=args.size), fork=args.fork)
    emit({"table": table.to_table, "json": table.to_json, "csv": table.to_csv}[output_format(args)](), args.out)
    return 0
