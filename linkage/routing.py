"""Chain routing: the tension run from the front sprocket over idlers to the cog.

The driving run leaves the front sprocket (the chainring at the BB, or a
gearbox's output sprocket), passes over or under zero or more free-turning
idlers and ends on the cog.  Every sprocket is a pitch circle with a
*signed* radius ``rho``: positive where the chain wraps it clockwise in the
drive-side view (the front sprocket, the cog and every ``"over"`` idler),
negative for an ``"under"`` idler (wrapped anti-clockwise).  Walking the run
from the front sprocket to the cog, a sprocket with ``rho > 0`` lies to the
left of the chain, one with ``rho < 0`` to the right, and every span is the
common tangent of its two circles for which

    n . (c_j - c_i) = rho_j - rho_i,        u = direction of the span,  n = z x u,

(external where the signs agree, internal -- crossing -- where they
differ).  Tangent points are ``c - rho n``.

Run length.  With ``psi`` the direction angle of each span and ``theta`` the
signed turn of the chain at each idler (from its incoming to its outgoing
span), the run between a point fixed on the front sprocket and a point fixed
on the cog, both keeping their orientation in the frame, is, up to a constant,

    L = sum(spans) + rho_front psi_first + sum(rho_k theta_k) - rho_cog psi_last.

Its exact rate follows from the velocities of the sprocket centres alone:
every angle term cancels against the change of the span lengths, so

    dL/dq = sum over spans of u . (v_j - v_i)  +  rho_cog * omega_cog,

where ``omega_cog`` is the rotation rate of the point fixed on the cog (0
when the cog keeps its orientation in the frame; the rotation rate of the
axle-carrying body when the rear wheel is locked to it).  Free idlers add
nothing: the pulley theorem, a free idler carries no torque.

Everything broadcasts over any leading batch shape ``B``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chain import sprocket_radius
from .errors import GeometryError
from .options import ChainSide, Invalid
from .vector2d import cross, dot, perp

__all__ = ["SIDES", "Run", "RoutingError", "chain_run", "run_growth", "length_rate", "signed_radii"]

#: How the chain passes an idler.
SIDES = ChainSide.values()


class RoutingError(GeometryError):
    """The chain cannot be routed: a tangent does not exist, or the chain would not touch an idler."""


@dataclass(frozen=True)
class Run:
    """The tension run at each sample; ``k`` sprockets (front, idlers..., cog), ``k - 1`` spans.

    Attributes
    ----------
    centres : ndarray, shape B + (k, 2)
        Sprocket centres (mm), front sprocket first, cog (rear axle) last.
    radii : ndarray, shape B + (k,)
        Signed pitch radii (mm): > 0 wrapped clockwise, < 0 anti-clockwise.
    directions : ndarray, shape B + (k - 1, 2)
        Unit direction of each span, walking from the front sprocket to the cog.
    spans : ndarray, shape B + (k - 1,)
        Free length of each span (mm).
    turns : ndarray, shape B + (k - 2,)
        Signed turn of the chain at each idler (rad, counter-clockwise
        positive); the wrap angle is ``turns * sign(radii)``.
    """

    centres: np.ndarray
    radii: np.ndarray
    directions: np.ndarray
    spans: np.ndarray
    turns: np.ndarray

    def __repr__(self) -> str:
        return f"Run({self.centres.shape[-2] - 2} idlers; batch shape {self.spans.shape[:-1]})"

    # ---------------------------------------------------------- geometry
    @property
    def starts(self) -> np.ndarray:
        """Where each span leaves its first sprocket (mm), shape B + (k - 1, 2)."""
        return self.centres[..., :-1, :] - self.radii[..., :-1, None] * perp(self.directions)

    @property
    def ends(self) -> np.ndarray:
        """Where each span reaches its second sprocket (mm), shape B + (k - 1, 2)."""
        return self.centres[..., 1:, :] - self.radii[..., 1:, None] * perp(self.directions)

    @property
    def wraps(self) -> np.ndarray:
        """Wrap angle of the chain on each idler (rad, >= 0 when it touches), shape B + (k - 2,)."""
        return self.turns * np.sign(self.radii[..., 1:-1])

    @property
    def arcs(self) -> np.ndarray:
        """Wrapped arc on each idler (mm), shape B + (k - 2,)."""
        return self.radii[..., 1:-1] * self.turns

    # ------------------------------------------ the chain-force line (last span)
    @property
    def direction(self) -> np.ndarray:
        """Unit vector from the cog's tangent point back along the last span (the tension on the cog), B + (2,)."""
        return -self.directions[..., -1, :]

    @property
    def cog_point(self) -> np.ndarray:
        """Tangent point on the cog (mm), where chain tension acts, shape B + (2,)."""
        return self.ends[..., -1, :]

    @property
    def ring_point(self) -> np.ndarray:
        """Tangent point on the front sprocket (mm), shape B + (2,)."""
        return self.starts[..., 0, :]

    @property
    def r_ring(self) -> np.ndarray:
        """Front sprocket pitch radius (mm), shape B."""
        return self.radii[..., 0]

    @property
    def r_cog(self) -> np.ndarray:
        """Cog pitch radius (mm), shape B."""
        return self.radii[..., -1]

    def segments(self) -> np.ndarray:
        """Every span as ``[start, end]`` (mm), shape B + (k - 1, 2, 2) (for drawings)."""
        return np.stack([self.starts, self.ends], axis=-2)

    def sprockets(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres B + (k, 2) and pitch radii B + (k,) of every sprocket (for drawings)."""
        return self.centres, np.abs(self.radii)

    def idler_forces(self, tension=1.0) -> np.ndarray:
        """Resultant chain force on each idler at its centre, ``T (u_out - u_in)`` (N), shape B + (k - 2, 2)."""
        u = self.directions
        return np.asarray(tension)[..., None, None] * (u[..., 1:, :] - u[..., :-1, :])


def signed_radii(radii, sides) -> np.ndarray:
    """Signed radii from pitch radii ``(..., k)`` and the sides of the idlers (``k - 2`` of "over"/"under")."""
    sign = np.array([1.0] + [1.0 if s == "over" else -1.0 for s in sides] + [1.0])
    return np.asarray(radii, dtype=float) * sign


def chain_run(centres, radii, *, invalid: str = "raise", names=None, stroke=None, gear=None) -> Run:
    """The tension run through sprockets at ``centres`` with signed ``radii``.

    Parameters
    ----------
    centres : ndarray, shape B + (k, 2)
        Front sprocket, idlers in order, cog (k >= 2).
    radii : ndarray, shape B + (k,)
        Signed pitch radii (see :func:`signed_radii`).
    invalid : {"raise", "nan"}
        Where a span's tangent does not exist or the chain would not touch an
        idler (negative wrap): raise :class:`RoutingError`, or give NaN there.
    names : sequence of str, length k - 2, optional
        Idler names for error messages.
    stroke : ndarray, shape B, optional
        Shock stroke of each sample (mm), for error messages.
    gear : (ndarray, ndarray), optional
        Front sprocket and cog teeth of each sample (broadcast to B), for error messages.

    Returns
    -------
    Run
    """
    invalid = Invalid.parse(invalid, what="invalid handling").value
    c = np.asarray(centres, dtype=float)
    rho = np.asarray(radii, dtype=float)
    if c.shape[:-1] != rho.shape:
        shape = np.broadcast_shapes(c.shape[:-1], rho.shape)
        c, rho = np.broadcast_to(c, shape + (2,)), np.broadcast_to(rho, shape)
    D = c[..., 1:, :] - c[..., :-1, :]
    dx, dy = D[..., 0], D[..., 1]
    d = np.sqrt(dx * dx + dy * dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        ca = (rho[..., 1:] - rho[..., :-1]) / d
        sa = np.sqrt(1.0 - ca * ca)
        D /= d[..., None]  # the unit vector D^ = (ux, uy), in place
    ux, uy = dx, dy
    # n = ca * D^ + sa * (z x D^), the unit vector from each tangent point towards its centre
    # (for rho > 0); the span runs along u with z x u = n, i.e. u = (n_y, -n_x)
    u = np.empty(d.shape + (2,))
    u[..., 0] = ca * uy + sa * ux
    u[..., 1] = sa * uy - ca * ux
    spans = d * sa
    bad_span = ~(np.abs(ca) < 1.0)
    ax, ay = u[..., :-1, 0], u[..., :-1, 1]
    bx, by = u[..., 1:, 0], u[..., 1:, 1]
    turns = np.arctan2(ax * by - ay * bx, ax * bx + ay * by)
    bad_wrap = turns * rho[..., 1:-1] < 0.0  # a negative wrap (NaN: a span that does not exist)
    bad_wrap |= np.isnan(turns)
    if bad_span.any() or bad_wrap.any():
        bad_wrap &= ~(bad_span[..., :-1] | bad_span[..., 1:])
        if invalid == "raise":
            _raise(bad_span, bad_wrap, rho, names, stroke, gear)
        else:  # nan
            bad = np.any(bad_span, axis=-1) | np.any(bad_wrap, axis=-1)
            u = np.where(bad[..., None, None], np.nan, u)
            spans = np.where(bad[..., None], np.nan, spans)
            turns = np.where(bad[..., None], np.nan, turns)
    return Run(c, rho, u, spans, turns)


def _raise(bad_span, bad_wrap, rho, names, stroke, gear=None):
    k = rho.shape[-1]
    labels = ["the front sprocket", *(f"idler {n!r}" for n in (names or [f"{i + 1}" for i in range(k - 2)])),
              "the cog"]

    def at(mask):
        flat = np.argwhere(mask)[0]
        where = ""
        if stroke is not None:
            s = np.broadcast_to(np.asarray(stroke, dtype=float), mask.shape[:-1])
            where = f" at stroke {float(s[tuple(flat[:-1])]):.2f} mm"
        if gear is not None:
            ring, cog = (int(np.broadcast_to(g, mask.shape[:-1])[tuple(flat[:-1])]) for g in gear)
            where += f" in gear {ring}x{cog}"
        return flat, where

    if np.any(bad_span):
        flat, where = at(bad_span)
        j = int(flat[-1])
        a, b = labels[j], labels[j + 1]
        kind = "internal" if rho[tuple(flat[:-1]) + (j,)] * rho[tuple(flat[:-1]) + (j + 1,)] < 0 else "external"
        raise RoutingError(f"no chain span from {a} to {b}{where}: their circles overlap, "
                           f"so the {kind} common tangent does not exist")
    flat, where = at(bad_wrap)
    j = int(flat[-1])
    raise RoutingError(f"the chain would not touch {labels[j + 1]}{where} (negative wrap): "
                       f"move it or change its side")


def run_growth(run: Run, topout: Run) -> np.ndarray:
    """Change of the run length ``L`` since ``topout`` (mm); sprockets keep their orientation, idlers free.

    ``delta(sum spans) + rho_front delta(psi_first) + sum rho_k delta(theta_k) - rho_cog delta(psi_last)``.
    """
    u, u0 = run.directions, topout.directions
    first = np.arctan2(cross(u0[..., 0, :], u[..., 0, :]), dot(u0[..., 0, :], u[..., 0, :]))  # in (-pi, pi]
    last = np.arctan2(cross(u0[..., -1, :], u[..., -1, :]), dot(u0[..., -1, :], u[..., -1, :]))
    out = (np.sum(run.spans, axis=-1) - np.sum(topout.spans, axis=-1) + run.radii[..., 0] * first
           - run.radii[..., -1] * last)
    if run.turns.shape[-1]:
        out = out + np.sum(run.radii[..., 1:-1] * (run.turns - topout.turns), axis=-1)
    return out


def length_rate(run: Run, velocities, cog_omega=0.0) -> np.ndarray:
    """Exact ``dL/dq`` of the run from the centres' velocities ``(B + (k, 2))``.

    ``sum u . (v_j - v_i) + rho_cog * cog_omega``: the front sprocket keeps
    its orientation in the frame, the point fixed on the cog turns at
    ``cog_omega`` (rad per unit q), idlers are free.
    """
    v = np.asarray(velocities, dtype=float)
    rel = v[..., 1:, :] - v[..., :-1, :]
    return np.sum(dot(run.directions, rel), axis=-1) + run.radii[..., -1] * np.asarray(cog_omega)


# ------------------------------------------------------------- the stage
@dataclass(frozen=True)
class RunStage:
    """The chain stage of the curve pipeline for a routed drivetrain.

    Attributes
    ----------
    run : Run
        The tension run at each sample (batch shape B).
    growth : ndarray, shape B
        Chain growth since top-out (mm).
    locked_rate : ndarray, shape B
        ``dL/ds`` with the front sprocket locked to the frame, the cog locked
        to the axle-carrying body and the idlers free (mm/mm).
    """

    run: Run
    growth: np.ndarray
    locked_rate: np.ndarray


def route_stage(bike, state, shape, r_front, r_cog, *, radius: str = "exact", invalid: str = "raise",
                gear=None) -> RunStage:
    """Run, growth and locked length rate of ``bike``'s routed drivetrain for a :class:`~linkage.curves.RearState`.

    ``shape`` is the broadcast batch shape (state x gears); ``r_front`` and
    ``r_cog`` the pitch radii, broadcast to it; ``gear`` (teeth) names the
    gear in error messages.  The top-out run is solved
    once along every batch axis on which its inputs do not vary.
    """
    d = bike.drivetrain
    m = len(d.idlers)
    r_idlers = sprocket_radius(np.array([i.teeth for i in d.idlers], dtype=float), d.pitch, mode=radius)
    r_idlers = r_idlers * signed_radii(np.ones(m + 2), [i.side for i in d.idlers])[1:-1]
    names = [i.point for i in d.idlers]
    front = state.front_sprocket

    def sprocket_data(axle, idlers, ax, sub):
        """Centres (sub + (k, 2)) and signed radii (sub + (k,)) of the batch part picked by index ``ax``."""
        c = np.empty(sub + (m + 2, 2))
        nb = len(shape)
        c[..., 0, :] = 0.0 if front is None else _part(front, ax, nb, 1)
        if m:
            c[..., 1:-1, :] = _part(idlers, ax, nb, 2)
        c[..., -1, :] = _part(axle, ax, nb, 1)
        rho = np.empty(sub + (m + 2,))
        rho[..., 0] = _part(r_front, ax, nb, 0)
        rho[..., 1:-1] = r_idlers
        rho[..., -1] = _part(r_cog, ax, nb, 0)
        return c, rho

    c, rho = sprocket_data(state.axle, state.idlers, None, shape)
    run = chain_run(c, rho, invalid=invalid, names=names, stroke=state.stroke, gear=gear)
    ax0 = _constant_axes(shape, (state.axle_topout, 1), (state.idler_topout, 2), (front, 1), (r_front, 0),
                         (r_cog, 0))
    sub0 = tuple(1 if isinstance(i, slice) and i.stop == 1 else n for i, n in zip(ax0, shape))
    c0, rho0 = sprocket_data(state.axle_topout, state.idler_topout, ax0, sub0)
    gear0 = None if gear is None else tuple(np.broadcast_to(g, shape)[ax0] for g in gear)
    run0 = chain_run(c0, rho0, invalid=invalid, names=names, stroke=np.zeros(sub0), gear=gear0)
    vel = np.zeros(shape + (m + 2, 2))
    if m:
        vel[..., 1:-1, :] = state.idler_velocity
    vel[..., -1, :] = state.axle_velocity
    rate = length_rate(run, vel, state.axle_omega)
    return RunStage(run, run_growth(run, run0), rate)


def _part(a, ax, nbatch: int, tail: int):
    """``a`` (batch dims, possibly fewer than ``nbatch``, then ``tail`` trailing dims) restricted by index ``ax``.

    ``ax`` (None: everything) holds one slice per batch axis; an array lacking
    leading batch axes broadcasts along them, so only its own axes are cut.
    """
    if ax is None:
        return a
    a = np.asarray(a)
    own = a.ndim - tail
    if own <= 0:
        return a
    return a[tuple(ax[nbatch - own:])]


def _constant_axes(shape, *arrays):
    """An index taking element 0 along every batch axis on which all ``arrays`` are broadcast.

    ``arrays`` are ``(array or None, number of trailing dims)``; an array's
    batch axes are aligned to the right of ``shape`` (numpy broadcasting);
    along an axis it lacks, has size 1 on, or has stride 0 on, it is constant.
    """
    nb = len(shape)
    index = []
    for i in range(nb):
        const = True
        for a, tail in arrays:
            if a is None:
                continue
            a = np.asarray(a)
            own = a.ndim - tail
            j = i - (nb - own)  # this batch axis in a's own axes
            if j >= 0 and a.shape[j] != 1 and a.strides[j] != 0:
                const = False
                break
        index.append(slice(0, 1) if const else slice(None))
    return tuple(index)
