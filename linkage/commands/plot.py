"""``linkage plot``: one comparison figure for one or several bikes."""

from __future__ import annotations

from pathlib import Path

from .. import budget, plot
from ..analysis import analyze
from ..errors import UsageError
from ..gears import parse_gears
from ..options import ImageFormat
from .analyze import (add_attitude_argument, add_bike_argument, add_fork_argument, add_yes_argument, load_bike_argument,
                      load_sizes_argument)

_FORMATS = ImageFormat.values()


def register(sub) -> None:
    p = sub.add_parser("plot", help="publication figure of one or several bikes",
                       description="A designer's sheet: the linkage at top-out, sag and bottom-out with the rear "
                                   "tyre's envelope against the frame, the axle path, and the leverage ratio, "
                                   "anti-squat and anti-rise, chain growth, pedal kickback and (with [geometry]) "
                                   "head angle, BB height, wheelbase and reach against wheel travel, sag marked on "
                                   "every curve; several bikes overlay for comparison.")
    add_bike_argument(p, nargs="*")
    p.add_argument("-o", "--out", required=True, metavar="CHART.png", help="output image (.png, .svg or .pdf)")
    p.add_argument("--gear", help="CHAINRINGxCOG for every bike (default: each bike's default gear)")
    p.add_argument("--gears", metavar="all|RxC,...",
                   help="overlay anti-squat, chain growth and pedal kickback in these gears (one colour per gear, "
                        "with a legend): 'all' or a list such as 32x24,32x52")
    p.add_argument("--steps", type=int, default=201, help="stroke samples (default 201)")
    add_attitude_argument(p)
    add_fork_argument(p)
    p.add_argument("--sizes", action="store_true", help="overlay every frame size of each file ([sizes.NAME])")
    p.add_argument("--title", help="figure title")
    add_yes_argument(p)
    p.set_defaults(func=run)


def _fork(mode, bike):
    """The fork mode for one of the bikes: a bike without a [fork] table can only be drawn at top-out."""
    return mode if mode is None or bike.fork is not None else "top"


def run(args) -> int:
    suffix = Path(args.out).suffix.lstrip(".").lower()
    if suffix not in _FORMATS:
        raise UsageError(f"{args.out}: output must end in .png, .svg or .pdf")
    budget.confirm(budget.analysis(budget.check_steps(args.steps), bikes=len(args.bike or [None])), yes=args.yes)
    if args.sizes:
        if args.size is not None:
            raise UsageError("give --sizes (every size) or --size NAME (one), not both")
        bikes = [s for b in (args.bike or [None]) for s in load_sizes_argument(b).values()]
    else:
        bikes = [load_bike_argument(b, size=args.size) for b in (args.bike or [None])]
    results = [analyze(b, gear=args.gear, steps=args.steps, attitude=args.attitude,
                       fork=_fork(args.fork, b)) for b in bikes]
    if args.gears is not None:  # a gear a bike lacks is refused before matplotlib is imported
        for b in bikes:
            parse_gears(b, args.gears)
    plot.off_screen()

    plot.save_figure(plot.plot_analyses(results, title=args.title, gears=args.gears, pyplot=False), args.out)
    print(f"wrote {args.out}")
    return 0
