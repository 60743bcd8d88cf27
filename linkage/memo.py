"""Results kept for each live bike: bikes are immutable values that compare by identity."""

from __future__ import annotations

import functools
import weakref
from typing import Callable, TypeVar

__all__ = ["per_bike"]

T = TypeVar("T")


def per_bike(fn: Callable[[object], T]) -> Callable[[object], T]:
    """``fn(bike)`` computed once for each live ``bike`` and kept while the bike lives (weakly keyed).

    An error is raised again on every call, never kept; an object that cannot
    be weakly referenced is computed every time.
    """
    kept: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    @functools.wraps(fn)
    def cached(bike):
        try:
            return kept[bike]
        except (KeyError, TypeError):
            pass
        value = fn(bike)
        try:
            kept[bike] = value
        except TypeError:  # pragma: no cover - not weak-referenceable
            pass
        return value

    return cached
