"""Bounded work: estimates of how long a command will take, and hard size limits.

Each command that can be asked for unbounded work (sensitivity and torque
maps, analyses with many samples, rides) calls :func:`confirm` once with an
:class:`Estimate` from this module before it starts.  Work estimated above
:data:`CONFIRM_SECONDS` is refused with the estimate unless the user passes
``--yes``; work beyond a hard limit (memory) is refused outright.  The rates
are measured on a 2-core laptop-class machine and are meant to be right to a
factor of a few, which is all a one-minute threshold needs.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

from .errors import UsageError
from .kinematics.assembly import CHECK_STEPS
from .kinematics.kernel import backend
from .options import BOUNDS, check_count

__all__ = ["Estimate", "confirm", "sensitivity_map", "torque_map", "analysis", "ride", "optimize", "CONFIRM_SECONDS",
           "MAX_STEPS", "MAX_RIDE_SAMPLES", "MAX_SAMPLE_RATE", "MIN_SAMPLE_RATE", "MIN_SPEED", "MAX_SPEED"]

#: Work estimated to take longer than this (s) needs ``--yes``.
CONFIRM_SECONDS = 60.0
#: Most stroke samples an analysis or a map candidate may ask for.
MAX_STEPS = BOUNDS["steps"].hi
#: Most time samples of a ride (memory: about 0.6 kB each).
MAX_RIDE_SAMPLES = 2_000_000
#: Ride output rates (Hz): the comfort weightings reach 100 Hz and need a few samples per period.
MIN_SAMPLE_RATE, MAX_SAMPLE_RATE = 250.0, 100_000.0
#: Riding speeds (m/s): a crawl to 360 km/h.
MIN_SPEED, MAX_SPEED = 0.1, 100.0

# measured costs (s)
_EXACT_CANDIDATE = 6e-6  # one candidate of a sensitivity map, shock-driven plan with an exact rule: any steps
_SHOCK_DRIVEN_CANDIDATE = 1e-5  # one candidate, shock-driven plan checked on the grid ...
# ... and each stroke it checks (its steps, and the grid below CHECK_STEPS of them), per kernel
_SHOCK_DRIVEN_SAMPLE = {"numpy": 7e-8, "numba": 5e-9}
_SEARCH_SAMPLE = 1.2e-6  # one design of a search at one stroke, shock-driven plan
_ROTATION_CANDIDATE = {"numpy": 3.5e-5, "numba": 3e-5}  # one candidate, rotation-driven plan: its angle scan ...
_ROTATION_SAMPLE = {"numpy": 2.5e-7, "numba": 1.6e-7}  # ... and each stroke (Newton iteration, checks, outputs)
_TORQUE_NODE = 1.2e-5  # one torque-map node (single pivot there over the travel)
_ANALYSIS_STEP = 3e-6
_RIDE_SAMPLE = {True: 4.5e-5, False: 2.5e-5}  # nonlinear, linear


@dataclass(frozen=True)
class Estimate:
    """Projected work of one command.

    Attributes
    ----------
    what : str
        The work, as the user asked for it (e.g. ``"a 1000 x 1000 sensitivity map at 100000 steps"``).
    seconds : float
        Projected wall time.
    """

    what: str
    seconds: float

    def describe(self) -> str:
        """``"about 8 h"`` and the like."""
        s = self.seconds
        if not math.isfinite(s):
            return "forever"
        for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
            if s >= size:
                return f"about {s / size:.2g} {unit}"
        return f"about {s:.2g} s"


def sensitivity_map(nx: int, ny: int, steps: int, *, shock_driven: bool, exact: bool = False) -> Estimate:
    """A sensitivity map of ``nx`` x ``ny`` candidates checked at ``steps`` strokes each.

    ``exact``: the shock-driven plan's validity rule is exact (see
    :func:`linkage.kinematics.assembly.exact_rule`), so the map's cost does
    not depend on ``steps``.  The costs are those of the kernel in use
    (:func:`linkage.kinematics.kernel.backend`).
    """
    g = float(nx) * float(ny)
    k = backend()
    if shock_driven and exact:
        per = _EXACT_CANDIDATE
    elif shock_driven:
        per = _SHOCK_DRIVEN_CANDIDATE + _SHOCK_DRIVEN_SAMPLE[k] * (steps + (CHECK_STEPS if steps < CHECK_STEPS else 0))
    else:
        per = _ROTATION_CANDIDATE[k] + _ROTATION_SAMPLE[k] * steps
    return Estimate(f"a {nx} x {ny} sensitivity map at {steps} steps", g * per)


def torque_map(nx: int, ny: int) -> Estimate:
    """A torque map of ``nx`` x ``ny`` candidate pivots."""
    return Estimate(f"a {nx} x {ny} torque map", float(nx) * float(ny) * _TORQUE_NODE)


def analysis(steps: int, *, bikes: int = 1) -> Estimate:
    """``bikes`` analyses at ``steps`` stroke samples."""
    return Estimate(f"{bikes} analysis at {steps} steps" if bikes == 1 else f"{bikes} analyses at {steps} steps",
                    bikes * float(steps) * _ANALYSIS_STEP)


def ride(duration: float, sample_rate: float, *, nonlinear: bool) -> Estimate:
    """A ride of ``duration`` s sampled at ``sample_rate`` Hz."""
    n = duration * sample_rate
    return Estimate(f"a {duration:g} s ride at {sample_rate:g} Hz", n * _RIDE_SAMPLE[bool(nonlinear)])


def optimize(candidates: int, steps: int, *, shock_driven: bool) -> Estimate:
    """A search or sweep over ``candidates`` designs (at most: a search may stop early), ``steps`` strokes each."""
    k = backend()
    per = (_SEARCH_SAMPLE * 3.0 * steps if shock_driven
           else 1.5 * (_ROTATION_CANDIDATE[k] + _ROTATION_SAMPLE[k] * steps))
    return Estimate(f"a search over up to {candidates} designs at {steps} steps", float(candidates) * per)


def check_steps(steps, option: str = "--steps") -> int:
    """``steps`` as an int in 2..:data:`MAX_STEPS`, else a one-line :class:`UsageError`."""
    return check_count("steps", steps, option)


def confirm(estimate: Estimate, *, yes: bool) -> None:
    """Refuse work projected beyond :data:`CONFIRM_SECONDS` unless ``yes``; say so when it goes ahead.

    Raises
    ------
    UsageError
        One line with the estimate, asking for ``--yes``.
    """
    if estimate.seconds <= CONFIRM_SECONDS:
        return
    if not yes:
        raise UsageError(f"{estimate.what} would take {estimate.describe()}; pass --yes to run it anyway")
    print(f"linkage: note: {estimate.what}: {estimate.describe()}", file=sys.stderr)
