"""The environment switches of linkage's speed settings, read and checked in one place.

``LINKAGE_MALLOC`` (the heap settings of :mod:`linkage.kinematics.heap`) and
``LINKAGE_VECTORS`` (numba's vector width, :mod:`linkage._jit`) each turn a
setting off with the value ``default``; unset or empty leaves it on.  Any
other value is a mistake, refused with a one-line :class:`UsageError` that
names the variable (as ``LINKAGE_KERNEL`` is, in
:func:`linkage.kinematics.kernel.backend`).
"""

from __future__ import annotations

import os

from .errors import UsageError

__all__ = ["wants_default"]


def wants_default(variable: str) -> bool:
    """True if the environment variable ``variable`` is ``default``, False if it is unset or empty.

    Raises
    ------
    UsageError
        If it holds anything else.
    """
    value = os.environ.get(variable, "").strip().lower()
    if value not in ("", "default"):
        raise UsageError(f"{variable} must be 'default' or unset, not {os.environ[variable].strip()!r}")
    return value == "default"
