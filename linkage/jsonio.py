"""The one JSON writer: strict JSON through orjson, numpy arrays serialised natively.

Every command and result object that writes JSON goes through :func:`dumps`.
Its semantics are :func:`linkage.fileio.json_safe`'s: every non-finite float
(NaN, inf), in a Python float or inside a numpy array, becomes ``null``;
tuples are arrays; the numbers are the shortest text that reads back to the
same float.
"""

from __future__ import annotations

import numpy as np
import orjson

__all__ = ["dumps"]

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _default(value):
    if isinstance(value, np.ndarray):  # not C-contiguous, or a dtype orjson does not take natively
        if value.dtype.kind in "fiub" and not value.flags.c_contiguous:
            return np.ascontiguousarray(value)
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def dumps(value, *, indent: bool = True) -> str:
    """Strict JSON text of ``value`` followed by a newline.

    Parameters
    ----------
    value : dict, list, numbers, str, None, numpy arrays and scalars
        Non-finite floats are written as ``null``.
    indent : bool
        Two-space indentation (default) or compact.

    Returns
    -------
    str
    """
    options = _OPTIONS | orjson.OPT_APPEND_NEWLINE | (orjson.OPT_INDENT_2 if indent else 0)
    return orjson.dumps(value, default=_default, option=options).decode("utf-8")
