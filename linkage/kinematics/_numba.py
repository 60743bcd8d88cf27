"""The dyad program of :mod:`linkage.kinematics.kernel`, compiled with numba (the ``fast`` extra).

The same operations as :func:`linkage.kinematics.kernel.run`, in the same
floating-point order, one configuration at a time, parallel over blocks of
the batch, compiled once and cached on disk (``cache=True``).  Imported only
when ``LINKAGE_KERNEL=numba`` and a mechanism is solved.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError as exc:  # pragma: no cover - depends on the environment
    from ..errors import UsageError

    raise UsageError('LINKAGE_KERNEL=numba needs numba: pip install -e ".[fast]"') from exc

from .kernel import (A_MOVES, A_SHOCK, AT_INFINITY, C_MOVES, C_SHOCK, DYAD, FIXED, IC, OMEGA, PLACE, PLACE_R,
                     POS, RIGID, ROTATE, TOGGLE_TOLERANCE, VEL, Program)

__all__ = ["solve"]

_BLOCK = 256  # configurations per parallel work item


@numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def _kernel(table, const, refx, refy, fixed, e2e, q, P, pidx, V, vidx, W, widx, C, ic_p, ic_b, ok, nbodies):
    n = refx.shape[0]
    G = refx.shape[1]
    N = q.shape[1]
    per_row = q.shape[0] > 1
    total = G * N
    tol2 = TOGGLE_TOLERANCE * TOGGLE_TOLERANCE
    inf2 = AT_INFINITY * AT_INFINITY
    nblocks = (total + _BLOCK - 1) // _BLOCK
    nops = table.shape[0]
    for blk in numba.prange(nblocks):
        px = np.zeros(n)
        py = np.zeros(n)
        vx = np.zeros(n)
        vy = np.zeros(n)
        om = np.zeros(nbodies)
        start = blk * _BLOCK
        stop = min(total, start + _BLOCK)
        for idx in range(start, stop):
            g = idx // N
            k = idx - g * N
            qv = q[g, k] if per_row else q[0, k]
            for f in range(fixed.shape[0]):
                p = fixed[f]
                px[p] = refx[p, g]
                py[p] = refy[p, g]
                vx[p] = 0.0
                vy[p] = 0.0
            shock = e2e[g] - qv
            good = True
            dx = 0.0
            dy = 0.0
            w = 0.0
            rj = 0
            cq = 0.0
            sq = 0.0
            icx = 0.0
            icy = 0.0
            for r in range(nops):
                op = table[r, 0]
                i = table[r, 1]
                j = table[r, 2]
                kk = table[r, 3]
                flags = table[r, 4]
                c = table[r, 5]
                if op == DYAD:
                    ra = shock if flags & A_SHOCK else const[c, g]
                    rc = shock if flags & C_SHOCK else const[c + 1, g]
                    if flags & FIXED:
                        ux = const[c + 3, g]
                        uy = const[c + 4, g]
                        dd = const[c + 5, g]
                        inv = const[c + 6, g]
                    else:
                        ddx = px[kk] - px[j]
                        ddy = py[kk] - py[j]
                        dd = ddx * ddx
                        dd += ddy * ddy
                        inv = 1.0 / np.sqrt(dd)
                        ux = ddx * inv
                        uy = ddy * inv
                    ra2 = ra * ra
                    along = (ra2 - rc * rc) + dd
                    along *= inv
                    along *= 0.5
                    h2 = ra2 - along * along
                    rmin = min(ra, rc)
                    if not (h2 > tol2 * (rmin * rmin)):
                        good = False
                    if flags & POS:
                        sh = np.sqrt(max(h2, 0.0)) * const[c + 2, g]
                        u1x = along * ux - sh * uy
                        u1y = along * uy + sh * ux
                        px[i] = px[j] + u1x
                        py[i] = py[j] + u1y
                        if flags & VEL:
                            u2x = px[i] - px[kk]
                            u2y = py[i] - py[kk]
                            b1 = -ra if flags & A_SHOCK else 0.0
                            b2 = -rc if flags & C_SHOCK else 0.0
                            has1 = (flags & A_SHOCK) != 0
                            has2 = (flags & C_SHOCK) != 0
                            if flags & A_MOVES:
                                t = u1x * vx[j] + u1y * vy[j]
                                b1 = b1 + t if has1 else t
                                has1 = True
                            if flags & C_MOVES:
                                t = u2x * vx[kk] + u2y * vy[kk]
                                b2 = b2 + t if has2 else t
                                has2 = True
                            det = 1.0 / (u1x * u2y - u1y * u2x)
                            if not has1:
                                vxi = -(b2 * u1y)
                                vyi = u1x * b2
                            elif not has2:
                                vxi = b1 * u2y
                                vyi = -(u2x * b1)
                            else:
                                vxi = b1 * u2y - b2 * u1y
                                vyi = u1x * b2 - u2x * b1
                            vx[i] = vxi * det
                            vy[i] = vyi * det
                elif op == RIGID:
                    dx = px[kk] - px[j]
                    dy = py[kk] - py[j]
                    rj = j
                    if flags & OMEGA:
                        dvx = vx[kk] - vx[j]
                        dvy = vy[kk] - vy[j]
                        w = (dx * dvy - dy * dvx) * const[c, g]
                        om[i] = w
                elif op == PLACE:
                    A = const[c, g]
                    B = const[c + 1, g]
                    ex = A * dx + B * dy
                    ey = A * dy - B * dx
                    px[i] = px[rj] + ex
                    py[i] = py[rj] + ey
                    if flags & VEL:
                        vx[i] = -(w * ey) + vx[rj]
                        vy[i] = w * ex + vy[rj]
                elif op == ROTATE:
                    cq = np.cos(qv)
                    sq = np.sin(qv)
                    w = 1.0
                    om[i] = 1.0
                elif op == PLACE_R:
                    ox = const[c, g]
                    oy = const[c + 1, g]
                    ex = cq * ox - sq * oy
                    ey = sq * ox + cq * oy
                    px[i] = px[j] + ex
                    py[i] = py[j] + ey
                    vx[i] = -ey
                    vy[i] = ex
                else:  # IC
                    wv = om[j]
                    speed2 = vx[i] * vx[i] + vy[i] * vy[i]
                    lim = wv * wv * inf2
                    winv = 1.0 / wv
                    if speed2 >= lim or np.isnan(lim):
                        icx = np.nan
                        icy = np.nan
                    else:
                        icx = px[i] - vy[i] * winv
                        icy = vx[i] * winv + py[i]
            if not good:
                ok[g] = False
            for m in range(pidx.shape[0]):
                P[0, m, g, k] = px[pidx[m]]
                P[1, m, g, k] = py[pidx[m]]
            for m in range(vidx.shape[0]):
                V[0, m, g, k] = vx[vidx[m]]
                V[1, m, g, k] = vy[vidx[m]]
            for m in range(widx.shape[0]):
                W[m, g, k] = om[widx[m]]
            if ic_p >= 0:
                C[0, g, k] = icx
                C[1, g, k] = icy


def solve(prog: Program, const, ref, e2e, q, P, V, W, C, ok, blame=None) -> None:
    """Evaluate ``prog`` for every geometry x driver value into the outputs (see ``_solve_many``).

    Parameters
    ----------
    const : ndarray, shape (n_consts, G)
    ref : ndarray, shape (G, n, 2)
    e2e : ndarray, shape (G,)
    q : ndarray, shape (1, N) or (G, N)
    P, V : ndarray, shape (2, k, G, N), or None
    W : ndarray, shape (b, G, N), or None
    C : ndarray, shape (2, G, N), or None
    ok : ndarray of bool, shape (G,)
        Cleared where a dyad fails its assembly check at some sample.
    blame : ndarray of int, shape (G, N), optional
        Set to the index of the first dyad that fails at each sample, else -1.
    """
    G = ref.shape[0]
    N = q.shape[1]
    none4 = np.empty((2, 0, 1, 1))
    idx = np.asarray
    fn = _specialised(prog)
    if fn is not None:
        fn(np.ascontiguousarray(const), np.ascontiguousarray(ref[..., 0].T), np.ascontiguousarray(ref[..., 1].T),
           np.ascontiguousarray(e2e), np.ascontiguousarray(q), none4 if P is None else P,
           none4 if V is None else V, np.empty((0, 1, 1)) if W is None else W,
           np.empty((2, 1, 1)) if C is None else C, ok, np.empty((0, 1), dtype=np.int64) if blame is None else blame)
        return
    if blame is not None:  # pragma: no cover - only the specialised kernels report per sample
        raise RuntimeError("per-sample blame needs a specialised kernel")
    _kernel(prog.table, np.ascontiguousarray(const), np.ascontiguousarray(ref[..., 0].T),
            np.ascontiguousarray(ref[..., 1].T), idx(prog.fixed, dtype=np.int64), np.ascontiguousarray(e2e),
            np.ascontiguousarray(q), none4 if P is None else P, idx(prog.points if P is not None else (), dtype=np.int64),
            none4 if V is None else V, idx(prog.velocities if V is not None else (), dtype=np.int64),
            np.empty((0, 1, 1)) if W is None else W, idx(prog.bodies if W is not None else (), dtype=np.int64),
            np.empty((2, G, N)) if C is None and prog.ic else (np.empty((2, 1, 1)) if C is None else C),
            prog.ic[0] if prog.ic else -1, prog.ic[1] if prog.ic else -1, ok, prog.n_bodies)


# ---------------------------------------------------------------------------
# Specialised kernels: the program written out as straight-line code.

def _source(prog: Program) -> str:
    """Numba source evaluating ``prog`` with its operations unrolled (the same operations as ``kernel.run``)."""
    T = "    " * 3
    body = []
    moving = set()  # points with a velocity
    emit = body.append
    rj = None
    d = -1
    for op, i, j, k, flags, c in prog.table.tolist():
        if op == DYAD:
            d += 1
            ra = "shock" if flags & A_SHOCK else f"const[{c}, g]"
            rc = "shock" if flags & C_SHOCK else f"const[{c + 1}, g]"
            emit(f"ra = {ra}")
            emit(f"rc = {rc}")
            if flags & FIXED:
                emit(f"ux = const[{c + 3}, g]")
                emit(f"uy = const[{c + 4}, g]")
                emit(f"dd = const[{c + 5}, g]")
                emit(f"inv = const[{c + 6}, g]")
            else:
                emit(f"ddx = px{k} - px{j}")
                emit(f"ddy = py{k} - py{j}")
                emit("dd = ddx * ddx + ddy * ddy")
                emit("inv = 1.0 / np.sqrt(dd)")
                emit("ux = ddx * inv")
                emit("uy = ddy * inv")
            emit("ra2 = ra * ra")
            emit("along = ((ra2 - rc * rc) + dd) * inv * 0.5")
            emit("h2 = ra2 - along * along")
            emit("rmin = ra if ra < rc else rc")
            emit("if not (h2 > tol2 * (rmin * rmin)):")
            emit("    good = False")
            emit(f"    if first < 0: first = {d}")
            if flags & POS:
                emit(f"sh = np.sqrt(max(h2, 0.0)) * const[{c + 2}, g]")
                emit("u1x = along * ux - sh * uy")
                emit("u1y = along * uy + sh * ux")
                emit(f"px{i} = px{j} + u1x")
                emit(f"py{i} = py{j} + u1y")
            if flags & VEL:
                emit(f"u2x = px{i} - px{k}")
                emit(f"u2y = py{i} - py{k}")
                b1 = "-ra" if flags & A_SHOCK else None
                b2 = "-rc" if flags & C_SHOCK else None
                if flags & A_MOVES:
                    emit(f"t1 = u1x * vx{j} + u1y * vy{j}")
                    b1 = "t1" if b1 is None else f"({b1} + t1)"
                if flags & C_MOVES:
                    emit(f"t2 = u2x * vx{k} + u2y * vy{k}")
                    b2 = "t2" if b2 is None else f"({b2} + t2)"
                emit("det = 1.0 / (u1x * u2y - u1y * u2x)")
                if b1 is None:
                    emit(f"vx{i} = (-({b2} * u1y)) * det")
                    emit(f"vy{i} = (u1x * {b2}) * det")
                elif b2 is None:
                    emit(f"vx{i} = ({b1} * u2y) * det")
                    emit(f"vy{i} = (-(u2x * {b1})) * det")
                else:
                    emit(f"vx{i} = ({b1} * u2y - {b2} * u1y) * det")
                    emit(f"vy{i} = (u1x * {b2} - u2x * {b1}) * det")
                moving.add(i)
        elif op == RIGID:
            emit(f"dx = px{k} - px{j}")
            emit(f"dy = py{k} - py{j}")
            rj = j
            if flags & OMEGA:
                if j not in moving:
                    emit(f"dvx = vx{k}")
                    emit(f"dvy = vy{k}")
                elif k not in moving:
                    emit(f"dvx = -vx{j}")
                    emit(f"dvy = -vy{j}")
                else:
                    emit(f"dvx = vx{k} - vx{j}")
                    emit(f"dvy = vy{k} - vy{j}")
                emit(f"w = (dx * dvy - dy * dvx) * const[{c}, g]")
                emit(f"om{i} = w")
        elif op == PLACE:
            emit(f"ex = const[{c}, g] * dx + const[{c + 1}, g] * dy")
            emit(f"ey = const[{c}, g] * dy - const[{c + 1}, g] * dx")
            emit(f"px{i} = px{rj} + ex")
            emit(f"py{i} = py{rj} + ey")
            if flags & VEL:
                emit(f"vx{i} = -(w * ey)" + (f" + vx{rj}" if rj in moving else ""))
                emit(f"vy{i} = w * ex" + (f" + vy{rj}" if rj in moving else ""))
                moving.add(i)
        elif op == ROTATE:
            emit("cq = np.cos(qv)")
            emit("sq = np.sin(qv)")
            emit(f"om{i} = 1.0")
        elif op == PLACE_R:
            emit(f"ex = cq * const[{c}, g] - sq * const[{c + 1}, g]")
            emit(f"ey = sq * const[{c}, g] + cq * const[{c + 1}, g]")
            emit(f"px{i} = px{j} + ex")
            emit(f"py{i} = py{j} + ey")
            if flags & VEL:
                emit(f"vx{i} = -ey")
                emit(f"vy{i} = ex")
                moving.add(i)
        else:  # IC of body j at point i
            emit(f"speed2 = vx{i} * vx{i} + vy{i} * vy{i}")
            emit(f"lim = om{j} * om{j} * inf2")
            emit(f"winv = 1.0 / om{j}")
            emit("if speed2 >= lim or np.isnan(lim):")
            emit("    icx = np.nan")
            emit("    icy = np.nan")
            emit("else:")
            emit(f"    icx = px{i} - vy{i} * winv")
            emit(f"    icy = vx{i} * winv + py{i}")
    for m, p in enumerate(prog.points):
        emit(f"P[0, {m}, g, k] = px{p}")
        emit(f"P[1, {m}, g, k] = py{p}")
    for m, p in enumerate(prog.velocities):
        emit(f"V[0, {m}, g, k] = {f'vx{p}' if p in moving else '0.0'}")
        emit(f"V[1, {m}, g, k] = {f'vy{p}' if p in moving else '0.0'}")
    for m, b in enumerate(prog.bodies):
        emit(f"W[{m}, g, k] = {f'om{b}' if f'om{b} =' in ' '.join(body) else '0.0'}")
    if prog.ic:
        emit("C[0, g, k] = icx")
        emit("C[1, g, k] = icy")
    fixed = "\n".join(f"{T}px{p} = refx[{p}, g]\n{T}py{p} = refy[{p}, g]" for p in prog.fixed)
    lines = "\n".join(T + b for b in body)
    return f'''"""Generated by linkage.kinematics._numba from a dyad program; do not edit."""
import numpy as np
import numba


@numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def kernel(const, refx, refy, e2e, q, P, V, W, C, ok, blame):
    G = refx.shape[1]
    N = q.shape[1]
    per_row = q.shape[0] > 1
    tol2 = {TOGGLE_TOLERANCE ** 2!r}
    inf2 = {AT_INFINITY ** 2!r}
    for idx in numba.prange(G * N):
        g = idx // N
        k = idx - g * N
        qv = q[g, k] if per_row else q[0, k]
        shock = e2e[g] - qv
        good = True
        first = -1
        if True:
{fixed}
{lines}
        if not good:
            ok[g] = False
        if blame.shape[0] > 0:
            blame[g, k] = first
'''


_SPECIALISED: dict = {}


def _specialised(prog: Program):
    """The compiled kernel of ``prog`` (None when no cache folder is writable: the generic kernel is used)."""
    import hashlib
    import importlib.util
    import os
    from pathlib import Path

    key = prog.table.tobytes() + repr((prog.points, prog.velocities, prog.bodies, prog.ic, prog.fixed)).encode()
    if key in _SPECIALISED:
        return _SPECIALISED[key]
    source = _source(prog)
    digest = hashlib.sha1((source + numba.__version__).encode()).hexdigest()[:16]
    root = Path(os.environ.get("LINKAGE_CACHE") or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
                / "linkage") / "kernels"
    path = root / f"dyads_{digest}.py"
    try:
        if not path.exists():
            from ..fileio import atomic_write_text

            root.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, source)
        import sys

        name = f"_linkage_dyads_{digest}"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # numba's disk cache finds the module by name
        spec.loader.exec_module(module)
        fn = module.kernel
    except Exception:  # pragma: no cover - an unwritable cache folder: fall back to the generic kernel
        fn = None
    _SPECIALISED[key] = fn
    return fn
