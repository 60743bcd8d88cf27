"""``linkage loads``: the force in every joint, the shock and every link through the travel, and bearing swings."""

from __future__ import annotations

import numpy as np

from .. import plot
from ..errors import UsageError
from ..fileio import atomic_write_text
from ..pivots.regions import make_grid
from ..statics import loads
from ..statics.maps import map_csv, map_json, map_table, pivot_load_map
from ..statics.plot import plot_pivot_load_map
from .analyze import (about, add_attitude_argument, add_bike_argument, add_output_arguments, emit, finite_float,
                      load_bike_argument, output_format)
from .pivots import check_plot_path

CASES = ("static", "pedal", "brake", "bump", "landing", "custom")


def register(sub) -> None:
    p = sub.add_parser("loads", help="pivot, shock and link loads and bearing swing for a load case",
                       description="Statics of the whole mechanism through the travel: the force in every joint "
                                   "(on each of its bodies), the shock force and the axial force of two-force "
                                   "links for a load case, and each bearing's swing.")
    add_bike_argument(p)
    p.add_argument("--case", choices=CASES, default="static",
                   help="load case (default static: the weight on both tyres)")
    p.add_argument("--mass", type=finite_float, metavar="KG", help="bike + rider (default [mass] total, else 100)")
    p.add_argument("--crank-torque", type=finite_float, dest="crank_torque", metavar="NM",
                   help="pedal: crank torque in N*m (default 100)")
    p.add_argument("--gear", help="pedal: CHAINRINGxCOG, e.g. 32x24 (default: first chainring, middle cog)")
    p.add_argument("--gearbox-ratio", type=finite_float, dest="gearbox_ratio", metavar="I",
                   help="pedal: gearbox ratio (crank turns per output-sprocket turn)")
    p.add_argument("--decel", type=finite_float, metavar="G", help="brake: deceleration in g (default 0.4)")
    p.add_argument("--rear-share", type=finite_float, dest="rear_share", metavar="F",
                   help="brake: the rear brake's share of the braking force, 0..1 (default 0.5)")
    p.add_argument("--factor", type=finite_float, metavar="N",
                   help="bump/landing: wheel force over the static rear load at sag (default 2 / 3)")
    p.add_argument("--angle", type=finite_float, metavar="DEG",
                   help="bump/landing: the wheel force's direction, degrees from vertical, + rearwards (default 0)")
    p.add_argument("--forces", metavar="FILE.toml", help="custom: [[force]] and [[couple]] tables")
    p.add_argument("--steps", type=int, default=201, help="stroke samples from top-out to full stroke (default 201)")
    add_attitude_argument(p)
    add_output_arguments(p)
    p.add_argument("--plot", metavar="PNG", help="draw force against wheel travel and the polar traces to this image")
    p.add_argument("--fea", metavar="FILE.csv",
                   help="write each joint's force on each body, in frame and body coordinates, at --fea-strokes")
    p.add_argument("--fea-strokes", dest="fea_strokes", default="top,sag,full", metavar="LIST",
                   help="comma-separated shock strokes in mm, or top, sag, full (default top,sag,full)")
    p.add_argument("--map", nargs=6, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "NX", "NY"),
                   help="instead: the main-pivot load of a single pivot at each node of this grid (mm; NX, NY "
                        "nodes), the case's forces at --map-stroke; --plot draws its contours")
    p.add_argument("--map-stroke", type=finite_float, dest="map_stroke", metavar="MM",
                   help="shock stroke of the map's state (default: sag)")
    p.set_defaults(func=run)


def _fea_strokes(text: str, bike) -> list[float]:
    named = {"top": 0.0, "sag": bike.shock.sag_stroke, "full": bike.shock.stroke}
    out = []
    for item in text.split(","):
        item = item.strip()
        if item in named:
            out.append(named[item])
            continue
        try:
            v = float(item)
        except ValueError:
            raise UsageError(f"--fea-strokes: {item!r} is not a stroke in mm nor top, sag, full") from None
        if not 0.0 <= v <= bike.shock.stroke:
            raise UsageError(f"--fea-strokes: stroke {item} mm is outside the shock's stroke "
                             f"0..{bike.shock.stroke:g} mm")
        out.append(v)
    return out


def run(args) -> int:
    if args.plot is not None:
        check_plot_path(args.plot)
    if args.forces is not None and args.case != "custom":
        raise UsageError("--forces is for --case custom")
    bike = load_bike_argument(args.bike, size=args.size)
    if args.map is not None:
        return _run_map(args, bike)
    with about(bike):
        fea = _fea_strokes(args.fea_strokes, bike) if args.fea else []
        result = loads(bike, case=args.case, steps=args.steps, strokes=fea, mass=args.mass,
                       crank_torque=args.crank_torque, gear=args.gear, gearbox_ratio=args.gearbox_ratio,
                       decel=args.decel, rear_share=args.rear_share, factor=args.factor, angle=args.angle,
                       custom=args.forces, attitude=args.attitude)
        text = {"table": result.to_table, "json": result.to_json, "csv": result.to_csv}[output_format(args)]()
    if args.fea:
        idx = [int(np.argmin(np.abs(result.stroke - s))) for s in fea]
        atomic_write_text(args.fea, result.fea_csv(idx))
    if args.plot:
        plot.off_screen()
        plot.save_figure(result.plot()[0], args.plot)
    emit(text, args.out)
    return 0


def _run_map(args, bike) -> int:
    with about(bike):
        grid = make_grid(*args.map)
        m = pivot_load_map(bike, grid.points, stroke=args.map_stroke, case=args.case, mass=args.mass,
                           crank_torque=args.crank_torque, gear=args.gear, gearbox_ratio=args.gearbox_ratio,
                           decel=args.decel, rear_share=args.rear_share, factor=args.factor, angle=args.angle,
                           custom=args.forces, attitude=args.attitude)
        fmt = output_format(args)
        text = {"table": lambda: map_table(m, bike.name, args.case), "csv": lambda: map_csv(m),
                "json": lambda: map_json(m, bike.name, args.case)}[fmt]()
    if args.plot:
        plot.off_screen()
        plot.save_figure(plot_pivot_load_map(m, bike), args.plot)
    emit(text, args.out)
    return 0
