"""Statics of the whole mechanism: every joint force and the shock force from every body's equilibrium.

Unknowns.  A point listed by ``k >= 2`` bodies is a *pin* (a revolute joint;
``k > 2`` is a concentric joint).  The pin exerts a force ``f_b`` on each of
its bodies; the pin itself is massless, so ``sum_b f_b = F_pin``, the external
load applied at the pin (a shock eye, an idler, the rear wheel's axle where
several bodies share that point).  One force per pin is eliminated with that
equation (the frame's where the frame is one of the bodies, else the last
body's), which leaves ``2 (k - 1)`` unknowns per pin; the shock force ``S``
(positive in compression, along the line of its eyes) is the last unknown.
Equations: force and moment balance of every moving body (3 each).  A
one-degree-of-freedom mechanism with its shock held gives a square system;
:class:`Structure` refuses any other.

Everything is vectorised over any batch shape ``B`` (strokes, or
geometries x strokes): the matrices are ``B + (3 m, 3 m)`` and are solved
with one batched :func:`numpy.linalg.solve`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import GeometryError
from ..memo import per_bike

__all__ = ["Structure", "ExternalLoads", "Statics", "structure", "solve_statics", "MOMENT_SCALE"]

#: Moment rows are divided by this length (mm) so that they are of the order of the force rows.
MOMENT_SCALE = 1000.0


@dataclass(frozen=True)
class Structure:
    """What the statics of a bike's topology needs, computed once per bike.

    Attributes
    ----------
    body_names : tuple of str, length m
        The moving bodies (the links, file order); body index ``-1`` is the frame.
    point_names : tuple of str
        The bike's points (indices into solved positions).
    pins : tuple of (int, tuple of int)
        ``(point index, body indices)`` of every point listed by two or more
        bodies, bodies in file order (frame first, as -1).
    eliminated : tuple of int
        Per pin, the body whose force follows from the pin's equilibrium.
    columns : dict
        ``(pin number, body index) -> first unknown column`` of the others.
    owner : dict
        ``point index -> body index`` of every point listed by one body only.
    ref : ndarray of int, shape (m,)
        Point index each moving body takes moments about (its first point).
    eyes : (int, int)
        The shock's eye point indices.
    """

    body_names: tuple[str, ...]
    point_names: tuple[str, ...]
    pins: tuple[tuple[int, tuple[int, ...]], ...]
    eliminated: tuple[int, ...]
    columns: dict
    owner: dict
    ref: np.ndarray
    eyes: tuple[int, int]
    _template: np.ndarray = field(repr=False)
    _moment_terms: tuple = field(repr=False)
    _reduction: tuple | None = field(default=None, repr=False)

    @property
    def size(self) -> int:
        """Number of unknowns (= equations)."""
        return 3 * len(self.body_names)

    @property
    def shock_column(self) -> int:
        """Column of the shock force."""
        return self.size - 1

    def body_index(self, name: str) -> int:
        """Index of body ``name`` (-1 for the frame)."""
        if name == "frame":
            return -1
        try:
            return self.body_names.index(name)
        except ValueError:
            raise GeometryError(f"unknown body {name!r}") from None

    def pin_of(self, point: int) -> int | None:
        """Pin number of point index ``point``, None when one body lists it."""
        for n, (p, _) in enumerate(self.pins):
            if p == point:
                return n
        return None


@per_bike
def structure(bike) -> Structure:
    """The :class:`Structure` of ``bike`` (raises :class:`GeometryError` unless statically determinate).

    Computed once for each live bike.
    """
    return _structure(bike)


def _structure(bike) -> Structure:
    names = bike.point_names
    links = bike.links
    body_names = tuple(b.name for b in links)
    listed: dict[int, list[int]] = {}
    for bi, body in enumerate((bike.frame, *links)):
        for p in body.points:
            listed.setdefault(names.index(p), []).append(bi - 1)
    pins: list[tuple[int, tuple[int, ...]]] = []
    elim: list[int] = []
    owner: dict[int, int] = {}
    columns: dict = {}
    col = 0
    for p in sorted(listed):
        bodies = tuple(listed[p])
        if len(bodies) == 1:
            owner[p] = bodies[0]
            continue
        n = len(pins)
        pins.append((p, bodies))
        e = -1 if -1 in bodies else bodies[-1]
        elim.append(e)
        for b in bodies:
            if b != e:
                columns[(n, b)] = col
                col += 2
    m = len(links)
    if col + 1 != 3 * m:
        raise GeometryError(f"bike {bike.name!r}: the statics are not determinate ({3 * m} equations of "
                            f"{m} moving bodies, {col + 1} unknowns of {len(pins)} joints and the shock)")
    ref = np.array([names.index(b.points[0]) for b in links], dtype=int)
    eyes = (names.index(bike.shock.eyes[0]), names.index(bike.shock.eyes[1]))
    # constant (force-row) entries, and the moment terms (row, column, sign, point, body) filled per sample
    template = np.zeros((3 * m, 3 * m))
    terms: list[tuple[int, int, float, int, int]] = []
    for n, (p, bodies) in enumerate(pins):
        e = elim[n]
        for b in bodies:
            if b == e or b < 0:
                continue
            c = columns[(n, b)]
            template[3 * b, c] = 1.0
            template[3 * b + 1, c + 1] = 1.0
            terms.append((3 * b + 2, c, 1.0, p, b))
        if e >= 0:
            for b in bodies:
                if b != e:
                    c = columns[(n, b)]
                    template[3 * e, c] = -1.0
                    template[3 * e + 1, c + 1] = -1.0
                    terms.append((3 * e + 2, c, -1.0, p, e))
    cols5 = [np.array(v) for v in zip(*terms)] if terms else [np.zeros(0, int)] * 5
    rows, cols, sign, pts, bods = cols5
    arrays = (rows.astype(int), cols.astype(int), sign.astype(float), pts.astype(int), bods.astype(int))
    return Structure(body_names, tuple(names), tuple(pins), tuple(elim), columns, owner, ref, eyes, template,
                     arrays, _reduction(template, m))


def _reduction(template: np.ndarray, m: int):
    """The force rows' constant part ``C0`` (2m x (3m - 1)): its pseudo-inverse and null-space basis.

    The force balance ``C0 y + c S = r`` fixes ``y = C0^+ (r - c S) + N z``
    (``C0`` has full row rank when every body is pinned to the frame through
    other bodies), which leaves an ``m x m`` system of the moment rows in
    ``(z, S)`` instead of the ``3m x 3m`` one.  None where ``C0`` is rank
    deficient (the full system is solved then).
    """
    force_rows, moment_rows = _rows(m)
    C0 = template[force_rows, :-1]
    u, sv, vt = np.linalg.svd(C0)
    rank = int(np.sum(sv > 1e-9 * sv.max())) if sv.size else 0
    if rank < 2 * m:
        return None
    return force_rows, moment_rows, np.linalg.pinv(C0), vt[rank:].T.copy()


@dataclass(frozen=True)
class ExternalLoads:
    """External loads on the mechanism at each sample (batch shape ``B``).

    Attributes
    ----------
    at_points : dict of int -> ndarray, shape B + (2,)
        Force (N) applied at a point: on the pin where several bodies list
        the point, else on the one body that does.
    on_bodies : list of (int, ndarray B + (2,), ndarray B + (2,))
        ``(body index, where (mm), force (N))`` applied to one body.
    couples : list of (int, ndarray B)
        ``(body index, moment (N*mm, counter-clockwise))``.

    Loads on the frame (body -1) are accepted and ignored: the frame is fixed.
    """

    at_points: dict = field(default_factory=dict)
    on_bodies: list = field(default_factory=list)
    couples: list = field(default_factory=list)

    def add_point(self, point: int, force) -> None:
        """Add ``force`` (B + (2,)) at point index ``point``."""
        f = np.asarray(force, dtype=float)
        self.at_points[point] = self.at_points[point] + f if point in self.at_points else f


@dataclass(frozen=True)
class Statics:
    """Solved statics at each sample (batch shape ``B``).

    Attributes
    ----------
    pin_forces : tuple of ndarray, shape B + (k, 2)
        Per pin (``Structure.pins`` order), the force (N, frame coordinates)
        the pin exerts on each of its ``k`` bodies, in the pin's body order.
    shock : ndarray, shape B
        Shock force (N), positive in compression.
    point_forces : ndarray, shape B + (n, 2)
        Per point listed by one body only, the external force on that body
        there (N), the shock's included (0 elsewhere).
    """

    pin_forces: tuple[np.ndarray, ...]
    shock: np.ndarray
    point_forces: np.ndarray


def _moment(r, f):
    return r[..., 0] * f[..., 1] - r[..., 1] * f[..., 0]


def _solve(st: Structure, Fs, Mr, Ms, rf, rm) -> np.ndarray:
    """The unknowns ``x`` (batch ``B``) from the force and the moment rows.

    Force rows: constant ``C0`` (the template), shock column ``Fs``, rhs
    ``rf``; moment rows: pair columns ``Mr``, shock column ``Ms``, rhs ``rm``.
    Through the m x m moment system where :func:`_reduction` allows, else the full system.
    """
    m = Ms.shape[-1]
    if st._reduction is None:
        fr, mr = _rows(m)
        A = np.empty(Ms.shape[:-1] + (3 * m, 3 * m))
        A[..., fr, :-1] = st._template[fr, :-1]
        A[..., fr, -1] = Fs
        A[..., mr, :-1] = Mr
        A[..., mr, -1] = Ms
        rhs = np.empty(Ms.shape[:-1] + (3 * m,))
        rhs[..., fr], rhs[..., mr] = rf, rm
        return np.linalg.solve(A, rhs[..., None])[..., 0]
    _, _, P, N0 = st._reduction
    DP = Mr @ P
    K = np.empty(Ms.shape + (m,))
    K[..., :m - 1] = Mr @ N0
    K[..., m - 1] = Ms - np.einsum("...ij,...j->...i", DP, Fs)
    zS = np.linalg.solve(K, (rm - np.einsum("...ij,...j->...i", DP, rf))[..., None])[..., 0]
    S = zS[..., m - 1]
    x = np.empty(Ms.shape[:-1] + (3 * m,))
    x[..., :-1] = np.einsum("ij,...j->...i", P, rf - Fs * S[..., None]) \
        + np.einsum("ij,...j->...i", N0, zS[..., :m - 1])
    x[..., -1] = S
    return x


def _rows(m: int):
    return np.sort(np.concatenate([3 * np.arange(m), 3 * np.arange(m) + 1])), 3 * np.arange(m) + 2


def solve_statics(st: Structure, points: np.ndarray, loads: ExternalLoads) -> Statics:
    """Solve the statics at every sample.

    Parameters
    ----------
    st : Structure
    points : ndarray, shape B + (n, 2)
        Solved point positions (mm).
    loads : ExternalLoads
        Broadcastable to ``B``.

    Returns
    -------
    Statics
        NaN where ``points`` are not finite.
    """
    points = np.asarray(points, dtype=float)
    B = points.shape[:-2]
    bad = ~np.isfinite(np.sum(points, axis=(-2, -1)))
    if np.any(bad):  # solve a stand-in geometry there (the first good one, else zeros), then NaN
        good = points[~bad]
        points = np.where(bad[..., None, None], good[0] if good.size else 0.0, points)
    m = len(st.body_names)
    n = 3 * m
    # force rows: 2b (x), 2b + 1 (y) of body b; their pair columns are constant (the template)
    Fs = np.zeros(B + (2 * m,))
    rf = np.zeros(B + (2 * m,))
    # moment rows (about each body's reference point, over MOMENT_SCALE)
    Mr = np.zeros(B + (m, n - 1))
    Ms = np.zeros(B + (m,))
    rm = np.zeros(B + (m,))
    rows, cols, sign, pts, bods = st._moment_terms
    if rows.size:
        r = (points[..., pts, :] - points[..., st.ref[bods], :]) / MOMENT_SCALE  # B + (t, 2)
        Mr[..., bods, cols] = -sign * r[..., 1]
        Mr[..., bods, cols + 1] = sign * r[..., 0]
    # the shock: +S u on eye 0's side, -S u on eye 1's, u from eye 1 to eye 0 (compression pushes them apart)
    e0, e1 = st.eyes
    d = points[..., e0, :] - points[..., e1, :]
    u = d / np.sqrt(d[..., 0:1] ** 2 + d[..., 1:2] ** 2)

    def target(p):
        """Body a load at point index p goes to (the pin's eliminated body where p is a pin)."""
        k = st.pin_of(p)
        return st.owner[p] if k is None else st.eliminated[k]

    def add_force(b, where, f, *, shock=False):
        if b < 0:
            return
        r = (where - points[..., st.ref[b], :]) / MOMENT_SCALE
        if shock:
            Fs[..., 2 * b] += f[..., 0]
            Fs[..., 2 * b + 1] += f[..., 1]
            Ms[..., b] += _moment(r, f)
        else:
            rf[..., 2 * b] -= f[..., 0]
            rf[..., 2 * b + 1] -= f[..., 1]
            rm[..., b] -= _moment(r, f)

    for p, sgn in ((e0, 1.0), (e1, -1.0)):
        add_force(target(p), points[..., p, :], sgn * u, shock=True)
    for p, f in loads.at_points.items():
        add_force(target(p), points[..., p, :], np.broadcast_to(f, B + (2,)))
    for b, where, f in loads.on_bodies:
        add_force(b, np.broadcast_to(where, B + (2,)), np.broadcast_to(f, B + (2,)))
    for b, c in loads.couples:
        if b >= 0:
            rm[..., b] -= np.broadcast_to(c, B) / MOMENT_SCALE
    try:
        x = _solve(st, Fs, Mr, Ms, rf, rm)
    except np.linalg.LinAlgError:
        raise GeometryError("the statics are singular (the mechanism is at a toggle position)") from None
    x[bad] = np.nan
    S = x[..., -1]
    forces = []
    for k, (p, bodies) in enumerate(st.pins):
        e = st.eliminated[k]
        f = np.zeros(B + (len(bodies), 2))
        total = np.zeros(B + (2,))
        if p in loads.at_points:
            total = total + np.broadcast_to(loads.at_points[p], B + (2,))
        if p == e0:
            total = total + S[..., None] * u
        elif p == e1:
            total = total - S[..., None] * u
        ie = bodies.index(e)
        for i, b in enumerate(bodies):
            if b != e:
                c = st.columns[(k, b)]
                f[..., i, :] = x[..., c:c + 2]
                total = total - f[..., i, :]
        f[..., ie, :] = total
        forces.append(f)
    single = np.zeros(B + (len(st.point_names), 2))
    for p, f in loads.at_points.items():
        if p in st.owner:
            single[..., p, :] += f
    if e0 in st.owner:
        single[..., e0, :] += S[..., None] * u
    if e1 in st.owner:
        single[..., e1, :] -= S[..., None] * u
    return Statics(tuple(forces), S, single)
