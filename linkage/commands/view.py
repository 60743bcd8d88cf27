"""``linkage view``: drag pivots in a browser and watch every curve change."""

from __future__ import annotations

from .analyze import add_bike_argument, add_fork_argument, load_bike_argument


def register(sub) -> None:
    p = sub.add_parser("view", help="interactive viewer: drag pivots, watch the curves (browser)",
                       description="Serve an interactive viser viewer of a bike: drag pivots, shock eyes "
                                   "and the axle, animate the travel, compare curves, save the edit.")
    add_bike_argument(p)
    p.add_argument("--port", type=int, default=8080, help="TCP port (default 8080; 0: any free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to bind (default 127.0.0.1, this machine only)")
    p.add_argument("--steps", type=int, default=201, help="stroke samples per analysis (default 201)")
    add_fork_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import UsageError

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port must be 0..65535, not {args.port}")
    if not 2 <= args.steps <= 100_000:
        raise UsageError(f"--steps must be 2..100000, not {args.steps}")
    bike = load_bike_argument(args.bike)
    from ..geometry import fork_mode

    fork_mode(bike, args.fork)  # a one-line error before the server starts
    from ..viewer.app import run as serve

    try:
        serve(bike, host=args.host, port=args.port, steps=args.steps, fork=args.fork)
    except OSError as exc:
        raise UsageError(f"cannot serve on {args.host}:{args.port} ({exc.strerror or exc})") from None
    return 0
