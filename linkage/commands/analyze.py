"""``linkage analyze``: every kinematic curve of a bike, as a table, JSON or CSV."""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path

from .. import budget, examples
from ..analysis import analyze
from ..errors import LinkageError
from ..fileio import atomic_write_text
from ..options import Attitude, ForkMode, OutputFormat, SprocketRadius
from ..design_check import check_design
from ..terminal import write_stdout
from ..bikefile import load_bike, size_names_of


def add_bike_argument(parser, *, nargs="?"):
    """The optional BIKE.toml argument shared by the commands (default: the bundled example)."""
    parser.add_argument("bike", nargs=nargs, metavar="BIKE.toml",
                        help="bike file (default: the bundled Horst four-bar example)")
    parser.add_argument("--size", metavar="NAME",
                        help="the frame size: one of the file's [sizes.NAME] tables (default: the file's own numbers)")


def add_fork_argument(parser):
    """The ``--fork top|sag|follow`` option shared by the commands that take ``--attitude``."""
    parser.add_argument("--fork", choices=ForkMode.values(), default=None,
                        help="fork compression for the pitch attitude and the geometry: top (as drawn, at "
                             "top-out), sag (held at the fork's sag) or follow (the fork's travel fraction "
                             "follows the rear's); default sag with a [fork] table, else top")


def add_attitude_argument(parser, *, help: str = "where the ground is (default level)"):
    """The ``--attitude level|pitch`` option shared by the commands."""
    parser.add_argument("--attitude", choices=Attitude.values(), default=Attitude.LEVEL.value, help=help)


def load_bike_argument(value, size=None):
    """Load the bike named on the command line, or the bundled example, and check its plausibility.

    ``size`` is the ``--size`` given (one of the file's ``[sizes.NAME]``
    tables).  Loading runs the static bounds of
    :data:`linkage.plausibility.TABLE`; :func:`linkage.design_check.check_design`
    runs the motion and design ones (every command goes through here).
    """
    if value is None:
        bike = examples.load() if size is None else load_bike(examples.path(), size=size)
    else:
        bike = load_bike(value, size=size)
    with about(bike):
        check_design(bike)
    return bike


def load_sizes_argument(value) -> dict:
    """Every frame size of the bike named on the command line (``--sizes``): ``{name: bike}``."""
    path = examples.path() if value is None else value
    return {name: load_bike_argument(path, size=name) for name in size_names_of(path)}


def finite_float(text: str) -> float:
    """argparse type: a finite number (``nan``, ``inf`` and overflowing values such as 1e400 are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, not {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {text!r}")
    return value


@contextlib.contextmanager
def about(bike, *others):
    """Name ``bike``'s file in any :class:`~linkage.errors.LinkageError` raised inside that names no file yet.

    ``others`` are the other files the block reads (a sketch): an error that
    names one of them is about it, and is left as it is.
    """
    try:
        yield
    except LinkageError as exc:
        source = getattr(bike, "source", None)
        named = [str(f) for f in (source, *others) if f is not None]
        if source is not None and not any(f in str(exc) for f in named):
            exc.args = (f"{source}: {exc}",) + exc.args[1:]
        raise


def add_yes_argument(parser):
    """``--yes``: run work estimated to take more than a minute."""
    parser.add_argument("--yes", action="store_true",
                        help="run even when the work is estimated to take more than a minute")


#: The format an ``--out`` file's suffix asks for when ``--format`` is not given.
SUFFIX_FORMATS = {".json": OutputFormat.JSON.value, ".csv": OutputFormat.CSV.value, ".txt": OutputFormat.TABLE.value}


#: Every text output format, the default of :func:`add_output_arguments`.
FORMATS = OutputFormat.values()


def add_output_arguments(p, formats=FORMATS, *, default: str = "a table") -> None:
    """``--format`` (default: the ``--out`` file's suffix, else ``default``) and ``--out FILE``."""
    suffixes = ", ".join(k for k, v in SUFFIX_FORMATS.items() if v in formats)
    p.add_argument("--format", choices=formats,
                   help=f"output format (default: from the --out file's suffix, {suffixes}; else {default})")
    p.add_argument("--out", metavar="FILE", help="write to FILE (atomically) instead of standard output")
    p.set_defaults(output_formats=formats)


def output_format(args, default: str = "table") -> str:
    """The ``--format`` given, else the one the ``--out`` file's suffix names, else ``default``."""
    if args.format is not None:
        return args.format
    if args.out:
        fmt = SUFFIX_FORMATS.get(Path(args.out).suffix.lower())
        if fmt is not None and fmt in args.output_formats:
            return fmt
    return default


def emit(text: str, out: str | None) -> None:
    """Print ``text``, or write it atomically to ``out``."""
    if out:
        atomic_write_text(out, text)
    else:
        write_stdout(text)


def register(sub) -> None:
    p = sub.add_parser("analyze", help="kinematic curves and summary of a bike",
                       description="Solve a bike over its shock stroke and report every kinematic curve.")
    add_bike_argument(p)
    p.add_argument("--gear", help="CHAINRINGxCOG, e.g. 32x24 (default: first chainring, middle cog)")
    p.add_argument("--gearbox-ratio", type=float, metavar="I", dest="gearbox_ratio",
                   help="gearbox ratio (crank turns per output-sprocket turn) of a bike with a gearbox; "
                        "default the first of [drivetrain] gearbox_ratios")
    p.add_argument("--steps", type=int, default=201, help="stroke samples from top-out to full stroke (default 201)")
    add_attitude_argument(p)
    add_fork_argument(p)
    p.add_argument("--sprocket-radius", choices=SprocketRadius.values(), default=SprocketRadius.EXACT.value,
                   dest="radius",
                   help="sprocket pitch radius: exact p/(2 sin(pi/N)) (default) or approx N p/(2 pi), "
                        "the convention of some other tools")
    add_output_arguments(p)
    add_yes_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    budget.confirm(budget.analysis(budget.check_steps(args.steps)), yes=args.yes)
    bike = load_bike_argument(args.bike, size=args.size)
    with about(bike):
        result = analyze(bike, gear=args.gear, steps=args.steps, attitude=args.attitude, radius=args.radius,
                         gearbox_ratio=args.gearbox_ratio, fork=args.fork)
        text = {"table": result.to_table, "json": result.to_json, "csv": result.to_csv}[output_format(args)]()
    emit(text, args.out)
    return 0
