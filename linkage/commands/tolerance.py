"""``linkage tolerance``: the spread of the summary metrics from random manufacturing errors of the pivots."""

from __future__ import annotations

from ..options import OutputFormat, ToleranceDistribution, check_count
from ..tolerances import check_tolerance, tolerance
from .analyze import (about, add_attitude_argument, add_bike_argument, add_fork_argument, add_output_arguments,
                      emit, finite_float, load_bike_argument, output_format)


def register(sub) -> None:
    p = sub.add_parser(
        "tolerance", help="spread (p5, p50, p95) of every summary metric from random pivot position errors",
        description=("Give every pivot (the joints and the shock eyes, or the points named by --pivots) an "
                     "independent random position error in x and y, solve all samples in one batch, and print "
                     "the nominal value and the 5th, 50th and 95th percentiles of every summary metric, with the "
                     "pivots whose errors contribute most to its spread (their share of the variance of a "
                     "least-squares linear fit of the metric on the errors). The shock keeps its eye-to-eye "
                     "length and stroke. See the definitions page, 'Manufacturing tolerances'."))
    add_bike_argument(p)
    p.add_argument("--pivot-tolerance", type=finite_float, default=0.2, metavar="MM", dest="pivot_tolerance",
                   help="each coordinate of each pivot is off by up to ±MM (default 0.2; 0 to 10)")
    p.add_argument("--distribution", choices=ToleranceDistribution.values(),
                   default=ToleranceDistribution.NORMAL.value,
                   help="normal: ±MM are the ±3 sigma limits (sigma = MM/3, the default); uniform: evenly over ±MM")
    p.add_argument("--samples", type=int, default=10_000, help="random samples (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="random seed: the same seed gives the same samples (default 0)")
    p.add_argument("--pivots", metavar="P1,P2,...",
                   help="the points to tolerance, comma-separated (default: every joint and shock eye)")
    p.add_argument("--gear", help="CHAINRINGxCOG, e.g. 32x24 (default: first chainring, middle cog)")
    add_attitude_argument(p)
    add_fork_argument(p)
    add_output_arguments(p, (OutputFormat.TABLE.value, OutputFormat.JSON.value, OutputFormat.CSV.value))
    p.set_defaults(func=run)


def run(args) -> int:
    check_tolerance(args.pivot_tolerance, "--pivot-tolerance")
    check_count("tolerance_samples", args.samples, "--samples")
    bike = load_bike_argument(args.bike, size=args.size)
    with about(bike):
        res = tolerance(bike, pivot_tolerance=args.pivot_tolerance, samples=args.samples, seed=args.seed,
                        distribution=args.distribution, pivots=args.pivots, gear=args.gear, attitude=args.attitude,
                        fork=args.fork)
        text = {"table": res.to_table, "json": res.to_json, "csv": res.to_csv}[output_format(args)]()
    emit(text, args.out)
    return 0
