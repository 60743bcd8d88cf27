"""Evaluators: the pruned dyad program run over a batch, with numpy or numba, into one set of outputs.

The solver's drivers (:mod:`linkage.kinematics.solver`) decide the driver
values; an :class:`Evaluator` evaluates the program there:

- :meth:`Evaluator.solve_pass` places the requested points at driver values
  ``q`` (1 or G, N) into :class:`Outputs`, clearing ``Outputs.ok`` where a
  dyad fails its check (when asked to check);
- :meth:`Evaluator.checks` runs the checks-only program at further driver
  values and says which geometries close at all of them.

:class:`NumpyEvaluator` works in blocks of geometries x strokes sized to stay
in cache, on the machine's cores; :class:`NumbaEvaluator` runs the compiled
program (the ``fast`` extra).  Both apply the operations in the same
floating-point order, so they give the same numbers.  The numpy evaluator
also serves the Newton iteration of rotation-driven plans
(:attr:`Evaluator.merges_newton`): its last evaluation is the pass.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .kernel import Program, constants, program, run
from .topology import Plan
from .validity import closes

__all__ = ["Outputs", "Solved", "Evaluator", "NumpyEvaluator", "NumbaEvaluator", "evaluator", "map_chunks",
           "single_threaded", "kernel_threads", "SERIAL_SAMPLES"]

#: Below this many samples (geometries x driver values) a compiled pass runs on one thread: starting numba's
#: threads costs more than they save there (and, on a loaded machine, a parallel region waits for its slowest
#: thread to be scheduled: several ms).  Measured with ``benchmarks/bench_optimize.py``.
SERIAL_SAMPLES = 1 << 19

#: The most threads a solve of this thread may use (None: the machine's cores); see :func:`single_threaded`.
_LIMIT: contextvars.ContextVar[int | None] = contextvars.ContextVar("linkage_kernel_threads", default=None)


@contextlib.contextmanager
def single_threaded():
    """Solve on the calling thread only within the block (this thread's context; other threads keep theirs).

    For callers that spread batches over workers of their own (a dask worker,
    a thread of a pool): each worker's solves then use one core.
    """
    token = _LIMIT.set(1)
    try:
        yield
    finally:
        _LIMIT.reset(token)


def _threads() -> int:
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    limit = _LIMIT.get()
    return n if limit is None else max(1, min(n, limit))


def kernel_threads() -> int:
    """Threads a solve started on this thread may use (the machine's cores, or 1 in :func:`single_threaded`)."""
    return _threads()


def map_chunks(work, starts) -> None:
    """Run ``work`` over chunk starts, on the machine's cores (numpy releases the GIL)."""
    starts = list(starts)
    threads = min(_threads(), len(starts), 8)
    if threads <= 1:
        for g0 in starts:
            work(g0)
        return
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(work, starts))


@dataclass(frozen=True)
class Solved:
    """What solving G geometries at N driver values gives (views of :class:`Outputs`)."""

    points: np.ndarray      # (G, N, k, 2)
    velocities: np.ndarray  # (G, N, k, 2)
    omega: np.ndarray       # (G, N, b)
    ic: np.ndarray | None   # (G, N, 2)
    valid: np.ndarray       # (G,)
    failure: list | None    # rotation-driven: per geometry, why it failed (see rotation.raise_rotation)


class Outputs:
    """The arrays a pass writes, structure of arrays, and the pass's own verdict per block.

    Attributes
    ----------
    P, V : ndarray, shape (2, k, G, N)
        Positions and velocities of the requested points.
    W : ndarray, shape (b, G, N)
        Angular velocities of the requested bodies.
    C : ndarray, shape (2, G, N), or None
        The instant centre of the axle-carrying body.
    ok : ndarray of bool, shape (G, blocks)
        False where a dyad failed its check in a block of strokes.
    """

    def __init__(self, G: int, N: int, points: int, velocities: int, bodies: int, ic: bool, cols: int):
        self.P = np.empty((2, points, G, N))
        self.V = np.empty((2, velocities, G, N))
        self.W = np.empty((bodies, G, N))
        self.C = np.empty((2, G, N)) if ic else None
        self.cols = cols
        self.ok = np.ones((G, (N + cols - 1) // cols), dtype=bool)

    def rescale(self, dsdq, g, k) -> None:
        """Velocities per unit driver angle -> per unit stroke (rotation-driven plans)."""
        inv = 1.0 / dsdq
        self.V[:, :, g, k] *= inv
        self.W[:, g, k] *= inv

    def result(self, valid: np.ndarray, failure: list | None) -> Solved:
        """The outputs with NaN for every invalid geometry, as (G, N, ...) views."""
        bad = ~valid
        if np.any(bad):
            self.P[:, :, bad] = np.nan
            self.V[:, :, bad] = np.nan
            self.W[:, bad] = np.nan
            if self.C is not None:
                self.C[:, bad] = np.nan
        C = self.C
        return Solved(self.P.transpose(2, 3, 1, 0), self.V.transpose(2, 3, 1, 0), self.W.transpose(1, 2, 0),
                      None if C is None else C.transpose(1, 2, 0), valid, failure)


class Evaluator(Protocol):
    """What a driver needs from a kernel."""

    #: The numpy evaluator makes the Newton iteration's last evaluation the pass (rotation-driven plans).
    merges_newton: bool
    out: Outputs

    def solve_pass(self, q: np.ndarray, *, check: bool) -> None:
        """Evaluate the outputs at driver values ``q`` (1 or G, N), checking the dyads if ``check``."""

    def checks(self, extra) -> np.ndarray:
        """(G,) True where every dyad closes at each of the driver values ``extra`` (a list of (1 or G, M))."""


class _Base:
    def __init__(self, plan: Plan, ref: np.ndarray, e2e: np.ndarray, N: int, *, points, velocities, bodies,
                 ic: tuple, chunk: int, merged: bool):
        G, n = ref.shape[:2]
        self.plan, self.ref, self.e2e, self.chunk = plan, ref, e2e, chunk
        self.points, self.vel, self.bodies, self.ic = tuple(points), tuple(velocities), tuple(bodies), ic
        # (merged: the pass is the Newton iteration's last evaluation, so it also places the shock eyes
        # with their velocities)
        eyes = tuple(e for e in plan.eyes if merged and e not in self.vel)
        self.prog: Program = program(plan, n, self.points, self.vel + eyes, self.bodies, ic)
        self.const = constants(self.prog, ref)
        self.checker = program(plan, n)  # the dyads' checks only
        self.rows = max(1, chunk // max(N, 1))
        cols = max(1, N if self.rows > 1 or merged else min(N, chunk))
        self.out = Outputs(G, N, len(self.points), len(self.vel), len(self.bodies), bool(ic), cols)

    def checker_constants(self) -> np.ndarray:
        return constants(self.checker, self.ref, reuse=(self.prog, self.const))


class NumpyEvaluator(_Base):
    """The program evaluated with numpy, in blocks of geometries x strokes on the machine's cores."""

    merges_newton = True

    def __init__(self, plan, ref, e2e, N, **kw):
        super().__init__(plan, ref, e2e, N, merged=not plan.shock_driven, **kw)
        self.rx, self.ry = ref[..., 0].T, ref[..., 1].T  # (n, G)

    def block(self, g: slice, k: slice, qb: np.ndarray, *, check: bool):
        """The program on geometries ``g`` x strokes ``k`` at driver values ``qb``, into the outputs."""
        o = self.out
        # outputs are written straight into their rows of P, V, W and C
        # where the program computes them; the rest are copied
        rows_out = ([(("px", p), o.P[0, i, g, k]) for i, p in enumerate(self.points)]
                    + [(("py", p), o.P[1, i, g, k]) for i, p in enumerate(self.points)]
                    + [(("vx", p), o.V[0, i, g, k]) for i, p in enumerate(self.vel)]
                    + [(("vy", p), o.V[1, i, g, k]) for i, p in enumerate(self.vel)]
                    + [(("w", b), o.W[i, g, k]) for i, b in enumerate(self.bodies)]
                    + ([(("ic", 0), o.C[0, g, k]), (("ic", 1), o.C[1, g, k])] if o.C is not None else []))
        dest: dict = {}
        for key, view in rows_out:
            dest.setdefault(key, view)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            blk = run(self.prog, self.const[:, g, None], self.rx[:, g, None], self.ry[:, g, None],
                      self.e2e[g, None], qb, check=check, out=dest)
            if check:
                o.ok[g, (k.start or 0) // o.cols] &= closes(blk)
            centre: Any = blk.ic  # (x, y) where the program computes the instant centre
            for (kind, at), view in rows_out:
                value = (centre[at] if kind == "ic" else blk.omega.get(at) if kind == "w"
                         else getattr(blk, kind)[at])
                if value is not view:
                    view[...] = 0.0 if value is None else value
        return blk

    def solve_pass(self, q, *, check):
        """See :meth:`Evaluator.solve_pass`: blocks of geometries x strokes on the machine's cores."""
        G, N = self.ref.shape[0], q.shape[1]
        rows, cols = self.rows, self.out.cols

        def work(start):
            g0, k0 = start
            g, k = slice(g0, min(G, g0 + rows)), slice(k0, min(N, k0 + cols))
            self.block(g, k, q[:, k], check=check)

        map_chunks(work, [(g0, k0) for g0 in range(0, G, rows) for k0 in range(0, N, cols)])

    def checks(self, extra):
        """See :meth:`Evaluator.checks`: blocks of geometries on the machine's cores."""
        G = self.ref.shape[0]
        cc = self.checker_constants()
        okc = np.ones(G, dtype=bool)
        crow = max(1, self.chunk // sum(q_.shape[1] for q_ in extra))

        def check(g0):
            g = slice(g0, min(G, g0 + crow))
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                for qc in extra:
                    blk = run(self.checker, cc[:, g, None], self.rx[:, g, None], self.ry[:, g, None],
                              self.e2e[g, None], qc if qc.shape[0] == 1 else qc[g])
                    okc[g] &= closes(blk)

        map_chunks(check, range(0, G, crow))
        return okc


class NumbaEvaluator(_Base):
    """The program compiled with numba (the ``fast`` extra).

    Parallel over a large batch; serial below :data:`SERIAL_SAMPLES` samples
    or in :func:`single_threaded` (the same numbers either way).
    """

    merges_newton = False

    def __init__(self, plan, ref, e2e, N, **kw):
        super().__init__(plan, ref, e2e, N, merged=False, **kw)
        from . import _numba

        self._numba = _numba

    def _parallel(self, q) -> bool:
        return kernel_threads() > 1 and self.ref.shape[0] * q.shape[1] >= SERIAL_SAMPLES

    def solve_pass(self, q, *, check):
        """See :meth:`Evaluator.solve_pass`."""
        o = self.out
        self._numba.solve(self.prog, self.const, self.ref, self.e2e, np.ascontiguousarray(q), o.P, o.V, o.W, o.C,
                          o.ok[:, 0], check=check, parallel=self._parallel(q))

    def checks(self, extra):
        """See :meth:`Evaluator.checks`."""
        cc = self.checker_constants()
        okc = np.ones(self.ref.shape[0], dtype=bool)
        for qc in extra:
            self._numba.solve(self.checker, cc, self.ref, self.e2e, qc, None, None, None, None, okc,
                              parallel=self._parallel(qc))
        return okc


def evaluator(kernel: str, plan: Plan, ref: np.ndarray, e2e: np.ndarray, N: int, *, points, velocities, bodies,
              ic: tuple = (), chunk: int = 1 << 16) -> NumpyEvaluator | NumbaEvaluator:
    """The evaluator of ``kernel`` (``"numpy"`` or ``"numba"``) for G geometries ``ref`` at N driver values."""
    cls = NumbaEvaluator if kernel == "numba" else NumpyEvaluator
    return cls(plan, ref, e2e, N, points=points, velocities=velocities, bodies=bodies, ic=ic, chunk=chunk)
