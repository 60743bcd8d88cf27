"""``linkage plot``: one comparison figure for one or several bikes."""

from __future__ import annotations

from .analyze import add_bike_argument, add_fork_argument, add_yes_argument

_FORMATS = ("png", "svg", "pdf")


def register(sub) -> None:
    p = sub.add_parser("plot", help="publication figure of one or several bikes",
                       description="Draw the linkage with its axle path and IC trace, and the leverage ratio, "
                                   "anti-squat and anti-rise, chain growth and pedal kickback against wheel "
                                   "travel; several bikes overlay for comparison.")
    add_bike_argument(p, nargs="*")
    p.add_argument("-o", "--out", required=True, metavar="CHART.png", help="output image (.png, .svg or .pdf)")
    p.add_argument("--gear", help="CHAINRINGxCOG for every bike (default: each bike's default gear)")
    p.add_argument("--steps", type=int, default=201, help="stroke samples (default 201)")
    p.add_argument("--attitude", choices=("level", "pitch"), default="level")
    add_fork_argument(p)
    p.add_argument("--title", help="figure title")
    add_yes_argument(p)
    p.set_defaults(func=run)


def _fork(mode, bike):
    """The fork mode for one of the bikes: a bike without a [fork] table can only be drawn at top-out."""
    return mode if mode is None or bike.fork is not None else "top"


def run(args) -> int:
    from pathlib import Path

    from ..analysis import analyze
    from ..errors import UsageError
    from .analyze import load_bike_argument

    suffix = Path(args.out).suffix.lstrip(".").lower()
    if suffix not in _FORMATS:
        raise UsageError(f"{args.out}: output must end in .png, .svg or .pdf")
    from .. import budget

    budget.confirm(budget.analysis(budget.check_steps(args.steps), bikes=len(args.bike or [None])), yes=args.yes)
    bikes = [load_bike_argument(b) for b in (args.bike or [None])]
    results = [analyze(b, gear=args.gear, steps=args.steps, attitude=args.attitude,
                       fork=_fork(args.fork, b)) for b in bikes]
    from ..plot import off_screen, plot_analyses, save_figure

    off_screen()

    save_figure(plot_analyses(results, title=args.title), args.out)
    print(f"wrote {args.out}")
    return 0
