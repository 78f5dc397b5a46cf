"""Measurement CSV files (docs/formats.md): joint readings with what an instrument measured for each of them.

One file holds one kind of measurement, chosen by its columns:

* ``position``: ``x_<u>, y_<u>, z_<u>`` — the TCP position measured in the world (instrument) frame;
* ``pose``: the position columns plus ``qw, qx, qy, qz`` — the TCP orientation as a unit quaternion, world frame;
* ``target``: a ``target`` column naming a known point (coordinates from a targets file) that the TCP touched;
* ``relative``: ``dx_<u>, dy_<u>, dz_<u>`` — the TCP displacement since the previous row of the same ``set``
  (the first row of each set has these cells empty), as in the relative measurements of Hayes 2002.

Joint columns ``q1_deg`` … (units required), optional ``sample`` (unique names), ``set`` and ``point`` (position
data with several measured points per pose: the point each row measures) columns, an optional
per-row ``sigma_<u>`` (standard deviation of each position coordinate) and optional approach-direction columns
``dir1`` … ``dirJ`` (−1, 0 or +1 per joint, empty: by the order rule; for backlash, docs/formats.md). Anything else is an error; nothing is dropped.
The file layout, the number grammar and the refusals are those of :mod:`kinecal.io._table` (docs/ingestion.md);
pandas/polars DataFrames and numpy arrays are read the same way, by their column names.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from .. import _core
from ..exceptions import DataError
from ._table import Columns, Role, open_columns
from .csvfile import ANGLE_SCALE, LENGTH_SCALE, joint_columns, write_text_atomic

__all__ = [
    "Measurements",
    "read_measurements",
    "read_measurements_csv",
    "read_targets_csv",
    "write_measurements_csv",
    "approach_directions",
    "KINDS",
]

F = npt.NDArray[np.float64]
_LEN = "|".join(LENGTH_SCALE)
_ANG = "|".join(ANGLE_SCALE)
KINDS = tuple(_core.measurement_kinds())
"""The measurement kinds (the engine's one list)."""


@dataclass(frozen=True)
class Measurements:
    """Measurements in SI units (m, rad), one row per robot configuration."""

    kind: str
    """``"position"``, ``"pose"``, ``"target"`` or ``"relative"``."""
    joints: F
    """(n, J) joint readings."""
    points: F
    """(n, 3): measured positions (position/pose), target coordinates (target), or displacements since the previous
    row (relative; NaN on the first row of each set)."""
    quaternions: F | None = None
    """(n, 4) measured orientations ``(w, x, y, z)`` (pose only)."""
    sigma: F | None = None
    """(n,) standard deviation of each position coordinate, metres, if given."""
    targets: list[str] | None = None
    """Target name per row (target only)."""
    samples: list[str] | None = None
    sets: list[str] | None = None
    source: str = "<memory>"
    lines: list[int] = field(default_factory=list)
    """1-based file line of each row (for error messages; empty for in-memory data)."""
    frame: str = "world"
    """The frame the points are expressed in (``"world"``: the robot's world frame, the instrument's frame when the
    robot's base frame is identified; another name for data still to be registered, see :mod:`kinecal.io.frames`)."""
    point_ids: list[str] | None = None
    """Position data with several measured points per pose (SMRs): the name of the point each row measures (the CSV's
    ``point`` column). Rows with the same joint readings are one pose."""
    directions: F | None = None
    """(n, J) explicit approach directions (−1, 0, +1; NaN where not given: the order rule decides), the CSV's
    ``dir1`` … ``dirJ`` columns; None: every direction by the order rule. The directions a model with backlash uses
    are :func:`approach_directions` of these, the row order and the sets."""

    def __len__(self) -> int:
        return int(self.joints.shape[0])


def read_targets_csv(path: object, *, columns: Sequence[str] | None = None) -> dict[str, F]:
    """Known target points: a CSV (or DataFrame/array) ``target,x_<u>,y_<u>,z_<u>`` → ``{name: (3,) metres}``; names
    unique."""
    cols = open_columns(path, columns=columns)
    index = {h: i for i, h in enumerate(cols.names)}
    if "target" not in index:
        raise DataError(f"{cols.where}: header needs a `target` column")
    xyz = []
    for axis in "xyz":
        found = [h for h in cols.names if re.fullmatch(rf"{axis}_({_LEN})", h)]
        if len(found) != 1:
            raise DataError(f"{cols.where}: header needs exactly one `{axis}_mm` or `{axis}_m` column")
        xyz.append((index[found[0]], LENGTH_SCALE[found[0].split("_")[1]]))
    roles: list[Role] = ["number"] * len(cols.names)
    roles[index["target"]] = "unique_text"
    extra = set(cols.names) - {"target"} - {cols.names[c] for c, _ in xyz}
    if extra:
        raise DataError(f"{cols.where}: unexpected column(s) {', '.join(sorted(extra))}")
    table = cols.read(roles, [xyz])
    names = table.texts[index["target"]]
    pts = table.blocks[0]
    for r, name in enumerate(names):
        if not name:
            raise DataError(f"{cols.row_place(r)}: `target` is empty")
    if not names:
        raise DataError(f"{cols.source}: no targets")
    return {name: pts[r].copy() for r, name in enumerate(names)}


class _Plan:
    """Which column is what in a measurement table (decided from the header alone, before any row is read)."""

    def __init__(self, cols: Columns, joint_types: Sequence[str]) -> None:
        self.cols = cols
        names = cols.names
        where = cols.where
        self.jcols, used = joint_columns(cols, joint_types)
        self.used = set(used)

        def col(name: str) -> int | None:
            if name in names:
                i = names.index(name)
                self.used.add(i)
                return i
            return None

        def unit_cols(group: Sequence[str], pattern: str, scales: Mapping[str, float]) -> list[tuple[int, float]]:
            found: list[int | None] = []
            for n in group:
                hits = [i for i, h in enumerate(names) if re.fullmatch(rf"{n}_({pattern})", h)]
                if n in names:
                    raise DataError(f"{where}: column {names.index(n) + 1} `{n}` has no unit; write e.g. `{n}_mm`")
                if len(hits) > 1:
                    raise DataError(f"{where}: more than one `{n}_…` column")
                found.append(hits[0] if hits else None)
            if all(f is None for f in found):
                return []
            if any(f is None for f in found):
                missing = [n for n, f in zip(group, found, strict=True) if f is None]
                raise DataError(f"{where}: incomplete column group: missing {', '.join(missing)}")
            out = []
            for i in found:
                assert i is not None
                self.used.add(i)
                out.append((i, scales[names[i].rsplit("_", 1)[1]]))
            return out

        self.pos = unit_cols(["x", "y", "z"], _LEN, LENGTH_SCALE)
        self.rel = unit_cols(["dx", "dy", "dz"], _LEN, LENGTH_SCALE)
        self.quat = [col(n) for n in ("qw", "qx", "qy", "qz")]
        if any(q is not None for q in self.quat) and not all(q is not None for q in self.quat):
            raise DataError(f"{where}: orientation needs all four columns qw, qx, qy, qz")
        self.tcol = col("target")
        nj = len(joint_types)
        dirs = [col(f"dir{j + 1}") for j in range(nj)]
        if any(d is not None for d in dirs) and not all(d is not None for d in dirs):
            missing = [f"dir{j + 1}" for j, d in enumerate(dirs) if d is None]
            raise DataError(f"{where}: incomplete direction columns: missing {', '.join(missing)} (one per joint)")
        self.dirs: list[int] = [d for d in dirs if d is not None]
        self.sig = unit_cols(["sigma"], _LEN, LENGTH_SCALE)
        self.scol, self.setcol, self.pcol = col("sample"), col("set"), col("point")
        kinds = [
            k for k, on in (("position", self.pos), ("target", self.tcol is not None), ("relative", self.rel)) if on
        ]
        if len(kinds) != 1:
            raise DataError(
                f"{where}: a measurement file needs exactly one of: position columns x_mm,y_mm,z_mm; a `target` "
                f"column; displacement columns dx_mm,dy_mm,dz_mm (found {', '.join(kinds) or 'none'})"
            )
        self.kind = kinds[0]
        if self.quat[0] is not None:
            if self.kind != "position":
                raise DataError(f"{where}: orientation columns qw..qz need position columns x,y,z")
            self.kind = "pose"
        extra = [f"`{h}`" for i, h in enumerate(names) if i not in self.used]
        if extra:
            raise DataError(f"{where}: unexpected column(s) {', '.join(extra)}; nothing is ignored silently")

    def roles(self) -> list[Role]:
        roles: list[Role] = ["number"] * len(self.cols.names)
        for c in (self.tcol, self.setcol, self.pcol):
            if c is not None:
                roles[c] = "text"
        if self.scol is not None:
            roles[self.scol] = "unique_text"
        for c, _ in self.rel:
            roles[c] = "number_or_blank"
        for c in self.dirs:
            roles[c] = "text"
        return roles


def read_measurements(
    source: object,
    joint_types: Sequence[str],
    targets: Mapping[str, npt.ArrayLike] | None = None,
    *,
    columns: Sequence[str] | None = None,
    name: str | None = None,
    frame: str = "world",
    allow_unterminated: bool = False,
) -> Measurements:
    """Measurements from a measurement CSV file, a pandas or polars DataFrame, a numpy structured array, or a 2-D
    array with ``columns`` — all read by their column names, with units in the names (docs/formats.md).

    ``targets`` (name → (3,) metres, e.g. from :func:`read_targets_csv`) is required for target data. ``name`` labels
    an in-memory table in messages; ``frame`` names the frame the points are in. ``allow_unterminated`` accepts a
    last line without its line end (refused by default: a file cut short looks exactly like that).
    Raises :class:`DataError` naming file, line and column (or row and column) for anything it cannot read exactly.
    """
    if not isinstance(frame, str) or not frame:
        raise DataError(f"`frame` must be a frame name, got {frame!r}")
    cols = open_columns(source, columns=columns, name=name, allow_unterminated=allow_unterminated)
    plan = _Plan(cols, joint_types)
    kind = plan.kind
    if kind == "target" and targets is None:
        raise DataError(f"{cols.source}: a target measurement file needs the targets' coordinates (a targets file)")
    nj = len(joint_types)
    quat_block = [(c, 1.0) for c in plan.quat if c is not None]
    blocks = [[plan.jcols[j] for j in range(nj)], plan.pos or plan.rel, quat_block, plan.sig]
    table = cols.read(plan.roles(), blocks)
    n = len(table)
    if n == 0:
        raise DataError(f"{cols.source}: no data rows")
    q, pts, quat_block_values, sig = table.blocks
    sets = table.texts[plan.setcol] if plan.setcol is not None else None
    if kind == "target":
        pts = np.full((n, 3), np.nan)
    elif kind == "relative":
        set_names = sets if sets is not None else [""] * n
        first = np.ones(n, dtype=bool)
        first[1:] = [set_names[r] != set_names[r - 1] for r in range(1, n)]
        blank = np.isnan(pts)
        bad_first = first & ~blank.all(axis=1)
        if bad_first.any():
            r = int(np.argmax(bad_first))
            raise DataError(f"{cols.row_place(r)}: the first row of a set has no previous row; leave dx, dy, dz empty")
        missing = ~first[:, None] & blank
        if missing.any():
            r, k = (int(i) for i in np.argwhere(missing)[0])
            raise DataError(f"{cols.row_place(r)}: {cols.column(plan.rel[k][0])} is empty")
    tnames: list[str] | None = None
    if kind == "target" and plan.tcol is not None and targets is not None:
        tnames = table.texts[plan.tcol]
        known = {k: np.asarray(v, dtype=float) for k, v in targets.items()}
        for r, t in enumerate(tnames):
            if t not in known:
                raise DataError(f"{cols.row_place(r)}: unknown target `{t}`; known targets: {', '.join(sorted(known))}")
            pts[r] = known[t]
    quats: F | None = quat_block_values if kind == "pose" else None
    sigma = sig[:, 0].copy() if plan.sig else None
    try:
        # unit quaternions and positive σ are checked by the engine; its errors name this file and line
        _core.check_measurement_values(kind, pts, quats, sigma)
    except DataError as e:
        row = getattr(e, "row", None)
        if isinstance(row, int) and 0 <= row < n:
            raise DataError(f"{cols.row_place(row)}: {e}") from None
        raise
    samples = table.texts[plan.scol] if plan.scol is not None else None
    pids: list[str] | None = None
    if plan.pcol is not None:
        if kind != "position":
            raise DataError(f"{cols.source}: a `point` column (several points per pose) needs position columns x, y, z")
        pids = table.texts[plan.pcol]
        for r, pid in enumerate(pids):
            if not pid:
                raise DataError(f"{cols.row_place(r)}: {cols.column(plan.pcol)} is empty")
    directions = _direction_cells(cols, plan, table.texts, n) if plan.dirs else None
    lines = table.lines.tolist()
    return Measurements(kind, q, pts, quats, sigma, tnames, samples, sets, cols.source, lines, frame, pids, directions)


_DIRECTION = {"-1": -1.0, "0": 0.0, "1": 1.0, "+1": 1.0, "": np.nan}


def _direction_cells(cols: Columns, plan: _Plan, texts: Mapping[int, list[str]], n: int) -> F:
    """The ``dir1`` … ``dirJ`` cells: −1, 0, +1 (or +1 written ``1``), empty for "by the order rule"; anything else
    is a DataError naming file, line and column."""
    out = np.empty((n, len(plan.dirs)))
    for j, c in enumerate(plan.dirs):
        for r, cell in enumerate(texts[c]):
            v = _DIRECTION.get(cell.strip())
            if v is None:
                raise DataError(
                    f"{cols.row_place(r)}: {cols.column(c)} must be -1, 0 or +1 (or empty: by the order of the rows), "
                    f"got {cell!r}"
                )
            out[r, j] = v
    return out


def approach_directions(robot: object, m: Measurements) -> F:
    """The approach direction (−1, 0, +1) of every joint at every row of ``m`` (n, J), by the order rule
    (docs/formats.md): rows in file order within their set, explicit ``m.directions`` cells overriding it."""
    from ..robot import Robot  # here: robot imports io

    if not isinstance(robot, Robot):
        raise DataError("`robot` must be a kinecal.Robot")
    return robot.approach_directions(m.joints, m.sets, m.directions)


def model_directions(robot: object, m: Measurements) -> F | None:
    """The approach directions a model evaluates ``m`` with: :func:`approach_directions` when the robot has backlash
    parameters (``jN.b``), else None (nothing depends on them)."""
    from ..robot import Robot

    if not isinstance(robot, Robot) or not robot.has_backlash:
        return None
    return approach_directions(robot, m)


def with_resolved_directions(robot: object, m: Measurements) -> Measurements:
    """``m`` with every approach direction resolved by the order rule (for a robot with backlash): subsets of it
    (cross-validation folds, a validation split) keep the directions the full sequence of rows gives."""
    d = model_directions(robot, m)
    return m if d is None else replace(m, directions=d)


def read_measurements_csv(
    path: object,
    joint_types: Sequence[str],
    targets: Mapping[str, npt.ArrayLike] | None = None,
    *,
    allow_unterminated: bool = False,
) -> Measurements:
    """Read a measurement CSV for a robot whose moving joints have ``joint_types`` (see :func:`read_measurements`,
    which also takes data frames and arrays; so does this function).

    ``targets`` (name → (3,) metres, e.g. from :func:`read_targets_csv`) is required for a ``target`` file.
    Raises :class:`DataError` naming file, line and column for anything it cannot read exactly.
    """
    return read_measurements(path, joint_types, targets, allow_unterminated=allow_unterminated)


def write_measurements_csv(path: str | os.PathLike[str] | None, m: Measurements, joint_types: Sequence[str]) -> str:
    """Write ``m`` as a measurement CSV in SI units (``q1_rad``/``q1_m``, ``x_m`` …, shortest round-trip numbers), so
    that :func:`read_measurements_csv` gives back bit-identical arrays; returns the text (``path=None``: only that).

    Target data are written with their ``target`` names (read them back with the same targets)."""
    if len(joint_types) != m.joints.shape[1]:
        raise DataError(f"`joint_types` must have {m.joints.shape[1]} entries, got {len(joint_types)}")
    header: list[str] = []
    cols: list[list[str]] = []
    n = len(m)

    def num(a: npt.ArrayLike) -> list[str]:
        return [repr(float(v)) for v in np.asarray(a, dtype=float)]

    if m.samples is not None:
        header.append("sample")
        cols.append([_quote(s) for s in m.samples])
    if m.sets is not None:
        header.append("set")
        cols.append([_quote(s) for s in m.sets])
    if m.point_ids is not None:
        header.append("point")
        cols.append([_quote(s) for s in m.point_ids])
    for j, t in enumerate(joint_types):
        header.append(f"q{j + 1}_{'m' if t == 'prismatic' else 'rad'}")
        cols.append(num(m.joints[:, j]))
    if m.kind in ("position", "pose"):
        for k, a in enumerate("xyz"):
            header.append(f"{a}_m")
            cols.append(num(m.points[:, k]))
    elif m.kind == "relative":
        for k, a in enumerate("xyz"):
            header.append(f"d{a}_m")
            cols.append(["" if np.isnan(v) else repr(float(v)) for v in m.points[:, k]])
    elif m.kind == "target":
        if m.targets is None:
            raise DataError("target measurements need their target names to be written")
        header.append("target")
        cols.append([_quote(s) for s in m.targets])
    if m.quaternions is not None:
        for k, a in enumerate(("qw", "qx", "qy", "qz")):
            header.append(a)
            cols.append(num(m.quaternions[:, k]))
    if m.sigma is not None:
        header.append("sigma_m")
        cols.append(num(m.sigma))
    if m.directions is not None:
        d = np.asarray(m.directions, dtype=float)
        for j in range(d.shape[1]):
            header.append(f"dir{j + 1}")
            cols.append(["" if np.isnan(v) else str(int(v)) for v in d[:, j]])
    text = ",".join(header) + "\n" + "".join(",".join(c[r] for c in cols) + "\n" for r in range(n))
    if path is not None:
        write_text_atomic(path, text)
    return text


def _quote(s: str) -> str:
    """A text cell as CSV: quoted when it holds a delimiter, a quote or spaces at its ends."""
    if any(ch in s for ch in ',"\n\r') or s != s.strip():
        return '"' + s.replace('"', '""') + '"'
    return s
