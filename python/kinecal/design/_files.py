"""Candidate pools from files and probing targets, and the selected-configurations file (docs/design.md)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .._convert import to_path
from ..exceptions import DataError
from ..io.csvfile import ANGLE_SCALE, LENGTH_SCALE, read_joints_csv, write_csv
from ..robot import Robot

__all__ = ["PoolTable", "read_pool_csv", "write_selection_csv", "probe_pool"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PoolTable:
    """Candidate configurations read from a pool CSV, SI units."""

    joints: FloatArray
    """(N, J) joint values (rad, m)."""
    groups: list[str] | None
    """The ``group`` column, if the file has one."""
    samples: list[str] | None
    """The ``sample`` column, if the file has one."""
    lines: list[int]
    """1-based file line of each row."""


def read_pool_csv(path: str | os.PathLike[str], robot: Robot) -> PoolTable:
    """A pool CSV: a joint CSV (``q1_deg`` … ``qJ_deg``, or ``_rad``; ``_mm``/``_m`` for prismatic joints; an
    optional ``sample`` column) with an optional ``group`` column (e.g. the datum ball each configuration probes), in
    the layout of every kinecal CSV (docs/ingestion.md: ``#`` comment lines before the header). Any other column, a
    missing unit, an empty, non-numeric or non-finite cell is a :class:`~kinecal.DataError` naming the file, line and
    column.
    """
    t = read_joints_csv(to_path(path, "path"), robot.joint_types, text_columns=("group",))
    return PoolTable(t.joints, t.texts.get("group"), t.samples, t.lines)


def write_selection_csv(
    path: str | os.PathLike[str] | None,
    robot: Robot,
    joints: npt.ArrayLike,
    *,
    samples: Sequence[str] | None = None,
    groups: Sequence[str] | None = None,
    angle_unit: str = "deg",
) -> str:
    """Write (or, with ``path=None``, return) the chosen configurations as a pool CSV: ``sample``, ``group`` (when
    given), ``q1_<unit>`` … (``angle_unit`` "deg" or "rad" for revolute joints, mm for prismatic ones), full
    precision. :func:`read_pool_csv` reads it back."""
    if angle_unit not in ANGLE_SCALE:
        raise DataError(f'`angle_unit` must be "deg" or "rad", got {angle_unit!r}')
    q = np.asarray(joints, dtype=np.float64)
    units = ["mm" if t == "prismatic" else angle_unit for t in robot.joint_types]
    scale = [1.0 / (LENGTH_SCALE if u == "mm" else ANGLE_SCALE)[u] for u in units]
    header = (["sample"] if samples is not None else []) + (["group"] if groups is not None else [])
    header += [f"q{j + 1}_{u}" for j, u in enumerate(units)]
    rows: list[list[object]] = []
    for k in range(q.shape[0]):
        row: list[object] = [] if samples is None else [samples[k]]
        row += [] if groups is None else [groups[k]]
        row += [float(q[k, j] * scale[j]) for j in range(q.shape[1])]
        rows.append(row)
    return write_csv(path, header, rows)


def probe_pool(robot: Robot, targets: Mapping[str, npt.ArrayLike]) -> tuple[FloatArray, list[str]]:
    """Candidate configurations probing each target point (world frame, m): ``kinecal.probe_configurations(robot,
    point)`` per target, grouped by target name. Returns ((N, J) joints, group label per candidate).

    Raises :class:`~kinecal.DataError` if a target gives no configuration.
    """
    from ..probing import probe_configurations as probe

    blocks: list[FloatArray] = []
    labels: list[str] = []
    for name, point in targets.items():
        q = np.asarray(probe(robot, np.asarray(point, dtype=np.float64)).joints, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != robot.n_joints:
            raise DataError(
                f"probe_configurations gave joints of shape {q.shape} for target `{name}`, "
                f"expected (k, {robot.n_joints})"
            )
        if q.shape[0] == 0 or not np.isfinite(q).all():
            raise DataError(f"target `{name}`: no reachable probing configuration (check its position and the tool)")
        blocks.append(q)
        labels += [name] * q.shape[0]
    if not blocks:
        raise DataError("no targets")
    return np.concatenate(blocks), labels
