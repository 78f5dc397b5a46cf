"""The checks a metrologist applies to a calibration, and their verdicts (docs/diagnostics.md).

Before the fit, on the data: unit mix-ups by name (degrees read as radians and back, metres labelled millimetres and
back) and repeated configurations. After it, on the result: residuals beyond any plausible instrument error, the χ²
consistency of σ̂² with the stated σ, suspected gross errors under the squared loss, a validation error worse than
before calibration, changes along weakly determined directions that move the TCP where the data do not look, and
implausibly large changes of link parameters.

Each :class:`Check` has a stable ``name``, a ``level`` (``"fail"``: the result must not be used as it is;
``"warn"``: use it with the caution given; ``"info"``), one plain sentence saying what was found and what to do,
and the numbers behind it in ``details``. :func:`verdict` condenses them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core

if TYPE_CHECKING:
    from .delta.robot import DeltaRobot
    from .io.measurements import Measurements
    from .robot import Robot

__all__ = [
    "Check",
    "Level",
    "verdict",
    "check_units",
    "find_repeats",
    "repeats_check",
    "check_result",
    "RESIDUAL_LIMIT",
    "LINK_CHANGE_WARN",
    "LINK_CHANGE_FAIL",
]

F = npt.NDArray[np.float64]
Level = Literal["fail", "warn", "info"]

#: Position residual RMS after calibration above which no instrument used for calibration can explain it (m): laser
#: trackers, CMMs and ball-probing devices measure to 0.01–0.1 mm; motion capture to ≈ 0.3 mm.
RESIDUAL_LIMIT = 1e-3
#: Changes of link parameters above which a calibration is flagged as implausible: (length in m, angle in rad).
#: Manufacturing and assembly deviations of industrial arms are fractions of a millimetre and of a degree.
LINK_CHANGE_WARN = (5e-3, math.radians(1.0))
LINK_CHANGE_FAIL = (50e-3, math.radians(10.0))
#: Rows the unit checks look at (evenly spaced over the data).
UNIT_SAMPLE = 256
#: χ² test: a p-value below this (either tail) flags σ̂² as inconsistent with the stated σ.
CHI2_ALPHA = 1e-3


@dataclass(frozen=True)
class Check:
    """One finding about a calibration's data or result."""

    name: str
    """Stable identifier, e.g. ``"units.joints"``, ``"chi2"`` (docs/diagnostics.md)."""
    level: Level
    message: str
    """One plain sentence: what was found and what to do."""
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "level": self.level, "message": self.message, "details": self.details}


def verdict(checks: Sequence[Check]) -> Literal["pass", "warn", "fail"]:
    """``"fail"`` if any check fails, ``"warn"`` if any warns, else ``"pass"``."""
    levels = {c.level for c in checks}
    return "fail" if "fail" in levels else "warn" if "warn" in levels else "pass"


# --------------------------------------------------------------------------------------------- before the fit
def check_units(robot: Robot, data: Measurements) -> list[Check]:
    """Unit mix-ups that show in the data themselves: revolute joint readings that only fit the joint limits after a
    degree↔radian conversion, and measured point clouds 1000× larger or smaller than the robot's reach. Looks at up
    to :data:`UNIT_SAMPLE` rows (evenly spaced), so it costs microseconds on any data set."""
    out: list[Check] = []
    try:
        q = np.asarray(data.joints, dtype=float)
        p = np.asarray(data.points, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return out  # the engine names what is wrong
    if q.ndim != 2 or q.shape[1] != robot.n_joints or len(q) < 3:
        return out
    take = np.unique(np.linspace(0, len(q) - 1, min(len(q), UNIT_SAMPLE)).astype(np.intp))
    qs = q[take]
    if not np.isfinite(qs).all() or (qs.size and np.abs(qs).max() > 1e6):
        return out  # refused by the engine as non-finite or implausible, with the row named
    rev = np.array([t == "revolute" for t in robot.joint_types])
    if rev.any():
        lim = np.where(np.isfinite(robot.joint_limits), robot.joint_limits, [[-2 * math.pi, 2 * math.pi]])
        lo, hi = lim[:, 0], lim[:, 1]
        outside = ((qs < lo - 1e-9) | (qs > hi + 1e-9)).mean(axis=0)
        conv = np.radians(qs)
        fits = ((conv >= lo) & (conv <= hi)).mean(axis=0)
        as_deg = np.flatnonzero(rev & (outside > 0.2) & (fits > 0.95)) + 1
        span = qs.max(axis=0) - qs.min(axis=0)
        rng = hi - lo
        as_rad = np.flatnonzero(rev & (rng > 1.0) & (span > 0) & (span < 0.02 * rng) & (np.degrees(span) > 0.2 * rng))
        if as_deg.size:
            out.append(
                Check(
                    "units.joints",
                    "fail",
                    f"joint readings of joint(s) {', '.join(map(str, as_deg))} lie outside the joint limits unless "
                    "they are degrees: they look like degrees read as radians — label the columns `q…_deg`",
                    {"joints": as_deg.tolist(), "suspected": "degrees read as radians"},
                )
            )
        elif as_rad.size >= max(2, int(rev.sum()) // 2):
            out.append(
                Check(
                    "units.joints",
                    "fail",
                    f"joint readings of joint(s) {', '.join(map(str, as_rad))} span less than 2 % of their ranges, as "
                    "radians read as degrees would — label the columns `q…_rad`",
                    {"joints": as_rad.tolist(), "suspected": "radians read as degrees"},
                )
            )
    if data.kind in ("position", "pose") and p.shape == q.shape[:1] + (3,):
        ps = p[take]
        if not np.isfinite(ps).all():
            return out
        pred = robot.positions(qs, directions=robot.unknown_directions(qs))  # a units screen: geometric
        with np.errstate(all="ignore"):  # absurd values (1e308) only make the ratio meaningless
            spread_m = float(np.sqrt(((ps - ps.mean(0)) ** 2).sum(axis=1).mean()))
            spread_p = float(np.sqrt(((pred - pred.mean(0)) ** 2).sum(axis=1).mean()))
        if math.isfinite(spread_m) and math.isfinite(spread_p) and spread_p > 0 and spread_m > 0:
            ratio = spread_m / spread_p
            if 1e-4 < ratio < 1e-2:
                out.append(
                    Check(
                        "units.points",
                        "fail",
                        f"the measured points spread {1 / ratio:.0f}× less than the robot's predicted positions: "
                        "they look like metres labelled millimetres — label the columns `x_m, y_m, z_m`",
                        {"ratio": ratio, "suspected": "metres labelled millimetres"},
                    )
                )
            elif 1e2 < ratio < 1e4:
                out.append(
                    Check(
                        "units.points",
                        "fail",
                        f"the measured points spread {ratio:.0f}× more than the robot's predicted positions: they "
                        "look like millimetres labelled metres — label the columns `x_mm, y_mm, z_mm`",
                        {"ratio": ratio, "suspected": "millimetres labelled metres"},
                    )
                )
    return out


def repeats_check(rep: _core.Repeats) -> Check:
    """The finding that repeated configurations were averaged before the fit."""
    return Check(
        "repeats",
        "warn",
        f"{rep.rows} rows hold only {rep.configurations} distinct configurations (up to {rep.max_repeats}× the same): "
        "the repeats were averaged into one point each (σ/√k), so the degrees of freedom and standard errors count "
        f"distinct configurations; the scatter of the repeats (repeatability {rep.repeatability * 1e3:.4f} mm per "
        "axis) says nothing about the model — measure more distinct configurations",
        {
            "rows": rep.rows,
            "configurations": rep.configurations,
            "max_repeats": rep.max_repeats,
            "repeatability": rep.repeatability,
        },
    )


def check_start(start: Any) -> list[Check]:
    """What the start from an instrument frame found (kinecal.start)."""
    from .start import POOR

    out = [Check("start", "info", note) for note in start.notes]
    # After the frame (and the points) were fitted alone, what is left is the robot's own error: it is never this
    # large. Without that stage, the registration's residual is what there is.
    left = start.stage_rms if start.stage_rms is not None else start.registration_rms
    if left is not None and left > POOR:
        out.append(
            Check(
                "start.poor",
                "warn",
                f"even the best instrument frame{' and point offsets' if start.stage_rms is not None else ''} leave "
                f"the nominal model {left * 1e3:.1f} mm from the measurements: the joint readings may not belong to "
                "the points (order, pairing), the joint zeros or signs may differ from the model, or the measured "
                "point is far from the TCP (point='unknown')",
                {"left": left},
            )
        )
    return out


def find_repeats(joints: F, resolution: float = 1e-9) -> npt.NDArray[np.intp]:
    """For each row of ``joints``, the index of its group of identical configurations (equal after rounding to
    ``resolution``, SI units), groups numbered in order of first appearance. Rows are hashed to one integer each
    (rounded values times fixed odd multipliers) and grouped on the hashes; rows that share a hash are compared in
    full, so a hash collision can only split a group, never merge different configurations."""
    key = np.round(np.asarray(joints, dtype=float) / resolution).astype(np.int64)
    mult = (np.arange(key.shape[1], dtype=np.int64) * np.int64(0x9E3779B97F4A7C15 >> 1) | 1).astype(np.int64)
    with np.errstate(over="ignore"):
        h = (key * mult).sum(axis=1)
    _, first, inverse = np.unique(h, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    same = (key == key[first[inverse]]).all(axis=1)
    group = np.where(same, first[inverse], np.arange(len(key)))  # a collision keeps the row on its own
    _, first_of, label = np.unique(group, return_index=True, return_inverse=True)
    order = np.argsort(first_of, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[label.ravel()]


# --------------------------------------------------------------------------------------------- after the fit
def _chi2_sf(x: float, k: int) -> float:
    """P(χ²_k > x), Wilson–Hilferty approximation (accurate to a few per cent in the tails used here)."""
    if k <= 0:
        return float("nan")
    a = 2.0 / (9.0 * k)
    z = ((x / k) ** (1.0 / 3.0) - (1.0 - a)) / math.sqrt(a)
    return 0.5 * math.erfc(z / math.sqrt(2.0))


def _link_change_checks(result: Any) -> list[Check]:
    out: list[Check] = []
    names = np.array(result.parameter_names)
    units = np.array(result.parameter_units)
    dx = np.asarray(result.x) - np.asarray(result.initial)
    frame = np.array([n.split(".", 1)[0] in ("base", "tool", "target") for n in result.parameter_names], dtype=bool)
    link = np.isin(names, result.free) & ~frame
    metre, radian = link & (units == "m"), link & (units == "rad")
    warn_at = np.where(metre, LINK_CHANGE_WARN[0], LINK_CHANGE_WARN[1])
    fail_at = np.where(metre, LINK_CHANGE_FAIL[0], LINK_CHANGE_FAIL[1])
    considered = metre | radian
    fails = np.flatnonzero(considered & (np.abs(dx) > fail_at))
    warns = np.flatnonzero(considered & (np.abs(dx) > warn_at) & (np.abs(dx) <= fail_at))

    def shown(i: int | np.integer[Any]) -> str:
        return f"{names[i]} {dx[i] * 1e3:+.3f} mm" if metre[i] else f"{names[i]} {math.degrees(dx[i]):+.4f}°"

    if fails.size:
        listed = [shown(i) for i in fails]
        out.append(
            Check(
                "changes.implausible",
                "fail",
                f"link parameters moved implausibly far ({', '.join(listed)}): real robots deviate from their nominal "
                "geometry by fractions of a millimetre and a degree — check the model (convention, joint zeros, "
                "signs), the units and the instrument frame",
                {"parameters": listed},
            )
        )
    if warns.size:
        listed = [shown(i) for i in warns]
        out.append(
            Check(
                "changes.large",
                "warn",
                f"large changes of link parameters ({', '.join(listed)}): plausible only if the nominal model is known "
                "to be off (repair, a different variant)",
                {"parameters": listed},
            )
        )
    return out


def _weak_direction_checks(result: Any, robot: Robot | DeltaRobot, rng_seed: int = 9283) -> list[Check]:
    """Changes along weakly determined directions, measured by how far they move the TCP in random configurations
    of a serial arm (not applied to a Delta robot, whose configurations are not joint-limit boxes)."""
    from .robot import Robot

    ia = result.identifiability_after
    if not ia.weak_directions or not isinstance(robot, Robot):
        return []
    free = list(result.free)
    index = {n: i for i, n in enumerate(result.parameter_names)}
    dx = np.array([result.x[index[n]] - result.initial[index[n]] for n in free])
    d = np.where(ia.column_scale > 0, ia.column_scale, 1.0)
    robot_names = set(robot.parameter_names)
    cols = [k for k, n in enumerate(free) if n in robot_names]
    if not cols:
        return []
    lim = np.where(np.isnan(robot.joint_limits), [[-math.pi, math.pi]], robot.joint_limits)
    rng = np.random.default_rng(rng_seed)
    q = rng.uniform(lim[:, 0], lim[:, 1], (500, robot.n_joints))
    jac = robot.identification_jacobian(q, [free[k] for k in cols])
    fit_rms = result.error_after.rms if result.error_after is not None else 0.0
    out: list[Check] = []
    for direction in ia.weak_directions:
        v = np.asarray(direction.scaled)
        c = float(v @ (d * dx))
        step = v * c / d  # the change along this direction, parameter units
        move = np.linalg.norm((jac @ step[cols]).reshape(-1, 3), axis=1)
        rms, worst = float(np.sqrt(np.mean(move**2))), float(move.max())
        if rms > max(3 * fit_rms, 20e-6):
            out.append(
                Check(
                    "weak_direction",
                    "fail",
                    f"the data barely determine {direction.description} (σ = {direction.singular_value:.1e}), yet the "
                    f"calibration moved along it enough to shift the TCP by {rms * 1e3:.3f} mm RMS (up to "
                    f"{worst * 1e3:.3f} mm) in other configurations — measure more varied poses (e.g. wrist angles "
                    "away from singularities) or fix these parameters",
                    {"direction": direction.description, "tcp_rms": rms, "tcp_max": worst},
                )
            )
    return out


def _inlier_rms(result: Any) -> float | None:
    """RMS of the per-point position-error norms after the fit, without the points flagged as outliers."""
    if result.native.residuals_after.position is None and result.error_after is not None:
        # the fitted rows are not positions (a Delta robot's closure equations): the result's pose errors
        return float(result.error_after.rms)
    r = np.asarray(result.residuals)
    n_points = result.native.residuals_after.n_points
    if n_points == 0 or r.size % n_points:
        return None
    rows = r.size // n_points
    if rows not in (3, 6):
        return None
    norms = np.linalg.norm(r.reshape(n_points, rows)[:, :3], axis=1)
    keep = np.ones(n_points, bool)
    keep[[b for b in result.outliers if b < n_points]] = False
    return float(np.sqrt(np.mean(norms[keep] ** 2))) if keep.any() else None


def check_result(
    result: Any,
    robot: Robot | DeltaRobot,
    *,
    stated_sigma: bool,
    validation: tuple[_core.ResidualStats, _core.ResidualStats] | None,
) -> list[Check]:
    """The checks on a fitted result (``result`` is a :class:`~kinecal.CalibrationResult` under construction)."""
    out: list[Check] = []
    after = result.error_after
    rms = _inlier_rms(result) if after is not None else None
    if rms is not None and rms > RESIDUAL_LIMIT:
        out.append(
            Check(
                "residuals.implausible",
                "fail",
                f"the position residuals after calibration (RMS {rms * 1e3:.3f} mm"
                f"{' without the outliers' if result.outliers else ''}) are far beyond any "
                "plausible instrument error: check the units (deg/rad, m/mm), the joint order, the instrument frame "
                "and that each joint reading belongs to its measured point",
                {"rms": rms, "limit": RESIDUAL_LIMIT},
            )
        )
    if result.dof > 0 and math.isfinite(result.sigma2):
        if stated_sigma:
            x = result.sigma2 * result.dof
            p_hi, ratio = _chi2_sf(x, result.dof), math.sqrt(result.sigma2)
            p_lo = 1.0 - p_hi
            if p_hi < CHI2_ALPHA:
                level: Level = "fail" if ratio > 3 else "warn"
                out.append(
                    Check(
                        "chi2",
                        level,
                        f"the residuals are {ratio:.2g}× the stated measurement σ (σ̂² = {result.sigma2:.3g}, χ² test "
                        f"p = {p_hi:.1e}): the model misses an error source or the data contain gross errors — "
                        "look at the outliers, add error terms, or state the real σ",
                        {"sigma2": result.sigma2, "dof": result.dof, "p": p_hi},
                    )
                )
            elif p_lo < CHI2_ALPHA:
                out.append(
                    Check(
                        "chi2",
                        "warn",
                        f"the residuals are only {ratio:.2g}× the stated measurement σ (σ̂² = {result.sigma2:.3g}, χ² "
                        f"test p = {p_lo:.1e}): σ is overstated, so the standard errors are too large",
                        {"sigma2": result.sigma2, "dof": result.dof, "p": p_lo},
                    )
                )
    if result.outliers:
        rows = ", ".join(str(b) for b in result.outliers[:12]) + (" …" if len(result.outliers) > 12 else "")
        if result.loss == "squared":
            out.append(
                Check(
                    "outliers",
                    "fail",
                    f"{len(result.outliers)} point(s) have residuals far beyond the others (rows {rows}, 0-based): "
                    "likely gross errors that pull the least-squares fit — refit with loss='huber' or 'l1', which "
                    "down-weight them (nothing is dropped)",
                    {"rows": list(result.outliers)},
                )
            )
        else:
            out.append(
                Check(
                    "outliers",
                    "info",
                    f"{len(result.outliers)} point(s) were down-weighted as outliers by the {result.loss} loss (rows "
                    f"{rows}, 0-based): inspect them",
                    {"rows": list(result.outliers)},
                )
            )
    if validation is not None:
        vb, va = validation[0].position, validation[1].position
        if vb is not None and va is not None:
            if va.rms >= vb.rms:
                out.append(
                    Check(
                        "validation.worse",
                        "fail",
                        f"on the validation set the calibrated model is worse than the nominal one (RMS "
                        f"{va.rms * 1e3:.3f} mm vs {vb.rms * 1e3:.3f} mm before): do not use it",
                        {"before": vb.rms, "after": va.rms},
                    )
                )
            elif after is not None and va.rms > 5 * after.rms and va.rms > 50e-6:
                out.append(
                    Check(
                        "validation.generalises_poorly",
                        "warn",
                        f"the validation error (RMS {va.rms * 1e3:.3f} mm) is {va.rms / after.rms:.1f}× the fit's: the "
                        "identification poses do not cover the workspace, or the model misses an error source",
                        {"validation_rms": va.rms, "fit_rms": after.rms},
                    )
                )
    out += _weak_direction_checks(result, robot)
    out += _link_change_checks(result)
    if result.dof == 0:
        out.append(
            Check(
                "redundancy",
                "warn",
                "no redundancy: the data have exactly as many independent equations as identified directions, so the "
                "zero residual says nothing about accuracy — measure more configurations and validate on held-out data",
            )
        )
    if not result.fully_identified:
        out.append(
            Check(
                "not_identified",
                "warn",
                "NOT FULLY IDENTIFIED: only the combinations the data determine were updated; the others (listed "
                "below) kept their starting values",
                {"combinations": list(result.unidentifiable)},
            )
        )
    if result.active_bounds:
        out.append(
            Check(
                "bounds",
                "warn",
                f"parameters held on their bounds (no standard error): {', '.join(result.active_bounds)}",
                {"parameters": list(result.active_bounds)},
            )
        )
    return out
