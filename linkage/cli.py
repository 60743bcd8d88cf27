"""The ``linkage`` command line.

Each sub-command lives in its own module under :mod:`linkage.commands` with a
``register(subparsers)`` function.  Only the module of the command being run
is imported (:data:`COMMAND_MODULES`), and the heavy engines (sympy,
matplotlib, scipy, viser) are imported inside the functions that need them,
so ``linkage analyze`` starts fast.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import re
import sys
import warnings
from typing import NoReturn

from . import __version__, options
from .errors import InclinedDrawingWarning, LinkageError, LinkageWarning
from .terminal import check_arguments, flush_stdout, one_line, stdout_error
from .kinematics import heap

_default_show = warnings.showwarning

#: Sub-command name -> module, in the order ``linkage --help`` lists them.  Only the module of the
#: command being run is imported (and every module for ``linkage --help`` or a mistyped command), so each
#: command module imports what it needs at its top without slowing the others.
COMMAND_MODULES = {
    "analyze": "linkage.commands.analyze",
    "geometry": "linkage.commands.geometry",
    "new": "linkage.commands.new",
    "level": "linkage.commands.level",
    "plot": "linkage.commands.plot",
    "pivots": "linkage.commands.pivots",
    "loads": "linkage.commands.loads",
    "optimize": "linkage.commands.optimize",
    "tolerance": "linkage.commands.tolerance",
    "check": "linkage.commands.check",
    "view": "linkage.commands.view",
    "spring": "linkage.commands.spring",
    "ride": "linkage.commands.ride",
    "import": "linkage.commands.cad_import",
    "export": "linkage.commands.export",
}


#: Commands that leave nothing for the interpreter's teardown to finish once they return (their files written
#: and closed, no child process or thread): :func:`console` freezes the garbage collector before the process
#: exits after one, sparing the teardown's passes over every object (a plot's matplotlib objects: 0.1 s of CPU).
QUICK_EXIT = frozenset({"plot"})

#: What argparse must take as a negative number, not an option: -1, -.5, -2.5e3, -1E-6.
_NEGATIVE_NUMBER = re.compile(r"^-(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?$")


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit status 2.

    Negative numbers in scientific notation (``--grid -1e6 ...``) are
    values, not options.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # pragma: no cover - exercised via CLI tests
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """A :class:`~linkage.errors.LinkageWarning` as one ``linkage: warning: ...`` line on stderr."""
    if issubclass(category, LinkageWarning):
        print(f"linkage: warning: {one_line(message)}", file=sys.stderr)
    else:
        _default_show(message, category, filename, lineno, file, line)


def _deferring(deferred: list):
    """:func:`_show_warning`, keeping :class:`~linkage.errors.InclinedDrawingWarning` messages in ``deferred``."""
    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, InclinedDrawingWarning):
            deferred.append(str(message))
        else:
            _show_warning(message, category, filename, lineno, file, line)

    return show


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``linkage`` argument parser.

    Parameters
    ----------
    argv : list of str, optional
        The arguments it will parse.  When their first word names a command, only that command is
        registered; otherwise (``--help``, a mistyped command, ``None``) every command is.
    """
    parser = _Parser(prog="linkage", description="Bicycle rear-suspension linkage kinematics and pivot analysis.")
    parser.add_argument("--version", action="version", version=f"linkage {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    names = [argv[0]] if argv and argv[0] in COMMAND_MODULES else list(COMMAND_MODULES)
    for name in names:
        importlib.import_module(COMMAND_MODULES[name]).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``linkage`` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    try:
        check_arguments(argv)  # before argparse echoes one back
    except LinkageError as exc:
        print(f"linkage: error: {one_line(exc)}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        settings = options.from_environment()  # the only place linkage reads its settings from the environment
        if not options.wants_default("LINKAGE_MALLOC"):
            heap.keep_freed_memory()  # this process's own heap (the library never touches it)
        deferred: list[str] = []
        with warnings.catch_warnings(), options.using(**settings):
            warnings.simplefilter("default", LinkageWarning)
            warnings.showwarning = _deferring(deferred)
            status = args.func(args)
            for message in dict.fromkeys(deferred):  # printed once the command has run, not before an error
                print(f"linkage: warning: {one_line(message)}", file=sys.stderr)
            flush_stdout()  # what print() left buffered: /dev/full fails here, not at the interpreter's exit
    except LinkageError as exc:
        print(f"linkage: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # a print() to a full or failing standard output; any other OSError is a bug
        error = stdout_error(exc)
        if error is None:
            raise
        print(f"linkage: error: {one_line(error)}", file=sys.stderr)
        return 2
    return int(status or 0)


def console() -> NoReturn:
    """The ``linkage`` program (the console script and ``python -m linkage``): :func:`main`, then exit.

    After a command of :data:`QUICK_EXIT` the garbage collector is frozen (:func:`gc.freeze`) first: the
    process is ending, its files are written, and the collections of the interpreter's teardown would only
    walk every object once more.  Exit handlers run as before; objects kept alive only by reference cycles
    are left to the operating system (hence the short list of commands that leave nothing open).
    """
    argv = sys.argv[1:]
    status = main(argv)
    if argv and argv[0] in QUICK_EXIT:
        gc.freeze()
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    console()
