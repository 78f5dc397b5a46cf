"""Calibration: identify robot parameters from measurements, with an honest statement of what the data determine.

>>> import kinecal
>>> from kinecal.simulate import simulate_positions
>>> nominal = kinecal.Robot.load("kuka_kr6_r700_sixx")
>>> truth = kinecal.Robot.load("kuka_kr6_r700_sixx_seed004_identified")
>>> result = kinecal.calibrate(nominal, simulate_positions(truth, 80, seed=1))
>>> result.success, result.error_after.rms < 20e-6
(True, True)
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core
from .exceptions import DataError
from .io.measurements import Measurements
from .robot import Robot, as_float_array

__all__ = ["ErrorStats", "Identifiability", "CalibrationResult", "Calibrator", "calibrate", "error_stats"]

F = npt.NDArray[np.float64]
Method = Literal["lm", "svd", "tikhonov"]
LossName = Literal["squared", "huber", "l1"]


@dataclass(frozen=True)
class ErrorStats:
    """Statistics of per-point error norms (metres for positions, radians for orientations)."""

    n: int
    mean: float
    rms: float
    max: float
    std: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> ErrorStats | None:
        return None if d is None else cls(int(d["n"]), d["mean"], d["rms"], d["max"], d["std"])

    def to_dict(self) -> dict[str, float]:
        return {"n": self.n, "mean": self.mean, "rms": self.rms, "max": self.max, "std": self.std}


def error_stats(norms: npt.ArrayLike) -> ErrorStats:
    """Mean, RMS, max and sample standard deviation of error norms."""
    v = np.asarray(norms, dtype=float).ravel()
    if v.size == 0:
        raise DataError("`norms` is empty")
    std = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return ErrorStats(int(v.size), float(v.mean()), float(np.sqrt((v**2).mean())), float(v.max()), std)


@dataclass(frozen=True)
class Identifiability:
    """What the data can determine, from the SVD and pivoted QR of the column-scaled identification Jacobian.

    Columns are scaled to unit Euclidean norm (after weighting rows by 1/σ), so singular values compare parameter
    directions, not units; ``column_scale`` holds the norms.
    """

    parameter_names: list[str]
    column_scale: list[float]
    singular_values: list[float]
    condition_number: float
    rank: int
    n_params: int
    n_equations: int
    threshold: float
    threshold_rule: str
    null_directions: list[str]
    """Combinations the data cannot determine, in words (e.g. ``"j6.alpha"``)."""
    weak_directions: list[str]
    base_parameters: list[str]
    dropped: list[str]
    """Each parameter left out of the base set, and what it is (nearly) a combination of, in words."""

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Identifiability:
        # Lists are copied: the native layer shares one list of names between entries.
        kw: dict[str, Any] = {k: list(v) if isinstance(v := d[k], list) else v for k in cls.__dataclass_fields__}
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class CalibrationResult:
    """The outcome of :func:`calibrate`, modelled on scipy's ``OptimizeResult``. Frozen."""

    robot: Robot
    """The calibrated robot (nominal values kept; ``robot.values_as_nominal()`` to save it as a new nominal)."""
    x: F
    """All parameter values after identification (SI, chain order; fixed ones unchanged)."""
    parameter_names: list[str]
    parameter_units: list[str]
    nominal: F
    initial: F
    std: F
    """Standard error of every parameter (NaN for fixed or not individually identifiable ones)."""
    free: list[str]
    covariance: F
    """Covariance of the free parameters (order of ``free``) on the identifiable subspace; NaN rows/columns for
    parameters that are not individually identifiable."""
    correlation: F
    identifiable: list[bool]
    """Per free parameter: individually determined by the data."""
    success: bool
    status: str
    message: str
    method: str
    loss: str
    nit: int
    rank: int
    singular_values: F
    fully_identified: bool
    unidentifiable: list[str]
    identifiability_before: Identifiability
    identifiability_after: Identifiability
    error_before: ErrorStats | None
    error_after: ErrorStats | None
    orientation_before: ErrorStats | None
    orientation_after: ErrorStats | None
    sigma2: float
    dof: int
    cost: float
    outliers: list[int]
    active_bounds: list[str]
    residuals: F | None = None
    """Final residuals ``measured − predicted`` (unweighted, SI), stacked per measurement."""
    jac: F | None = None
    """Final Jacobian ``∂predicted/∂x`` of the free parameters (columns in the order of ``free``), if requested."""
    warnings: list[str] = field(default_factory=list)
    """Plain-language cautions about the result (e.g. no redundancy, parameters on bounds)."""
    validation_before: ErrorStats | None = None
    validation_after: ErrorStats | None = None
    validation_orientation_before: ErrorStats | None = None
    validation_orientation_after: ErrorStats | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def parameter_table(self, length_unit: str = "mm", angle_unit: str = "deg") -> str:
        """Free parameters: nominal, identified, change and standard error, in the given units."""
        ls = 1e3 if length_unit == "mm" else 1.0
        aus = 180 / math.pi if angle_unit == "deg" else 1.0
        lines = [f"{'parameter':<12} {'unit':>4} {'nominal':>14} {'identified':>14} {'change':>11} {'std error':>10}"]
        index = {n: i for i, n in enumerate(self.parameter_names)}
        for name, ident in zip(self.free, self.identifiable, strict=True):
            i = index[name]
            u = self.parameter_units[i]
            s, shown = {"m": (ls, length_unit), "rad": (aus, angle_unit), "1": (1.0, "")}[u]
            se = "not ident." if not ident else ("—" if math.isnan(self.std[i]) else f"{self.std[i] * s:.2e}")
            lines.append(
                f"{name:<12} {shown:>4} {self.nominal[i] * s:>14.5f} {self.x[i] * s:>14.5f} "
                f"{(self.x[i] - self.initial[i]) * s:>+11.5f} {se:>10}"
            )
        return "\n".join(lines)

    def error_table(self, length_unit: str = "mm") -> str:
        """Before/after position-error statistics (mean, RMS, max, std) of the identification and validation sets."""
        ls = 1e3 if length_unit == "mm" else 1.0
        rows = [("identification", self.error_before, self.error_after)]
        if self.validation_before is not None:
            rows.append(("validation", self.validation_before, self.validation_after))
        u = length_unit
        out = [f"{'position error':<26} {'n':>5} {'mean ' + u:>10} {'RMS ' + u:>10} {'max ' + u:>10} {'std ' + u:>10}"]
        for label, before, after in rows:
            for tag, st in (("before", before), ("after", after)):
                if st is not None:
                    out.append(
                        f"{label + ' ' + tag:<26} {st.n:>5} {st.mean * ls:>10.4f} {st.rms * ls:>10.4f} "
                        f"{st.max * ls:>10.4f} {st.std * ls:>10.4f}"
                    )
        return "\n".join(out)

    def summary(self) -> str:
        """Everything a report needs, as text."""
        parts = [self.message]
        parts += [f"WARNING: {w}" for w in self.warnings]
        parts += ["", self.error_table(), "", self.parameter_table()]
        if self.unidentifiable:
            parts += ["", "Not determined by the data:"] + [f"  - {u}" for u in self.unidentifiable]
        ia = self.identifiability_after
        parts += [
            "",
            f"rank {ia.rank} of {ia.n_params} parameters, {ia.n_equations} equations; condition number "
            f"{ia.condition_number:.3g} (columns scaled to unit norm)",
        ]
        return "\n".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """The result as plain data: the ``result.json`` format of docs/formats.md."""

        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)

        def st(s: ErrorStats | None) -> dict[str, float] | None:
            return None if s is None else s.to_dict()

        free = set(self.free)
        params = []
        for i, n in enumerate(self.parameter_names):
            params.append(
                {
                    "name": n,
                    "unit": self.parameter_units[i],
                    "nominal": float(self.nominal[i]),
                    "initial": float(self.initial[i]),
                    "identified": float(self.x[i]),
                    "std_error": num(float(self.std[i])),
                    "free": n in free,
                    "identifiable": n in free and self.identifiable[self.free.index(n)],
                }
            )
        return {
            "format": "kinecal-calibration-result",
            "version": 1,
            "robot": self.robot.name,
            "units": "SI (m, rad)",
            "solver": {
                "method": self.method,
                "loss": self.loss,
                "iterations": self.nit,
                "status": self.status,
                "success": self.success,
                "message": self.message,
                "warnings": self.warnings,
                "sigma2": num(self.sigma2),
                "dof": self.dof,
                "cost": self.cost,
                "outliers": self.outliers,
                "active_bounds": self.active_bounds,
            },
            "parameters": params,
            "covariance": {
                "parameters": self.free,
                "matrix": [[num(v) for v in row] for row in self.covariance.tolist()],
                "correlation": [[num(v) for v in row] for row in self.correlation.tolist()],
            },
            "identifiability": {
                "before": self.identifiability_before.to_dict(),
                "after": self.identifiability_after.to_dict(),
                "fully_identified": self.fully_identified,
                "unidentifiable": self.unidentifiable,
            },
            "residuals": {
                "identification": {
                    "position_before": st(self.error_before),
                    "position_after": st(self.error_after),
                    "orientation_before": st(self.orientation_before),
                    "orientation_after": st(self.orientation_after),
                },
                "validation": None
                if self.validation_before is None
                else {
                    "position_before": st(self.validation_before),
                    "position_after": st(self.validation_after),
                    "orientation_before": st(self.validation_orientation_before),
                    "orientation_after": st(self.validation_orientation_after),
                },
            },
        }

    def save_json(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_dict` as JSON (atomically: a temporary file, then a rename). Non-finite numbers (an
        infinite condition number, a missing standard error) are written as ``null``."""
        text = json.dumps(_finite(self.to_dict()), indent=2, allow_nan=False) + "\n"
        tmp = os.fspath(path) + ".tmp"
        try:
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)


def _finite(v: Any) -> Any:
    """``v`` with every non-finite float replaced by ``None`` (JSON has no NaN or infinity)."""
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def _poses(points: F, quaternions: F) -> F:
    """(n, 16) row-major 4 × 4 poses from positions and unit quaternions (w, x, y, z)."""
    w, x, y, z = (quaternions[:, k] for k in range(4))
    t = np.zeros((len(points), 4, 4))
    t[:, 0, 0] = 1 - 2 * (y * y + z * z)
    t[:, 0, 1] = 2 * (x * y - w * z)
    t[:, 0, 2] = 2 * (x * z + w * y)
    t[:, 1, 0] = 2 * (x * y + w * z)
    t[:, 1, 1] = 1 - 2 * (x * x + z * z)
    t[:, 1, 2] = 2 * (y * z - w * x)
    t[:, 2, 0] = 2 * (x * z - w * y)
    t[:, 2, 1] = 2 * (y * z + w * x)
    t[:, 2, 2] = 1 - 2 * (x * x + y * y)
    t[:, :3, 3] = points
    t[:, 3, 3] = 1.0
    return np.ascontiguousarray(t.reshape(-1, 16))


def _data_args(robot: Robot, data: Measurements, what: str) -> dict[str, Any]:
    if not isinstance(data, Measurements):
        raise DataError(f"`{what}` must be kinecal.io.Measurements (read_measurements_csv or kinecal.simulate)")
    if data.kind not in ("position", "pose", "target", "relative"):
        raise DataError(f"`{what}.kind` must be position, pose, target or relative, got {data.kind!r}")
    joints = as_float_array(data.joints, f"{what}.joints")
    if joints.ndim != 2 or joints.shape[1] != robot.n_joints:
        raise DataError(f"`{what}.joints` must have shape (n, {robot.n_joints}), got {joints.shape}")
    n = joints.shape[0]
    if n == 0:
        raise DataError(f"`{what}` has no measurements")
    if not np.isfinite(joints).all():
        raise DataError(f"`{what}.joints` must be finite")
    pts = as_float_array(data.points, f"{what}.points")
    if pts.shape != (n, 3):
        raise DataError(f"`{what}.points` must have shape ({n}, 3), got {pts.shape}")
    for name, seq in (("sets", data.sets), ("targets", data.targets), ("samples", data.samples)):
        if seq is not None and len(seq) != n:
            raise DataError(f"`{what}.{name}` must have {n} entries (one per row), got {len(seq)}")
    if data.sigma is not None:
        sig = as_float_array(data.sigma, f"{what}.sigma")
        if sig.shape != (n,) or not (np.isfinite(sig).all() and (sig > 0).all()):
            raise DataError(f"`{what}.sigma` must be {n} positive finite values, got shape {sig.shape}")
    if data.kind == "pose":
        if data.quaternions is None:
            raise DataError(f"`{what}.quaternions` are required for pose measurements")
        quat = as_float_array(data.quaternions, f"{what}.quaternions")
        if quat.shape != (n, 4):
            raise DataError(f"`{what}.quaternions` must have shape ({n}, 4), got {quat.shape}")
        norms = np.linalg.norm(quat, axis=1)
        if not (np.isfinite(norms).all() and np.allclose(norms, 1.0, atol=1e-6)):
            raise DataError(f"`{what}.quaternions` must be unit quaternions (w, x, y, z)")
    if data.kind == "target" and data.targets is None:
        raise DataError(f"`{what}.targets` (a target name per row) are required for target measurements")
    if data.kind in ("position", "pose", "target") and not np.isfinite(pts).all():
        raise DataError(f"`{what}.points` must be finite")
    pairs: list[tuple[int, int]] = []
    points = pts
    if data.kind == "relative":
        sets = data.sets or [""] * n
        keep = []
        for k in range(1, n):
            if sets[k] == sets[k - 1]:
                pairs.append((k - 1, k))
                keep.append(k)
        points = np.ascontiguousarray(points[keep])
        if not np.isfinite(points).all():
            raise DataError(f"`{what}.points`: every row but the first of a set needs a finite displacement")
    targets: list[int] = []
    target_xyz = np.zeros((0, 3))
    if data.kind == "target":
        names = sorted(set(data.targets or []))
        idx = {t: i for i, t in enumerate(names)}
        targets = [idx[t] for t in data.targets or []]
        target_xyz = np.array([pts[targets.index(i)] for i in range(len(names))]).reshape(-1, 3)
        if not np.array_equal(target_xyz[targets], pts):
            raise DataError(f"`{what}.points`: rows naming the same target must give the same coordinates")
    return {
        "kind": data.kind,
        "joints": joints,
        "points": points,
        "poses": None if data.kind != "pose" or data.quaternions is None else _poses(pts, data.quaternions),
        "pairs": pairs,
        "targets": targets,
        "target_xyz": np.ascontiguousarray(target_xyz, dtype=np.float64),
        "sigma": None if data.sigma is None else np.ascontiguousarray(data.sigma, dtype=np.float64),
    }


def _stats_pair(robot_before: Robot, robot_after: Robot, data: Measurements) -> tuple[Any, ...]:
    args = _data_args(robot_before, data, "validate")
    before = _core.residual_stats(robot_before._r, **args)
    after = _core.residual_stats(robot_after._r, **args)
    return (
        ErrorStats.from_dict(before["position"]),
        ErrorStats.from_dict(after["position"]),
        ErrorStats.from_dict(before["orientation"]),
        ErrorStats.from_dict(after["orientation"]),
    )


def calibrate(
    robot: Robot,
    data: Measurements,
    *,
    method: Method = "lm",
    validate: Measurements | None = None,
    free: str | Iterable[str] | None = None,
    subspace: bool = False,
    rank_rtol: float | None = None,
    hayes_threshold: bool = False,
    loss: LossName = "squared",
    huber_k: float = 1.5,
    bounds: Mapping[str, float] | None = None,
    damping: float = 1e-6,
    toward_nominal: bool = False,
    sigma: float | None = None,
    sigma_orientation: float | None = None,
    max_iterations: int = 100,
    return_jacobian: bool = False,
) -> CalibrationResult:
    """Identify the parameters of ``robot`` from ``data``.

    ``method``: ``"lm"`` (Levenberg–Marquardt, default), ``"svd"`` (Hayes' iterative truncated-SVD least squares) or
    ``"tikhonov"`` (damped least squares with λ = ``damping``; ``toward_nominal`` also pulls towards nominal).
    ``free``: names/``*``-patterns of the parameters to identify (default: those the robot marks ``identify``).
    A rank-deficient problem raises :class:`~kinecal.IdentifiabilityError` naming the undetermined combinations,
    unless ``subspace=True``, which confines the update to what the data determine and reports the rest.
    ``rank_rtol``: relative singular-value threshold of the numerical rank (default 1e-5 of the largest, on the
    column-scaled Jacobian); ``hayes_threshold`` uses Hayes' absolute ``n·ε`` instead (perfect data only).
    ``loss``: ``"squared"``, ``"huber"`` (threshold ``huber_k`` robust σ) or ``"l1"``; robust losses report outliers.
    ``bounds``: ``{name: e}`` limits ``|x − nominal| ≤ e`` (SI). ``sigma``/``sigma_orientation``: measurement
    standard deviations (m, rad) if the data do not carry them. ``validate``: a held-out set for before/after
    statistics. ``return_jacobian``: keep the final identification Jacobian in ``result.jac``.
    """
    if not isinstance(robot, Robot):
        raise DataError("`robot` must be a kinecal.Robot")
    args = _data_args(robot, data, "data")
    names = robot.parameter_names
    free_idx = None if free is None else robot.select(free)
    if method not in ("lm", "svd", "tikhonov"):
        raise DataError(f'`method` must be "lm", "svd" or "tikhonov", got {method!r}')
    if loss not in ("squared", "huber", "l1"):
        raise DataError(f'`loss` must be "squared", "huber" or "l1", got {loss!r}')
    if not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1:
        raise DataError(f"`max_iterations` must be a positive integer, got {max_iterations!r}")
    for nm, val in (("rank_rtol", rank_rtol), ("sigma", sigma), ("sigma_orientation", sigma_orientation)):
        if val is not None and not (isinstance(val, (int, float, np.floating)) and math.isfinite(val) and val > 0):
            raise DataError(f"`{nm}` must be a positive number, got {val!r}")
    if rank_rtol is not None and not rank_rtol < 1:
        raise DataError(f"`rank_rtol` must be below 1, got {rank_rtol}")
    for nm, val in (("huber_k", huber_k), ("damping", damping)):
        if not (isinstance(val, (int, float, np.floating)) and math.isfinite(val) and val > 0):
            raise DataError(f"`{nm}` must be a positive number, got {val!r}")
    bvec = None
    if bounds is not None:
        mask = robot._r.identify_mask
        free_set = set(free_idx if free_idx is not None else [i for i, f in enumerate(mask) if f])
        index = {n: i for i, n in enumerate(names)}
        bvec = np.full(len(names), np.inf)
        for k, v in bounds.items():
            if k not in index:
                raise DataError(f"`bounds`: unknown parameter `{k}`")
            if index[k] not in free_set:
                raise DataError(f"`bounds`: `{k}` is not identified (fixed parameters cannot be bounded)")
            try:
                e = float(v)
            except (TypeError, ValueError):
                raise DataError(f"`bounds[{k!r}]` must be a number, got {v!r}") from None
            if not (e >= 0 and math.isfinite(e)):
                raise DataError(f"`bounds[{k!r}]` must be finite and ≥ 0, got {v!r}")
            bvec[index[k]] = e
    options: dict[str, Any] = {
        "method": method,
        "subspace": bool(subspace),
        "rank_rtol": rank_rtol,
        "hayes_threshold": bool(hayes_threshold),
        "loss": loss,
        "huber_k": float(huber_k),
        "bounds": bvec,
        "damping": float(damping),
        "toward_nominal": bool(toward_nominal),
        "free": free_idx,
        "sigma_position": sigma,
        "sigma_orientation": sigma_orientation,
        "max_iterations": int(max_iterations),
        "return_jacobian": bool(return_jacobian),
    }
    raw = _core.identify(robot._r, **args, **options)
    x = np.asarray(raw["x"], dtype=float)
    calibrated = Robot(robot._r.with_values(x))  # finite by construction: no re-validation
    extra: dict[str, Any] = {}
    vb = va = vob = voa = None
    if validate is not None:
        vb, va, vob, voa = _stats_pair(robot, calibrated, validate)
    return CalibrationResult(
        robot=calibrated,
        x=x,
        parameter_names=names,
        parameter_units=robot.parameter_units,
        nominal=robot.nominal,
        initial=robot.values,
        std=np.asarray(raw["std"], dtype=float),
        free=list(raw["free"]),
        covariance=np.asarray(raw["covariance"], dtype=float),
        correlation=np.asarray(raw["correlation"], dtype=float),
        identifiable=raw["identifiable"],
        success=raw["success"],
        status=raw["status"],
        message=raw["message"],
        method=raw["method"],
        loss=raw["loss"],
        nit=raw["iterations"],
        rank=raw["after"]["rank"],
        singular_values=np.asarray(raw["after"]["singular_values"], dtype=float),
        fully_identified=raw["fully_identified"],
        unidentifiable=raw["unidentifiable"],
        identifiability_before=Identifiability.from_dict(raw["before"]),
        identifiability_after=Identifiability.from_dict(raw["after"]),
        error_before=ErrorStats.from_dict(raw["residuals_before"]["position"]),
        error_after=ErrorStats.from_dict(raw["residuals_after"]["position"]),
        orientation_before=ErrorStats.from_dict(raw["residuals_before"]["orientation"]),
        orientation_after=ErrorStats.from_dict(raw["residuals_after"]["orientation"]),
        sigma2=raw["sigma2"],
        dof=raw["dof"],
        cost=raw["cost"],
        outliers=raw["outliers"],
        active_bounds=raw["active_bounds"],
        validation_before=vb,
        validation_after=va,
        validation_orientation_before=vob,
        validation_orientation_after=voa,
        residuals=np.asarray(raw["residuals"], dtype=float),
        jac=None if raw["jac"] is None else np.asarray(raw["jac"], dtype=float),
        warnings=_warnings(raw),
        extra=extra,
    )


def _warnings(raw: Mapping[str, Any]) -> list[str]:
    out = []
    if raw["dof"] == 0:
        out.append(
            "no redundancy: the data have exactly as many independent equations as identified directions, so the "
            "zero residual says nothing about accuracy; measure more configurations and validate on held-out data"
        )
    if not raw["fully_identified"]:
        out.append(
            "not fully identified: only the combinations the data determine were updated; the others (listed "
            "below) kept their starting values"
        )
    if raw["active_bounds"]:
        out.append(f"parameters held on their bounds (no standard error): {', '.join(raw['active_bounds'])}")
    return out


class Calibrator:
    """Estimator-style front end of :func:`calibrate`: the robot and options in ``__init__`` (not validated there),
    ``fit(data)`` validates and runs, fitted state has a trailing underscore (``result_``, ``robot_``).

    >>> from kinecal import demo
    >>> nominal, ident, valid = demo.datasets()
    >>> Calibrator(nominal, method="lm").fit(ident, validate=valid).result_.fully_identified
    True
    """

    def __init__(self, robot: Robot, **options: Any) -> None:
        self.robot = robot
        self.options = options

    def fit(self, data: Measurements, validate: Measurements | None = None) -> Calibrator:
        self.result_ = calibrate(self.robot, data, validate=validate, **self.options)
        self.robot_ = self.result_.robot
        return self
