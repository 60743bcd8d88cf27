r"""The command line's edge: one-line messages, bounded arguments, standard output that may fail.

Everything a user typed or a file named can reach a message: a file name or
a bike name with a newline must not split a one-line error in two, so
:func:`one_line` shows control characters escaped (``\n``, ``\x1b``).
Arguments longer than :data:`MAX_ARGUMENT_CHARS` are refused before any work
(a 100 000-character ``--title`` would otherwise take a minute to lay out).
Standard output may be closed, full (``/dev/full``) or a pipe whose reader
left: :func:`write_stdout` and :func:`flush_stdout` turn a failed write into
a one-line :class:`~linkage.errors.UsageError`.
"""

from __future__ import annotations

import errno
import os
import sys

from .errors import UsageError

__all__ = ["one_line", "check_arguments", "write_stdout", "flush_stdout", "stdout_error", "progress_bar",
           "MAX_ARGUMENT_CHARS"]

#: Longest command-line argument (characters): the longest path Linux takes (PATH_MAX).
MAX_ARGUMENT_CHARS = 4096

_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(ch: str) -> str:
    if ch in _NAMED:
        return _NAMED[ch]
    code = ord(ch)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def one_line(text) -> str:
    r"""``text`` as one printable line: newlines, tabs and every other control or format character escaped.

    Printable characters (accents, CJK, emoji) stay as they are; a backslash
    stays a single backslash.

    >>> one_line("bad\nname\x1b[31m")
    'bad\\nname\\x1b[31m'
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else _escape(ch) for ch in text)


def check_arguments(argv, *, limit: int = MAX_ARGUMENT_CHARS) -> None:
    """Refuse any argument longer than ``limit`` characters, naming its position (a one-line UsageError)."""
    for k, arg in enumerate(argv, 1):
        if isinstance(arg, str) and len(arg) > limit:
            shown = one_line(arg[:24])
            raise UsageError(f"argument {k} ({shown}...) is {len(arg):,} characters long; at most {limit:,}")


def _silence_stdout() -> None:
    """Point file descriptor 1 at /dev/null so the interpreter's final flush does not fail a second time."""
    stream = sys.stdout
    if stream is None:
        return
    try:
        fd = stream.fileno()
    except (OSError, ValueError, AttributeError):  # a StringIO (tests) or a closed stream
        return
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, fd)
        finally:
            os.close(null)
    except OSError:
        pass


def _failed(exc: OSError) -> UsageError:
    _silence_stdout()
    return UsageError(f"cannot write to standard output ({exc.strerror or exc}); give --out FILE instead")


def write_stdout(text: str) -> None:
    """Write ``text`` to standard output and flush it; a closed or failing stdout is a one-line UsageError.

    A reader that went away (``BrokenPipeError``) is passed on: the command
    line ends quietly then, as ``head`` expects.
    """
    stream = sys.stdout
    if stream is None or getattr(stream, "closed", False):
        raise UsageError("standard output is closed; give --out FILE instead")
    try:
        stream.write(text)
        stream.flush()
    except BrokenPipeError:
        _silence_stdout()
        raise
    except OSError as exc:
        raise _failed(exc) from None


def flush_stdout() -> None:
    """Flush standard output (what ``print`` left buffered); a failure is a one-line UsageError."""
    stream = sys.stdout
    if stream is None or getattr(stream, "closed", False):
        return
    try:
        stream.flush()
    except BrokenPipeError:
        _silence_stdout()
        raise
    except OSError as exc:
        raise _failed(exc) from None


#: The errors a write to a full, failing or closed descriptor gives.
_WRITE_ERRNOS = frozenset(getattr(errno, n) for n in ("ENOSPC", "EIO", "EBADF", "EDQUOT", "EFBIG", "ENXIO")
                          if hasattr(errno, n))


def stdout_error(exc: OSError) -> UsageError | None:
    """The one-line error for ``exc`` when it is a failed write to standard output (a ``print``), else None.

    Such an error names no file (every file this package writes goes through
    :mod:`linkage.fileio`, whose errors name theirs) and is one a write to a
    full or failing descriptor gives (ENOSPC, EIO, EBADF, ...).
    """
    if isinstance(exc, BrokenPipeError) or exc.filename is not None or exc.errno not in _WRITE_ERRNOS:
        return None
    return _failed(exc)


def progress_bar(total: int, progress, *, desc: str, unit: str):
    """A tqdm bar on standard error for long work, or None.

    ``progress`` False: never; True: always; None: when standard error is a
    terminal.  The bar appears only after a second (``delay``) and is removed
    when it closes, so short work prints nothing.
    """
    if progress is False:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    tty = bool(getattr(sys.stderr, "isatty", lambda: False)())
    return tqdm(total=total, desc=desc, unit=unit, delay=1.0, leave=False, disable=not (tty or progress),
                file=sys.stderr)
