"""Pose CSV files: one TCP pose per row, units in the column names, orientation as a unit quaternion or
a rotation matrix — the format ``kinecal fk`` writes, so its output feeds ``kinecal ik`` and ``kinecal compensate``.

Columns: an optional ``sample``; the position ``x_mm, y_mm, z_mm`` (or ``x_m, y_m, z_m``); the orientation, either
``qw, qx, qy, qz`` (a unit quaternion, scalar first) or ``r11 … r33`` (the rotation matrix, row by row). Any other
column, a mix of units, both orientations or neither is refused. The cells are read by kinecal's strict CSV reader
(docs/ingestion.md: ``#`` comment lines before the header, one number grammar, every cell checked). Rounded
values (a quaternion whose norm is 1 ± 1e-3, a matrix 1e-3 from orthonormal) are projected onto the nearest rotation;
anything further off is refused with the file, line and reason. Documented in docs/formats.md.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from ._convert import to_path
from .exceptions import DataError
from .io._table import Role, open_columns
from .rotations import matrices_to_quaternions, nearest_rotation, quaternions_to_matrices

__all__ = [
    "PoseTable",
    "read_poses_csv",
    "pose_header",
    "pose_cells",
    "quaternions_to_matrices",
    "matrices_to_quaternions",
]

F = npt.NDArray[np.float64]

_LENGTH = {"m": 1.0, "mm": 1e-3}
_QUAT = ["qw", "qx", "qy", "qz"]
_MATRIX = [f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
#: Largest deviation from a rotation that is rounded onto one (|‖q‖ − 1|, or the max entry of RᵀR − I).
_ROUNDING = 1e-3

Orientation = Literal["quaternion", "matrix"]


@dataclass(frozen=True)
class PoseTable:
    """Poses read from a file, SI units."""

    poses: F
    """(n, 4, 4) homogeneous TCP poses, metres."""
    samples: list[str] | None
    """The ``sample`` column, if the file had one."""
    lines: list[int]
    """The 1-based file line of each row."""
    orientation: Orientation
    """How the file gave the orientation (outputs use the same)."""
    length_unit: str
    """The file's length unit, ``"mm"`` or ``"m"``."""


def read_poses_csv(path: str | os.PathLike[str]) -> PoseTable:
    """Read a pose CSV (module docstring). Raises :class:`DataError` naming the file, line and column for a missing or
    unknown column, missing units, mixed units, empty, non-numeric or non-finite cells, or an orientation that is not
    a rotation."""
    cols = open_columns(to_path(path, "path"))
    p, header = cols.where, cols.names
    col = {h: c for c, h in enumerate(header)}
    units = {h.split("_", 1)[1] for h in header if h[:2] in ("x_", "y_", "z_")}
    if not units:
        raise DataError(f"{p}: header lacks the position columns x_mm, y_mm, z_mm (or x_m, y_m, z_m)")
    if len(units) > 1 or not units <= set(_LENGTH):
        raise DataError(f"{p}: position columns must all be in mm or all in m (x_mm, y_mm, z_mm), got {sorted(units)}")
    unit = units.pop()
    xyz = [f"{a}_{unit}" for a in "xyz"]
    has_q, has_r = any(h in col for h in _QUAT), any(h in col for h in _MATRIX)
    if has_q and has_r:
        raise DataError(f"{p}: give the orientation as qw, qx, qy, qz or as r11 … r33, not both")
    if not (has_q or has_r):
        raise DataError(f"{p}: header lacks the orientation: qw, qx, qy, qz (unit quaternion) or r11 … r33")
    orient: Orientation = "quaternion" if has_q else "matrix"
    rot_cols = _QUAT if has_q else _MATRIX
    expected = xyz + rot_cols
    missing = [h for h in expected if h not in col]
    if missing:
        raise DataError(f"{p}: header lacks column(s) {', '.join(missing)}")
    for c, h in enumerate(header):
        if h not in expected and h != "sample":
            raise DataError(
                f"{p}: column {c + 1} `{h}` is not a pose column (sample, {', '.join(xyz)}, "
                f"{'qw, qx, qy, qz' if has_q else 'r11 … r33'}); remove it or rename it"
            )
    roles: list[Role] = ["number"] * len(header)
    if "sample" in col:
        roles[col["sample"]] = "unique_text"
    scale = _LENGTH[unit]
    table = cols.read(roles, [[(col[h], scale) for h in xyz], [(col[h], 1.0) for h in rot_cols]])
    xyz_m, rot = table.blocks
    n = len(table)
    lines = table.lines.tolist()
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, 3] = xyz_m
    if has_q:
        norm = np.linalg.norm(rot, axis=1)
        bad = np.flatnonzero(np.abs(norm - 1) > _ROUNDING)
        if bad.size:
            raise DataError(
                f"{cols.row_place(int(bad[0]))}: the quaternion (qw, qx, qy, qz) must have norm 1, got "
                f"{norm[bad[0]]:.6g}"
            )
        poses[:, :3, :3] = quaternions_to_matrices(rot / norm[:, None])
    else:
        m = rot.reshape(n, 3, 3)
        dev = np.abs(np.einsum("nki,nkj->nij", m, m) - np.eye(3)).max(axis=(1, 2)) if n else np.zeros(0)
        det = np.linalg.det(m) if n else np.zeros(0)
        bad = np.flatnonzero((dev > _ROUNDING) | (det <= 0))
        if bad.size:
            k = int(bad[0])
            raise DataError(
                f"{cols.row_place(k)}: r11 … r33 is not a rotation matrix (|RᵀR − I| = {dev[k]:.2e}, "
                f"det = {det[k]:.3f})"
            )
        poses[:, :3, :3] = m
        for r in np.flatnonzero(dev >= 1e-12).tolist():
            poses[r, :3, :3] = nearest_rotation(m[r])
    samples = table.texts[col["sample"]] if "sample" in col else None
    return PoseTable(poses, samples, lines, orient, unit)


def pose_header(orientation: Orientation, length_unit: str) -> list[str]:
    """The pose columns of a written file: ``x_<unit>, y_<unit>, z_<unit>`` and the orientation columns."""
    if length_unit not in _LENGTH:
        raise DataError(f"`length_unit` must be mm or m, got {length_unit!r}")
    return [f"{a}_{length_unit}" for a in "xyz"] + (_QUAT if orientation == "quaternion" else _MATRIX)


def pose_cells(pose: F, orientation: Orientation, length_unit: str) -> list[object]:
    """One pose (4, 4) as the cells of :func:`pose_header` (empty cells for a NaN pose)."""
    if not np.isfinite(pose).all():
        return [""] * (3 + (4 if orientation == "quaternion" else 9))
    s = 1.0 / _LENGTH[length_unit]
    cells: list[object] = [float(pose[i, 3] * s) for i in range(3)]
    if orientation == "quaternion":
        cells += [float(x) for x in matrices_to_quaternions(pose[:3, :3])[0]]
    else:
        cells += [float(x) for x in pose[:3, :3].ravel()]
    return cells
