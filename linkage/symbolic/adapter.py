"""Adapter: a :class:`~linkage.bike.Bike` -> which points play which role -> kernel parameters."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..errors import UsageError

__all__ = ["Topology", "topology", "parameters", "drive_parameters"]


@dataclass(frozen=True)
class Topology:
    """Which points of a bike play which role in a symbolic model.

    Attributes
    ----------
    kind : str
        ``"single_pivot"`` or ``"four_bar"``.
    roles : mapping of str to int
        Point index of each role: ``A``, ``F``, ``E``, ``P`` and, for a
        four-bar, ``B``, ``C``, ``D``.
    bodies : mapping of str to str
        Body names: ``driven`` (carries ``E``) and, for a four-bar,
        ``coupler`` and ``other``.
    ic_body_pivot : int or None
        For a four-bar whose axle body (docs/definitions.md: first link listing the
        axle) is a frame-pinned link (split pivot), that link's frame pivot:
        the IC is there; None when the IC is the coupler's.
    """

    kind: str
    roles: Mapping[str, int]
    bodies: Mapping[str, str]
    ic_body_pivot: int | None = None


def _fail(bike, why):
    return UsageError(f"bike {bike.name!r} is not a single pivot or a four-bar the symbolic kernels cover: {why}")


def topology(bike) -> Topology:
    """Detect a single pivot or a four-bar in ``bike.frame``/``links``/``shock``.

    Raises
    ------
    UsageError
        Naming the bike, if it is neither (or its shock is not between the
        frame and a frame-pinned link).
    """
    frame = set(bike.frame.points)
    links = bike.links
    e1, e2 = bike.shock.eyes
    axle = bike.wheels.rear_axle
    pinned = [(b, [p for p in b.points if p in frame]) for b in links]
    if any(len(shared) > 1 for _, shared in pinned):
        raise _fail(bike, "a link shares more than one point with the frame")
    grounded = [(b, shared[0]) for b, shared in pinned if shared]
    if e1 in frame and e2 in frame:
        raise _fail(bike, "both shock eyes are on the frame")
    f_eye, m_eye = (e1, e2) if e1 in frame else (e2, e1)
    if f_eye not in frame:
        raise _fail(bike, "no shock eye is on the frame (floating shock)")
    idx = bike.index
    if len(links) == 1:
        (arm, pivot), = grounded if grounded else [(None, None)]
        if arm is None:
            raise _fail(bike, "its one link is not pinned to the frame")
        if m_eye not in arm.points or axle not in arm.points or m_eye == pivot or axle == pivot:
            raise _fail(bike, f"the shock eye and the axle must be points of {arm.name!r} off its pivot")
        return Topology("single_pivot", MappingProxyType({"A": idx(pivot), "F": idx(f_eye), "E": idx(m_eye),
                                                         "P": idx(axle)}),
                        MappingProxyType({"driven": arm.name}))
    if len(links) != 3 or len(grounded) != 2:
        raise _fail(bike, f"it has {len(links)} links, {len(grounded)} of them pinned to the frame "
                          "(a single pivot has 1 of 1, a four-bar 2 of 3)")
    coupler = next(b for b, shared in pinned if not shared)
    (l1, p1), (l2, p2) = grounded
    if p1 == p2:
        raise _fail(bike, f"{l1.name!r} and {l2.name!r} share their frame pivot")
    if set(l1.points) & set(l2.points):
        raise _fail(bike, f"{l1.name!r} and {l2.name!r} are joined to each other")
    joints = []
    for lk in (l1, l2):
        shared = [p for p in lk.points if p in coupler.points]
        if len(shared) != 1:
            raise _fail(bike, f"{lk.name!r} and {coupler.name!r} must share exactly one joint")
        joints.append(shared[0])
    driven = [i for i, lk in enumerate((l1, l2)) if m_eye in lk.points]
    if len(driven) != 1:
        raise _fail(bike, "the shock must run from the frame to one of the two frame-pinned links")
    i = driven[0]
    (dl, dp, dj), (ol, op, oj) = [((l1, l2)[k], (p1, p2)[k], joints[k]) for k in (i, 1 - i)]
    if m_eye == dp:
        raise _fail(bike, f"the shock eye is at the pivot of {dl.name!r}")
    if axle not in coupler.points:
        raise _fail(bike, f"the rear axle is not on the coupler {coupler.name!r}")
    ic_pivot = None
    if bike.axle_body.name != coupler.name:  # split pivot: the axle is also the joint of a pinned link
        ic_pivot = idx(dp) if bike.axle_body.name == dl.name else idx(op)
    roles = {"A": idx(dp), "B": idx(dj), "C": idx(oj), "D": idx(op), "E": idx(m_eye), "F": idx(f_eye),
             "P": idx(axle)}
    return Topology("four_bar", MappingProxyType(roles),
                    MappingProxyType({"driven": dl.name, "coupler": coupler.name, "other": ol.name}), ic_pivot)


def _angle(u, v):
    """Signed angle from vectors u to v, shape (...)."""
    return np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0], np.sum(u * v, axis=-1))


def parameters(topo: Topology, coords, eye_to_eye) -> dict[str, np.ndarray]:
    """Kernel parameters of drawn coordinates.

    Parameters
    ----------
    topo : Topology
    coords : array_like, shape (..., n, 2)
        Drawn coordinates (mm); leading axes are a batch of geometries.
    eye_to_eye : float or array_like, shape (...)
        Shock length at top-out (mm).

    Returns
    -------
    dict of str to ndarray, each shape (...)
        Keyed by :data:`PARAMETERS` names.
    """
    c = np.asarray(coords, dtype=float)
    pt = {k: c[..., i, :] for k, i in topo.roles.items()}
    A, E, F, P = pt["A"], pt["E"], pt["F"], pt["P"]
    hyp = lambda v: np.hypot(v[..., 0], v[..., 1])
    cross = lambda u, v: u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    out = {"L_0": np.broadcast_to(np.asarray(eye_to_eye, dtype=float), c.shape[:-2]),
           "x_A": A[..., 0], "y_A": A[..., 1], "x_F": F[..., 0], "y_F": F[..., 1],
           "r_AE": hyp(E - A), "sigma_1": np.sign(cross(F - A, E - A))}
    if topo.kind == "single_pivot":
        out.update(r_AP=hyp(P - A), delta_P=_angle(E - A, P - A))
        return out
    B, C, D = pt["B"], pt["C"], pt["D"]
    bc = C - B
    r_bc = hyp(bc)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_u = np.sum((P - B) * bc, axis=-1) / r_bc
        p_v = cross(bc, P - B) / r_bc
    out.update(x_D=D[..., 0], y_D=D[..., 1], r_AB=hyp(B - A), delta_B=_angle(E - A, B - A), r_BC=r_bc,
               r_CD=hyp(C - D), p_u=p_u, p_v=p_v, sigma_2=np.sign(cross(D - B, C - B)))
    return out


def drive_parameters(bike, gear=None) -> dict[str, float]:
    """Drivetrain, wheel and mass parameters of the anti-squat kernels (keys ``DRIVE_PARAMETERS``).

    Parameters
    ----------
    bike : Bike
    gear : str or (int, int), optional
        Default the bike's default gear.
    """
    ring, cog = bike.gear(gear)
    w = bike.wheels
    return {"r_ring": bike.drivetrain.radius(ring), "r_cog": bike.drivetrain.radius(cog), "R_w": w.rear_radius,
            "x_W": bike.point(w.front_axle)[0], "y_G": bike.mass_centre[1]}
