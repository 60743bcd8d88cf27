"""The C heap tuned for the numpy kernel's temporaries (glibc only).

The numpy kernel evaluates blocks of 10^4 to 10^5 samples, and each
operation of a block makes a temporary of 0.1 to 1 MB.  With glibc's default
heap trimming these are handed back to the system when they are freed and
faulted back in, zero-filled, when the next block allocates them: a
rotation-driven sensitivity map of 1600 candidates takes some 17 000 page
faults, a fifth of its time.  :func:`keep_freed_memory` raises the heap's trim
threshold and fixes its mmap threshold, once per process, so that freed
blocks are reused instead.

It changes no number; its cost is that up to :data:`TRIM_THRESHOLD` bytes of
freed memory stay with the process for reuse.  The ``linkage`` command line
calls it for its own process; the library never does (a program that imports
linkage keeps its allocator as it set it).  ``LINKAGE_MALLOC=default`` in the
environment leaves the command line's allocator as it is; on a C library
other than glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading

__all__ = ["TRIM_THRESHOLD", "MMAP_THRESHOLD", "keep_freed_memory", "tuned"]

#: Freed memory (bytes) at the top of the heap that is kept rather than returned.
TRIM_THRESHOLD = 256 << 20
#: Allocations (bytes) at or above this size are mapped on their own (glibc's largest setting).
MMAP_THRESHOLD = 32 << 20

_M_TRIM_THRESHOLD = -1  # from glibc's malloc.h
_M_MMAP_THRESHOLD = -3
_LOCK = threading.Lock()
_done: bool | None = None


def keep_freed_memory() -> bool:
    """Tune glibc's heap for the kernel's temporaries, once per process.

    Returns
    -------
    bool
        True if the heap is tuned (now or by an earlier call), False on a
        C library other than glibc.
    """
    global _done
    if _done is not None:
        return _done
    with _LOCK:
        if _done is None:
            _done = _tune()
    return _done


def tuned() -> bool:
    """Whether this process's heap is tuned (:func:`keep_freed_memory` has been called here and took effect)."""
    return _done is True


def _tune() -> bool:
    if not sys.platform.startswith("linux") or not _glibc():
        return False
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # pragma: no cover - a glibc without mallopt
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) & bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))


def _glibc() -> bool:
    try:
        return (os.confstr("CS_GNU_LIBC_VERSION") or "").startswith("glibc")
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not a GNU C library
        return False
