"""Calibration: identify robot parameters from measurements, with an honest statement of what the data determine.

>>> import kinecal
>>> from kinecal.simulate import simulate_positions
>>> nominal = kinecal.Robot.load("kuka_kr6_r700_sixx")
>>> truth = kinecal.Robot.load("kuka_kr6_r700_sixx_icli2020")
>>> result = kinecal.calibrate(nominal, simulate_positions(truth, 80, seed=1))
>>> result.fully_identified, result.error_after.rms < 20e-6
(True, True)
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core
from ._convert import as_float_array, to_bool, to_float, to_int
from .constraints import constraint_args
from .diagnostics import check_units
from .exceptions import DataError, IdentifiabilityError, KinecalError, UnknownParameterError
from .io.measurements import Measurements, model_directions
from .result import CalibrationResult
from .robot import Robot
from .start import FrameOption, PointOption, Start, plan, redundant_with_points

__all__ = ["CalibrationResult", "Calibrator", "calibrate"]

F = npt.NDArray[np.float64]
Method = Literal["lm", "svd", "tikhonov"]
LossName = Literal["squared", "huber", "l1"]


def _point_args(data: Measurements, what: str, offsets: Mapping[str, Any] | None, unknown: bool) -> dict[str, Any]:
    """The several-points-per-pose arrays: point index per row, names (sorted), starting offsets (k, 3)."""
    if data.point_ids is None:
        if offsets is not None:
            raise DataError("`point_offsets` apply to data with a point name per row (`point_ids`, a `point` column)")
        return {}
    n = len(data)
    if len(data.point_ids) != n:
        raise DataError(f"`{what}.point_ids` must have {n} entries (one per row), got {len(data.point_ids)}")
    if data.kind != "position":
        raise DataError(f"`{what}.point_ids`: several points per pose need position data, got {data.kind!r}")
    names, rows, _ = _point_index(data)
    idx = {p: i for i, p in enumerate(names)}
    given = {} if offsets is None else dict(offsets)
    missing = [p for p in names if p not in given]
    if missing and not unknown:
        raise DataError(
            f"no offsets given for point(s) {', '.join(missing)}: pass `point_offsets={{name: (x, y, z)}}` (m, in the "
            "end frame) or `point='unknown'` to identify them"
        )
    extra = sorted(set(given) - set(names))
    if extra:
        raise DataError(f"`point_offsets` names point(s) not in the data: {', '.join(extra)}")
    off = np.zeros((len(names), 3))
    for p, v in given.items():
        a = as_float_array(v, f"point_offsets[{p!r}]").ravel()
        if a.shape != (3,):
            raise DataError(f"`point_offsets[{p!r}]` must be (x, y, z) in metres, got shape {a.shape}")
        off[idx[p]] = a
    return {"point_of_row": rows, "point_names": names, "point_offsets": off}


def _point_index(data: Measurements) -> tuple[list[str], list[int], npt.NDArray[np.intp]]:
    """The data's point names (sorted) and each row's index into them, as a list and as an array. Kept on the data
    object with a copy of the ids it was made from (a list edited in place is seen): every calibration of the same
    data (cross-validation folds, repeated fits) reuses it instead of converting one Python string per row again."""
    ids = data.point_ids
    assert ids is not None
    cached = data.__dict__.get("_point_index")
    if cached is not None and cached[0] == ids:
        return cached[1], cached[2], cached[3]
    names = sorted({str(p) for p in ids})
    idx = {p: i for i, p in enumerate(names)}
    rows = [idx[str(p)] for p in ids]
    arr = np.asarray(rows, dtype=np.intp)
    data.__dict__["_point_index"] = (list(ids), names, rows, arr)
    return names, rows, arr


def _measurement_args(robot: Robot, data: Measurements, what: str) -> dict[str, Any]:
    """The arrays of ``data`` as the core takes them (types converted here; every value is checked in the core)."""
    if not isinstance(data, Measurements):
        raise DataError(f"`{what}` must be kinecal.Measurements (read_measurements_csv or kinecal.simulate)")
    joints = as_float_array(data.joints, f"{what}.joints")
    if joints.ndim != 2:
        raise DataError(f"`{what}.joints` must have shape (n, {robot.n_joints}), got {joints.shape}")
    n = joints.shape[0]
    points = as_float_array(data.points, f"{what}.points")
    if points.ndim != 2:
        raise DataError(f"`{what}.points` must have shape ({n}, 3), got {points.shape}")
    for name, seq in (("sets", data.sets), ("targets", data.targets), ("samples", data.samples)):
        if seq is not None and len(seq) != n:
            raise DataError(f"`{what}.{name}` must have {n} entries (one per row), got {len(seq)}")
    quat = None
    if data.quaternions is not None:
        quat = as_float_array(data.quaternions, f"{what}.quaternions")
        if quat.ndim != 2:
            raise DataError(f"`{what}.quaternions` must have shape ({n}, 4), got {quat.shape}")
    sigma = None if data.sigma is None else as_float_array(data.sigma, f"{what}.sigma").ravel()
    if data.kind in ("relative", "target") and points.shape != (n, 3):
        # these kinds are rearranged here, row by row, before the engine sees them
        raise DataError(f"`{what}.points` must have shape ({n}, 3), got {points.shape}")
    pairs: list[tuple[int, int]] = []
    if data.kind == "relative":
        sets = data.sets or [""] * n
        keep = [k for k in range(1, n) if sets[k] == sets[k - 1]]
        pairs = [(k - 1, k) for k in keep]
        points = np.ascontiguousarray(points[keep])
        if not np.isfinite(points).all():
            raise DataError(f"`{what}.points`: every row but the first of a set needs a finite displacement")
    targets: list[int] = []
    names: list[str] = []
    target_xyz = np.zeros((0, 3))
    if data.kind == "target":
        if data.targets is None:
            raise DataError(f"`{what}.targets` (a target name per row) are required for target measurements")
        names = sorted(set(data.targets))
        idx = {t: i for i, t in enumerate(names)}
        targets = [idx[t] for t in data.targets]
        target_xyz = np.ascontiguousarray(points[[targets.index(i) for i in range(len(names))]])
        if not np.array_equal(target_xyz[targets], points, equal_nan=True):
            raise DataError(f"`{what}.points`: rows naming the same target must give the same coordinates")
    constraint: dict[str, Any] = {}
    if data.kind in ("fixed_point", "plane"):  # constraint measurements (kinecal.constraints)
        constraint = constraint_args(data, what)
        targets, names = constraint.pop("targets"), constraint.pop("target_names")
    return {
        **constraint,
        "kind": data.kind,
        "joints": joints,
        "points": points,
        "quaternions": quat,
        "pairs": pairs,
        "targets": targets,
        "target_xyz": np.ascontiguousarray(target_xyz, dtype=np.float64),
        "target_names": names,
        "sigma": sigma,
        "directions": model_directions(robot, data),
    }


def _located(e: KinecalError, data: Measurements) -> KinecalError:
    """``e`` with the file and line of its data row, when the core named a row and ``data`` came from a file."""
    row = getattr(e, "row", None)
    if isinstance(row, int) and data.kind != "relative" and 0 <= row < len(data.lines):
        return type(e)(f"{data.source}:{data.lines[row]}: {e}")
    return e


def _residual_stats(
    robot: Robot, data: Measurements, what: str, offsets: Mapping[str, Any] | None = None
) -> _core.ResidualStats:
    try:
        args = _measurement_args(robot, data, what)
        args.update(_point_args(data, what, offsets, unknown=False))
        return _core.residual_stats(robot._r, **args)
    except KinecalError as e:
        raise _located(e, data) from None


def _patterns(free: str | Iterable[str] | None, name: str) -> list[str] | None:
    if free is None:
        return None
    if isinstance(free, str):
        return [free]
    try:
        out = list(free)
    except TypeError:
        raise DataError(f"`{name}` must be a name, a pattern or a list of them, got {free!r}") from None
    if not all(isinstance(p, str) for p in out):
        raise DataError(f"`{name}` must contain parameter names or patterns (strings), got {out!r}")
    return out


def _bounds(bounds: Mapping[str, float] | None) -> list[tuple[str, float]] | None:
    if bounds is None:
        return None
    if not isinstance(bounds, Mapping):
        raise DataError(f"`bounds` must be a mapping {{parameter name: bound (SI)}}, got {bounds!r}")
    out = []
    for k, v in bounds.items():
        if not isinstance(k, str):
            raise DataError(f"`bounds`: keys must be parameter names, got {k!r}")
        out.append((k, to_float(v, f"bounds[{k!r}]")))
    return out


def _opt_float(v: object, name: str) -> float | None:
    return None if v is None else to_float(v, name)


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
    repeats: Literal["average", "keep"] = "average",
    frame: FrameOption = "auto",
    point: PointOption = "known",
    point_offsets: Mapping[str, npt.ArrayLike] | None = None,
    payload: tuple[float, npt.ArrayLike] | None = None,
) -> CalibrationResult:
    """Identify the parameters of ``robot`` from ``data``.

    ``method``: ``"lm"`` (Levenberg–Marquardt, default), ``"svd"`` (Hayes' iterative truncated-SVD least squares) or
    ``"tikhonov"`` (damped least squares with λ = ``damping``; ``toward_nominal`` also pulls towards nominal).
    ``free``: names/``*``-patterns of the parameters to identify (default: those the robot marks ``identify``; the
    measurement model's own parameters, e.g. ``target.*`` of unknown target points, can be named too).
    A rank-deficient problem raises :class:`~kinecal.IdentifiabilityError` naming the undetermined combinations,
    unless ``subspace=True``, which confines the update to what the data determine and reports the rest.
    ``rank_rtol``: relative singular-value threshold of the numerical rank (default 1e-5 of the largest, on the
    column-scaled Jacobian); ``hayes_threshold`` uses Hayes' absolute ``n·ε`` instead (perfect data only).
    ``loss``: ``"squared"``, ``"huber"`` (threshold ``huber_k`` robust σ) or ``"l1"``; robust losses report outliers.
    ``bounds``: ``{name: e}`` limits ``|x − nominal| ≤ e`` (SI). ``sigma``/``sigma_orientation``: measurement
    standard deviations (m, rad) if the data do not carry them. ``validate``: a held-out set for before/after
    statistics. ``return_jacobian``: keep the final identification Jacobian in ``result.jac``. ``repeats``:
    ``"average"`` (default) averages repeated configurations of position and target data into one point each (σ/√k),
    ``"keep"`` fits every row (the degrees of freedom then overstate what the data say).

    Measurements in an instrument frame: ``frame="auto"`` (default) registers the nominal predictions onto the
    measurements when they are far apart and starts the base frame from that (kinecal.start); ``"unknown"`` always
    does, ``"known"`` never. ``point="unknown"`` identifies the measured point's offset too (the tool's x, y, z, or
    the offsets of named points); ``point_offsets`` gives the starting offsets of named points (data with a
    ``point_ids`` per row: several points per pose), in the end frame, metres. With a registered frame or unknown
    points, the frame and points are fitted first, then the full model (``result.start`` says what was done).

    ``payload = (mass, (x, y, z))``: the load ``data`` (and ``validate``) were measured with, kg and m in the flange
    frame, for a robot with masses (joint compliance ``jN.c``); default: the robot file's ``[payload]``.

    Every value is checked by the engine; errors about a data row name the file and line it came from. The result
    carries the checks of docs/diagnostics.md (``result.checks``, ``result.verdict``); a failed check means the
    result must not be used as it is, even though the solver converged.
    """
    if not isinstance(robot, Robot):
        from .delta import DeltaRobot

        if isinstance(robot, DeltaRobot):
            raise DataError("`robot` is a Delta robot: calibrate it with kinecal.delta.calibrate (docs/delta.md)")
        raise DataError("`robot` must be a kinecal.Robot")
    for name, v in (("method", method), ("loss", loss), ("repeats", repeats), ("frame", frame), ("point", point)):
        if not isinstance(v, str):
            raise DataError(f"`{name}` must be a name, got {v!r}")
    if payload is not None:
        if not (isinstance(payload, tuple | list) and len(payload) == 2):
            raise DataError(f"`payload` must be (mass, (x, y, z)), got {payload!r}")
        robot = robot.with_payload(payload[0], payload[1])
    args = _measurement_args(robot, data, "data")
    if point not in ("known", "unknown"):
        raise DataError(f'`point` must be "known" or "unknown", got {point!r}')
    args.update(_point_args(data, "data", point_offsets, unknown=point == "unknown"))
    stated_sigma = sigma is not None or data.sigma is not None
    sigma_value = _opt_float(sigma, "sigma")
    options: dict[str, Any] = {
        "method": method,
        "subspace": to_bool(subspace, "subspace"),
        "rank_rtol": _opt_float(rank_rtol, "rank_rtol"),
        "hayes_threshold": to_bool(hayes_threshold, "hayes_threshold"),
        "loss": loss,
        "huber_k": to_float(huber_k, "huber_k"),
        "bounds": _bounds(bounds),
        "damping": to_float(damping, "damping"),
        "toward_nominal": to_bool(toward_nominal, "toward_nominal"),
        "free": _patterns(free, "free"),
        "sigma_position": sigma_value,
        "sigma_orientation": _opt_float(sigma_orientation, "sigma_orientation"),
        "max_iterations": to_int(max_iterations, "max_iterations"),
        "return_jacobian": to_bool(return_jacobian, "return_jacobian"),
        "repeats": repeats,
    }
    user_robot = robot
    free_source = "the `free` argument" if options["free"] is not None else None
    robot, start, args = _start(robot, data, args, options, frame=frame, point=point)
    if free_source is None:
        free_source = robot.identify_source
        if point == "unknown" and args.get("point_names"):
            free_source += ", with the offsets of the measured points (point.*)"
    try:
        native = _core.identify(robot._r, **args, **options)
    except KinecalError as e:
        located = _located(e, data)
        if isinstance(e, UnknownParameterError) and "`base." in str(e) and "base.x" not in user_robot.parameter_names:
            raise UnknownParameterError(
                f"{e}. The robot has no base frame: pass frame='unknown' (command line: --frame unknown) to add one "
                "started from the data, or give the robot a [base] table"
            ) from None
        if isinstance(e, UnknownParameterError) and re.search(r"`j[^`]*\.(b|h[^`]*)`", str(e)):
            raise UnknownParameterError(
                f"{e}. Backlash (jN.b) and periodic joint errors (jN.h{{h}}s/c) exist only where declared: use "
                "Robot.with_backlash() / Robot.with_periodic_errors(harmonics=(1, 2)), or `backlash = 0` / "
                "`harmonics = [1, 2]` on the joints of the robot file"
            ) from None
        if (
            isinstance(e, UnknownParameterError)
            and re.search(r"`j[^`]*\.c`", str(e))
            and not any(n.endswith(".c") for n in user_robot.parameter_names)
        ):
            raise UnknownParameterError(
                f"{e}. Joint compliances (jN.c) exist only on a robot with masses: give the links `mass` and `com` "
                "(and the load a [payload] table) in the robot file (docs/formats.md, 'Masses and joint compliance'), "
                "e.g. as the built-in kuka_kr6_r700_sixx does"
            ) from None
        hints = [c.message for c in check_units(user_robot, data) if c.level == "fail"]
        if hints and not isinstance(e, DataError):
            raise type(e)(f"{located}\nLikely cause: {'; '.join(hints)}") from None
        raise located from None
    rigid = data.kind == "fixed_point" or (data.kind == "plane" and args.get("unknown_planes"))
    base_free = [n for n in native.free if n.startswith("base.")] if rigid else []
    if base_free:
        # unknown points or planes move with the robot: the base frame is null at a consistent solution, even where
        # the nominal model's misfit makes its rotations look determined (the subspace would fit them to the misfit)
        raise IdentifiabilityError(
            f"the base frame is not determined by {data.kind} data ({', '.join(base_free)}): the points touched are "
            "unknown, so moving the whole robot moves them with it; measure a known point or give the base frame"
        )
    result_robot = Robot(robot._r.with_values(native.x[: len(robot.parameter_names)]))
    validation = None
    if validate is not None:
        offsets = _identified_offsets(native, args)
        validation = (
            _residual_stats(robot, validate, "validate", offsets),
            _residual_stats(result_robot, validate, "validate", offsets),
        )
    return CalibrationResult(
        native, robot, result_robot, validation, data, stated_sigma, start, free_source, validation_data=validate
    )


def _identified_offsets(native: _core.Identification, args: Mapping[str, Any]) -> dict[str, F] | None:
    names = args.get("point_names") or []
    if not names:
        return None
    table = native.parameters
    x = native.x
    return {p: np.array([x[table.index(f"point.{p}.{a}")] for a in "xyz"]) for p in names}


def _start(
    robot: Robot,
    data: Measurements,
    args: dict[str, Any],
    options: dict[str, Any],
    *,
    frame: FrameOption,
    point: PointOption,
) -> tuple[Robot, Start | None, dict[str, Any]]:
    """The robot and data arguments the full fit starts from (kinecal.start): a registered instrument frame, and the
    frame and point offsets fitted alone first when they are unknown."""
    points = args.get("point_names") or []
    if point == "unknown" and not points:
        if "tool.x" not in robot.parameter_names:
            robot = robot.with_tool((0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        robot = robot.with_identify(
            sorted(set(robot.identify) | {"tool.x", "tool.y", "tool.z"}),
            f"{robot.identify_source}, with the measured point's offset (tool.x, tool.y, tool.z)",
        )
    start: Start | None = None
    if data.kind in ("position", "pose") and args["joints"].ndim == 2 and len(args["joints"]) >= 3:
        pr = _point_index(data)[2] if points else None
        robot, start = plan(robot, args["joints"], args["points"], frame, pr, args.get("point_offsets"))
    if frame == "unknown" and start is None and data.kind not in ("position", "pose"):
        raise DataError("`frame='unknown'` needs position or pose data with at least three configurations")
    stage_free = []
    if start is not None:
        stage_free.append("base.*")
    if point == "unknown":
        stage_free += ["point.*"] if points else ["tool.x", "tool.y", "tool.z"]
    notes: list[str] = []
    if options["free"] is None:
        free = list(robot.identify)
        if point == "unknown":
            held = set(redundant_with_points(robot)) - ({"tool.x", "tool.y", "tool.z"} if not points else set())
            dropped = [p for p in free if p in held]
            free = [p for p in free if p not in held] + (["point.*"] if points else [])
            if dropped:
                notes.append(
                    f"{', '.join(dropped)} held fixed: with the measured point(s) unknown they move the points as a "
                    "change of the points' offsets does"
                )
        options["free"] = free
    elif start is not None and not any(p.startswith("base") for p in options["free"]):
        options["free"] = list(options["free"]) + ["base.*"]
    if not stage_free:
        return robot, start, args
    stage = _core.identify(robot._r, **args, **{**options, "free": stage_free, "subspace": True, "max_iterations": 200})
    n = len(robot.parameter_names)
    robot = Robot(robot._r.with_values(stage.x[:n]))
    if points:
        args = {
            **args,
            "point_offsets": np.array(
                [[stage.x[stage.parameters.index(f"point.{p}.{a}")] for a in "xyz"] for p in points]
            ),
        }
    info = start or Start("given")
    after = stage.residuals_after.position
    start = Start(
        info.frame,
        info.registration_rms,
        info.nominal_rms,
        info.frame_values,
        stage_rms=None if after is None else after.rms,
        stage_iterations=stage.iterations,
        notes=[*info.notes, *notes, f"fitted {', '.join(stage_free)} alone first ({stage.iterations} iterations)"],
    )
    return robot, start, args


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
