"""The dyad program of :mod:`linkage.kinematics.kernel`, compiled with numba (the ``fast`` extra).

Each pruned program is written out as straight-line code (:func:`_source`):
the same operations as :func:`linkage.kinematics.kernel.run`, in the same
floating-point order, one configuration at a time, parallel over the batch,
compiled once and cached on disk (``cache=True``).  Imported only when
the kernel is numba and a mechanism is solved.  The generated source
holds only integers and arithmetic derived from the topology, never text
from a bike file.
"""

from __future__ import annotations

import hashlib
import importlib.util
import re
import sys

import numpy as np

from .._jit import numba
from ..fileio import atomic_write_text
from ..options import current, default_cache
from .kernel import (A_MOVES, A_SHOCK, AT_INFINITY, C_MOVES, C_SHOCK, DYAD, FIXED, OMEGA, PLACE, PLACE_R, POS,
                     RIGID, ROTATE, TOGGLE_TOLERANCE, VEL, Program)

__all__ = ["solve", "shock_stroke"]


def solve(prog: Program, const, ref, e2e, q, P, V, W, C, ok, blame=None, *, check: bool = True,
          parallel: bool = True) -> None:
    """Evaluate ``prog`` for every geometry x driver value into the outputs (see :mod:`linkage.kinematics.evaluators`).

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
    check : bool
        Evaluate the dyads' assembly checks; without them (where the exact
        validity rule has decided every sample, as in the numpy pass) ``ok``
        is left as it is and a dyad that cannot close gives NaN.
    parallel : bool
        Spread the batch over numba's threads; False runs the same program
        on the calling thread (the same numbers).
    """
    none4 = np.empty((2, 0, 1, 1))
    _specialised(prog, parallel=parallel, check=check)(np.ascontiguousarray(const), np.ascontiguousarray(ref[..., 0].T),
                       np.ascontiguousarray(ref[..., 1].T), np.ascontiguousarray(e2e), np.ascontiguousarray(q),
                       none4 if P is None else P, none4 if V is None else V,
                       np.empty((0, 1, 1)) if W is None else W, np.empty((2, 1, 1)) if C is None else C, ok,
                       np.empty((0, 1), dtype=np.int64) if blame is None else blame)


def shock_stroke(prog: Program, const, ref, e2e, q, stroke, rate, blame) -> None:
    """Shock stroke, its rate and the failing dyad of every geometry x driver value (rotation-driven plans).

    ``prog`` places the two shock eyes (``prog.points``; with their
    velocities when ``rate`` is wanted).  Compiled without numba's own
    threads, for callers that run blocks on threads of their own (the kernel
    releases the GIL); the same operations as the numpy evaluation.

    Parameters
    ----------
    stroke : ndarray, shape (G, N)
        Set to ``e2e - |eye 1 - eye 2|``.
    rate : ndarray, shape (G, N), or None
        Set to ``d stroke / dq``.
    blame : ndarray of int, shape (G, N)
        Set to the index of the first dyad that fails at each sample, else -1.
    """
    G, N = stroke.shape
    _specialised(prog, parallel=False, eyes=True)(
        np.ascontiguousarray(const), np.ascontiguousarray(ref[..., 0].T), np.ascontiguousarray(ref[..., 1].T),
        np.ascontiguousarray(e2e), np.ascontiguousarray(q), stroke.reshape(1, 1, G, N),
        np.empty((1, 0, 1, 1)) if rate is None else rate.reshape(1, 1, G, N), np.empty((0, 1, 1)),
        np.empty((2, 1, 1)), np.ones(G, dtype=bool), blame)


def _eyes_source(prog: Program) -> str:
    """:func:`_source` of ``prog`` writing the shock stroke (``P``) and its rate (``V``) instead of the eyes."""
    lines = _source(prog).split("\n")

    def output(ln):
        return ln.lstrip().startswith(("P[", "V["))

    e1, e2 = prog.points
    rhs = {ln.split("=")[0].strip(): ln.split("=")[1].strip() for ln in lines if ln.lstrip().startswith("V[")}
    body = [f"dxe = px{e1} - px{e2}", f"dye = py{e1} - py{e2}", "length = np.sqrt(dxe * dxe + dye * dye)",
            "P[0, 0, g, k] = e2e[g] - length"]
    if prog.velocities:
        vx = [rhs[f"V[0, {m}, g, k]"] for m in (0, 1)]
        vy = [rhs[f"V[1, {m}, g, k]"] for m in (0, 1)]
        body += ["if V.shape[1] > 0:",
                 f"    V[0, 0, g, k] = -((dxe * ({vx[0]} - {vx[1]}) + dye * ({vy[0]} - {vy[1]})) / length)"]
    out = []
    for k, ln in enumerate(lines):  # each run of output lines (one per loop of the kernel) becomes ``body``
        if output(ln):
            if not output(lines[k - 1]):
                indent = ln[:len(ln) - len(ln.lstrip())]
                out += [indent + b for b in body]
        else:
            out.append(ln)
    return "\n".join(out)


# ---------------------------------------------------------------------------
# Specialised kernels: the program written out as straight-line code.

def _source(prog: Program, check: bool = True) -> str:
    """Numba source evaluating ``prog`` with its operations unrolled (the same operations as ``kernel.run``).

    Without ``check`` the dyads' assembly checks are left out, as
    ``kernel.run(..., check=False)`` leaves them out.
    """
    T = "    " * 3
    body: list[str] = []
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
            if check:
                emit("rmin = ra if ra < rc else rc")
                emit("closes = h2 > tol2 * (rmin * rmin)")  # False for NaN; branch-free, so that the loop vectorises
                emit(f"first = {d} if (first < 0) & (not closes) else first")
                emit("good &= closes")
            if flags & POS:
                emit(f"sh = np.sqrt({'max(h2, 0.0)' if check else 'h2'}) * const[{c + 2}, g]")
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
                if b1 is None and b2 is None:  # the joint does not move
                    emit(f"vx{i} = det * 0.0")
                    emit(f"vy{i} = det * 0.0")
                elif b1 is None:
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
            emit("far = (speed2 >= lim) | np.isnan(lim)")
            emit(f"icx = np.nan if far else px{i} - vy{i} * winv")
            emit(f"icy = np.nan if far else vx{i} * winv + py{i}")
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
    T2 = "    " * 4
    fixed2 = "\n".join(f"{T2}px{p} = refx[{p}, g]\n{T2}py{p} = refy[{p}, g]" for p in prog.fixed)
    lines2 = "\n".join(T2 + b for b in body)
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
    want_blame = blame.shape[0] > 0
    if G >= 64:  # parallel over geometries, no index arithmetic per sample
        for g in numba.prange(G):
            qrow = q[g] if per_row else q[0]
            all_good = True
            for k in range(N):
                qv = qrow[k]
                shock = e2e[g] - qv
                good = True
                first = -1
{fixed2}
{lines2}
                all_good &= good
                if want_blame:
                    blame[g, k] = first
            if not all_good:
                ok[g] = False
    else:  # few geometries: parallel over every sample
        for idx in numba.prange(G * N):
            g = idx // N
            k = idx - g * N
            qv = q[g, k] if per_row else q[0, k]
            shock = e2e[g] - qv
            good = True
            first = -1
{fixed}
{lines}
            if not good:
                ok[g] = False
            if want_blame:
                blame[g, k] = first
'''


def _hoisted(source: str) -> str:
    """``source`` with every per-geometry read and output row taken out of the loop over driver values.

    In the loop over geometries, the constants, the fixed points, ``e2e`` and
    the output rows are read once per geometry, so the inner loop touches
    only ``q`` and contiguous output rows and LLVM vectorises it.
    """
    head, sep, rest = source.partition("            for k in range(N):\n")
    loop, sep2, tail = rest.partition("    else:  # few geometries")
    if not sep or not sep2:  # pragma: no cover - the generator always writes both loops
        return source
    inner = "    " * 4
    hoist = [f"{inner[4:]}e2eg = e2e[g]"]
    body = []
    for ln in loop.split("\n"):
        m = re.fullmatch(r"\s*(p[xy]\d+ = ref[xy]\[\d+, g\])", ln)
        if m:
            hoist.append(inner[4:] + m.group(1))
        else:
            body.append(ln)
    text = "\n".join(body).replace("e2e[g]", "e2eg")
    for c in sorted(set(re.findall(r"const\[(\d+), g\]", text)), key=int):
        text = text.replace(f"const[{c}, g]", f"c{c}")
        hoist.append(f"{inner[4:]}c{c} = const[{c}, g]")
    for arr, idx in sorted(set(re.findall(r"\b([PVWC])\[((?:\d+, )*)g, k\]", text))):
        if re.search(rf"^{inner}\s+.*\b{arr}\[{idx}g, k\]", text, flags=re.M):
            continue  # written under a condition (an optional output): its row may not exist
        row = arr + "_" + idx.replace(", ", "_")
        text = text.replace(f"{arr}[{idx}g, k]", f"{row}[k]")
        hoist.append(f"{inner[4:]}{row} = {arr}[{idx}g]")
    return head + "\n".join(hoist) + "\n" + sep + text + sep2 + tail


_SPECIALISED: dict = {}


def _specialised(prog: Program, parallel: bool = True, eyes: bool = False, check: bool = True):
    """The compiled kernel of ``prog`` (parallel over the batch unless ``parallel`` is False).

    ``eyes``: the kernel of :func:`shock_stroke` (:func:`_eyes_source`);
    ``check``: with the dyads' assembly checks (:func:`_source`).

    Its source is written once into the cache folder, where numba keeps the
    machine code (``cache=True``); without a writable folder it is compiled
    in memory for this process.
    """
    key = prog.table.tobytes() + repr((prog.points, prog.velocities, prog.bodies, prog.ic, prog.fixed,
                                       parallel, eyes, check)).encode()
    if key in _SPECIALISED:
        return _SPECIALISED[key]
    source = _hoisted(_eyes_source(prog) if eyes else _source(prog, check))
    if not parallel:
        source = source.replace("parallel=True", "parallel=False")
    digest = hashlib.sha1((source + numba.__version__).encode()).hexdigest()[:16]
    root = (current().cache or default_cache()) / "kernels"
    path = root / f"dyads_{digest}.py"
    name = f"_linkage_dyads_{digest}"
    try:
        if not path.exists():
            root.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, source)
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:  # pragma: no cover
            raise ImportError(path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # numba's disk cache finds the module by name
        spec.loader.exec_module(module)
        fn = module.kernel
    except Exception:  # pragma: no cover - no writable cache folder: compile for this process only
        namespace: dict = {}
        exec(compile(source.replace("cache=True", "cache=False"), f"<{name}>", "exec"), namespace)
        fn = namespace["kernel"]
    _SPECIALISED[key] = fn
    return fn
