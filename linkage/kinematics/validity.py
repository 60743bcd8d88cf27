"""The one validity rule of :func:`~linkage.kinematics.solver.solve` and :func:`~linkage.kinematics.solver.solve_batch`.

A geometry is valid when its drawing is finite and every dyad closes, with a
relative half-chord above :data:`~linkage.kinematics.kernel.TOGGLE_TOLERANCE`,
wherever it is solved:

- **shock-driven plans** (:class:`ShockRule`): at every stroke in
  ``[0, full]`` and at the drawn stroke, which must lie in ``[0, full]``
  (within the bike file's top-out tolerance) and not be a toggle.  Where the
  plan allows it, that is decided exactly at each geometry's closed-form
  extreme strokes (:mod:`linkage.kinematics.assembly`); otherwise on a
  uniform grid;
- **rotation-driven plans**: on the driver-angle scan of
  :func:`~linkage.kinematics.rotation.rotation_angles`, and where the
  outputs are returned the stroke's rate ``d stroke / d angle`` must not
  vanish (:func:`rates_finite`, :func:`outputs_finite`).

An evaluator applies the checks (:func:`closes` on each block it runs); the
rule says at which strokes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parts import TOPOUT_TOLERANCE
from .assembly import exact_rule, exact_strokes, grid_strokes
from .kernel import TOGGLE_TOLERANCE
from .topology import Dyad, Plan

__all__ = ["ShockRule", "shock_rule", "check_strokes", "drawn_at_toggle", "closes", "rates_finite",
           "outputs_finite"]


def check_strokes(plan: Plan, ref: np.ndarray, e2e, full: float, stroke: np.ndarray) -> np.ndarray:
    """The strokes (mm) at which assembly is checked besides the requested ones, shape (G or 1, M).

    The one validity rule for a shock-driven plan: every dyad must close
    with a relative half-chord above :data:`TOGGLE_TOLERANCE` at every
    stroke in ``[0, full]`` and at the drawn stroke.  Where the plan allows
    (see :mod:`linkage.kinematics.assembly`) this is decided exactly at each
    geometry's closed-form extreme strokes, shape (G, M); otherwise on
    :data:`~linkage.kinematics.assembly.CHECK_STEPS` uniform strokes shared
    by every geometry, shape (1, M) (M = 0 when the request already covers
    ``[0, full]`` that finely).  The drawn stroke is not included.
    """
    rule = exact_rule(plan)
    if rule is None:
        return grid_strokes(full, stroke)[None, :]
    e2e = np.broadcast_to(np.asarray(e2e, dtype=float), ref.shape[:1])
    return exact_strokes(rule, ref, e2e, full)


def drawn_at_toggle(plan: Plan, ref: np.ndarray) -> np.ndarray:
    """Geometries ``ref`` (G, n, 2) drawn at a toggle of some dyad (the branch is ambiguous), (G,) bool."""
    dyads = [step for step in plan.steps if isinstance(step, Dyad)]
    if not dyads:  # pragma: no cover - every plan has the shock's dyad or a rotation's
        return np.zeros(ref.shape[0], dtype=bool)
    x, y = (np.ascontiguousarray(ref[..., m].T) for m in (0, 1))  # (n, G)
    a, c, j = ([getattr(d, f) for d in dyads] for f in ("a", "c", "joint"))
    cax, cay, jax, jay = x[c] - x[a], y[c] - y[a], x[j] - x[a], y[j] - y[a]  # (dyads, G)
    side = cax * jay - cay * jax
    scale = np.hypot(cax, cay) * np.hypot(jax, jay)
    return ~np.all(np.abs(side) > TOGGLE_TOLERANCE * scale, axis=0)


def closes(blk) -> np.ndarray:
    """(g,) True where every dyad of a :func:`~linkage.kinematics.kernel.run` block closes at every sample."""
    tol2 = TOGGLE_TOLERANCE ** 2
    good = np.ones(blk.checks[0][0].shape[0] if blk.checks else 1, dtype=bool)
    for h2, rmin in blk.checks:
        good &= np.all(h2 > tol2 * (rmin * rmin), axis=-1)
    return good


@dataclass(frozen=True)
class ShockRule:
    """The validity rule of G geometries of a shock-driven plan, for one request.

    Attributes
    ----------
    drawn : ndarray of bool, shape (G,)
        The drawn stroke lies in ``[0, full]`` (within the top-out
        tolerance) and no dyad is drawn at a toggle.
    extra : tuple of ndarray, each shape (G or 1, M)
        Strokes checked by the checks-only program besides the pass.
    in_pass : bool
        Whether the pass over the requested strokes checks its own samples
        (not needed where the exact rule decides all of ``[0, full]``).
    """

    drawn: np.ndarray
    extra: tuple
    in_pass: bool


def shock_rule(plan: Plan, ref: np.ndarray, e2e: np.ndarray, full: float, s: np.ndarray,
               checked: np.ndarray) -> ShockRule:
    """The :class:`ShockRule` of solving ``ref`` (G, n, 2) at strokes ``s`` (N,), checking ``checked`` (M,) too."""
    drawn_s = e2e - np.hypot(*(ref[:, plan.eyes[0]] - ref[:, plan.eyes[1]]).T)
    drawn_ok = ((drawn_s >= -TOPOUT_TOLERANCE - 1e-9) & (drawn_s <= full + 1e-6 * e2e)
                & ~drawn_at_toggle(plan, ref))
    union = np.concatenate([s, checked]) if checked.size else s
    # the closed-form extremes (G, M) or the uniform grid (1, M), and each geometry's drawn stroke (G, 1)
    exact = exact_rule(plan) is not None
    rule = check_strokes(plan, ref, e2e, full, union)
    drawn = np.clip(drawn_s, 0.0, full)[:, None]
    drawn[np.isnan(drawn)] = 0.0  # (a geometry that is not finite is refused already)
    if exact:  # (the closed-form strokes are finite: see exact_strokes)
        extra = [np.concatenate([rule, drawn], axis=1)]
    else:
        extra = [q_ for q_ in (rule, drawn) if q_.size]
    # the exact rule decides every stroke in [0, full]: the pass itself checks nothing
    in_pass = not (exact and s.size and s.min() >= 0.0 and s.max() <= full)
    if checked.size and not (exact and checked.min() >= 0.0 and checked.max() <= full):
        extra.append(checked[None, :])  # checked as the pass would check them
    return ShockRule(drawn_ok, tuple(extra), bool(in_pass))


def rates_finite(dsdq: np.ndarray) -> np.ndarray:
    """(G,) True where ``d stroke / d angle`` (G, M) does not vanish at any sample (velocities stay finite)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.all(np.isfinite(1.0 / dsdq), axis=1)


def outputs_finite(V: np.ndarray, W: np.ndarray) -> np.ndarray:
    """(G,) True where every velocity (2, k, G, N) and angular velocity (b, G, N) is finite.

    Passing every dyad check implies finite values for a shock-driven plan; a
    rotation-driven one can still meet ``d stroke / d angle = 0``.
    """
    return np.isfinite(V.sum(axis=(0, 1, 3))) & np.isfinite(W.sum(axis=(0, 2)))
