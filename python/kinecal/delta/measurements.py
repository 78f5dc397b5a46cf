"""Delta measurement data: measured motor angles with the measured platform position and, optionally, orientation —
from numpy arrays or from a measurement CSV in the serial arms' conventions (docs/delta.md).

The CSV has a header with units in every column name: ``q1_deg,q2_deg,q3_deg`` (or ``_rad``; one column per motor,
chain order), ``x_mm,y_mm,z_mm`` (or ``_m``), optionally ``qw,qx,qy,qz`` (the platform orientation as a unit
quaternion) and ``sample`` (text, carried through). Lines starting with ``#`` are comments. Anything else — another
number of motor columns, a column without a unit, an unknown column, an empty or non-numeric cell — is a
:class:`~kinecal.DataError` naming the file, line and column; nothing is guessed or dropped.

The cells are read by kinecal's strict CSV reader (``kinecal.io``, docs/ingestion.md: the file layout, number
grammar and refusals of every kinecal CSV); this module adds the Delta columns: three motor columns and no
measurement kinds other than position and pose.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .. import _core
from .._convert import as_float_array, to_int, to_path
from ..exceptions import DataError, KinecalError
from ..io._table import Role, open_columns
from ..io.csvfile import write_csv

__all__ = [
    "DeltaMeasurements",
    "read_measurements_csv",
    "write_measurements_csv",
    "read_table",
    "Table",
    "LENGTH_UNITS",
    "ANGLE_UNITS",
]

F = npt.NDArray[np.float64]

#: Length units of position columns (metres per unit).
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
#: Angle units of motor columns (radians per unit).
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}

_MOTOR = re.compile(r"q(\d+)(?:_(.*))?")
_POSITION = re.compile(r"([xyz])(?:_(.*))?")
_QUAT = ("qw", "qx", "qy", "qz")


def _frozen(a: F) -> F:
    a.flags.writeable = False
    return a


class DeltaMeasurements:
    """A Delta measurement set in SI units: ``motors`` (n, 3) rad, ``positions`` (n, 3) m of the platform in the
    base (instrument) frame, and optionally its orientations (``quaternions`` (n, 4) ``(w, x, y, z)`` or
    ``rotations`` (n, 3, 3)). Model 54's implicit calibration needs orientations; model 24 uses positions only.

    Every value is checked once, by the core, when the set is made: shapes (exactly three motor angles per row),
    finite values, unit quaternions (within 1e-6), orthonormal matrices; an error names the array and the row
    (``row`` attribute, 0-based). Read-only.
    """

    __slots__ = ("_m", "motors", "positions", "quaternions", "rotations", "samples", "source", "lines")

    _m: _core.DeltaMeasurements
    motors: F
    """(n, 3) measured motor angles, rad, chain order."""
    positions: F
    """(n, 3) measured platform positions, m."""
    quaternions: F | None
    """(n, 4) measured orientations ``(w, x, y, z)``, w ≥ 0, if measured."""
    rotations: F | None
    """(n, 3, 3) the same as rotation matrices."""
    samples: list[str] | None
    """The ``sample`` column, if any."""
    source: str
    """Where the data came from (a file path, or ``"<memory>"``)."""
    lines: list[int]
    """The 1-based file line of each row (empty for arrays)."""

    def __init__(
        self,
        motors: npt.ArrayLike,
        positions: npt.ArrayLike,
        quaternions: npt.ArrayLike | None = None,
        *,
        rotations: npt.ArrayLike | None = None,
        samples: Sequence[str] | None = None,
        source: str = "<memory>",
        lines: Sequence[int] | None = None,
    ) -> None:
        m = as_float_array(motors, "motors")
        p = as_float_array(positions, "positions")
        if m.ndim != 2:
            raise DataError(f"`motors` must have shape (n, 3): one angle per chain, got {m.shape}")
        if p.ndim != 2:
            raise DataError(f"`positions` must have shape (n, 3), got {p.shape}")
        q = None if quaternions is None else as_float_array(quaternions, "quaternions")
        r = None if rotations is None else as_float_array(rotations, "rotations")
        if q is not None and q.ndim != 2:
            raise DataError(f"`quaternions` must have shape (n, 4), got {q.shape}")
        if r is not None and r.ndim != 3:
            raise DataError(f"`rotations` must have shape (n, 3, 3), got {r.shape}")
        native = _core.DeltaMeasurements(m, p, q, r)
        n = len(native)
        if samples is not None:
            samples = [str(s) for s in samples]
            if len(samples) != n:
                raise DataError(f"`samples` must have {n} entries (one per row), got {len(samples)}")
        rows = [] if lines is None else [int(x) for x in lines]
        if rows and len(rows) != n:
            raise DataError(f"`lines` must have {n} entries (one per row), got {len(rows)}")
        self._set(native, None if samples is None else list(samples), str(source), rows)

    def _set(self, native: _core.DeltaMeasurements, samples: list[str] | None, source: str, lines: list[int]) -> None:
        s = object.__setattr__
        s(self, "_m", native)
        s(self, "motors", _frozen(native.motors))
        s(self, "positions", _frozen(native.positions))
        q, r = native.quaternions, native.rotations
        s(self, "quaternions", None if q is None else _frozen(q))
        s(self, "rotations", None if r is None else _frozen(r))
        s(self, "samples", samples)
        s(self, "source", source)
        s(self, "lines", lines)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("DeltaMeasurements is read-only")

    @classmethod
    def from_poses(
        cls, motors: npt.ArrayLike, poses: npt.ArrayLike, *, samples: Sequence[str] | None = None
    ) -> DeltaMeasurements:
        """From motor angles (n, 3) rad and measured platform poses (n, 4, 4) (m; homogeneous matrices)."""
        t = as_float_array(poses, "poses")
        if t.ndim != 3 or t.shape[1:] != (4, 4):
            raise DataError(f"`poses` must have shape (n, 4, 4), got {t.shape}")
        bad = np.flatnonzero(np.any(t[:, 3, :] != [0.0, 0.0, 0.0, 1.0], axis=1))
        if bad.size:
            e = DataError(f"`poses` row {bad[0] + 1}: the last row of a homogeneous matrix must be (0, 0, 0, 1)")
            e.row = int(bad[0])  # type: ignore[attr-defined]
            raise e
        return cls(motors, t[:, :3, 3], rotations=np.ascontiguousarray(t[:, :3, :3]), samples=samples)

    def __len__(self) -> int:
        return len(self._m)

    @property
    def has_orientations(self) -> bool:
        return self._m.has_orientations

    def select(self, rows: Sequence[int] | npt.ArrayLike) -> DeltaMeasurements:
        """The measurements at ``rows`` (0-based indices, or a boolean mask of length n)."""
        idx = np.asarray(rows)
        if idx.dtype == np.bool_:
            if idx.shape != (len(self),):
                raise DataError(f"a boolean `rows` mask must have shape ({len(self)},), got {idx.shape}")
            idx = np.flatnonzero(idx)
        if idx.ndim != 1 or not (idx.size == 0 or np.issubdtype(idx.dtype, np.integer)):
            raise DataError(f"`rows` must be row indices or a boolean mask, got {rows!r}")
        picked = [int(i) for i in idx]
        out = object.__new__(DeltaMeasurements)
        native = self._m.select([i if i >= 0 else i + len(self) for i in picked])
        samples = None if self.samples is None else [self.samples[i] for i in picked]
        lines = [self.lines[i] for i in picked] if self.lines else []
        out._set(native, samples, self.source, lines)
        return out

    def head(self, n: int) -> DeltaMeasurements:
        """The first ``n`` measurements."""
        return self.select(list(range(min(to_int(n, "n"), len(self)))))

    def located(self, e: KinecalError) -> KinecalError:
        """``e`` with the file and line of its data row, when the core named a row and the data came from a file."""
        row = getattr(e, "row", None)
        if isinstance(row, int) and self.lines and 0 <= row < len(self.lines):
            out = type(e)(f"{self.source}:{self.lines[row]}: {e}")
            out.row = row  # type: ignore[attr-defined]
            return out
        return e

    def __repr__(self) -> str:
        return f"DeltaMeasurements(n={len(self)}, orientations={self.has_orientations}, source={self.source!r})"


_ROTATION = tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
_GROUPS = {
    "motors": "motor angles q1_deg, q2_deg, q3_deg",
    "positions": "positions x_mm, y_mm, z_mm",
    "quaternions": "orientation qw, qx, qy, qz",
    "rotations": "rotation r11 … r33",
}


@dataclass(frozen=True)
class Table:
    """A Delta CSV read into SI units: the column groups it had (motor angles rad, positions m, quaternions,
    rotation matrices), the ``sample`` column and the file line of each row."""

    source: str
    motors: F | None
    positions: F | None
    quaternions: F | None
    rotations: F | None
    samples: list[str] | None
    lines: list[int]

    def locate(self, e: KinecalError) -> KinecalError:
        """``e`` prefixed with the file and line of its ``row``, if it has one."""
        row = getattr(e, "row", None)
        if isinstance(row, int) and 0 <= row < len(self.lines):
            out = type(e)(f"{self.source}:{self.lines[row]}: {e}")
            out.row = row  # type: ignore[attr-defined]
            return out
        return e


def read_table(path: str | os.PathLike[str], required: Sequence[str], allowed: Sequence[str] = ()) -> Table:
    """Read a Delta CSV with the column groups ``required`` and, optionally, ``allowed`` (``"motors"``,
    ``"positions"``, ``"quaternions"``, ``"rotations"``) and an optional ``sample`` column; anything else is refused
    (module docs)."""
    p = to_path(path, "path")
    cols = open_columns(p)
    header = cols.names
    ok = set(required) | set(allowed)
    wanted = " and ".join(_GROUPS[g] for g in required)
    motors: dict[int, tuple[int, float]] = {}
    xyz: dict[str, tuple[int, float]] = {}
    quat: dict[str, int] = {}
    rot: dict[str, int] = {}
    sample: int | None = None
    seen: set[str] = set()

    def refuse(where: str, h: str) -> DataError:
        groups = [_GROUPS[g] for g in (*required, *allowed)] + ["sample"]
        return DataError(
            f"{where} is not a column of this file ({'; '.join(groups)}); nothing is ignored silently — remove or "
            "rename it"
        )

    for c, h in enumerate(header):
        where = f"{cols.where}: column {c + 1} `{h}`"
        if h in seen:
            raise DataError(f"{where} appears twice")
        seen.add(h)
        if h == "sample":
            sample = c
            continue
        if h in _QUAT:
            if "quaternions" not in ok:
                raise refuse(where, h)
            quat[h] = c
            continue
        if h in _ROTATION:
            if "rotations" not in ok:
                raise refuse(where, h)
            rot[h] = c
            continue
        m = _MOTOR.fullmatch(h)
        if m and "motors" in ok:
            j, unit = int(m.group(1)), m.group(2)
            if unit is None:
                raise DataError(f"{where} has no unit; write `{h}_deg` or `{h}_rad`")
            if unit not in ANGLE_UNITS:
                raise DataError(f"{where}: motor angles are in {' or '.join(ANGLE_UNITS)}, got unit `{unit}`")
            if not 1 <= j <= 3:
                raise DataError(
                    f"{where}: a Delta robot has three motors, columns q1 … q3 (one per chain); this file has a "
                    "motor column beyond them — is it data of another robot?"
                )
            if j in motors:
                raise DataError(f"{where}: motor {j} appears twice")
            motors[j] = (c, ANGLE_UNITS[unit])
            continue
        m = _POSITION.fullmatch(h)
        if m and "positions" in ok:
            axis, unit = m.group(1), m.group(2)
            if unit is None:
                raise DataError(f"{where} has no unit; write `{h}_mm` or `{h}_m`")
            if unit not in LENGTH_UNITS:
                raise DataError(f"{where}: positions are in {' or '.join(LENGTH_UNITS)}, got unit `{unit}`")
            if axis in xyz:
                raise DataError(f"{where}: the {axis} coordinate appears twice")
            xyz[axis] = (c, LENGTH_UNITS[unit])
            continue
        raise refuse(where, h)
    if "motors" in ok and (motors or "motors" in required):
        missing = [f"q{j}" for j in (1, 2, 3) if j not in motors]
        if missing:
            have = ", ".join(f"q{j}" for j in sorted(motors)) or "none"
            raise DataError(
                f"{p}: the header lacks motor column(s) {', '.join(missing)} (e.g. `{missing[0]}_deg`): a Delta robot "
                f"has three motors, one per chain (found {len(motors)}: {have})"
            )
    if "positions" in ok and (xyz or "positions" in required):
        absent = [a for a in "xyz" if a not in xyz]
        if absent:
            raise DataError(
                f"{p}: the header lacks position column(s) {', '.join(a + '_mm' for a in absent)} (this file needs "
                f"{wanted})"
            )
    for got, names, what in ((quat, _QUAT, "the orientation"), (rot, _ROTATION, "the rotation")):
        if got and len(got) != len(names):
            lack = [k for k in names if k not in got]
            raise DataError(f"{p}: {what} needs all of {', '.join(names)} (missing {', '.join(lack)})")
    if quat and rot:
        raise DataError(f"{p}: give the orientation as qw … qz or as r11 … r33, not both")
    roles: list[Role] = ["number"] * len(header)
    if sample is not None:
        roles[sample] = "unique_text"
    groups = [
        [motors[j] for j in sorted(motors)],
        [xyz[a] for a in sorted(xyz)],
        [(quat[k], 1.0) for k in _QUAT if k in quat],
        [(rot[k], 1.0) for k in _ROTATION if k in rot],
    ]
    table = cols.read(roles, [g for g in groups if g])
    if len(table) == 0:
        raise DataError(f"{p}: no data rows")
    blocks = iter(table.blocks)
    mot, pos, qs, rs = (next(blocks) if g else None for g in groups)
    if rs is not None:
        rs = rs.reshape(-1, 3, 3)
    samples = table.texts[sample] if sample is not None else None
    lines = table.lines.tolist()
    return Table(p, mot, pos, qs, rs, samples, lines)


def read_measurements_csv(path: str | os.PathLike[str]) -> DeltaMeasurements:
    """Read a Delta measurement CSV (module docs, docs/delta.md) into SI units.

    Raises :class:`~kinecal.DataError` naming the file, line and column for anything it cannot read exactly: a
    number of motor columns other than three (naming the missing or extra ones), a column without a unit or with
    a unit that does not fit, an incomplete position or quaternion group, an unknown or repeated column, an empty,
    non-numeric or non-finite cell, a row with the wrong number of cells, a non-unit quaternion.
    """
    t = read_table(path, ["motors", "positions"], ["quaternions"])
    assert t.motors is not None and t.positions is not None
    try:
        return DeltaMeasurements(
            t.motors, t.positions, t.quaternions, samples=t.samples, source=t.source, lines=t.lines
        )
    except KinecalError as e:
        located = t.locate(e)
        raise (located if located is not e else type(e)(f"{t.source}: {e}")) from None


def write_measurements_csv(
    path: str | os.PathLike[str] | None,
    data: DeltaMeasurements,
    *,
    length_unit: str = "mm",
    angle_unit: str = "deg",
) -> str:
    """Write ``data`` as a Delta measurement CSV (or, with ``path=None``, return the text): ``sample`` if the data
    have one, ``q1_<angle_unit>`` … ``q3``, ``x_<length_unit>`` … ``z``, and ``qw,qx,qy,qz`` with orientations.
    Full-precision numbers: reading the file back gives the same values (bit for bit in ``m``/``rad``)."""
    if not isinstance(data, DeltaMeasurements):
        raise DataError(f"`data` must be DeltaMeasurements, got {type(data).__name__}")
    if length_unit not in LENGTH_UNITS:
        raise DataError(f"`length_unit` must be {' or '.join(LENGTH_UNITS)}, got {length_unit!r}")
    if angle_unit not in ANGLE_UNITS:
        raise DataError(f"`angle_unit` must be {' or '.join(ANGLE_UNITS)}, got {angle_unit!r}")
    ls, asc = LENGTH_UNITS[length_unit], ANGLE_UNITS[angle_unit]
    header = [] if data.samples is None else ["sample"]
    header += [f"q{j}_{angle_unit}" for j in (1, 2, 3)] + [f"{a}_{length_unit}" for a in "xyz"]
    if data.quaternions is not None:
        header += list(_QUAT)
    rows: list[list[object]] = []
    for k in range(len(data)):
        row: list[object] = [] if data.samples is None else [data.samples[k]]
        row += [float(v) / asc for v in data.motors[k]] + [float(v) / ls for v in data.positions[k]]
        if data.quaternions is not None:
            row += [float(v) for v in data.quaternions[k]]
        rows.append(row)
    return write_csv(None if path is None else to_path(path, "path"), header, rows)
