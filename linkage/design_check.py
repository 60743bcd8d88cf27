"""The design stage of the plausibility model: bounds on the curves a bike's design gives.

:mod:`linkage.plausibility` holds the table of every bound and judges the
static and motion stages, below the solver (every :func:`~linkage.solve`
runs the motion checks).  The design stage judges what a bike's curves
are at top-out, sag and full stroke, so it solves and computes curves: it
sits above them, here.  Every command calls :func:`check_design` once on
the bike it loads.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np

from .curves import RearState, rear_curves, rear_state
from .errors import ImplausibleError
from .kinematics.solver import solve
from .plausibility import Stage, judge

__all__ = ["design_values", "check_design"]


def design_values(bike) -> dict[str, np.ndarray]:
    """Every design quantity of :data:`TABLE` from the curves at top-out, sag and full stroke.

    Anti-squat and anti-rise at sag and chain growth and pedal kickback at
    full stroke in the level attitude, for every chainring x cog (x gearbox
    ratio); the geometry (``[geometry]``) at top-out in the pitch attitude
    with the fork at its default mode, as ``linkage geometry`` reports it,
    the head angle signed (above 90 deg when the steering axis leans forward).
    """
    shock, d = bike.shock, bike.drivetrain
    sol = solve(bike, [0.0, shock.sag_stroke, shock.stroke])
    if d.gearbox_ratios:
        rings, cogs, ratios = (a.ravel() for a in np.meshgrid(d.chainrings, d.cogs, d.gearbox_ratios,
                                                               indexing="ij"))
    else:
        rings, cogs = (a.ravel() for a in np.meshgrid(d.chainrings, d.cogs, indexing="ij"))
        ratios = None
    state = rear_state(bike, sol)
    # (3, 1) strokes x (1, gears) gears
    wide_fields: dict[str, Any] = {k: (None if v is None else np.asarray(v)[:, None]) for k, v in vars(state).items()}
    wide = RearState(**wide_fields)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = rear_curves(bike, wide, gear=(rings[None, :], cogs[None, :]), attitude="level", invalid="nan",
                        gearbox_ratio=None if ratios is None else ratios[None, :], chunk=None)
    out = {"anti_squat": c.anti_squat[1], "anti_rise": c.anti_rise[1:2, 0], "chain_growth": c.chain_growth[2],
           "pedal_kickback": c.pedal_kickback[2]}
    # NaN anti-squat or anti-rise: the axle moves along the ground (no load-transfer work); NaN chain growth
    # or kickback: a chain run that does not exist in some gear, which the analysis itself refuses naming the
    # idler and the stroke; neither is a value to judge
    out = {k: np.asarray(v, dtype=float)[np.isfinite(v)] for k, v in out.items()}
    if bike.geometry is not None:
        top = rear_state(bike, sol, index=slice(0, 1))
        with np.errstate(invalid="ignore", divide="ignore"):
            p = rear_curves(bike, top, gear=d.default_gear(), attitude="pitch")
        g = bike.geometry
        axis = bike.point(g.head_top) - bike.point(g.head_bottom)
        t = p.ground.along[0]
        n = p.ground.normal[0]
        out["head_angle"] = np.degrees(np.arctan2(axis @ n, -(axis @ t)))[None]
        out.update({k: p[k][:1] for k in ("seat_angle", "trail", "reach")})
    return {k: np.asarray(v, dtype=float).reshape(1, -1) for k, v in out.items()}


#: The verdict of :func:`check_design` for each live bike: None (plausible), or the refusal.
_DESIGN: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def check_design(bike) -> None:
    """Refuse (or warn about) a bike whose curves are outside the design bounds of :data:`TABLE`.

    Every command calls it once on the bike it loads; the verdict is kept
    for the bike (a second call repeats a refusal and warns nothing new).

    Raises
    ------
    ImplausibleError
        The first design quantity outside its refuse bounds.

    Warns
    -----
    LinkageWarning
        For each design quantity outside its warn bounds.
    """
    try:
        known = _DESIGN[bike]
    except (KeyError, TypeError):
        pass
    else:
        if known is not None:
            raise ImplausibleError(str(known))
        return
    try:
        judge(bike, Stage.DESIGN, design_values(bike), {}, stacklevel=3)
    except ImplausibleError as exc:
        _remember(bike, exc)
        raise
    _remember(bike, None)


def _remember(bike, verdict) -> None:
    try:
        _DESIGN[bike] = verdict
    except TypeError:  # pragma: no cover - not weak-referenceable
        pass
