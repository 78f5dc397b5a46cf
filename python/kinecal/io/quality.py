"""Data quality before any fit: duplicated rows, non-finite values, joints outside their limits, repeated poses whose
measurements disagree, and outliers by a robust score. Every finding lists its rows (and file lines); nothing is
dropped without being listed (:meth:`QualityReport.without`).

This looks at the data alone (and the nominal model); the checks of docs/diagnostics.md look at a fit's result.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._convert import to_float
from ..exceptions import DataError
from .measurements import Measurements

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["Finding", "QualityReport", "check_quality", "MODIFIED_Z_LIMIT"]

#: Modified z-score above which a point is an outlier (Iglewicz & Hoaglin 1993).
MODIFIED_Z_LIMIT = 3.5


@dataclass(frozen=True)
class Finding:
    """One quality finding: what, how serious, and which rows."""

    check: str
    """``duplicates``, ``non_finite``, ``joint_limits``, ``inconsistent_repeats`` or ``outliers``."""
    level: str
    """``"warn"`` (look at these rows) or ``"info"``."""
    message: str
    rows: list[int]
    """0-based data rows."""
    lines: list[int] = field(default_factory=list)
    """Their file lines (when the data came from a file)."""

    def to_dict(self) -> dict[str, object]:
        return {
            "check": self.check,
            "level": self.level,
            "message": self.message,
            "rows": self.rows,
            "lines": self.lines,
        }


@dataclass(frozen=True)
class QualityReport:
    """What :func:`check_quality` found (empty ``findings``: nothing)."""

    source: str
    n_rows: int
    kind: str
    findings: list[Finding]
    checked: list[str]
    """The checks that ran."""

    @property
    def ok(self) -> bool:
        return not any(f.level == "warn" for f in self.findings)

    def rows(self, *checks: str) -> list[int]:
        """Rows flagged by the given checks (all checks when none are named)."""
        out: set[int] = set()
        for f in self.findings:
            if not checks or f.check in checks:
                out.update(f.rows)
        return sorted(out)

    def without(self, data: Measurements, *checks: str) -> tuple[Measurements, list[int]]:
        """``data`` without the rows flagged by ``checks`` (all when none are named), and the rows dropped."""
        from ..stats.validation import subset

        drop = set(self.rows(*checks))
        keep = [r for r in range(len(data)) if r not in drop]
        return subset(data, keep), sorted(drop)

    def summary(self) -> str:
        if not self.findings:
            return f"{self.source}: {self.n_rows} rows, no quality findings ({', '.join(self.checked)} checked)"
        lines = [f"{self.source}: {self.n_rows} rows"]
        lines += [f"{f.level.upper()}: {f.message}" for f in self.findings]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        return {
            "source": self.source,
            "n_rows": self.n_rows,
            "kind": self.kind,
            "ok": self.ok,
            "checked": self.checked,
            "findings": [f.to_dict() for f in self.findings],
        }


def _where(data: Measurements, rows: list[int], limit: int = 8) -> str:
    def one(r: int) -> str:
        name = f" `{data.samples[r]}`" if data.samples is not None else ""
        return f"line {data.lines[r]}{name}" if len(data.lines) == len(data) else f"row {r}{name}"

    shown = ", ".join(one(r) for r in rows[:limit])
    return shown + (f" and {len(rows) - limit} more" if len(rows) > limit else "")


def _finding(data: Measurements, check: str, level: str, text: str, rows: list[int]) -> Finding:
    lines = [data.lines[r] for r in rows] if len(data.lines) == len(data) else []
    return Finding(check, level, f"{text}: {_where(data, rows)}", rows, lines)


def check_quality(
    data: Measurements,
    robot: Robot | None = None,
    *,
    repeat_tolerance: float | None = None,
    outlier_z: float = MODIFIED_Z_LIMIT,
) -> QualityReport:
    """Look at ``data`` before any fit.

    - ``duplicates``: rows identical to an earlier row in every value (a row exported twice?);
    - ``non_finite``: NaN or infinite joints or measurements (possible in data built in memory);
    - ``joint_limits`` (with ``robot``): readings outside the robot's joint limits;
    - ``inconsistent_repeats``: rows with the same joint readings (and the same measured point, with
      ``point_ids``) whose measured points lie more than
      ``repeat_tolerance`` (default: 5 σ of the data, else 0.1 mm) from the group's mean;
    - ``outliers`` (with ``robot``, point data): the nominal model's errors after the best rigid fit of the measuring
      frame (:func:`kinecal.register_frames`) scored by the modified z-score 0.6745·(e − median)/MAD of their norms
      (Iglewicz & Hoaglin 1993); a point above ``outlier_z`` is listed. The frame fit is repeated on the
      points below the limit (three rounds), so that a gross outlier does not tilt the frame for the others.
      A systematic model error raises every point
      alike, so only points far from the bulk are flagged. Not for data with several points per pose (their offsets
      are unknown before the fit): an ``info`` finding says so.
    """
    if not isinstance(data, Measurements):
        raise DataError("`data` must be kinecal.Measurements")
    zlim = to_float(outlier_z, "outlier_z")
    n = len(data)
    findings: list[Finding] = []
    checked = ["duplicates", "non_finite", "inconsistent_repeats"]
    q = data.joints
    values = [q, np.nan_to_num(data.points, nan=np.inf)]
    if data.quaternions is not None:
        values.append(data.quaternions)
    whole = np.hstack(values)

    def point(r: int) -> bytes:
        """The measured point's name (several points per pose: rows of one pose differ in it)."""
        return b"\0" + data.point_ids[r].encode() if data.point_ids is not None else b""

    seen: dict[bytes, int] = {}
    dup = []
    for r in range(n):
        key = whole[r].tobytes() + (data.targets[r].encode() if data.targets else b"") + point(r)
        if key in seen:
            dup.append(r)
        else:
            seen[key] = r
    if dup:
        findings.append(_finding(data, "duplicates", "warn", f"{len(dup)} row(s) repeat an earlier row exactly", dup))
    bad = ~np.isfinite(q).all(axis=1)
    if data.kind != "relative":
        bad |= ~np.isfinite(data.points).all(axis=1)
    if data.quaternions is not None:
        bad |= ~np.isfinite(data.quaternions).all(axis=1)
    if bad.any():
        rows = [int(r) for r in np.flatnonzero(bad)]
        findings.append(_finding(data, "non_finite", "warn", f"{len(rows)} row(s) hold NaN or infinite values", rows))
    if robot is not None:
        checked.append("joint_limits")
        lim = robot.joint_limits
        if lim.shape[0] != q.shape[1]:
            raise DataError(f"`robot` has {lim.shape[0]} joints, the data {q.shape[1]}")
        lo = np.where(np.isnan(lim[:, 0]), -np.inf, lim[:, 0])
        hi = np.where(np.isnan(lim[:, 1]), np.inf, lim[:, 1])
        out = ((q < lo) | (q > hi)).any(axis=1)
        if out.any():
            rows = [int(r) for r in np.flatnonzero(out)]
            joints = sorted({int(j) + 1 for j in np.argwhere((q < lo) | (q > hi))[:, 1]})
            findings.append(
                _finding(
                    data,
                    "joint_limits",
                    "warn",
                    f"{len(rows)} row(s) outside the joint limits (joint(s) {', '.join(map(str, joints))})",
                    rows,
                )
            )
    if data.kind in ("position", "pose"):
        tol = repeat_tolerance
        if tol is None:
            tol = 5 * float(np.median(data.sigma)) if data.sigma is not None else 1e-4
        tol = to_float(tol, "repeat_tolerance")
        groups: dict[bytes, list[int]] = {}
        for r in range(n):
            groups.setdefault(q[r].tobytes() + point(r), []).append(r)
        incons: list[int] = []
        worst = 0.0
        for rows in groups.values():
            if len(rows) < 2:
                continue
            p = data.points[rows]
            d = np.linalg.norm(p - p.mean(axis=0), axis=1)
            if d.max() > tol:
                incons += rows
                worst = max(worst, float(d.max()))
        if incons:
            findings.append(
                _finding(
                    data,
                    "inconsistent_repeats",
                    "warn",
                    f"{len(incons)} row(s) repeat a configuration but their measurements disagree by up to "
                    f"{worst * 1e3:.3f} mm (tolerance {tol * 1e3:.3f} mm)",
                    sorted(incons),
                )
            )
    if robot is not None and data.point_ids is not None:
        findings.append(
            _finding(
                data,
                "outliers",
                "info",
                "outliers not screened here: with several points per pose their offsets are not known before the fit "
                "(the calibration's own outlier screen applies)",
                [],
            )
        )
    elif robot is not None and data.kind in ("position", "pose", "target") and n >= 4:
        checked.append("outliers")
        ok = np.isfinite(data.points).all(axis=1) & np.isfinite(q).all(axis=1)
        idx = np.flatnonzero(ok)
        pred = robot.positions(q[idx], directions=robot.unknown_directions(q[idx]))  # a screen: geometric
        e = _robust_errors(pred, data.points[idx], zlim)
        med = float(np.median(e))
        mad = float(np.median(np.abs(e - med)))
        if mad > 0:
            z = 0.6745 * (e - med) / mad
            rows = [int(idx[i]) for i in np.flatnonzero(z > zlim)]
            if rows:
                findings.append(
                    _finding(
                        data,
                        "outliers",
                        "warn",
                        f"{len(rows)} point(s) far from the others (modified z-score > {zlim:g} of the nominal "
                        "model's error after the best rigid fit of the measuring frame)",
                        rows,
                    )
                )
    return QualityReport(data.source, n, data.kind, findings, checked)


def _robust_errors(pred: np.ndarray, meas: np.ndarray, zlim: float) -> np.ndarray:
    """Distances |T·pred − meas| after the rigid fit T of ``pred`` onto ``meas``, refitted on the inliers."""
    from ..frames import register_frames

    keep = np.ones(len(pred), dtype=bool)
    e: np.ndarray = np.asarray(np.linalg.norm(meas - pred, axis=1))
    for _ in range(3):
        try:
            reg = register_frames(pred[keep], meas[keep])
        except DataError:  # too few or collinear inliers: score what we have
            return e
        e = np.asarray(np.linalg.norm(np.asarray(reg.apply(np.ascontiguousarray(pred))) - meas, axis=1))
        med = float(np.median(e[keep]))
        mad = float(np.median(np.abs(e[keep] - med)))
        if mad <= 0:
            return e
        new = 0.6745 * (e - med) / mad <= zlim
        if new.sum() < 4 or (new == keep).all():
            break
        keep = new
    return e
