"""The two dense linear-algebra routines the ride command needs, in numpy.

:func:`expm` (scaling and squaring with the [13/13] Padé approximant,
Higham 2005, "The scaling and squaring method for the matrix exponential
revisited", SIAM J. Matrix Anal. Appl. 26(4)) and :func:`eigh_generalized`
(the Cholesky reduction LAPACK's ``sygv`` uses).  They keep ``scipy.linalg``,
whose import alone costs more than a whole ride simulation, off the start-up
path of ``linkage ride``; the tests check both against scipy.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["expm", "eigh_generalized"]

_B13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0, 129060195264000.0,
        10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential of a square matrix ``a`` (n, n)."""
    a = np.asarray(a, dtype=float)
    norm = float(np.max(np.sum(np.abs(a), axis=0))) if a.size else 0.0
    s = max(0, int(math.ceil(math.log2(norm / _THETA13)))) if norm > _THETA13 else 0
    a = a / 2.0**s
    b = _B13
    eye = np.eye(a.shape[0])
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a2 @ a4
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
    v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye
    r = np.linalg.solve(v - u, v + u)
    for _ in range(s):
        r = r @ r
    return r


def eigh_generalized(k: np.ndarray, m: np.ndarray):
    """Eigenvalues (ascending) and M-orthonormal eigenvectors of ``K phi = w M phi`` (K symmetric, M s.p.d.)."""
    low = np.linalg.cholesky(m)
    inv = np.linalg.inv(low)
    c = inv @ k @ inv.T
    w, v = np.linalg.eigh(0.5 * (c + c.T))
    return w, inv.T @ v
