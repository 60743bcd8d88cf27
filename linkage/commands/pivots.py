"""``linkage pivots``: torque maps of candidate pivots, and sensitivity maps of any point."""

from __future__ import annotations

from ..fileio import json_safe

from .analyze import add_bike_argument, add_fork_argument, emit, load_bike_argument

#: Default torque-map grid: a 500 mm square around the BB (XMIN XMAX YMIN YMAX NX NY).
DEFAULT_TORQUE_GRID = (-200.0, 300.0, -100.0, 400.0, 101, 101)
#: Default sensitivity-map grid: the moved point +- this (mm), nodes per side.
DEFAULT_MOVE_HALF, DEFAULT_MOVE_NODES = 40.0, 41
#: Nodes per side of a grid laid over a region's bounding box.
DEFAULT_REGION_NODES_TORQUE, DEFAULT_REGION_NODES_MOVE = 101, 41

_TORQUE_METRICS = ("torque", "anti_squat", "anti_rise", "chain_growth_end", "kickback_end")
_MOVE_METRICS = ("anti_squat", "anti_rise", "leverage_ratio", "progression", "kickback_end", "travel")


def register(sub) -> None:
    p = sub.add_parser(
        "pivots", help="torque of the pedalling forces about candidate pivots; sensitivity maps",
        description=("Map the net moment of chain tension, traction and load transfer about candidate "
                     "single pivots (N*m, positive when it would compress a swingarm pivoted there), with "
                     "the zero-torque line where every pivot gives 100 % anti-squat; or, with --move, "
                     "move one point of the bike over a grid and map a metric at sag."))
    add_bike_argument(p)
    p.add_argument("--gear", help="CHAINRINGxCOG, e.g. 32x24 (default: first chainring, middle cog)")
    p.add_argument("--stroke", type=float, metavar="S", help="shock stroke (mm) of the state (default: sag)")
    p.add_argument("--crank-torque", type=float, default=100.0, metavar="NM",
                   help="crank torque (N*m, default 100)")
    p.add_argument("--attitude", choices=("level", "pitch"), default="level", help="where the ground is")
    add_fork_argument(p)
    p.add_argument("--grid", nargs=6, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "NX", "NY"),
                   help="grid of candidates (mm; NX, NY nodes from 2 to 1000). Default: x -200..300, "
                        "y -100..400, 101 x 101 for a torque map; the moved point +-40 mm, 41 x 41 with "
                        "--move; a region's bounding box when a region is given")
    p.add_argument("--move", metavar="POINT", help="sensitivity map: move this point of the bike")
    p.add_argument("--metric", help="sensitivity metric (anti_squat, anti_rise, leverage_ratio, progression, "
                                    "kickback_end, travel; default anti_squat); for a torque map, the field "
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
    p.add_argument("--tyre-clearance", type=float, metavar="MM",
                   help="keep candidates out of the rear tyre's swept envelope plus MM")
    p.add_argument("--target", type=float, help="report the candidate whose metric is closest to this "
                                                "(default 100 for anti_squat/anti_rise, 0 for torque)")
    p.add_argument("--max-kickback", type=float, metavar="DEG",
                   help="best candidate only among |kickback at end of travel| <= DEG")
    p.add_argument("--format", choices=("json", "csv"), default="json", help="output format (default json)")
    p.add_argument("--plot", metavar="PNG", help="also draw the map over the bike to this image")
    p.add_argument("--out", metavar="FILE", help="write to FILE (atomically) instead of standard output")
    p.set_defaults(func=run)


# ------------------------------------------------------------------ helpers
def _region(args, bike, grid_rect):
    """The region the candidates must lie in, or None."""
    from pathlib import Path

    from ..errors import UsageError
    from ..pivots.regions import feasible_region, load_region, rectangle, region_from_bike, region_names

    within = None

    def meet(geom):
        nonlocal within
        within = geom if within is None else within.intersection(geom)

    if args.region is not None:
        path = Path(args.region)
        if path.suffix.lower() in (".json", ".toml", ".csv") or path.exists():
            meet(load_region(path))
        elif args.region in region_names(bike):
            meet(region_from_bike(bike, args.region))
        else:
            have = ", ".join(region_names(bike)) or "none"
            raise UsageError(f"--region {args.region!r} is neither a polygon file nor a [regions.NAME] "
                             f"table of the bike file (it has: {have})")
    if args.feasible:
        if args.move is None:
            raise UsageError("--feasible needs --move POINT (or give --region NAME)")
        meet(region_from_bike(bike, args.move))
    lengths = {}
    for name, lo, hi in args.length:
        bike.point(name)  # names an unknown point
        lengths[name] = (_num(lo, f"--length {name} MIN"), _num(hi, f"--length {name} MAX"))
    keep = [load_region(f) for f in args.keep_out]
    if lengths or keep or args.tyre_clearance is not None:
        if within is None and not lengths:
            within = rectangle(*grid_rect)
        within = feasible_region(bike, lengths, within=within, keep_out=keep,
                                 tyre_clearance=args.tyre_clearance)
    if within is not None and (within.is_empty or not within.area > 0):
        raise UsageError("the region is empty")
    return within


def _num(text, what):
    from ..errors import UsageError

    try:
        return float(text)
    except ValueError:
        raise UsageError(f"{what} must be a number, not {text!r}") from None


def _grid(args, bike, default, nodes):
    from ..pivots.regions import grid_over, make_grid

    rect = tuple(args.grid[:4]) if args.grid else default[:4]
    region = _region(args, bike, tuple(_num(v, w) for v, w in zip(rect, ("grid XMIN", "grid XMAX",
                                                                         "grid YMIN", "grid YMAX"))))
    if args.grid:
        return make_grid(*args.grid, region=region)
    if region is not None:
        return grid_over(region, nodes, nodes)
    return make_grid(*default)


def _best(args, result, metric):
    from ..errors import UsageError
    from ..pivots.regions import best_candidate

    if args.target is None and args.max_kickback is None:
        return None, False
    target = args.target
    if target is None:
        if metric in ("anti_squat", "anti_rise"):
            target = 100.0
        elif metric == "torque":
            target = 0.0
        else:
            raise UsageError(f"give --target for metric {metric!r}")
    return best_candidate(result, metric=metric, target=target, max_kickback=args.max_kickback), True


def _csv(x, y, columns, units):
    import csv
    import io
    import math

    import numpy as np

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["x (mm)", "y (mm)"] + [f"{c} ({units[c]})" if units.get(c) else c for c in columns])
    xx, yy = np.meshgrid(x, y)
    cols = [np.asarray(v).ravel() for v in columns.values()]
    for k, (px, py) in enumerate(zip(xx.ravel(), yy.ravel())):
        row = [repr(float(px)), repr(float(py))]
        for c in cols:
            v = c[k]
            if isinstance(v, (bool, np.bool_)):
                row.append("1" if v else "0")
            else:
                row.append(repr(float(v)) if math.isfinite(v) else "")
        w.writerow(row)
    return buf.getvalue()


def _check_plot_path(path):
    from pathlib import Path

    from ..errors import UsageError

    if path is not None and Path(path).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise UsageError(f"--plot {path}: the image must end in .png, .svg or .pdf")


def _save_plot(ax, path):
    import io
    from pathlib import Path

    from ..fileio import atomic_write_bytes

    buf = io.BytesIO()
    ax.figure.savefig(buf, format=Path(path).suffix.lower().lstrip("."), dpi=130)
    atomic_write_bytes(path, buf.getvalue())
    import matplotlib.pyplot as plt

    plt.close(ax.figure)


def _plot_backend():
    import matplotlib

    matplotlib.use("Agg")


# --------------------------------------------------------------------- run
def run(args) -> int:
    from ..errors import UsageError

    _check_plot_path(args.plot)
    bike = load_bike_argument(args.bike)
    if args.move is not None:
        return _run_move(args, bike)
    metric = args.metric
    if metric is not None and metric not in _TORQUE_METRICS:
        raise UsageError(f"unknown torque-map metric {metric!r} (choose from {', '.join(_TORQUE_METRICS)}; "
                         "sensitivity metrics need --move POINT)")
    return _run_torque(args, bike, metric)


def _run_torque(args, bike, metric):
    """Torque map; ``metric`` (None: plot torque, target anti-squat) is plotted and targeted."""
    import json

    import numpy as np

    from ..pivots.maps import TORQUE_FIELDS, drive_state, torque_map

    state = drive_state(bike, stroke=args.stroke, gear=args.gear, crank_torque=args.crank_torque,
                        attitude=args.attitude, fork=args.fork)
    grid = _grid(args, bike, DEFAULT_TORQUE_GRID, DEFAULT_REGION_NODES_TORQUE)
    res = torque_map(bike, grid, state=state)
    best, wanted = _best(args, res, metric or "anti_squat")
    x0, x1, y0, y1 = grid.bounds
    ax_, ay_ = state.axle
    seg = res.zero_line.segment(min(x0, ax_) - 1.0, max(x1, ax_) + 1.0, min(y0, ay_) - 1.0, max(y1, ay_) + 1.0)
    if seg is None:  # pragma: no cover - the line runs through the axle, inside that box
        seg = np.array([state.axle, state.axle + 1000.0 * res.zero_line.direction])
    if args.format == "json":
        doc = {"bike": bike.name, "kind": "torque", "stroke": state.stroke, "gear": list(state.gear),
               "crank_torque": state.crank_torque, "attitude": state.attitude,
               "units": {"x": "mm", "y": "mm", **TORQUE_FIELDS, "zero_line": "mm", "forces": "N"},
               "x": res.x.tolist(), "y": res.y.tolist()}
        for k in TORQUE_FIELDS:
            doc[k] = getattr(res, k).tolist()
        doc["zero_line"] = seg.tolist()
        doc["zero_line_point"] = res.zero_line.point.tolist()
        doc["zero_line_direction"] = res.zero_line.direction.tolist()
        doc["axle"] = state.axle.tolist()
        doc["forces"] = {"chain_tension": state.chain_tension, "traction": state.traction,
                         "load_transfer": state.load_transfer, "resultant": state.resultant.tolist()}
        if grid.region is not None:
            doc["inside"] = grid.inside.tolist()
        if wanted:
            doc["best"] = None if best is None else best.to_dict()
        text = json.dumps(json_safe(doc), allow_nan=False) + "\n"
    else:
        text = _csv(res.x, res.y, {k: getattr(res, k) for k in TORQUE_FIELDS}, TORQUE_FIELDS)
    emit(text, args.out)
    if wanted and best is None:
        import sys

        print("linkage: note: no candidate meets the target's conditions", file=sys.stderr)
    if args.plot:
        _plot_backend()
        from ..pivots.plot import plot_torque_map

        _save_plot(plot_torque_map(res, bike, field=metric or "torque", best=best), args.plot)
    return 0


def _run_move(args, bike):
    import json

    from ..errors import UsageError
    from ..pivots.maps import METRICS, sensitivity_map

    if args.move not in bike.point_names:
        raise UsageError(f"--move: unknown point {args.move!r} (the bike has {', '.join(bike.point_names)})")
    metric = args.metric or "anti_squat"
    if metric not in METRICS:
        raise UsageError(f"unknown metric {metric!r} (choose from {', '.join(METRICS)})")
    px, py = bike.point(args.move)
    h, n = DEFAULT_MOVE_HALF, DEFAULT_MOVE_NODES
    grid = _grid(args, bike, (px - h, px + h, py - h, py + h, n, n), DEFAULT_REGION_NODES_MOVE)
    res = sensitivity_map(bike, args.move, grid, metric, stroke=args.stroke, gear=args.gear,
                          attitude=args.attitude, steps=args.steps, fork=args.fork)
    best, wanted = _best(args, res, metric)
    if args.format == "json":
        doc = {"bike": bike.name, "kind": "sensitivity", "point": args.move, "metric": metric,
               "stroke": res.stroke, "steps": res.steps, "gear": list(res.gear), "attitude": res.attitude,
               "units": {"x": "mm", "y": "mm", **METRICS}, "x": res.x.tolist(), "y": res.y.tolist()}
        for k in METRICS:
            doc[k] = res.metrics[k].tolist()
        doc["valid"] = res.valid.tolist()
        doc["failed"] = res.failed
        doc["outside"] = res.outside
        doc["current"] = {"x": float(px), "y": float(py), **res.current}
        if wanted:
            doc["best"] = None if best is None else best.to_dict()
        text = json.dumps(json_safe(doc), allow_nan=False) + "\n"
    else:
        text = _csv(res.x, res.y, {"valid": res.valid, **res.metrics}, METRICS)
    emit(text, args.out)
    import sys

    if res.failed:
        print(f"linkage: note: {res.failed} of {res.valid.size - res.outside} candidates do not assemble "
              "over the stroke (masked)", file=sys.stderr)
    if wanted and best is None:
        print("linkage: note: no candidate meets the target's conditions", file=sys.stderr)
    if args.plot:
        _plot_backend()
        from ..pivots.plot import plot_sensitivity_map

        _save_plot(plot_sensitivity_map(res, bike, best=best), args.plot)
    return 0
