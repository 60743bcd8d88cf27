"""The strokes at which the validity rule checks assembly.

Every dyad of a shock-driven plan must close, with a relative half-chord
above the toggle tolerance, at *every* stroke in ``[0, full]``.  A dyad's
check depends on one scalar only (its anchor distance, or the shock length
for the shock's own dyad), and the set of values of that scalar that pass is
an interval (see :func:`exact_strokes`).  So the check over the whole stroke
is decided exactly by the strokes where the scalar is extreme:

* the shock's dyad: its shock length is linear in stroke, so the two ends of
  the stroke, plus the stroke where the shock length equals the dyad's other
  side (where the shorter side, and so the tolerance, switches);
* a dyad anchored on the frame and on a body that turns with the shock's
  dyad about a frame pivot (the rocker of a four-bar, the swingarm of a
  single pivot): the ends of the stroke and, in closed form, the strokes
  where the moving anchor points straight at the fixed one or straight away
  from it, when the swept arc contains them;
* a dyad between two fixed points, or two points of one rotating body: its
  anchor distance is constant.

:func:`exact_rule` recognises such plans from their topology.  Any other
plan (deeper six-bar dyads, whose anchor distances have no closed-form
extremes) is checked on :data:`CHECK_STEPS` uniform strokes by
:func:`grid_strokes`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .topology import Dyad, Plan, Rigid

__all__ = ["CHECK_STEPS", "ExactRule", "exact_rule", "exact_strokes", "grid_strokes"]

#: Uniform stroke samples of the check of a plan without closed-form extremes.
CHECK_STEPS = 1001


@dataclass(frozen=True)
class ExactRule:
    """A shock-driven plan whose dyad checks are decided at closed-form strokes.

    Attributes
    ----------
    pivot : int
        The frame point about which the shock's dyad turns its joint.
    eye : int
        The shock's frame-side eye (the shock-length anchor of that dyad).
    joint : int
        The joint the shock's dyad places.
    arcs : tuple of (int, int)
        ``(fixed anchor, turning anchor)`` of each dyad anchored on the frame
        and on a point turning with ``joint`` about ``pivot``.
    """

    pivot: int
    eye: int
    joint: int
    arcs: tuple[tuple[int, int], ...]


@lru_cache(maxsize=256)
def exact_rule(plan: Plan) -> ExactRule | None:
    """The closed-form check strokes of ``plan``, or None when a dyad has none.

    A point is *fixed* (never moves), *turning* (rotates rigidly with the
    shock's dyad about its frame pivot) or neither; each dyad's anchors must
    be two fixed points, two turning ones (the pivot counts as both), a fixed
    and a turning one, or the shock's own dyad between two fixed points.
    """
    if not plan.shock_driven:
        return None
    turning: dict[int, bool | None] = {}  # computed points: False fixed, True turning, None neither
    shock: tuple[int, int, int] | None = None
    arcs = []

    def kind(p):
        return turning.get(p, False)

    def on_rocker(p):
        return kind(p) is True or (shock is not None and p == shock[0])

    for step in plan.steps:
        if isinstance(step, Dyad):
            ka, kc = kind(step.a), kind(step.c)
            if step.a_shock or step.c_shock:
                if ka is not False or kc is not False or shock is not None:
                    return None
                eye, pivot = (step.a, step.c) if step.a_shock else (step.c, step.a)
                shock = (pivot, eye, step.joint)
                turning[step.joint] = True
            elif ka is False and kc is False:
                turning[step.joint] = False
            elif on_rocker(step.a) and on_rocker(step.c):
                turning[step.joint] = True
            elif {ka, kc} == {False, True}:
                arcs.append((step.a, step.c) if ka is False else (step.c, step.a))
                turning[step.joint] = None
            else:
                return None
        elif isinstance(step, Rigid):
            if on_rocker(step.a) and on_rocker(step.b):
                mark: bool | None = True
            elif kind(step.a) is False and kind(step.b) is False:
                mark = False
            else:
                mark = None
            turning.update(dict.fromkeys(step.targets, mark))
        else:  # pragma: no cover - a Rotate step only starts rotation-driven plans
            return None
    if shock is None:  # pragma: no cover - every shock-driven plan has the shock's dyad
        return None
    return ExactRule(shock[0], shock[1], shock[2], tuple(arcs))


def exact_strokes(rule: ExactRule, ref: np.ndarray, e2e: np.ndarray, full: float) -> np.ndarray:
    """The strokes (mm) that decide every dyad's check over ``[0, full]``, shape (G, 3 + 2 * arcs).

    Parameters
    ----------
    rule : ExactRule
    ref : ndarray, shape (G, n, 2)
        Drawn coordinates.
    e2e : ndarray, shape (G,)
        Top-out eye-to-eye lengths.
    full : float
        Shock stroke (mm).

    Notes
    -----
    With sides ``ra``, ``rc`` and anchor distance ``d``, the squared
    half-chord is ``((ra + rc)^2 - d^2) (d^2 - (ra - rc)^2) / (4 d^2)``,
    concave in ``d^2``; with the shock length ``L`` as a side it is concave
    in ``L^2`` on each side of ``L = `` the other side.  So the passing values
    form an interval (per side of the switch), and a check holds over the
    whole stroke exactly when it holds where its scalar is extreme: the
    strokes returned here.  A stroke that does not apply to a geometry (an
    extreme the rocker does not sweep, or one that is not finite) is
    returned as 0, which is checked anyway.
    """
    x, y = ref[..., 0], ref[..., 1]  # (G, n), one coordinate at a time

    def from_pivot(p):
        return x[:, p] - x[:, rule.pivot], y[:, p] - y[:, rule.pivot]

    G = ref.shape[0]
    out = np.zeros((G, 3 + 2 * len(rule.arcs)))
    with np.errstate(invalid="ignore", divide="ignore"):
        (oex, oey), (oxx, oxy) = from_pivot(rule.eye), from_pivot(rule.joint)
        d2, r2 = oex * oex + oey * oey, oxx * oxx + oxy * oxy
        out[:, 2] = e2e - np.sqrt(r2)  # the shock length equals the rocker side
        beta, theta0 = np.arctan2(oey, oex), np.arctan2(oxy, oxx)
        side = np.sign(oex * oxy - oey * oxx)  # the joint's drawn side of pivot -> eye
        dr = 2.0 * np.sqrt(d2 * r2)
        for m, (fixed, moving) in enumerate(rule.arcs):
            (fx, fy), (mx, my) = from_pivot(fixed), from_pivot(moving)
            alpha, kappa0 = np.arctan2(fy, fx), np.arctan2(my, mx)
            for k, target in enumerate((alpha, alpha + np.pi)):
                rel = theta0 + (target - kappa0) - beta  # the joint's angle from pivot -> eye then
                reach = side * np.sin(rel) > 0.0  # the joint stays on its drawn side
                length = np.sqrt(np.maximum(d2 + r2 - dr * np.cos(rel), 0.0))
                out[:, 3 + 2 * m + k] = np.where(reach, e2e - length, 0.0)
    out[~((out > 0.0) & (out < full))] = 0.0
    out[:, 1] = full  # (the far end of the stroke; column 0 is top-out)
    return out


def grid_strokes(full: float, stroke: np.ndarray) -> np.ndarray:
    """The uniform check strokes (mm) of a plan without closed-form extremes, shape (M,).

    :data:`CHECK_STEPS` uniform strokes over ``[0, full]``, unless the
    requested ``stroke`` already covers ``[0, full]`` at least that finely
    (then an empty array).
    """
    ordered = np.sort(stroke)
    dense = (stroke.size >= CHECK_STEPS and ordered[0] <= 0.0 and ordered[-1] >= full
             and np.max(np.diff(ordered)) <= full / (CHECK_STEPS - 1) * (1 + 1e-9))
    return np.empty(0) if dense else np.linspace(0.0, full, CHECK_STEPS)
