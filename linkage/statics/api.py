"""``loads(bike, case=...)``: the statics of a load case over the travel, as a :class:`Loads` result."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import UsageError
from ..fileio import loads_nested, read_text
from ..kinematics.solver import solve, solve_batch
from ..options import Attitude
from .bearings import body_angles, relative_rotation, to_body_frame
from .cases import DEFAULT_FACTORS, DEFAULT_MASS, Case, CaseOptions, case_loads
from .result import JointLoad, Loads
from .solver import Statics, solve_statics, structure

__all__ = ["loads", "loads_batch", "loads_from_solution", "case_options", "read_custom"]


def _number(name, value, *, positive=False, low=None, high=None, unit=""):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{name} must be a number{unit}, not {value!r}") from None
    if not math.isfinite(v) or (positive and v <= 0) or (low is not None and v < low) \
            or (high is not None and v > high):
        bound = "a positive" if positive else "a finite"
        rng = f" in [{low:g}, {high:g}]" if low is not None and high is not None else ""
        raise UsageError(f"{name} must be {bound} number{unit}{rng}, not {value!r}")
    return v


def read_custom(path: str | Path) -> Mapping[str, Any]:
    """Read a custom load case's TOML file (``[[force]]`` and ``[[couple]]`` tables)."""
    text = read_text(path, what="custom loads file")
    try:
        return loads_nested(tomllib.loads, text, where=path)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: not valid TOML: {exc}") from None


def case_options(bike, case="static", *, mass=None, crank_torque=None, gear=None, gearbox_ratio=None,
                 decel=None, rear_share=None, factor=None, angle=None, custom=None,
                 attitude: str = "level") -> CaseOptions:
    """Validated :class:`CaseOptions` of a case for ``bike`` (None: the documented default)."""
    c = Case.parse(case)
    Attitude.parse(attitude)
    m = getattr(bike, "mass_total", None)
    m = _number("mass", mass if mass is not None else (m if m is not None else DEFAULT_MASS), positive=True,
                unit=" of kg")
    ring, cog = bike.gear(gear)
    ratio = bike.drivetrain.gearbox_ratio(gearbox_ratio)
    tau = _number("crank torque", 100.0 if crank_torque is None else crank_torque, positive=True, unit=" of N*m")
    dec = _number("deceleration", 0.4 if decel is None else decel, positive=True, unit=" of g")
    share = _number("rear brake share", 0.5 if rear_share is None else rear_share, low=0.0, high=1.0)
    fac = _number("wheel force factor", DEFAULT_FACTORS.get(c, 2.0) if factor is None else factor, positive=True)
    ang = _number("wheel force angle", 0.0 if angle is None else angle, low=-90.0, high=90.0, unit=" of degrees")
    source = "custom loads"
    if c == Case.CUSTOM:
        if custom is None:
            raise UsageError("the custom case needs a table of forces (custom=..., --forces FILE.toml)")
        if isinstance(custom, (str, Path)):
            source = str(custom)
            custom = read_custom(custom)
        if not isinstance(custom, Mapping):
            raise UsageError("custom loads must be a table ([[force]], [[couple]])")
    elif custom is not None:
        raise UsageError(f"custom forces are for the custom case, not {c.value}")
    return CaseOptions(c, m, tau, (ring, cog), ratio, dec, share, fac, ang, custom or {}, attitude, source)


def _strokes(bike, steps: int, extra=()) -> tuple[np.ndarray, int]:
    if int(steps) != steps or steps < 2 or steps > 100001:
        raise UsageError(f"steps must be an integer from 2 to 100001, not {steps}")
    full = bike.shock.stroke
    s = np.union1d(np.linspace(0.0, full, int(steps)), [bike.shock.sag_stroke, *extra])
    return s, int(np.searchsorted(s, bike.shock.sag_stroke))


def loads(bike, case="static", *, steps: int = 201, strokes=(), mass=None, crank_torque=None, gear=None,
          gearbox_ratio=None, decel=None, rear_share=None, factor=None, angle=None, custom=None,
          attitude: str = "level") -> Loads:
    """The force in every joint, the shock and every two-force link of ``bike`` through the travel.

    Parameters
    ----------
    bike : Bike
    case : {"static", "pedal", "brake", "bump", "landing", "custom"}
        The load case (docs/definitions.md, "Pivot loads").
    steps : int
        Uniform stroke samples from top-out to full stroke (sag and ``strokes`` are added).
    strokes : sequence of float
        Extra strokes (mm) to include (for FEA load cases).
    mass : float, optional
        Bike + rider (kg); default ``[mass] total``, else 100 kg.
    crank_torque, gear, gearbox_ratio
        Pedal case: crank torque (N*m, default 100), gear (default the bike's), gearbox ratio.
    decel, rear_share
        Brake case: deceleration (g, default 0.4) and the rear brake's share of the braking force (default 0.5).
    factor, angle
        Bump / landing: wheel force over the static rear load at sag (default 2 and 3) and its
        direction (degrees from the ground normal, positive rearwards; default 0).
    custom : mapping or path
        Custom case: ``[[force]]`` and ``[[couple]]`` tables.
    attitude : {"level", "pitch"}

    Returns
    -------
    Loads

    Examples
    --------
    >>> import linkage
    >>> r = linkage.loads(linkage.examples.load("single_pivot"), case="static")
    >>> bool(r.shock[r.sag_index] > 0)  # the weight compresses the shock
    True
    """
    opts = case_options(bike, case, mass=mass, crank_torque=crank_torque, gear=gear, gearbox_ratio=gearbox_ratio,
                        decel=decel, rear_share=rear_share, factor=factor, angle=angle, custom=custom,
                        attitude=attitude)
    extra = [_number("stroke", s, low=0.0, high=bike.shock.stroke, unit=" of mm") for s in strokes]
    s, isag = _strokes(bike, steps, extra)
    sol = solve(bike, s)
    return loads_from_solution(bike, sol, opts, sag_index=isag)


def loads_batch(bike, coords, case="static", *, steps: int = 201, **options) -> tuple[Statics, np.ndarray]:
    """The statics of a load case for G geometries of ``bike``'s topology at once.

    Parameters
    ----------
    bike : Bike
        Supplies the topology, the wheels, the mass centre and the case's defaults.
    coords : array_like, shape (G, n, 2)
        Drawn coordinates of each geometry (see :func:`linkage.solve_batch`).
    case, steps, **options
        As :func:`loads` (sag and the uniform strokes; ``custom`` only with ``point`` forces).

    Returns
    -------
    (Statics, ndarray of bool)
        Forces of shape (G, N, ...) (NaN for geometries that do not assemble) and the validity mask (G,).
    """
    opts = case_options(bike, case, **options)
    s, isag = _strokes(bike, steps)
    sol = solve_batch(bike, coords, s)
    st = structure(bike)
    ext, wheel = case_loads(bike, sol, st, opts, sag_index=isag, invalid="nan")
    return solve_statics(st, sol.points, ext), sol.valid


def loads_from_solution(bike, sol, opts: CaseOptions, *, sag_index: int) -> Loads:
    """:func:`loads` for a solved bike (``sol`` sample 0 at top-out) and validated options."""
    st = structure(bike)
    ext, wheel = case_loads(bike, sol, st, opts, sag_index=sag_index)
    res = _round_off(solve_statics(st, sol.points, ext), wheel.hub)
    angles = body_angles(bike, sol)
    N = sol.stroke.shape[0]
    theta = np.concatenate([np.zeros((N, 1)), angles], axis=1)  # frame first
    joints = []
    for (p, bodies), f in zip(st.pins, res.pin_forces):
        th = theta[:, [b + 1 for b in bodies]]
        local = to_body_frame(f, th)
        rot = np.stack([relative_rotation(th[:, i], th[:, 0]) for i in range(len(bodies))], axis=1)
        names = tuple("frame" if b < 0 else st.body_names[b] for b in bodies)
        loaded = p in st.eyes or (p in ext.at_points and bool(np.any(np.asarray(ext.at_points[p]) != 0.0)))
        joints.append(JointLoad(st.point_names[p], names, f, local, rot, loaded, sol.points[:, p].copy()))
    links = _two_force(bike, st, res, ext, sol)
    axle = sol[bike.wheels.rear_axle]
    return Loads(bike.name, opts, sol.stroke.copy(), axle[:, 1] - axle[0, 1], sag_index, tuple(joints),
                 res.shock, links, wheel, angles, st.body_names, axle.copy())


#: Forces below this fraction of the largest force of a stroke are round-off of the solve, reported as 0.
ROUND_OFF = 1e-10


def _round_off(res: Statics, hub: np.ndarray) -> Statics:
    """``res`` with every force below :data:`ROUND_OFF` of the stroke's largest force set to exactly 0."""
    scale = np.maximum(np.abs(res.shock), np.hypot(hub[..., 0], hub[..., 1]))
    for f in res.pin_forces:
        scale = np.maximum(scale, np.max(np.hypot(f[..., 0], f[..., 1]), axis=-1))
    tol = ROUND_OFF * scale

    def clean(a, t):
        return np.where(np.abs(a) <= t, 0.0, a)

    pins = tuple(clean(f, tol[..., None, None]) for f in res.pin_forces)
    return Statics(pins, clean(res.shock, tol), clean(res.point_forces, tol[..., None, None]))


def _two_force(bike, st, res, ext, sol) -> dict:
    """Axial force (N, + tension) of every link with two points and no load of its own."""
    loaded = {b for b, *_ in ext.on_bodies} | {b for b, _ in ext.couples}
    out = {}
    for b, body in enumerate(bike.links):
        if len(body.points) != 2 or b in loaded:
            continue
        p, q = (st.point_names.index(x) for x in body.points)
        n = st.pin_of(q)
        if n is None:
            fq = res.point_forces[:, q]
        else:
            fq = res.pin_forces[n][:, st.pins[n][1].index(b)]
        d = sol.points[:, q] - sol.points[:, p]
        out[body.name] = np.einsum("ij,ij->i", fq, d) / np.hypot(d[:, 0], d[:, 1])
    return out
