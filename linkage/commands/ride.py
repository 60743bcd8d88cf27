"""``linkage ride``: the bike-rider vibration model over a road, with ISO 2631-1 comfort."""

from __future__ import annotations

import argparse

from .. import budget, plot
from ..errors import UsageError
from ..jsonio import dumps
from ..ride.plot import ride_figure
from ..ride.result import run_ride
from ..ride.roads import parse_road
from .analyze import add_output_arguments, add_yes_argument, emit, finite_float, output_format
from .spring import add_spring_arguments, build_setup


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "ride", help="ride comfort (ISO 2631-1) of the bike-rider model over a road",
        description="Size the rear spring and damper as `linkage spring` does, build the five-coordinate "
                    "bike-rider model at sag, ride it over a road and report the natural frequencies, the "
                    "ISO 2631-1 weighted accelerations, VDV, crest factor and comfort wording at the saddle "
                    "and the handlebar.")
    add_spring_arguments(p)
    p.add_argument("--speed", type=finite_float, default=5.0, metavar="M/S", help="riding speed in m/s (default 5)")
    p.add_argument("--road", default="sine:amplitude=25,wavelength=500", metavar="SPEC",
                   help="sine:amplitude=MM,wavelength=MM | bump:height=MM,length=MM | iso8608:CLASS[,seed=N] "
                        "(default sine:amplitude=25,wavelength=500)")
    p.add_argument("--duration", type=finite_float, default=10.0, metavar="S", help="simulated seconds (default 10)")
    p.add_argument("--sample-rate", type=finite_float, default=1000.0, metavar="HZ", help="output rate (default 1000)")
    p.add_argument("--linear", action="store_true",
                   help="linear model about sag (default: wheel rate along the leverage curve, end stops, "
                        "tyre lift-off)")
    add_output_arguments(p, ("table", "json"))
    p.add_argument("--plot", metavar="FILE.png", help="write a figure of the time response and transmissibility "
                                                      "(.png, .svg or .pdf)")
    add_yes_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.plot is not None and not str(args.plot).lower().endswith((".png", ".svg", ".pdf")):
        raise UsageError(f"--plot {args.plot}: the figure must end in .png, .svg or .pdf")
    road = parse_road(args.road)
    if not budget.MIN_SPEED <= args.speed <= budget.MAX_SPEED:
        raise UsageError(f"--speed must be {budget.MIN_SPEED:g} to {budget.MAX_SPEED:g} m/s, not {args.speed:g}")
    if not budget.MIN_SAMPLE_RATE <= args.sample_rate <= budget.MAX_SAMPLE_RATE:
        raise UsageError(f"--sample-rate must be {budget.MIN_SAMPLE_RATE:g} to {budget.MAX_SAMPLE_RATE:g} Hz, "
                         f"not {args.sample_rate:g}")
    if not args.duration > 0 or not args.duration * args.sample_rate <= budget.MAX_RIDE_SAMPLES:
        raise UsageError(f"--duration must be positive and at most {budget.MAX_RIDE_SAMPLES:g} samples long "
                         f"({budget.MAX_RIDE_SAMPLES / args.sample_rate:g} s at {args.sample_rate:g} Hz), "
                         f"not {args.duration:g} s")
    budget.confirm(budget.ride(args.duration, args.sample_rate, nonlinear=not args.linear), yes=args.yes)
    setup = build_setup(args)
    result = run_ride(setup, road, speed=args.speed, duration=args.duration, fs=args.sample_rate,
                      nonlinear=not args.linear)
    text = dumps(result.to_dict()) if output_format(args) == "json" else result.to_table()
    if args.plot:
        _write_plot(result, args.plot)
    emit(text, args.out)
    return 0


def _write_plot(result, path) -> None:
    plot.off_screen()
    fig = ride_figure(result.response, result.frequency, modes=result.modes)
    plot.save_figure(fig.axes[0], path)
