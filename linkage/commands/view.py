"""``linkage view``: drag pivots in a browser and watch every curve change."""

from __future__ import annotations

from pathlib import Path

from ..errors import UsageError
from ..extras import require
from ..geometry import fork_mode
from ..options import check_count
from ..viewer.app import run as serve
from ..viewer.photo import check_photo
from .analyze import add_bike_argument, add_fork_argument, load_bike_argument


def register(sub) -> None:
    p = sub.add_parser("view", help="interactive viewer: drag pivots, watch the curves (browser)",
                       description="Serve an interactive viser viewer of a bike: drag pivots, shock eyes "
                                   "and the axle, animate the travel, compare curves, save the edit.")
    add_bike_argument(p)
    p.add_argument("compare", nargs="?", metavar="B.toml",
                   help="a second bike to compare, read-only: its curves in the plots (labelled by its file "
                        "name) and its bodies drawn faint")
    p.add_argument("--port", type=int, default=8080, help="TCP port (default 8080; 0: any free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to bind (default 127.0.0.1, this machine only; any other is reachable "
                        "from the network and prints a warning)")
    p.add_argument("--read-only", action="store_true", help="no Save or Save as: nothing is written")
    p.add_argument("--save-dir", metavar="DIR",
                   help="the folder Save as writes under (default: the bike file's folder; for a bundled "
                        "example, the current folder)")
    p.add_argument("--photo", metavar="IMAGE", help="a side photo (PNG/JPEG) to trace, laid behind the bike")
    p.add_argument("--steps", type=int, default=201, help="stroke samples per analysis (default 201)")
    add_fork_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    check_count("port", args.port, "--port")
    check_count("map_steps", args.steps, "--steps")
    require("viewer", "linkage view")
    bike = load_bike_argument(args.bike, size=args.size)
    compare = None if args.compare is None else load_bike_argument(args.compare)  # a bad file: said here
    fork_mode(bike, args.fork)  # a one-line error before the server starts
    if args.photo is not None:
        check_photo(args.photo)  # missing, a FIFO, not PNG/JPEG, too many pixels: said here, not in the browser
    try:
        serve(bike, host=args.host, port=args.port, steps=args.steps, read_only=args.read_only, fork=args.fork,
              save_dir=args.save_dir, photo=None if args.photo is None else str(Path(args.photo).resolve()),
              compare=compare)
    except OSError as exc:
        raise UsageError(f"cannot serve on {args.host}:{args.port} ({exc.strerror or exc})") from None
    return 0
