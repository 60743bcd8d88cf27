"""Topology of the mechanism: degrees of freedom and the dyad solving plan.

The mechanism is the frame, the links and the shock.  A point named in two
bodies is a revolute joint.  :func:`plan_for` decomposes the mechanism into
a sequence of closed-form steps, from the frame outwards:

* :class:`Rotate` -- the driver is the rotation of a body pinned to the frame
  (used when the shock cannot drive a dyad directly, e.g. a floating shock);
* :class:`Dyad` -- an RRR dyad: a joint located from two known points at known
  distances (one of them may be the shock's eye-to-eye length);
* :class:`Rigid` -- a body with two known points: all its other points follow.

The plan depends on topology only; the same plan solves every geometry of a
batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import BikeFileError
from ..memo import per_bike

__all__ = ["Rotate", "Dyad", "Rigid", "Plan", "plan_for", "degrees_of_freedom"]


@dataclass(frozen=True)
class Rotate:
    """Driver: ``body`` turns by the driver angle about frame point ``pivot``."""

    body: int
    pivot: int
    targets: tuple[int, ...]


@dataclass(frozen=True)
class Dyad:
    """Locate ``joint`` at distance from ``a`` and from ``c``.

    ``a_shock``/``c_shock`` mark a distance that is the shock length; the others
    are the drawn distances within ``bodies[0]``/``bodies[1]``.
    """

    joint: int
    a: int
    c: int
    a_shock: bool
    c_shock: bool
    bodies: tuple[str, str]


@dataclass(frozen=True)
class Rigid:
    """Body ``body`` has known points ``a`` and ``b``: place ``targets`` rigidly."""

    body: int
    a: int
    b: int
    targets: tuple[int, ...]


@dataclass(frozen=True)
class Plan:
    """A solving plan.

    Attributes
    ----------
    steps : tuple
        :class:`Rotate`, :class:`Dyad` and :class:`Rigid` steps in order.
    shock_driven : bool
        True when the shock length is the driver (closed form in stroke);
        False when a body's rotation is the driver and the stroke is found by
        Newton iteration on the shock length.
    body_names : tuple of str
        Frame first, then links in file order.
    eyes : tuple of int
        Point indices of the shock eyes.
    """

    steps: tuple
    shock_driven: bool
    body_names: tuple[str, ...]
    eyes: tuple[int, int]

    @property
    def driver(self) -> str:
        """Human-readable driver description."""
        if self.shock_driven:
            return "shock"
        rot = self.steps[0]
        return f"rotation of {self.body_names[rot.body]!r}"


def _topology(bike):
    index = {n: i for i, n in enumerate(bike.point_names)}
    bodies = tuple(tuple(index[p] for p in b.points) for b in bike.bodies)
    names = tuple(b.name for b in bike.bodies)
    eyes = (index[bike.shock.eyes[0]], index[bike.shock.eyes[1]])
    return bodies, names, eyes, len(bike.point_names)


def degrees_of_freedom(bike) -> int:
    """Grübler count of the mechanism without its shock: 3 per link, -2 per joint."""
    bodies, _, _, n = _topology(bike)
    count = np.zeros(n, dtype=int)
    for pts in bodies:
        for p in pts:
            count[p] += 1
    return 3 * (len(bodies) - 1) - 2 * int(np.sum(np.maximum(count - 1, 0)))


@per_bike
def plan_for(bike) -> Plan:
    """The solving plan for ``bike`` (cached by topology, and kept for each live bike).

    Raises
    ------
    BikeFileError
        If the mechanism does not have exactly one degree of freedom, or does
        not decompose into RRR dyads.
    """
    return _plan_for(bike)


def _plan_for(bike) -> Plan:
    where = f"{bike.source}: " if bike.source else ""
    dof = degrees_of_freedom(bike)
    if dof != 1:
        bodies = ", ".join(repr(b.name) for b in bike.links)
        raise BikeFileError(
            f"{where}the mechanism (frame, {bodies}) has {dof} degrees of freedom without its shock; "
            "a rear suspension needs exactly 1")
    bodies, names, eyes, n = _topology(bike)
    # Drawn positions only break ties (coincident anchors); the plan is
    # otherwise topological, so the cache key is the topology plus which
    # anchor pairs coincide.
    xy = np.asarray(bike.coords, dtype=float)
    close = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) < 1e-9
    coincident = frozenset(zip(*(int_.tolist() for int_ in np.nonzero(np.triu(close, 1)))))
    plan = _plan(bodies, names, eyes, n, coincident)
    if plan is None:
        raise BikeFileError(
            f"{where}the mechanism does not decompose into RRR dyads from a link pinned to the frame "
            "(no closed-form solving order exists; six-bars must be Stephenson or Watt chains that so decompose)")
    return plan


@lru_cache(maxsize=256)
def _plan(bodies, names, eyes, n, coincident):
    plan = _try(bodies, names, eyes, n, coincident, driver=None)
    if plan is not None:
        return plan
    frame = set(bodies[0])
    for b in range(1, len(bodies)):
        for p in bodies[b]:
            if p in frame:
                plan = _try(bodies, names, eyes, n, coincident, driver=(b, p))
                if plan is not None:
                    return plan
    return None


def _try(bodies, names, eyes, n, coincident, driver):
    def same(i, j):
        return i == j or (min(i, j), max(i, j)) in coincident

    known = set(bodies[0])
    solved = {0}
    steps = []
    shock_used = False
    if driver is not None:
        b, pivot = driver
        targets = tuple(p for p in bodies[b] if p not in known)
        steps.append(Rotate(b, pivot, targets))
        known.update(bodies[b])
        solved.add(b)
    while True:
        progress = False
        for b in range(1, len(bodies)):
            if b in solved:
                continue
            kp = [p for p in bodies[b] if p in known]
            pairs = [(i, j) for i in kp for j in kp if i < j and not same(i, j)]
            if pairs:
                a, c = pairs[0]
                targets = tuple(p for p in bodies[b] if p not in known)
                steps.append(Rigid(b, a, c, targets))
                known.update(targets)
                solved.add(b)
                progress = True
        if progress:
            continue
        for j in range(n):
            if j in known:
                continue
            sources = []  # (anchor, is_shock, body name)
            for b in range(1, len(bodies)):
                if b in solved or j not in bodies[b]:
                    continue
                kp = [p for p in bodies[b] if p in known]
                if kp:
                    sources.append((kp[0], False, names[b]))
            if driver is None and not shock_used and j in eyes:
                other = eyes[1] if j == eyes[0] else eyes[0]
                if other in known:
                    sources.append((other, True, "shock"))
            pair = next(((s1, s2) for k, s1 in enumerate(sources) for s2 in sources[k + 1:]
                         if not same(s1[0], s2[0])), None)
            if pair is None:
                continue
            (a, a_shock, na), (c, c_shock, nc) = pair
            steps.append(Dyad(j, a, c, a_shock, c_shock, (na, nc)))
            shock_used = shock_used or a_shock or c_shock
            known.add(j)
            progress = True
            break
        if not progress:
            break
    if len(known) < n or len(solved) < len(bodies):
        return None
    if driver is None and not shock_used:
        return None
    return Plan(tuple(steps), driver is None, names, eyes)
