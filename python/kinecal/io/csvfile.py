"""Joint CSV files (docs/formats.md): a header with units in every joint column name, one configuration per row.

Joint columns are ``q1_deg`` … ``qJ_deg`` (or ``_rad``; ``_mm``/``_m`` for prismatic joints). A ``sample`` column, if
present, is carried through to outputs (names unique). Any other column is refused: nothing is dropped silently.
Lines starting with ``#`` before the header are comments (the file layout and the refusals are those of
:mod:`kinecal.io._table`, docs/ingestion.md).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..exceptions import DataError
from ._table import Columns, Role, open_columns

__all__ = [
    "JointTable",
    "read_joints_csv",
    "write_csv",
    "write_text_atomic",
    "parse_number",
    "joint_columns",
    "LENGTH_SCALE",
    "ANGLE_SCALE",
]

LENGTH_SCALE = {"m": 1.0, "mm": 1e-3}
ANGLE_SCALE = {"rad": 1.0, "deg": math.pi / 180.0}
_JOINT_ANY = re.compile(r"q(\d+)(?:_([a-z]+))?")


@dataclass(frozen=True)
class JointTable:
    """Joint configurations read from a file, in SI units (rad, m)."""

    joints: npt.NDArray[np.float64]
    """(n, J) joint values, SI."""
    samples: list[str] | None
    """The ``sample`` column, if the file had one."""
    lines: list[int]
    """The 1-based file line of each row."""
    texts: dict[str, list[str]] = field(default_factory=dict)
    """The optional text columns asked for with ``text_columns`` that the file has, by name (cells stripped)."""

    def __len__(self) -> int:
        return int(self.joints.shape[0])


_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def parse_number(cell: str, where: str) -> float:
    """A finite number from a text cell in kinecal's number grammar (ASCII digits, optional sign, decimal point and
    exponent; no digit separators, no other scripts' digits, no decimal comma), or :class:`DataError` saying
    ``where`` (file:line: column)."""
    c = cell.strip(" \t")
    if not c:
        raise DataError(f"{where} is empty")
    if _NUMBER.fullmatch(c) is None:
        if c.lower().lstrip("+-") in ("nan", "inf", "infinity"):
            raise DataError(f"{where}: {c!r} is not finite")
        raise DataError(f"{where}: {c!r} is not a number")
    v = float(c)
    if not math.isfinite(v):
        raise DataError(f"{where}: {c!r} is not finite")
    return v


def joint_columns(cols: Columns, joint_types: Sequence[str]) -> tuple[dict[int, tuple[int, float]], set[int]]:
    """``{joint index: (column, scale to SI)}`` of the ``qN_<unit>`` columns and the set of those columns;
    :class:`DataError` at the header for a unit missing or unfit for the joint type, a joint out of range or twice,
    or a missing joint."""
    nj = len(joint_types)
    found: dict[int, tuple[int, float]] = {}
    for c, name in enumerate(cols.names):
        m = _JOINT_ANY.fullmatch(name)
        if not m:
            continue
        j, unit = int(m.group(1)), m.group(2)
        if unit is None:
            raise DataError(
                f"{cols.where}: column {c + 1} `{name}` has no unit; write `{name}_deg`, `{name}_rad`, "
                f"`{name}_mm` or `{name}_m`"
            )
        if not 1 <= j <= nj:
            raise DataError(f"{cols.where}: column {c + 1} `{name}`: the robot has joints 1 to {nj}")
        kind = joint_types[j - 1]
        allowed = LENGTH_SCALE if kind == "prismatic" else ANGLE_SCALE
        if unit not in allowed:
            raise DataError(
                f"{cols.where}: column {c + 1} `{name}`: joint {j} is {kind}, its unit must be one of "
                f"{', '.join(allowed)}"
            )
        if j - 1 in found:
            raise DataError(f"{cols.where}: column {c + 1} `{name}`: joint {j} appears twice")
        found[j - 1] = (c, allowed[unit])
    missing = [f"q{j + 1}" for j in range(nj) if j not in found]
    if missing:
        raise DataError(f"{cols.where}: header lacks joint column(s) {', '.join(missing)} (e.g. `{missing[0]}_deg`)")
    return found, {c for c, _ in found.values()}


def read_joints_csv(
    path: object,
    joint_types: Sequence[str],
    *,
    columns: Sequence[str] | None = None,
    allow_unterminated: bool = False,
    text_columns: Sequence[str] = (),
) -> JointTable:
    """Read a joint CSV (or a pandas/polars DataFrame, a structured array, a 2-D array with ``columns``) for a robot
    whose moving joints have ``joint_types`` ("revolute"/"prismatic").

    Raises :class:`DataError` naming the file, line and column for a missing header, a joint column without a
    unit, a wrong unit for the joint type, missing or extra columns, empty, non-numeric or non-finite cells, a repeated
    sample name, a last line without its line end (unless ``allow_unterminated``). ``text_columns`` names further
    optional columns of non-empty text (e.g. a pool's ``group``); an empty cell in one is a :class:`DataError`.
    """
    cols = open_columns(path, columns=columns, allow_unterminated=allow_unterminated)
    jcols, used = joint_columns(cols, joint_types)
    roles: list[Role] = ["ignore"] * len(cols.names)
    sample_col = None
    text_at: dict[str, int] = {}
    for c, name in enumerate(cols.names):
        if c in used:
            roles[c] = "number"
        elif name == "sample" and sample_col is None:
            sample_col = c
            roles[c] = "unique_text"
        elif name in text_columns and name not in text_at:
            text_at[name] = c
            roles[c] = "text"
        elif name == "sample" or name in text_at:
            raise DataError(f"{cols.where}: column {c + 1} `{name}` appears twice")
        else:
            extra = "".join(f", `{t}`" for t in text_columns)
            raise DataError(
                f"{cols.where}: column {c + 1} `{name}` is not a joint column (q1_deg … q{len(joint_types)}_deg), "
                f"`sample`{extra}; remove it or rename it"
            )
    table = cols.read(roles, [[jcols[j] for j in range(len(joint_types))]])
    if len(table) == 0:
        raise DataError(f"{cols.source}: no data rows")
    q = table.blocks[0]
    samples = table.texts[sample_col] if sample_col is not None else None
    texts = {name: table.texts[c] for name, c in text_at.items()}
    for name, cells in texts.items():
        empty = next((r for r, v in enumerate(cells) if not v), None)
        if empty is not None:
            raise DataError(f"{cols.row_place(empty)}: column {text_at[name] + 1} `{name}` is empty")
    return JointTable(q, samples, table.lines.tolist(), texts)


def write_csv(path: str | os.PathLike[str] | None, header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """Write (or, with ``path=None``, return) a CSV with full-precision floats."""

    def fmt(v: object) -> str:
        return repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)

    text = ",".join(header) + "\n" + "".join(",".join(fmt(v) for v in row) + "\n" for row in rows)
    if path is not None:
        write_text_atomic(path, text)
    return text


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory and a rename, so that a reader never
    sees half a file; the temporary file never outlives a failure. :class:`DataError` names the path and the reason
    (missing directory, a directory, no permission)."""
    p = os.fspath(path)
    if os.path.isdir(p):
        raise DataError(f"{p}: is a directory; give a file name")
    tmp = p + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.replace(tmp, p)
    except OSError as e:
        raise DataError(f"{p}: cannot write the file: {e.strerror or e}") from None
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
