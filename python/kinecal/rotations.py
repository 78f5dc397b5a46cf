"""Rotation conversions shared by the file readers and the statistics: unit quaternions (scalar first) ↔ rotation
matrices, and the rotation nearest to a rounded matrix."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["quaternions_to_matrices", "matrices_to_quaternions", "nearest_rotation"]

F = npt.NDArray[np.float64]


def quaternions_to_matrices(q: npt.ArrayLike) -> F:
    """Unit quaternions (n, 4), scalar first (w, x, y, z) → rotation matrices (n, 3, 3). Not normalised here."""
    a = np.asarray(q, dtype=float).reshape(-1, 4)
    w, x, y, z = a.T
    r = np.empty((len(a), 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - w * z)
    r[:, 0, 2] = 2 * (x * z + w * y)
    r[:, 1, 0] = 2 * (x * y + w * z)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - w * x)
    r[:, 2, 0] = 2 * (x * z - w * y)
    r[:, 2, 1] = 2 * (y * z + w * x)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def matrices_to_quaternions(r: npt.ArrayLike) -> F:
    """Rotation matrices (n, 3, 3) → unit quaternions (n, 4), scalar first with w ≥ 0 (Shepperd's method: the
    largest of w, x, y, z is computed from the diagonal, the others from off-diagonal sums, so it is accurate for
    every rotation)."""
    m = np.asarray(r, dtype=float).reshape(-1, 3, 3)
    out = np.empty((len(m), 4))
    for k, a in enumerate(m):
        t = np.trace(a)
        d = (t, a[0, 0], a[1, 1], a[2, 2])
        i = int(np.argmax(d))
        if i == 0:
            s = 2 * math.sqrt(max(1 + t, 0.0))
            q = (s / 4, (a[2, 1] - a[1, 2]) / s, (a[0, 2] - a[2, 0]) / s, (a[1, 0] - a[0, 1]) / s)
        elif i == 1:
            s = 2 * math.sqrt(max(1 + a[0, 0] - a[1, 1] - a[2, 2], 0.0))
            q = ((a[2, 1] - a[1, 2]) / s, s / 4, (a[0, 1] + a[1, 0]) / s, (a[0, 2] + a[2, 0]) / s)
        elif i == 2:
            s = 2 * math.sqrt(max(1 + a[1, 1] - a[0, 0] - a[2, 2], 0.0))
            q = ((a[0, 2] - a[2, 0]) / s, (a[0, 1] + a[1, 0]) / s, s / 4, (a[1, 2] + a[2, 1]) / s)
        else:
            s = 2 * math.sqrt(max(1 + a[2, 2] - a[0, 0] - a[1, 1], 0.0))
            q = ((a[1, 0] - a[0, 1]) / s, (a[0, 2] + a[2, 0]) / s, (a[1, 2] + a[2, 1]) / s, s / 4)
        v = np.array(q)
        out[k] = -v if v[0] < 0 else v
    return out


def nearest_rotation(r: F) -> F:
    """The rotation nearest to ``r`` (3, 3) in the Frobenius norm (polar decomposition by SVD)."""
    u, _, vt = np.linalg.svd(r)
    d = np.sign(np.linalg.det(u @ vt))
    return np.asarray(u @ np.diag([1.0, 1.0, d]) @ vt)
