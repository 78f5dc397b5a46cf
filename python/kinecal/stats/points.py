"""Per-point prediction errors of a robot model on a measurement set (what validation statistics and plots use)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..exceptions import DataError
from ..io.measurements import Measurements, model_directions
from ..robot import Robot
from ..rotations import quaternions_to_matrices
from .errors import ErrorStats, error_stats

__all__ = ["PointErrors", "prediction_errors", "rotation_angles"]

F = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PointErrors:
    """Errors ``measured − predicted`` of one model on one data set, world frame, SI."""

    position: F
    """(m, 3) position errors (m): points, target points, or displacements (relative data)."""
    measured: F
    """(m, 3) what was measured (for relative data: the displacement)."""
    predicted: F
    """(m, 3) what the model predicts."""
    rows: list[int]
    """Data row of each error (relative data: the later row of each pair)."""
    orientation: F | None = None
    """(m,) orientation error angles (rad), pose data only."""

    def stats(self) -> ErrorStats:
        return error_stats(self.position, self.orientation)

    @property
    def norms(self) -> F:
        return np.asarray(np.linalg.norm(self.position, axis=1))


def rotation_vectors(r: F) -> F:
    """(n, 3) rotation vectors (axis × angle, rad) of rotation matrices (n, 3, 3); accurate for small angles."""
    v = np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]], axis=1) / 2
    s = np.linalg.norm(v, axis=1)
    c = (np.trace(r, axis1=1, axis2=2) - 1) / 2
    angle = np.arctan2(s, c)
    scale = np.where(s > 1e-300, angle / np.where(s > 1e-300, s, 1.0), 1.0)
    return np.asarray(v * scale[:, None])


def rotation_angles(r: F) -> F:
    """Rotation angles (rad) of rotation matrices (n, 3, 3)."""
    return np.asarray(np.linalg.norm(rotation_vectors(r), axis=1))


def prediction_errors(
    robot: Robot,
    data: Measurements,
    targets: Mapping[str, npt.ArrayLike] | None = None,
    points: Mapping[str, npt.ArrayLike] | None = None,
) -> PointErrors:
    """``measured − predicted`` of ``robot`` on ``data`` for every kind: positions and poses (TCP in the world frame),
    target points (``targets`` overrides the data's coordinates by name, e.g. identified target positions), and
    relative displacements between consecutive rows of a set.

    Position data with several points per pose (``data.point_ids``) need ``points``: each point's offset ``o`` in the
    end frame (m), predicted at ``R·o + t`` of the end frame's pose — as the calibration models them. Raises
    :class:`DataError` naming a point without an offset."""
    if not isinstance(robot, Robot) or not isinstance(data, Measurements):
        raise DataError("`robot` must be a kinecal.Robot and `data` kinecal.Measurements")
    n = len(data)
    if data.point_ids is not None:
        if data.kind != "position":
            raise DataError(f"`data.point_ids`: several points per pose need position data, got {data.kind!r}")
        if points is None:
            raise DataError("`points`: data with several points per pose need each point's offset {name: (x, y, z)}")
        if len(data.point_ids) != n:
            raise DataError(f"`data.point_ids` must have {n} entries (one per row), got {len(data.point_ids)}")
        names = sorted(set(data.point_ids))
        missing = [p for p in names if p not in points]
        if missing:
            raise DataError(f"`points` lacks the offset of point(s) {', '.join(missing)}")
        off = {p: np.asarray(points[p], dtype=float).reshape(3) for p in names}
        o = np.array([off[p] for p in data.point_ids]).reshape(n, 3)
        t = robot.fk(data.joints, directions=model_directions(robot, data))
        pred = np.einsum("nij,nj->ni", t[:, :3, :3], o) + t[:, :3, 3]
        return PointErrors(data.points - pred, data.points.copy(), pred, list(range(n)))
    rows = list(range(n))
    if data.kind == "relative":
        sets = data.sets or [""] * n
        rows = [k for k in range(1, n) if sets[k] == sets[k - 1]]
        p = robot.positions(data.joints, directions=model_directions(robot, data))
        pred = p[rows] - p[[k - 1 for k in rows]]
        meas = data.points[rows]
        return PointErrors(meas - pred, meas, pred, rows)
    if data.kind == "pose":
        t = robot.fk(data.joints, directions=model_directions(robot, data))
        pred = t[:, :3, 3]
        meas = data.points
        assert data.quaternions is not None
        rm = quaternions_to_matrices(data.quaternions)
        angles = rotation_angles(rm @ np.transpose(t[:, :3, :3], (0, 2, 1)))
        return PointErrors(meas - pred, meas, pred, rows, angles)
    pred = robot.positions(data.joints, directions=model_directions(robot, data))
    meas = data.points.copy()
    if data.kind == "target" and targets is not None and data.targets is not None:
        for r, name in enumerate(data.targets):
            if name in targets:
                meas[r] = np.asarray(targets[name], dtype=float)
    return PointErrors(meas - pred, meas, pred, rows)
