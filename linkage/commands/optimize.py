"""``linkage optimize``: move points of a bike until it meets target bands (or trace a Pareto front)."""

from __future__ import annotations

import sys
from pathlib import Path

from .. import budget, plot, synthesis
from ..cad import export_drawing
from ..errors import UsageError
from ..jsonio import dumps
from ..kinematics.topology import plan_for
from ..options import OutputFormat, check_count
from ..pivots.candidates import clearance
from ..pivots.regions import load_region
from ..synthesis.cluster import check_address, identify
from ..synthesis.designs import check_workers
from ..synthesis.metrics import metrics_help
from ..tomledit import read_raw_text, write_bike
from .analyze import (add_attitude_argument, add_bike_argument, add_fork_argument, add_yes_argument, emit,
                      finite_float, load_bike_argument)


def register(sub) -> None:
    p = sub.add_parser(
        "optimize", help="move points to meet target bands on any metric; Pareto fronts",
        description=("Search the positions of the --move points (differential evolution over whole "
                     "populations at once) for designs that meet every --target band, ranked by "
                     "--minimize/--maximize or by the distance to the band centres; write the best as bike "
                     "files that keep the input's comments."))
    add_bike_argument(p)
    plain = p.format_help

    def format_help():  # the metrics are listed lazily: building the parser imports nothing of the package
        return plain() + "\n" + metrics_help() + "\n"

    p.format_help = format_help
    p.add_argument("--list-metrics", action="store_true",
                   help="list every metric and qualifier with its unit, and exit")
    p.add_argument("--move", action="append", default=[], metavar="POINT",
                   help="a point to move (repeatable; required)")
    p.add_argument("--target", action="append", default=[], metavar="METRIC=LO:HI",
                   help="a band, e.g. anti_squat@sag=95:110, kickback_end=:12, anti_squat@sag:all_gears=80:130, "
                        "leverage_ratio@end=2.3:2.6 (repeatable; either end may be empty)")
    p.add_argument("--target-curve", action="append", default=[], metavar="CURVE=FILE.csv:TOL",
                   help="a target curve against wheel travel with a tolerance, e.g. leverage_ratio=lr.csv:0.05 "
                        "(columns: wheel travel mm, value; curves leverage_ratio, anti_squat, anti_rise, kickback, "
                        "...; repeatable)")
    sense = p.add_mutually_exclusive_group()
    sense.add_argument("--minimize", metavar="METRIC", help="rank the designs meeting every band by this metric")
    sense.add_argument("--maximize", metavar="METRIC", help="rank them by this metric, largest first")
    p.add_argument("--road", metavar="CLASS|SPEC",
                   help="the road of comfort_av: an ISO 8608 class letter (A-H) or a linkage ride --road SPEC "
                        "(default C)")
    p.add_argument("--speed", type=finite_float, metavar="M/S", help="riding speed of comfort_av (m/s, default 5)")
    p.add_argument("--ride-duration", type=finite_float, metavar="S",
                   help="simulated seconds of each comfort_av ride (default 4)")
    p.add_argument("--pareto", metavar="M1,M2",
                   help="instead of one best design, the non-dominated designs over two metrics (each minimised; "
                        "prefix max: to maximise one)")
    p.add_argument("--samples", type=int, default=4096, help="designs sampled for --pareto (default 4096)")
    p.add_argument("--gear", help="CHAINRINGxCOG (default: first chainring, middle cog)")
    add_attitude_argument(p, help="where the ground is")
    add_fork_argument(p)
    p.add_argument("--steps", type=int, default=101, help="stroke samples per candidate (default 101)")
    p.add_argument("--region", action="append", default=[], metavar="[POINT=]SPEC",
                   help="the region a moved point must stay in: a polygon file or a [regions.NAME] table "
                        "(POINT= may be left out with one --move; repeatable)")
    p.add_argument("--feasible", action="store_true",
                   help="require a [regions.POINT] table for every moved point (by default each moved point with "
                        "one stays in it)")
    p.add_argument("--ignore-regions", action="store_true", help="ignore the bike file's [regions] tables")
    p.add_argument("--length", nargs=3, action="append", default=[], metavar=("A[:B]", "MIN", "MAX"),
                   help="distance range (mm) between points A and B of the design; A alone with one --move "
                        "means from the moved point to A (repeatable)")
    p.add_argument("--keep-out", action="append", default=[], metavar="FILE",
                   help="polygon file of an area no moved point may occupy (repeatable)")
    p.add_argument("--span", type=finite_float, default=40.0, metavar="MM",
                   help="a moved point without a region ranges over its drawn position +- MM (default 40)")
    p.add_argument("--tyre-clearance", type=finite_float, default=0.0, metavar="MM",
                   help="margin of the default tyre keep-out (mm, default 0)")
    p.add_argument("--min-spacing", type=finite_float, default=25.0, metavar="MM",
                   help="no moved point closer than MM to another unless drawn concentric (default 25)")
    p.add_argument("--chainring-clearance", type=finite_float, default=5.0, metavar="MM",
                   help="keep moved points, over the travel, this far outside the largest chainring's pitch circle "
                        "(default 5)")
    p.add_argument("--chain-clearance", type=finite_float, default=5.0, metavar="MM",
                   help="keep moved points, over the travel, this far off the chain's tension run (default 5)")
    p.add_argument("--no-default-keep-out", action="store_true",
                   help="turn the tyre, chainring, chain-run and spacing keep-outs off")
    shock = p.add_mutually_exclusive_group()
    shock.add_argument("--shock", metavar="E2ExSTROKE",
                       help="the shock every design has, e.g. 210x55 (mm; default: the bike's own). A moved shock "
                            "eye never changes the shock: the other eye slides along the shock to keep its size")
    shock.add_argument("--shock-sizes", metavar="metric|trunnion|FILE",
                       help="let the search choose the shock among standard sizes: the shipped metric or trunnion "
                            "table, or a TOML file of [eye_to_eye, stroke] pairs; the written file records the size")
    p.add_argument("--top", type=int, default=1, metavar="K", help="write and list the K best designs (default 1)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0): the same seed, the same designs")
    p.add_argument("--popsize", type=int, default=24, help="population per design variable (default 24)")
    p.add_argument("--maxiter", type=int, default=60, help="generations (default 60)")
    p.add_argument("--islands", type=int, default=1, metavar="K",
                   help="K independent searches side by side (the first is the --seed search alone), their candidates "
                        "evaluated in one batch per generation: the best of K seeds in one run, and batches large "
                        "enough for a cluster (default 1)")
    p.add_argument("--no-polish", action="store_true",
                   help="skip the final polish (a compass search in batches, about 5-10 %% of the search time)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="threads evaluating each population (default 1), or with --dask local the workers of the "
                        "local cluster (default 2)")
    p.add_argument("--dask", metavar="ADDRESS",
                       help="evaluate on a dask.distributed scheduler at ADDRESS, or 'local' for a LocalCluster "
                            "of threads listening on 127.0.0.1 only (needs the distributed extra)")
    p.add_argument("--format", choices=(OutputFormat.TABLE, OutputFormat.JSON), default="table", help="output format")
    p.add_argument("--out", metavar="BEST.toml",
                   help="write the best design(s) as bike files: BEST.toml, BEST-2.toml, ...; a .dxf or .svg "
                        "name writes them as CAD drawings instead (top-out, sag and full travel, as linkage export)")
    p.add_argument("--plot", metavar="PNG", help="with --pareto: draw the front to this image")
    add_yes_argument(p)
    p.set_defaults(func=run)


def _regions(args) -> dict:
    out = {}
    for spec in args.region:
        name, eq, value = spec.partition("=")
        if not eq:
            if len(args.move) != 1:
                raise UsageError(f"--region {spec!r}: write POINT=SPEC when several points move")
            name, value = args.move[0], spec
        out[name] = value
    return out


def _lengths(args) -> list:
    out = []
    for ab, lo, hi in args.length:
        a, colon, b = ab.partition(":")
        if not colon:
            if len(args.move) != 1:
                raise UsageError(f"--length {ab}: write A:B when several points move")
            a, b = args.move[0], ab
        try:
            out.append((a, b, float(lo), float(hi)))
        except ValueError:
            raise UsageError(f"--length {ab}: MIN and MAX must be numbers, not {lo!r} {hi!r}") from None
    return out


def _write_designs(result, bike, out) -> list:
    import tomlkit

    path = Path(out)
    if path.suffix.lower() in (".dxf", ".svg"):  # the designs as CAD drawings (linkage export's layers)
        written = []
        for k, design in enumerate(result.designs, 1):
            target = path if k == 1 else path.with_name(f"{path.stem}-{k}{path.suffix}")
            export_drawing(design.bike(result.problem), target)
            written.append(target)
        return written
    if bike.source is None:
        raise UsageError("this bike was not read from a file: nothing to keep the layout of")
    template = read_raw_text(bike.source)
    written = []
    for k, design in enumerate(result.designs, 1):
        target = path if k == 1 else path.with_name(f"{path.stem}-{k}{path.suffix}")
        table = tomlkit.table()
        for key, value in result.design_table(design).items():
            table.add(key, value)
        write_bike(design.bike(result.problem), template, target, source=str(bike.source), tables={"design": table})
        written.append(target)
    return written


def run(args) -> int:
    clearance(args.min_spacing, "--min-spacing")  # the same rule as linkage pivots'
    clearance(args.tyre_clearance, "--tyre-clearance")
    if args.dask is not None and args.dask != "local":
        identify(check_address(args.dask))  # a one-line error within seconds, before any work
    if args.list_metrics:
        print(metrics_help())
        return 0
    if not args.move:
        raise UsageError("give at least one --move POINT")
    bike = load_bike_argument(args.bike, size=args.size)
    if args.out and not args.out.lower().endswith((".toml", ".dxf", ".svg")):
        raise UsageError(f"--out {args.out}: a bike file ends in .toml (or .dxf, .svg for CAD drawings)")
    for option, value in (("--samples", args.samples), ("--popsize", args.popsize), ("--maxiter", args.maxiter)):
        check_count("designs", value, option)
    check_count("islands", args.islands, "--islands")
    candidates = args.samples if args.pareto else (args.islands * args.popsize * 2 * max(len(args.move), 1)
                                                   * (args.maxiter + 1))
    budget.confirm(budget.optimize(candidates, budget.check_steps(args.steps),
                                   shock_driven=plan_for(bike).shock_driven), yes=args.yes)
    options = dict(gear=args.gear, attitude=args.attitude, fork=args.fork, steps=args.steps, regions=_regions(args),
                   feasible=True if args.feasible else (False if args.ignore_regions else None),
                   ignore_regions=args.ignore_regions, lengths=_lengths(args), span=args.span,
                   chainring_clearance=args.chainring_clearance, chain_clearance=args.chain_clearance,
                   min_spacing=args.min_spacing, tyre_clearance=args.tyre_clearance,
                   default_keep_out=not args.no_default_keep_out, shock=args.shock, shock_sizes=args.shock_sizes,
                   road=args.road, speed=args.speed, ride_duration=args.ride_duration)
    if args.keep_out:
        options["keep_out"] = [load_region(f) for f in args.keep_out]
    local_workers = check_workers(2 if args.workers is None else args.workers)
    if args.dask is not None and args.dask != "local" and args.workers is not None:
        raise UsageError("--workers sizes a local cluster (--dask local) or the threads; a remote scheduler "
                         "has its own workers")
    client = synthesis.connect(args.dask, workers=local_workers) if args.dask else None
    threads = 1 if args.workers is None or client is not None else args.workers
    res: synthesis.ParetoResult | synthesis.OptimizeResult
    try:
        if args.pareto:
            axes = [a.strip() for a in args.pareto.split(",")]
            if args.out:
                raise UsageError("--out writes one best design: not with --pareto (use --format json)")
            res = synthesis.pareto_front(bike, moves=args.move, axes=axes, targets=args.target,
                                         samples=args.samples, seed=args.seed, workers=threads, client=client,
                                         **options)
            if args.plot:
                plot.off_screen()
                plot.save_figure(res.plot(), args.plot)
        else:
            if args.plot:
                raise UsageError("--plot draws a Pareto front: give --pareto M1,M2")
            if not args.target and not args.target_curve:
                raise UsageError("give at least one --target METRIC=LO:HI (or --target-curve)")
            res = synthesis.optimize(bike, moves=args.move, targets=args.target, target_curves=args.target_curve,
                                     minimize=args.minimize,
                                     maximize=args.maximize, top=args.top, seed=args.seed, popsize=args.popsize,
                                     maxiter=args.maxiter, islands=args.islands, workers=threads, client=client,
                                     polish=not args.no_polish, **options)
            if args.out:
                for path in _write_designs(res, bike, args.out):
                    print(f"wrote {path}", file=sys.stderr)
    finally:
        if client is not None:
            client.close()
    if args.format == "json":
        emit(dumps(res.to_json_dict()), None)
    else:
        emit(res.to_table(), None)
    return 0
