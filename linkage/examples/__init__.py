"""Bundled example bikes, one per suspension layout.

>>> from linkage import examples
>>> examples.names()[:2]
['single_pivot', 'linkage_single_pivot']
>>> bike = examples.load("horst")
"""

from __future__ import annotations

from pathlib import Path

from ..errors import UsageError
from ..bikefile import load_bike

__all__ = ["DEFAULT", "names", "path", "load"]

_HERE = Path(__file__).resolve().parent

#: The example used when a command is given no bike file.
DEFAULT = "horst"

_ORDER = ("single_pivot", "linkage_single_pivot", "horst", "short_link", "split_pivot", "floating_shock",
          "stephenson_six_bar", "watt_six_bar", "high_pivot_idler", "high_pivot_four_bar", "downhill_idler",
          "gearbox")


def names() -> list[str]:
    """Names of the bundled examples, simplest layout first."""
    found = {p.stem for p in _HERE.glob("*.toml")}
    return [n for n in _ORDER if n in found] + sorted(found - set(_ORDER))


def path(name: str = DEFAULT) -> Path:
    """Path of the bundled example ``name``."""
    p = _HERE / f"{name}.toml"
    if not p.is_file():
        raise UsageError(f"no bundled example {name!r} (choose from {', '.join(names())})")
    return p


def load(name: str = DEFAULT):
    """Load the bundled example ``name`` as a :class:`~linkage.bike.Bike`."""
    return load_bike(path(name))
