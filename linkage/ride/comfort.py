"""ISO 2631-1 comfort of a simulated ride at the saddle and the handlebar.

The weightings and values themselves are :mod:`linkage.ride.iso2631`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .iso2631 import ComfortResult, comfort_reaction, evaluate, vibration_total_value
from .response import TimeResponse

__all__ = ["PointComfort", "RideComfort", "ride_comfort"]


@dataclass(frozen=True)
class PointComfort:
    """ISO 2631-1 values at one contact point.

    Attributes
    ----------
    vertical : ComfortResult
        Wk on the vertical acceleration.
    horizontal : ComfortResult
        Wd on the fore-aft acceleration (from pitch).
    total : float
        ``sqrt(awz^2 + awx^2)`` (k = 1), m/s^2.
    comfort : str
        Wording for ``total``.
    """

    vertical: ComfortResult
    horizontal: ComfortResult
    total: float
    comfort: str

    def as_dict(self) -> dict:
        """The results by name (nested ``vertical`` and ``horizontal``)."""
        return {"vertical": self.vertical.as_dict(), "horizontal": self.horizontal.as_dict(),
                "total": self.total, "comfort": self.comfort}


@dataclass(frozen=True)
class RideComfort:
    """Comfort at the saddle and the handlebar for one time response."""

    saddle: PointComfort
    handlebar: PointComfort
    discard: float

    def as_dict(self) -> dict:
        """The results by name (nested ``saddle`` and ``handlebar``)."""
        return {"saddle": self.saddle.as_dict(), "handlebar": self.handlebar.as_dict(), "discard": self.discard}


def ride_comfort(response: TimeResponse, *, discard: float | None = None) -> RideComfort:
    """ISO 2631-1 weighted values of a ride at the saddle and bar.

    ``discard`` (s) skips the start: default 0 for a single bump, else
    ``min(1, duration / 5)`` (start-up transients of model and filter).
    """
    fs = response.fs
    if discard is None:
        discard = 0.0 if response.road.kind == "bump" else min(1.0, 0.2 * (response.t[-1] - response.t[0]))

    def point(vert, hor):
        v = evaluate(vert, fs, weighting="Wk", discard=discard)
        h = evaluate(hor, fs, weighting="Wd", discard=discard)
        tot = vibration_total_value(v.av, h.av)
        return PointComfort(v, h, tot, comfort_reaction(tot))

    return RideComfort(point(response.saddle_acceleration, response.saddle_horizontal),
                       point(response.handlebar_acceleration, response.handlebar_horizontal), float(discard))
