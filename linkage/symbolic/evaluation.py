"""Evaluation: the generated kernels for one bike over its stroke (numpy only)."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..errors import AssemblyError, GeometryError
from ..kinematics.instant_centre import AT_INFINITY
from ..kinematics.solver import CHECK_STEPS, TOGGLE_TOLERANCE, check_strokes, stroke_grid
from ..kinematics.topology import plan_for
from .adapter import drive_parameters, parameters, topology
from .runtime import call

__all__ = ["SymbolicCurves", "evaluate"]


@dataclass(frozen=True)
class SymbolicCurves:
    """Kernel results for one bike over the stroke (level attitude).

    Attributes
    ----------
    kind : str
        ``"single_pivot"`` or ``"four_bar"``.
    stroke : ndarray, shape (N,)
        Shock stroke (mm).
    axle : ndarray, shape (N, 2)
        Rear-axle path (mm).
    points : mapping of str to ndarray, each shape (N, 2)
        Every moving point the model solves, by bike point name.
    ic : ndarray, shape (N, 2)
        Instant centre of the axle body (mm); NaN where at infinity.
    leverage_ratio : ndarray, shape (N,)
        ``d axle_y / ds`` (symbolic derivative).
    wheel_travel : ndarray, shape (N,)
        ``axle_y(s) - axle_y(0)`` (mm).
    anti_squat : ndarray, shape (N,)
        Anti-squat (%) by the line construction; NaN where undefined.
    gear : (int, int)
    """

    kind: str
    stroke: np.ndarray
    axle: np.ndarray
    points: Mapping[str, np.ndarray]
    ic: np.ndarray
    leverage_ratio: np.ndarray
    wheel_travel: np.ndarray
    anti_squat: np.ndarray
    gear: tuple[int, int]


def _ic(out, topo, coords):
    w = out["ic_w"]
    with np.errstate(invalid="ignore", divide="ignore"):
        ic = np.stack([out["ic_x"] / w, out["ic_y"] / w], axis=-1)
    axle = np.stack([out["x_P"], out["y_P"]], axis=-1)
    far = ~(np.hypot(*(ic - axle).swapaxes(0, -1)).swapaxes(0, -1) <= AT_INFINITY)
    ic = np.where(far[..., None], np.nan, ic)
    if topo.ic_body_pivot is not None:
        ic = np.broadcast_to(np.asarray(coords)[..., topo.ic_body_pivot, :][..., None, :], ic.shape).copy()
    return ic


def _toggle_check(bike, topo, params, full, where):
    """AssemblyError (bodies, stroke) if the closure fails or toggles anywhere in 0..full."""
    # the uniform grid and the validity rule's own strokes (the closed-form extremes)
    grid = np.linspace(0.0, full, CHECK_STEPS)
    rule = check_strokes(plan_for(bike), bike.coords[None], bike.shock.eye_to_eye, full, grid)
    grid = np.union1d(grid, rule[0])
    disc = call(f"{topo.kind}_assembly", grid, params)
    pairs = [("disc_1", (topo.bodies["driven"], "shock"), params["r_AE"])]
    if topo.kind == "four_bar":
        pairs.append(("disc_2", (topo.bodies["coupler"], topo.bodies["other"]),
                      np.minimum(params["r_BC"], params["r_CD"])))
    worst = None
    for key, bodies, scale in pairs:
        rel = disc[key] / (1.0 if key == "disc_1" else scale * scale)
        bad = ~(rel > TOGGLE_TOLERANCE ** 2)
        if np.any(bad):
            k = int(np.argmax(bad))
            if worst is None or grid[k] < worst[0]:
                worst = (grid[k], bodies, rel[k])
    if worst is not None:
        sk, bodies, rel = worst
        what = "cannot assemble" if not rel >= 0 else "pass a toggle (dead-centre) position"
        raise AssemblyError(f"{where}bodies {bodies[0]!r} and {bodies[1]!r} {what} at stroke {sk:.2f} mm",
                            bodies=bodies, stroke=float(sk))


def evaluate(bike, stroke=None, *, steps: int = 201, gear=None) -> SymbolicCurves:
    """Evaluate the symbolic kernels for ``bike`` (a single pivot or a four-bar).

    Parameters
    ----------
    bike : Bike
    stroke : array_like, shape (N,), optional
        Shock strokes in [0, full stroke] (mm); default ``steps`` uniform samples.
    steps : int
        Number of samples when ``stroke`` is not given.
    gear : str or (int, int), optional
        For anti-squat; default the bike's default gear.

    Returns
    -------
    SymbolicCurves

    Raises
    ------
    UsageError
        If the topology is neither a single pivot nor a four-bar (names the bike).
    AssemblyError
        If the mechanism cannot assemble or toggles inside the stroke.

    Examples
    --------
    >>> import linkage.symbolic as sym
    >>> from linkage import examples
    >>> r = sym.evaluate(examples.load("horst"), [0.0, 27.5, 55.0])
    >>> r.kind
    'four_bar'
    >>> [f"{v:.3f}" for v in r.leverage_ratio]
    ['3.006', '2.589', '2.615']
    """
    where = f"{bike.source}: " if bike.source else ""
    topo = topology(bike)
    ring, cog = bike.gear(gear)
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    full = bike.shock.stroke
    if s.ndim != 1 or not np.all(np.isfinite(s)) or np.any(s < -1e-9) or np.any(s > full + 1e-9):
        raise GeometryError(f"{where}stroke samples must be a finite 1-d array in 0..{full:g} mm")
    coords = np.asarray(bike.coords, dtype=float)
    params = parameters(topo, coords, bike.shock.eye_to_eye)
    if params["sigma_1"] == 0 or params.get("sigma_2", 1.0) == 0:
        raise AssemblyError(f"{where}bike {bike.name!r} is drawn at a toggle (dead-centre) position: "
                            "the assembly branch is ambiguous", bodies=tuple(topo.bodies.values()))
    _toggle_check(bike, topo, params, full, where)
    out = call(f"{topo.kind}_kinematics", s, params)
    drive = drive_parameters(bike, (ring, cog))
    squat = call(f"{topo.kind}_anti_squat", s, params, drive)["anti_squat"]
    top = call(f"{topo.kind}_kinematics", np.zeros(1), params)
    names = {"E": "x_E", "P": "x_P", "B": "x_B", "C": "x_C"}
    points = {bike.point_names[topo.roles[r]]: np.stack([out[k], out["y" + k[1:]]], axis=-1)
              for r, k in names.items() if r in topo.roles}
    axle = np.stack([out["x_P"], out["y_P"]], axis=-1)
    return SymbolicCurves(topo.kind, s, axle, MappingProxyType(points), _ic(out, topo, coords),
                          out["leverage_ratio"].copy(), out["y_P"] - top["y_P"][0],
                          np.where(np.isfinite(squat), squat, np.nan), (ring, cog))
