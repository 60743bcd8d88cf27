"""The gear-dependent curves of one analysis in several gears (pure computation).

Anti-squat, pedal kickback and chain growth depend on the gear; the kinematic
state over the stroke does not.  :func:`gear_curves` composes the curves of
an :class:`~linkage.analysis.Analysis`'s state for a list of gears at once
(the gears broadcast against the stroke samples), as ``linkage plot --gears``
draws them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .curves import rear_curves, rear_state
from .errors import UsageError

__all__ = ["GEAR_FIELDS", "GearCurves", "parse_gears", "gear_curves"]

#: The curves that depend on the gear.
GEAR_FIELDS = ("anti_squat", "pedal_kickback", "chain_growth")


@dataclass(frozen=True)
class GearCurves:
    """The gear-dependent curves of one analysis in ``G`` gears over its ``N`` stroke samples.

    Attributes
    ----------
    gears : ndarray of int, shape (G, 2)
        Chainring and cog teeth of each row.
    wheel_travel : ndarray, shape (N,)
        Wheel travel (mm) of the samples.
    anti_squat, pedal_kickback, chain_growth : ndarray, shape (G, N)
        % , deg and mm, in each gear at each sample.
    sag_travel : float
        Wheel travel at sag (mm).
    at_sag : dict of str to ndarray, shape (G,)
        Each of :data:`GEAR_FIELDS` at sag in each gear (the analysis's gear table).
    gearbox_ratio : float or None
        The gearbox ratio of the analysis (kickback depends on it).
    """

    gears: np.ndarray
    wheel_travel: np.ndarray
    anti_squat: np.ndarray
    pedal_kickback: np.ndarray
    chain_growth: np.ndarray
    sag_travel: float
    at_sag: dict
    gearbox_ratio: float | None = None

    def labels(self) -> list[str]:
        """``"32x24"`` for each row."""
        return [f"{r}x{c}" for r, c in self.gears]


def parse_gears(bike, spec) -> list[tuple[int, int]]:
    """The gears ``spec`` names on ``bike``: ``"all"`` (every chainring x cog) or ``"32x24,32x52"``.

    A list of gears (strings or pairs) is validated as it is.  A gear the bike
    lacks is a one-line :class:`~linkage.errors.BikeFileError` naming it.
    """
    if isinstance(spec, str):
        text = spec.strip()
        if text == "all":
            d = bike.drivetrain
            return [(int(r), int(c)) for r in d.chainrings for c in d.cogs]
        items: list = [t.strip() for t in text.split(",")]
        if not all(items):
            raise UsageError(f"--gears {spec!r}: give 'all' or a comma-separated list such as 32x24,32x52")
    else:
        items = list(spec)
    if not items:
        raise UsageError("--gears: no gear given")
    out: list[tuple[int, int]] = []
    for g in items:
        gear = bike.gear(g)
        if gear not in out:
            out.append(gear)
    return out


def gear_curves(analysis, gears) -> GearCurves:
    """Anti-squat, kickback and chain growth of ``analysis`` in each of ``gears`` over its stroke.

    Parameters
    ----------
    analysis : Analysis
    gears : str or list
        As :func:`parse_gears` takes.

    Returns
    -------
    GearCurves
        The same attitude, fork mode, sprocket radius and gearbox ratio as the analysis.
    """
    bike = analysis.bike
    chosen = np.array(parse_gears(bike, gears), dtype=int).reshape(-1, 2)
    state = rear_state(bike, analysis.solution, fork=analysis.fork)
    c = rear_curves(bike, state, gear=(chosen[:, :1], chosen[:, 1:]), attitude=analysis.attitude,
                    radius=analysis.radius, gearbox_ratio=analysis.gearbox_ratio)
    ratio = analysis.gearbox_ratio
    rows = {(tuple(r["gear"]), r.get("gearbox_ratio")): r for r in analysis.gear_table}
    picked = [rows[((int(r), int(g)), ratio)] for r, g in chosen]
    at_sag = {f: np.array([row[f] for row in picked], dtype=float) for f in GEAR_FIELDS}
    n = analysis.curves.wheel_travel.size
    arrays = {f: np.broadcast_to(np.asarray(getattr(c, f), dtype=float), (len(chosen), n)) for f in GEAR_FIELDS}
    return GearCurves(chosen, analysis.curves.wheel_travel, arrays["anti_squat"], arrays["pedal_kickback"],
                      arrays["chain_growth"], float(analysis.at_sag["wheel_travel"]), at_sag, ratio)
