"""Reading and writing files safely.

Writes go to a temporary file in the target's own folder, are flushed to
disk, and replace the target with one atomic rename, so a reader sees the old
file or the new one, never a part.  Only regular files are written: a device
node, a FIFO, a socket or a folder is refused; a symbolic link is written
through to the file it points at (the link stays a link).  The temporary
file is removed on every error and on SIGINT/SIGTERM; one left behind by a
process killed outright (``kill -9``) carries a recognisable name
(``.NAME.PID.XXXX.linkage.tmp``) and is removed by the next write to the same
target once that process is gone (:func:`sweep_temporaries`).

Reads accept regular files only (``/dev/zero`` or a FIFO is refused at once,
without blocking) and at most a stated size.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import stat
import tempfile
import threading
from pathlib import Path

from .errors import UsageError

__all__ = ["file_kind", "read_text", "loads_nested", "atomic_write_text", "atomic_write_bytes", "rewrite_text",
           "match_line_endings", "sweep_temporaries", "json_safe", "MAX_READ_BYTES", "MAX_NESTING", "TEMP_SUFFIX"]

#: Largest file :func:`read_text` reads unless told otherwise (bytes).
MAX_READ_BYTES = 1 << 20
#: Deepest nesting of arrays and tables a data file may have (bike files nest 3 deep, region files 2).
MAX_NESTING = 32
#: Suffix of every temporary file the writers create.
TEMP_SUFFIX = ".linkage.tmp"

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"))


def file_kind(mode: int) -> str:
    """What a ``stat`` mode that is not a regular file is, for messages: ``"a FIFO (named pipe)"``, ..."""
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def _size_text(n: int) -> str:
    return f"{n / (1 << 20):g} MiB" if n >= 1 << 20 else f"{n} bytes"


# ------------------------------------------------------------------ reading
def check_regular(path: str | Path, *, what: str, error: type[Exception] = UsageError,
                  limit: int = MAX_READ_BYTES) -> os.stat_result:
    """The ``stat`` of ``path``, a regular file of at most ``limit`` bytes, or ``error`` naming it as ``what``.

    A missing, unreadable, special (device, FIFO, folder) or oversized file is
    refused without opening it.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{path}: no such {what}") from None
    except (OSError, ValueError) as exc:
        raise error(f"{path}: cannot read {what} ({getattr(exc, 'strerror', None) or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: is {file_kind(st.st_mode)}, not a {what}")
    if st.st_size > limit:
        raise error(f"{path}: {what} is larger than {_size_text(limit)} ({st.st_size} bytes)")
    return st


def read_bytes(path: str | Path, *, what: str, error: type[Exception] = UsageError,
               limit: int = MAX_READ_BYTES, head: int | None = None) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` bytes (only the first ``head``, if given).

    A missing, unreadable, special (device, FIFO, folder) or oversized file
    raises ``error`` naming it as ``what``; nothing blocks and nothing larger
    than ``limit`` is read into memory.
    """
    path = Path(path)
    check_regular(path, what=what, error=error, limit=limit)
    want = limit if head is None else min(head, limit)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # swapped after the stat
            raise error(f"{path}: is not a regular file, not a {what}")
        chunks, size = [], 0
        while size <= want:
            chunk = os.read(fd, min(1 << 16, want + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if head is not None:
        return b"".join(chunks)[:want]
    if size > limit:  # grown since the stat
        raise error(f"{path}: {what} is larger than {_size_text(limit)}")
    return b"".join(chunks)


def read_text(path: str | Path, *, what: str, error: type[Exception] = UsageError,
              limit: int = MAX_READ_BYTES) -> str:
    """The UTF-8 text of the regular file ``path``, at most ``limit`` bytes (see :func:`read_bytes`)."""
    data = read_bytes(path, what=what, error=error, limit=limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{Path(path)}: cannot read {what} (not UTF-8 text: {exc.reason} at byte {exc.start})") from None


def loads_nested(loads, text: str, *, where, error: type[Exception] = UsageError, limit: int = MAX_NESTING):
    """``loads(text)`` (``tomllib.loads``, ``json.loads``) of data nested at most ``limit`` deep.

    Deeper data (``[[[[...]]]]`` thousands deep) is ``error`` naming ``where``,
    never a RecursionError, whether the parser or the code after it would
    have recursed.  The parser's own errors pass through.
    """
    try:
        data = loads(text)
    except RecursionError:
        raise error(f"{where}: arrays or tables nested more than {limit} levels deep") from None
    stack = [(data, 0)]
    while stack:  # iterative: the check itself cannot recurse
        value, depth = stack.pop()
        if isinstance(value, (dict, list)):
            if depth >= limit:
                raise error(f"{where}: arrays or tables nested more than {limit} levels deep")
            stack.extend((v, depth + 1) for v in (value.values() if isinstance(value, dict) else value))
    return data


# ------------------------------------------------------------------ writing
def _target(path: Path) -> Path:
    """The file a write to ``path`` must replace: ``path`` itself, or a symlink's final target."""
    try:
        link = path.is_symlink()
    except OSError as exc:  # a name longer than the file system allows (ENAMETOOLONG), a loop in the folders
        raise UsageError(f"{path}: cannot write ({exc.strerror or exc})") from None
    if not link:
        return path
    try:
        return Path(os.path.realpath(path, strict=False))
    except (OSError, RuntimeError) as exc:  # a symlink loop
        raise UsageError(f"{path}: cannot follow the symbolic link ({exc})") from None


_TEMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[A-Za-z0-9_]+" + re.escape(TEMP_SUFFIX) + "$")
_live: set[str] = set()  # temporary files this process is writing now
_live_lock = threading.Lock()


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True
    return True


def sweep_temporaries(path: str | Path) -> list[Path]:
    """Remove temporary files left next to ``path`` by writers that died (``kill -9``).

    Only this module's own temporaries of that target are touched, and only
    those of processes that no longer run (or of this process, when no write
    of it is under way).  Returns the removed paths.  Called by every write.
    """
    target = _target(Path(path))
    folder = target.parent if str(target.parent) else Path(".")
    removed: list[Path] = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = _TEMP_RE.match(name)
        if not m or m.group("name") != target.name:
            continue
        tmp = folder / name
        pid = int(m.group("pid"))
        with _live_lock:
            busy = str(tmp) in _live
        if busy or (pid != os.getpid() and _alive(pid)):
            continue
        with contextlib.suppress(OSError):
            os.unlink(tmp)
            removed.append(tmp)
    return removed


class _Signalled(BaseException):
    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _signals_raise():
    """Turn SIGINT/SIGTERM into an exception while a write is under way (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}

    def handler(signum, frame):
        raise _Signalled(signum)

    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except (ValueError, OSError):  # pragma: no cover - no signals here
        pass
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to the regular file ``path`` atomically; the old file survives any error.

    A symbolic link is written through (its target is replaced atomically,
    the link is kept).  Device nodes, FIFOs, sockets and folders are refused.

    Returns
    -------
    Path
        ``path`` as given.

    Raises
    ------
    UsageError
        Naming ``path``, when it cannot be written.
    """
    path = Path(path)
    if "\x00" in str(path):
        raise UsageError(f"{str(path)!r}: a file name cannot contain a NUL byte")
    target = _target(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{path}: folder {folder} does not exist")
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise UsageError(f"{path}: cannot write ({exc.strerror or exc})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise UsageError(f"{path}: is a folder, not a file")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise UsageError(f"{path}: is {file_kind(st.st_mode)}, not a regular file; refusing to replace it")
    sweep_temporaries(target)
    signum = None
    tmp = None
    with _signals_raise():
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=TEMP_SUFFIX, dir=folder)
            with _live_lock:
                _live.add(tmp)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, (st.st_mode & 0o7777) if st is not None else 0o644)
            os.replace(tmp, target)
            tmp_done, tmp = tmp, None
            with _live_lock:
                _live.discard(tmp_done)
            _fsync_folder(folder)
        except BaseException as exc:
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
                with _live_lock:
                    _live.discard(tmp)
            if isinstance(exc, _Signalled):
                signum = exc.signum
            elif isinstance(exc, OSError):
                raise UsageError(f"{path}: cannot write ({exc.strerror or exc})") from None
            else:
                raise
    if signum is not None:  # the handlers are restored: deliver the signal as if it came now
        signal.raise_signal(signum)
        raise KeyboardInterrupt  # pragma: no cover - a handler that returned
    return path


def _fsync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def match_line_endings(text: str, like: str) -> str:
    """``text`` with the line endings and final-newline state of ``like``.

    ``like`` is the text a file had before it is rewritten: CRLF or LF line
    ends (the more frequent one; LF when it has no line end) and whether it
    ends with a newline are carried over to ``text``.
    """
    crlf = like.count("\r\n")
    newline = "\r\n" if crlf and crlf >= like.count("\n") - crlf else "\n"
    body = text.replace("\r\n", "\n")
    ends = body.endswith("\n")
    body = body.rstrip("\n") if ends else body
    if like and not like.endswith("\n"):
        final = ""
    elif like:
        final = "\n"
    else:
        final = "\n" if ends else ""
    out = body + final
    return out.replace("\n", newline) if newline != "\n" else out


def rewrite_text(path: str | Path, text: str) -> Path:
    """Atomically replace the text of ``path``, keeping its line endings and final newline.

    A file that does not exist yet is written as ``text`` is.
    """
    path = Path(path)
    old = read_text(path, what="file", limit=1 << 30) if path.exists() else None
    return atomic_write_text(path, text if old is None else match_line_endings(text, old))


# ------------------------------------------------------------------- values
def json_safe(value):
    """``value`` with every non-finite float (NaN, inf) replaced by None, for strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value
