"""The ``linkage`` command line.

Each sub-command lives in its own module under :mod:`linkage.commands` with a
``register(subparsers)`` function.  Those modules import only the standard
library at import time; heavy imports (sympy, matplotlib, viser) happen
inside the command that needs them, so ``linkage analyze`` starts fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import LinkageError

#: Sub-command modules, in the order ``linkage --help`` lists them.
COMMAND_MODULES = (
    "linkage.commands.analyze",
    "linkage.commands.geometry",
    "linkage.commands.plot",
    "linkage.commands.pivots",
    "linkage.commands.optimize",
    "linkage.commands.view",
    "linkage.commands.spring",
    "linkage.commands.ride",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit status 2."""

    def error(self, message):  # pragma: no cover - exercised via CLI tests
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``linkage`` argument parser, with every sub-command registered."""
    parser = _Parser(prog="linkage", description="Bicycle rear-suspension linkage kinematics and pivot analysis.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"linkage {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # a command still being written
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``linkage`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except LinkageError as exc:
        print(f"linkage: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
