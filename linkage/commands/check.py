"""``linkage check``: whether a design written by ``linkage optimize`` still meets the bands it was made for."""

from __future__ import annotations

from ..jsonio import dumps
from ..options import OutputFormat
from ..synthesis.checking import check_design
from .analyze import add_bike_argument, emit, load_bike_argument


def register(sub) -> None:
    p = sub.add_parser(
        "check", help="re-evaluate a design's [design] table band by band (exit 1 if a band is broken)",
        description=("Measure a bike file written by `linkage optimize --out` under the conditions its [design] "
                     "table records (gear, attitude, fork, steps) and say, band by band, whether each target "
                     "still holds and by how much. Exit status: 0 when every band holds, 1 when a band is "
                     "broken (or the packaging checks fail, or the shock is not the recorded size), 2 on bad "
                     "input."))
    add_bike_argument(p)
    p.add_argument("--format", choices=(OutputFormat.TABLE, OutputFormat.JSON), default="table", help="output format")
    p.set_defaults(func=run)


def run(args) -> int:
    bike = load_bike_argument(args.bike, size=args.size)
    res = check_design(bike)
    if args.format == "json":
        emit(dumps(res.to_json_dict()), None)
    else:
        emit(res.to_table(), None)
    return 0 if res.holds else 1
