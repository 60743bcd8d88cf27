"""Packaging keep-outs and the clearance report of a design.

Besides the rear tyre's swept envelope (:mod:`linkage.synthesis.designs`),
every search keeps its moved points, over the whole travel, off

* the largest chainring: a disc around the front sprocket's centre (the BB,
  or ``[drivetrain] output``) of radius ``p / (2 sin(pi / N))`` (the pitch
  radius of the largest chainring, N teeth, chain pitch p) plus
  ``chainring_clearance`` (default :data:`CHAINRING_CLEARANCE`);
* the chain's tension run: the segments from the largest chainring over any
  idlers to the smallest and to the largest cog, at every stroke sample,
  by at least ``chain_clearance`` (default :data:`CHAIN_CLEARANCE`).

A point the bike as drawn already puts closer than that (a main pivot by the
chain line of a high-pivot bike, a concentric BB pivot) is the designer's:
it is held no closer than drawn.  Idler centres, the front sprocket's
centre and the rear axle are the chain's own and are not held.

:func:`clearance_report` measures a bike over its travel: the rear tyre to
the seat tube and to every frame point, the chainring to every pivot (mm;
negative is an overlap).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..chain import chain_line, sprocket_radius
from ..kinematics.kernel import backend
from ..kinematics.solver import solve, stroke_grid
from ..routing import chain_run, signed_radii

__all__ = ["CHAINRING_CLEARANCE", "CHAIN_CLEARANCE", "ring_radius", "chain_segments", "point_segment_distance",
           "keep_out_distances", "too_close", "Clearances", "clearance_report"]

#: Default margin (mm) beyond the largest chainring's pitch radius (about a tooth's height above it).
CHAINRING_CLEARANCE = 5.0
#: Default margin (mm) of a point from the chain's tension run (a chain is about 8 mm deep).
CHAIN_CLEARANCE = 5.0


def ring_radius(bike) -> float:
    """Pitch radius (mm) of the bike's largest chainring."""
    d = bike.drivetrain
    return float(sprocket_radius(max(d.chainrings), d.pitch))


def _front(bike, positions: dict) -> np.ndarray:
    out = bike.drivetrain.output
    return np.zeros(2) if out is None else positions[out]


def chain_segments(bike, axle: np.ndarray, idlers=(), front=None) -> np.ndarray:
    """Tension-run spans of the largest chainring to the smallest and largest cog, shape (..., S, 2, 2) (mm).

    ``axle`` (..., 2) is the rear axle, ``idlers`` a sequence of (..., 2)
    idler centres in order, ``front`` (..., 2) the front sprocket's centre
    (default: the origin).  A sample whose run does not exist holds NaN.
    """
    d = bike.drivetrain
    axle = np.asarray(axle, dtype=float)
    ring = float(sprocket_radius(max(d.chainrings), d.pitch))
    out = []
    for cog in sorted({min(d.cogs), max(d.cogs)}):
        r_cog = float(sprocket_radius(cog, d.pitch))
        if not idlers and front is None:  # the closed form of the plain chain line
            with np.errstate(invalid="ignore"):
                line = chain_line(axle, ring, r_cog)
            out.append(line.segments())
            continue
        f = np.zeros_like(axle) if front is None else np.broadcast_to(np.asarray(front, dtype=float), axle.shape)
        centres = np.stack([f, *[np.asarray(i, dtype=float) for i in idlers], axle], axis=-2)
        radii = [ring, *(float(sprocket_radius(i.teeth, d.pitch)) for i in d.idlers), r_cog]
        run = chain_run(centres, signed_radii(radii, [i.side for i in d.idlers]), invalid="nan")
        out.append(run.segments())
    return np.concatenate(out, axis=-3)


def point_segment_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Distance (mm) from points ``p`` (..., 2) to segments ``seg`` (..., 2, 2), broadcast."""
    px, py = p[..., 0], p[..., 1]
    ax, ay, bx, by = seg[..., 0, 0], seg[..., 0, 1], seg[..., 1, 0], seg[..., 1, 1]
    ux, uy = bx - ax, by - ay
    vx, vy = px - ax, py - ay
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip((vx * ux + vy * uy) / (ux * ux + uy * uy), 0.0, 1.0)
    dx, dy = vx - t * ux, vy - t * uy
    return np.sqrt(dx * dx + dy * dy)


def keep_out_distances(bike, paths: np.ndarray, axle: np.ndarray, idlers=(), front=None) -> tuple:
    """Closest approach over the travel of each checked point to the chainring disc's centre and the chain run.

    Parameters
    ----------
    paths : ndarray, shape (G, N, P, 2)
        The checked points at each stroke sample.
    axle : ndarray, shape (G, N, 2)
    idlers : sequence of ndarray, shape (G, N, 2)
    front : ndarray, shape (G, N, 2), optional

    Returns
    -------
    (ndarray, ndarray)
        Distances to the front sprocket's centre and to the tension run, each (G, P), mm
        (NaN where a run does not exist).
    """
    px, py = paths[..., 0], paths[..., 1]  # (G, N, P)
    if front is None:
        ring = np.sqrt(px * px + py * py).min(axis=1)
    else:
        fx, fy = front[..., 0][..., None], front[..., 1][..., None]
        ring = np.sqrt((px - fx) ** 2 + (py - fy) ** 2).min(axis=1)
    segs = chain_segments(bike, axle, idlers, front)  # (G, N, S, 2, 2)
    best = None
    for k in range(segs.shape[-3]):
        d = point_segment_distance(paths, segs[..., k, None, :, :])  # (G, N, P)
        best = d if best is None else np.fmin(best, d)
    assert best is not None
    with np.errstate(invalid="ignore"):
        chain = np.where(np.isnan(best).any(axis=1), np.nan, np.nanmin(np.where(np.isnan(best), np.inf, best), axis=1))
    return ring, chain


def too_close(bike, paths: np.ndarray, axle: np.ndarray, ring_limit, chain_limit, idlers=(), front=None, *,
              ring_first: bool = False) -> tuple:
    """Which candidates break the chainring or the chain-run keep-out: two boolean arrays (G,).

    The same test as comparing :func:`keep_out_distances` with the limits
    ``ring_limit`` and ``chain_limit`` (P,), at less cost on a plain drivetrain
    (no idlers, front sprocket at the BB): the distance to each run's
    tangent line bounds the distance to the span from below, and only the
    few samples within ``chain_limit`` of a line are measured to the span.
    ``ring_first`` gives the chain-run verdict only for the candidates that
    clear the chainring (False for the others, which a search refuses for the
    chainring already); the compiled test (numba kernel) then skips them.
    """
    ring_bad, chain_bad = _too_close(bike, paths, axle, ring_limit, chain_limit, idlers, front, ring_first)
    if ring_first:
        chain_bad &= ~ring_bad
    return ring_bad, chain_bad


def _too_close(bike, paths, axle, ring_limit, chain_limit, idlers, front, ring_first) -> tuple:
    ring_limit = np.asarray(ring_limit, dtype=float)
    chain_limit = np.asarray(chain_limit, dtype=float)
    if idlers or front is not None:
        ring, chain = keep_out_distances(bike, paths, axle, idlers, front)
        with np.errstate(invalid="ignore"):
            return np.any(ring < ring_limit, axis=1), np.any(~(chain >= chain_limit), axis=1)
    r_ring, cogs = plain_radii(bike)
    G = paths.shape[0]
    check_chain = bool(np.any(chain_limit > 0))
    if backend() == "numba":  # the same test compiled (linkage.synthesis._fast)
        from ._fast import too_close_plain

        return too_close_plain(paths, axle, ring_limit, chain_limit, r_ring, cogs, check_chain, ring_first=ring_first)
    ring_bad = np.zeros(G, dtype=bool)
    chain_bad = np.zeros(G, dtype=bool)
    P = paths.shape[2]
    for a in range(0, G, _BLOCK):  # blocks that stay in cache
        blk = slice(a, a + _BLOCK)
        both = np.ascontiguousarray(np.moveaxis(paths[blk], (2, 3), (0, 1)))  # (P, 2, b, N): each point's x and y
        px, py = both[:, 0], both[:, 1]  # (P, b, N), each point's samples contiguous
        bad = ring_bad[blk]
        for k in range(P):  # the root of the least square is the least distance (sqrt is monotonic), one a path
            bad |= np.sqrt((px[k] * px[k] + py[k] * py[k]).min(axis=1)) < ring_limit[k]
        ring_bad[blk] = bad
        if not check_chain:
            continue
        ax, ay = -axle[blk, :, 0], -axle[blk, :, 1]  # cog centre -> ring centre (b, N)
        dist = np.sqrt(ax * ax + ay * ay)
        ux, uy = ax / dist, ay / dist
        bad = chain_bad[blk]
        for r_cog in cogs:
            with np.errstate(invalid="ignore"):
                ca = (r_cog - r_ring) / dist
                sa = np.sqrt(1.0 - ca * ca)
            nx, ny = ca * ux - sa * uy, ca * uy + sa * ux  # the run's upward normal (see linkage.chain.chain_line)
            for k in range(P):
                side = nx * px[k]
                side += ny * py[k]
                side -= r_ring  # signed distance to the run's tangent line (b, N)
                with np.errstate(invalid="ignore"):
                    near = ~(np.abs(side) >= chain_limit[k])  # NaN (no run) counts as near
                g, n = np.nonzero(near)
                if g.size == 0:
                    continue
                # the few samples near a line: measured to the span itself
                seg = np.stack([np.stack([r_ring * nx[g, n], r_ring * ny[g, n]], -1),
                                np.stack([-ax[g, n] + r_cog * nx[g, n], -ay[g, n] + r_cog * ny[g, n]], -1)], axis=-2)
                pt = np.stack([px[k][g, n], py[k][g, n]], -1)
                with np.errstate(invalid="ignore"):
                    hit = ~(point_segment_distance(pt, seg) >= chain_limit[k])
                bad[g[hit]] = True
        chain_bad[blk] = bad
    return ring_bad, chain_bad


def plain_radii(bike) -> tuple[float, list[float]]:
    """Pitch radii (mm) of the runs :func:`too_close` checks: the largest chainring, the smallest and largest cogs."""
    d = bike.drivetrain
    return ring_radius(bike), [float(sprocket_radius(c, d.pitch)) for c in sorted({min(d.cogs), max(d.cogs)})]


#: Candidates :func:`too_close` measures at once.
_BLOCK = 1024


@dataclass(frozen=True)
class Clearances:
    """The clearance report of a bike over its travel (mm; negative: an overlap).

    Attributes
    ----------
    tyre_seat_tube : float or None
        Rear tyre to the seat tube (the BB to the saddle line of ``[geometry]``; None without it).
    tyre_points : dict of str -> float
        Rear tyre to each frame point.
    chainring_pivots : dict of str -> float
        Largest chainring's pitch circle to each pivot (its closest approach over the travel).
    """

    tyre_seat_tube: float | None
    tyre_points: dict
    chainring_pivots: dict

    def to_lines(self) -> list[str]:
        """The report as indented lines of text."""
        lines = []
        if self.tyre_seat_tube is not None:
            lines.append(f"    clearance tyre to seat tube      {self.tyre_seat_tube:8.1f} mm")
        if self.tyre_points:
            name, v = min(self.tyre_points.items(), key=lambda kv: kv[1])
            rest = ", ".join(f"{k} {x:.1f}" for k, x in sorted(self.tyre_points.items(), key=lambda kv: kv[1]))
            lines.append(f"    clearance tyre to frame points   {v:8.1f} mm at {name} ({rest})")
        if self.chainring_pivots:
            name, v = min(self.chainring_pivots.items(), key=lambda kv: kv[1])
            rest = ", ".join(f"{k} {x:.1f}" for k, x in sorted(self.chainring_pivots.items(), key=lambda kv: kv[1]))
            lines.append(f"    clearance chainring to pivots    {v:8.1f} mm at {name} ({rest})")
        return lines

    def to_json_dict(self) -> dict:
        """Plain data."""
        return {"tyre_seat_tube": self.tyre_seat_tube, "tyre_points": dict(self.tyre_points),
                "chainring_pivots": dict(self.chainring_pivots)}


def clearance_report(bike, *, steps: int = 101) -> Clearances:
    """Tyre to seat tube and to every frame point, chainring to every pivot, over the travel of ``bike``."""
    sol = solve(bike, stroke_grid(bike, steps))
    w = bike.wheels
    axle = sol[w.rear_axle]
    R = w.rear_radius
    seat = None
    if bike.geometry is not None:
        saddle = bike.point(bike.geometry.saddle)
        seg = np.array([[0.0, 0.0], saddle])
        seat = float(point_segment_distance(axle, seg[None]).min() - R)
    tyre = {f: float(np.hypot(*(axle - bike.point(f)).T).min() - R)
            for f in bike.frame.points if f not in (w.front_axle, w.rear_axle)}
    counts: dict = {}
    for body in (bike.frame, *bike.links):
        for p in body.points:
            counts[p] = counts.get(p, 0) + 1
    pivots = [p for p, c in counts.items() if c >= 2 and p != w.rear_axle]
    ring = ring_radius(bike)
    positions = {p: sol[p] for p in pivots}
    front = _front(bike, {bike.drivetrain.output: sol[bike.drivetrain.output]} if bike.drivetrain.output else {})
    chain = {p: float(np.hypot(*(positions[p] - front).T).min() - ring) for p in pivots}
    return Clearances(seat, tyre, chain)
