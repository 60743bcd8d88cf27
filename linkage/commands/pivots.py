"""``linkage pivots``: torque maps of candidate pivots, and sensitivity maps of any point.

Only option parsing: the grid, the region, the best candidate and the outputs
are :mod:`linkage.pivots`'s.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .. import budget, plot
from ..errors import UsageError
from ..kinematics.assembly import exact_rule
from ..kinematics.topology import plan_for
from ..pivots import drive_state, sensitivity_map, torque_map
from ..pivots.candidates import candidate_grid, choose, clearance, default_target, packaging_region
from ..pivots.plot import plot_sensitivity_map, plot_torque_map
from ..pivots.regions import (DEFAULT_MOVE_HALF, DEFAULT_MOVE_NODES, DEFAULT_REGION_NODES_MOVE,
                              DEFAULT_REGION_NODES_TORQUE, DEFAULT_TORQUE_GRID)
from ..pivots.sensitivity import check_metric
from .analyze import (about, add_attitude_argument, add_bike_argument, add_fork_argument, add_output_arguments,
                      add_yes_argument, emit, finite_float, load_bike_argument, output_format)

#: Option ranges: crank torque (N*m; a sprinting rider peaks near 200) and tyre clearance (mm).
MAX_CRANK_TORQUE = 10_000.0

_TORQUE_METRICS = ("torque", "anti_squat", "anti_rise", "chain_growth_end", "kickback_end")


def register(sub) -> None:
    p = sub.add_parser(
        "pivots", help="torque of the pedalling forces about candidate pivots; sensitivity maps",
        description=("Map the net moment of chain tension, traction and load transfer about candidate "
                     "single pivots (N*m, positive when it would compress a swingarm pivoted there), with "
                     "the zero-torque line where every pivot gives 100 % anti-squat; or, with --move, "
                     "move one point of the bike over a grid and map a metric at sag."))
    add_bike_argument(p)
    p.add_argument("--gear", help="CHAINRINGxCOG, e.g. 32x24 (default: first chainring, middle cog)")
    p.add_argument("--stroke", type=finite_float, metavar="S", help="shock stroke (mm) of the state (default: sag)")
    p.add_argument("--crank-torque", type=finite_float, default=100.0, metavar="NM",
                   help="crank torque (N*m, default 100)")
    add_attitude_argument(p, help="where the ground is")
    p.add_argument("--gearbox-ratio", type=float, metavar="I", dest="gearbox_ratio",
                   help="gearbox ratio (crank turns per output-sprocket turn) of a bike with a gearbox; "
                        "default the first of [drivetrain] gearbox_ratios")
    add_fork_argument(p)
    p.add_argument("--grid", nargs=6, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "NX", "NY"),
                   help="grid of candidates (mm; NX, NY nodes from 2 to 1000). Default: x -200..300, "
                        "y -100..400, 101 x 101 for a torque map; the moved point +-40 mm, 41 x 41 with "
                        "--move; a region's bounding box when a region is given")
    p.add_argument("--move", metavar="POINT", help="sensitivity map: move this point of the bike")
    p.add_argument("--metric", help="sensitivity metric (anti_squat, anti_rise, leverage_ratio, progression, "
                                    "kickback_end, travel, and with [geometry] bb_height, head_angle, reach, ...; "
                                    "default anti_squat); for a torque map, the field "
                                    "plotted and targeted: torque, anti_squat, anti_rise, chain_growth_end, "
                                    "kickback_end (default: plot torque, target anti_squat)")
    p.add_argument("--steps", type=int, default=101, help="stroke samples per candidate with --move (default 101)")
    p.add_argument("--region", metavar="SPEC",
                   help="only candidates inside a polygon: a .json/.toml/.csv file of vertices, or the name "
                        "of a [regions.NAME] table of the bike file")
    p.add_argument("--feasible", action="store_true",
                   help="only candidates inside the bike file's [regions.POINT] table for the --move point")
    p.add_argument("--length", nargs=3, action="append", default=[], metavar=("POINT", "MIN", "MAX"),
                   help="link-length range (mm) from the candidate to POINT (repeatable): the feasible "
                        "region is the intersection of these annuli")
    p.add_argument("--keep-out", action="append", default=[], metavar="FILE",
                   help="polygon file of an area candidates may not occupy (repeatable)")
    p.add_argument("--min-spacing", type=finite_float, default=25.0, metavar="MM",
                   help="the best candidate keeps this far from every other point (default 25)")
    p.add_argument("--no-default-keep-out", action="store_true",
                   help="let the best candidate lie inside the rear tyre's swept envelope or near another point")
    p.add_argument("--tyre-clearance", type=finite_float, metavar="MM",
                   help="keep candidates out of the rear tyre's swept envelope plus MM")
    p.add_argument("--target", type=finite_float, help="report the candidate whose metric is closest to this "
                                                "(default 100 for anti_squat/anti_rise, 0 for torque)")
    p.add_argument("--max-kickback", type=finite_float, metavar="DEG",
                   help="best candidate only among |kickback at end of travel| <= DEG")
    p.add_argument("--plot", metavar="PNG", help="also draw the map over the bike to this image")
    add_output_arguments(p, default="a table on a terminal, else JSON")
    add_yes_argument(p)
    p.set_defaults(func=run)


# ------------------------------------------------------------------ helpers
def _num(text, what):
    try:
        return float(text)
    except ValueError:
        raise UsageError(f"{what} must be a number, not {text!r}") from None


def _grid(args, bike, default, nodes):
    if args.feasible and args.move is None:
        raise UsageError("--feasible needs --move POINT (or give --region NAME)")
    lengths = {name: (_num(lo, f"--length {name} MIN"), _num(hi, f"--length {name} MAX"))
               for name, lo, hi in args.length}
    return candidate_grid(bike, grid=args.grid, default=default, nodes=nodes, region=args.region,
                          feasible=args.move if args.feasible else None, lengths=lengths,
                          keep_out=args.keep_out, tyre_clearance=args.tyre_clearance)


def _format(args) -> str:
    tty = args.out is None and getattr(sys.stdout, "isatty", lambda: False)()
    return output_format(args, "table" if tty else "json")


def _choice(args, bike, result, metric, fmt):
    """The best candidate: when asked for (--target, --max-kickback), or for a table when a default target exists."""
    asked = args.target is not None or args.max_kickback is not None
    if not asked:
        if fmt != "table":
            return None
        try:
            default_target(metric)
        except UsageError:
            return None
    keep = None
    if not args.no_default_keep_out:
        keep = packaging_region(bike, moved=args.move, min_spacing=args.min_spacing,
                                tyre_clearance=args.tyre_clearance or 0.0)
    return choose(result, metric=metric, target=args.target, max_kickback=args.max_kickback, keep_out=keep)


def check_plot_path(path):
    if path is not None and Path(path).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise UsageError(f"--plot {path}: the image must end in .png, .svg or .pdf")


def _save_plot(ax, path):
    plot.save_figure(ax, path)


def _plot_backend():
    plot.off_screen()


def _emit(args, result, choice, fmt, asked):
    text = result.to_csv() if fmt == "csv" else getattr(result, f"to_{fmt}")(choice=choice)
    emit(text, args.out)
    if asked and choice is not None and choice.candidate is None:
        print("linkage: note: no candidate meets the target's conditions", file=sys.stderr)


# --------------------------------------------------------------------- run
def run(args) -> int:
    check_plot_path(args.plot)
    if not 0.0 < args.crank_torque <= MAX_CRANK_TORQUE:
        raise UsageError(f"--crank-torque must be above 0 and at most {MAX_CRANK_TORQUE:g} N*m, "
                         f"not {args.crank_torque:g}")
    if args.tyre_clearance is not None:
        clearance(args.tyre_clearance, "--tyre-clearance")
    clearance(args.min_spacing, "--min-spacing")  # the same rule as linkage optimize's
    bike = load_bike_argument(args.bike, size=args.size)
    with about(bike):
        if args.move is not None:
            return _run_move(args, bike)
        metric = args.metric
        if metric is not None and metric not in _TORQUE_METRICS:
            raise UsageError(f"unknown torque-map metric {metric!r} (choose from {', '.join(_TORQUE_METRICS)}; "
                             "sensitivity metrics need --move POINT)")
        return _run_torque(args, bike, metric)


def _run_torque(args, bike, metric):
    """Torque map; ``metric`` (None: plot torque, target anti-squat) is plotted and targeted."""
    state = drive_state(bike, stroke=args.stroke, gear=args.gear, crank_torque=args.crank_torque,
                        attitude=args.attitude, gearbox_ratio=args.gearbox_ratio, fork=args.fork)
    grid = _grid(args, bike, DEFAULT_TORQUE_GRID, DEFAULT_REGION_NODES_TORQUE)
    budget.confirm(budget.torque_map(grid.x.size, grid.y.size), yes=args.yes)
    res = torque_map(bike, grid, state=state)
    fmt = _format(args)
    choice = _choice(args, bike, res, metric or "anti_squat", fmt)
    _emit(args, res, choice, fmt, args.target is not None or args.max_kickback is not None)
    if args.plot:
        _plot_backend()
        _save_plot(plot_torque_map(res, bike, field=metric or "torque",
                                   best=None if choice is None else choice.candidate), args.plot)
    return 0


def _run_move(args, bike):
    if args.move not in bike.point_names:
        raise UsageError(f"--move: unknown point {args.move!r} (the bike has {', '.join(bike.point_names)})")
    metric = args.metric or "anti_squat"
    check_metric(bike, metric)
    px, py = bike.point(args.move)
    h, n = DEFAULT_MOVE_HALF, DEFAULT_MOVE_NODES
    grid = _grid(args, bike, (px - h, px + h, py - h, py + h, n, n), DEFAULT_REGION_NODES_MOVE)
    plan = plan_for(bike)
    budget.confirm(budget.sensitivity_map(grid.x.size, grid.y.size, budget.check_steps(args.steps),
                                          shock_driven=plan.shock_driven, exact=exact_rule(plan) is not None),
                   yes=args.yes)
    res = sensitivity_map(bike, args.move, grid, metric, stroke=args.stroke, gear=args.gear,
                          attitude=args.attitude, steps=args.steps, gearbox_ratio=args.gearbox_ratio, fork=args.fork)
    fmt = _format(args)
    choice = _choice(args, bike, res, metric, fmt)
    if res.failed:
        why = " or cannot route the chain" if bike.drivetrain.idlers else ""
        print(f"linkage: note: {res.failed} of {res.valid.size - res.outside} candidates do not assemble "
              f"over the stroke{why} (masked)", file=sys.stderr)
    _emit(args, res, choice, fmt, args.target is not None or args.max_kickback is not None)
    if args.plot:
        _plot_backend()
        _save_plot(plot_sensitivity_map(res, bike, best=None if choice is None else choice.candidate), args.plot)
    return 0
