"""Batches: positions, IC and leverage ratio of many four-bar geometries at once (the benchmark hook)."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..errors import GeometryError, UsageError
from ..kinematics.instant_centre import AT_INFINITY
from ..kinematics.solver import TOGGLE_TOLERANCE, stroke_grid
from .adapter import parameters, topology
from .runtime import kernels
from .spec import KERNEL_OUTPUTS, PARAMETERS

__all__ = ["FourBarBatch", "four_bar_batch"]

#: Elements (geometries x strokes) per block of :func:`four_bar_batch`: small enough to stay in cache.
_BLOCK = 8192
#: Threads of :func:`four_bar_batch` (numpy releases the GIL inside each operation).
_THREADS = min(4, os.cpu_count() or 1)


@dataclass(frozen=True)
class FourBarBatch:
    """Positions, IC and leverage ratio of G four-bar geometries at N strokes.

    Attributes
    ----------
    stroke : ndarray, shape (N,)
    points : mapping of str to ndarray, each shape (G, N, 2)
        Moving points (``E``, ``B``, ``C`` and the axle), by bike point name.
    axle : ndarray, shape (G, N, 2)
    ic : ndarray, shape (G, N, 2)
        The coupler's instant centre (NaN where at infinity).
    leverage_ratio : ndarray, shape (G, N)
    valid : ndarray of bool, shape (G,)
        Geometries that assemble without a toggle over the requested strokes
        and are drawn inside the stroke (as :func:`~linkage.kinematics.solver.solve_batch`);
        the others hold NaN.
    """

    stroke: np.ndarray
    points: Mapping[str, np.ndarray]
    axle: np.ndarray
    ic: np.ndarray
    leverage_ratio: np.ndarray
    valid: np.ndarray


def four_bar_batch(bike, coords, stroke=None, *, steps: int = 201, eye_to_eye=None) -> FourBarBatch:
    """Evaluate the four-bar kernel for G geometries of ``bike``'s topology at once.

    Parameters
    ----------
    bike : Bike
        A four-bar: supplies the topology, stroke and eye-to-eye length.
    coords : array_like, shape (G, n, 2)
        Drawn coordinates of each geometry, in ``bike.point_names`` order.
    stroke : array_like, shape (N,), optional
        Shock strokes (mm); default ``steps`` uniform samples.
    eye_to_eye : float or array_like, shape (G,), optional
        Top-out eye-to-eye lengths; default the bike's.

    Returns
    -------
    FourBarBatch
    """
    topo = topology(bike)
    if topo.kind != "four_bar":
        raise UsageError(f"bike {bike.name!r} is a {topo.kind.replace('_', ' ')}, not a four-bar")
    c = np.asarray(coords, dtype=float)
    if c.ndim != 3 or c.shape[1:] != bike.coords.shape:
        raise GeometryError(f"coords must have shape (G, {bike.coords.shape[0]}, 2), not {c.shape}")
    s = stroke_grid(bike, steps) if stroke is None else np.atleast_1d(np.asarray(stroke, dtype=float))
    e2e = bike.shock.eye_to_eye if eye_to_eye is None else eye_to_eye
    params = parameters(topo, c, e2e)
    G, N = c.shape[0], s.size
    names = [bike.point_names[topo.roles[r]] for r in ("E", "B", "C", "P")]
    pts = {name: np.empty((G, N, 2)) for name in names}
    ic = np.empty((G, N, 2))
    lr = np.empty((G, N))
    ok = np.ones((G, N), dtype=bool)
    kernel = kernels()["four_bar_kinematics"]
    rows = max(1, _BLOCK // max(N, 1))
    cols = min(N, _BLOCK)
    blocks = [(r, k) for r in range(0, G, rows) for k in range(0, N, cols)]
    tol = TOGGLE_TOLERANCE ** 2

    def work(block):
        r0, k0 = block
        r1, k1 = min(G, r0 + rows), min(N, k0 + cols)
        args = [params[n][r0:r1, None] for n in PARAMETERS["four_bar"]]
        with np.errstate(invalid="ignore", divide="ignore"):
            out = dict(zip(KERNEL_OUTPUTS["four_bar_kinematics"], kernel(s[None, k0:k1], *args)))
            for name, r in zip(names, "EBCP"):
                pts[name][r0:r1, k0:k1, 0] = out["x_" + r]
                pts[name][r0:r1, k0:k1, 1] = out["y_" + r]
            w = out["ic_w"]
            dx, dy = out["ic_x"] - w * out["x_P"], out["ic_y"] - w * out["y_P"]
            far = ~(np.hypot(dx, dy) <= AT_INFINITY * np.abs(w))  # |IC - axle| > AT_INFINITY
            ic[r0:r1, k0:k1, 0] = np.where(far, np.nan, out["ic_x"] / w)
            ic[r0:r1, k0:k1, 1] = np.where(far, np.nan, out["ic_y"] / w)
            lr[r0:r1, k0:k1] = out["leverage_ratio"]
            rmin = np.minimum(params["r_BC"][r0:r1], params["r_CD"][r0:r1])[:, None]
            ok[r0:r1, k0:k1] = (out["disc_1"] > tol) & (out["disc_2"] > tol * rmin * rmin)

    if len(blocks) > 1 and _THREADS > 1:
        with ThreadPoolExecutor(min(_THREADS, len(blocks))) as pool:
            list(pool.map(work, blocks))
    else:
        for block in blocks:
            work(block)
    drawn = params["L_0"] - np.hypot(*(c[:, topo.roles["E"]] - c[:, topo.roles["F"]]).T)  # drawn stroke
    valid = (ok.all(axis=1) & (params["sigma_1"] != 0) & (params["sigma_2"] != 0)
             & np.all(np.isfinite(c), axis=(1, 2)) & (drawn >= -1e-9) & (drawn <= bike.shock.stroke + 1e-9))
    bad = ~valid
    if np.any(bad):
        for arr in (ic, lr, *pts.values()):
            arr[bad] = np.nan
    return FourBarBatch(s, MappingProxyType(pts), pts[names[3]], ic, lr, valid)
