"""The result of a calibration: the engine's typed result, the calibrated robot, validation statistics, and their
presentation — the text summary, the result JSON (docs/formats.md) and warnings in plain words."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _core
from .diagnostics import Check, check_result, check_start, check_units, repeats_check, verdict
from .exceptions import DataError
from .io.csvfile import write_text_atomic
from .io.measurements import Measurements
from .robot import Robot
from .start import Start

if TYPE_CHECKING:
    from .delta.robot import DeltaRobot

__all__ = [
    "CalibrationResult",
    "SavedResult",
    "load_result",
    "RESULT_FORMAT_VERSION",
    "identifiability_dict",
    "norm_stats_dict",
]

F = npt.NDArray[np.float64]

#: Version of the result JSON layout (docs/formats.md).
RESULT_FORMAT_VERSION = 2


class CalibrationResult:
    """The outcome of :func:`calibrate`, modelled on scipy's ``OptimizeResult`` (read-only).

    It wraps the engine's typed result (``native``, a ``kinecal._core.Identification``) and adds the calibrated
    robot, the validation statistics and the presentation: :meth:`summary`, :meth:`to_dict` (the result JSON of
    docs/formats.md) and :meth:`save_json`.
    """

    __slots__ = (
        "native",
        "robot",
        "nominal_robot",
        "validation_before",
        "validation_after",
        "jac",
        "_data",
        "_stated_sigma",
        "_checks",
        "validation_data",
        "start",
        "free_source",
        "_pose_errors",
        "_extra_checks",
    )

    native: _core.Identification
    robot: Robot | DeltaRobot
    """The calibrated robot (nominal values kept; ``robot.values_as_nominal()`` to save it as a new nominal)."""
    nominal_robot: Robot | DeltaRobot
    """The robot the calibration started from."""
    validation_before: _core.ResidualStats | None
    """Residual statistics of the starting robot on the validation set, if one was given."""
    validation_after: _core.ResidualStats | None
    _data: Measurements | None
    _stated_sigma: bool
    _checks: list[Check] | None
    validation_data: Measurements | None
    """The validation set, if one was given (its per-point errors go into the result JSON's ``data`` section)."""
    free_source: str
    """Which parameters were identified and why, in words: the `free` argument, or the robot's identify set and
    where it comes from (a robot file's [identify] table, the default set, …)."""
    start: Start | None
    """How the fit was started from an instrument frame (registration, frame and points first), if it was."""
    _pose_errors: tuple[_core.ResidualStats, _core.ResidualStats] | None
    _extra_checks: tuple[Check, ...]
    jac: F | None
    """Final Jacobian ``∂predicted/∂x`` of the free parameters (columns in the order of ``free``), if requested."""

    def __init__(
        self,
        native: _core.Identification,
        nominal_robot: Robot | DeltaRobot,
        robot: Robot | DeltaRobot,
        validation: tuple[_core.ResidualStats, _core.ResidualStats] | None,
        data: Measurements | None = None,
        stated_sigma: bool = False,
        start: Start | None = None,
        free_source: str = "",
        validation_data: Measurements | None = None,
        *,
        pose_errors: tuple[_core.ResidualStats, _core.ResidualStats] | None = None,
        extra_checks: Sequence[Check] = (),
    ) -> None:
        """``pose_errors``: position/orientation errors of the starting and the calibrated robot on the
        identification data, for models whose fitted residuals are not pose errors (the Delta robot's closure
        equations); they then stand in ``error_before``/``error_after``. ``extra_checks``: findings of the caller
        (e.g. model-specific unit checks and notes), listed first."""
        set_ = object.__setattr__
        set_(self, "native", native)
        set_(self, "nominal_robot", nominal_robot)
        set_(self, "robot", robot)
        set_(self, "validation_before", None if validation is None else validation[0])
        set_(self, "validation_after", None if validation is None else validation[1])
        set_(self, "jac", native.jac)
        set_(self, "_data", data)
        set_(self, "_stated_sigma", stated_sigma)
        set_(self, "_checks", None)
        set_(self, "validation_data", validation_data)
        set_(self, "start", start)
        set_(self, "free_source", free_source)
        set_(self, "_pose_errors", pose_errors)
        set_(self, "_extra_checks", tuple(extra_checks))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("CalibrationResult is read-only")

    @property
    def checks(self) -> list[Check]:
        """What the checks of docs/diagnostics.md found (units, repeats, χ², outliers, validation, weak directions,
        implausible changes, …); computed when first asked for (they cost more than a small fit)."""
        if self._checks is None:
            found: list[Check] = list(self._extra_checks)
            if self._data is not None and isinstance(self.nominal_robot, Robot):
                found += check_units(self.nominal_robot, self._data)
            rep = self.native.repeats
            if rep is not None:
                found.append(repeats_check(rep))
            validation = None
            if self.validation_before is not None and self.validation_after is not None:
                validation = (self.validation_before, self.validation_after)
            if self.start is not None:
                found += check_start(self.start)
            found += check_result(self, self.nominal_robot, stated_sigma=self._stated_sigma, validation=validation)
            object.__setattr__(self, "_checks", found)
        return list(self._checks or [])

    @property
    def data_rows(self) -> list[int]:
        """For each point of the fit, the 0-based row of the data it came from (repeated configurations are averaged
        into one point, shown at their first row)."""
        return self.native.data_rows

    @property
    def verdict(self) -> str:
        """``"fail"`` (a check says the result must not be used as it is), ``"warn"`` or ``"pass"``."""
        return verdict(self.checks)

    @property
    def success(self) -> bool:
        """Whether no check failed (``verdict != "fail"``): the solver converging is not enough."""
        return self.verdict != "fail"

    @property
    def warnings(self) -> list[str]:
        """The messages of the failing and warning checks, failures first."""
        order = {"fail": 0, "warn": 1}
        found = [c for c in self.checks if c.level in order]
        return [c.message for c in sorted(found, key=lambda c: order[c.level])]

    # ---------------------------------------------------------------- parameters (the model's table)
    @property
    def parameters(self) -> _core.ParameterTable:
        """The model's parameters with their identified values (``identify``: whether each was free); the robot's
        first, then the measurement model's own (e.g. ``target.<name>.x`` of unknown target points)."""
        return self.native.parameters

    @property
    def parameter_names(self) -> list[str]:
        return self.native.parameters.names

    @property
    def parameter_units(self) -> list[str]:
        return self.native.parameters.units

    @property
    def x(self) -> F:
        """All parameter values after identification (SI; fixed ones unchanged)."""
        return self.native.x

    @property
    def nominal(self) -> F:
        return self.native.parameters.nominal

    @property
    def initial(self) -> F:
        return self.native.initial

    @property
    def std(self) -> F:
        """Standard error of every parameter (NaN for fixed or not individually identifiable ones)."""
        return self.native.std

    @property
    def free(self) -> list[str]:
        """Names of the free parameters, in the order of ``covariance``."""
        return self.native.free

    @property
    def identifiable(self) -> list[bool]:
        """Per free parameter (order of ``free``): individually determined by the data."""
        flags = self.native.identifiable
        index = {n: i for i, n in enumerate(self.parameter_names)}
        return [flags[index[n]] for n in self.free]

    @property
    def covariance(self) -> F:
        """Covariance of the free parameters (order of ``free``) on the identifiable subspace; NaN rows/columns for
        parameters that are not individually identifiable."""
        return self.native.covariance

    @property
    def correlation(self) -> F:
        return self.native.correlation

    # ---------------------------------------------------------------- solver
    @property
    def status(self) -> str:
        """The test that ended the iteration (``"small_step"``, ``"no_further_reduction"``, … docs/formats.md)."""
        return self.native.convergence

    @property
    def message(self) -> str:
        return self.native.message

    @property
    def method(self) -> str:
        return self.native.method

    @property
    def loss(self) -> str:
        return self.native.loss

    @property
    def nit(self) -> int:
        """Solver iterations (summed over robust reweightings)."""
        return self.native.iterations

    @property
    def residuals(self) -> F:
        """Final residuals ``measured − predicted`` (unweighted, SI), stacked per measurement."""
        return self.native.residuals

    @property
    def cost(self) -> float:
        """Half the σ-weighted sum of squares at the solution."""
        return 0.5 * self.native.residuals_after.weighted_norm**2

    @property
    def sigma2(self) -> float:
        """σ̂² = weighted RSS / (equations − rank); ≈ 1 when the stated σ are right."""
        return self.native.sigma2

    @property
    def dof(self) -> int:
        return self.native.dof

    @property
    def outliers(self) -> list[int]:
        """Points flagged as outliers by a robust loss (0-based rows)."""
        return self.native.outliers

    @property
    def active_bounds(self) -> list[str]:
        return self.native.active_bounds

    # ---------------------------------------------------------------- identifiability
    @property
    def rank(self) -> int:
        return self.native.after.rank

    @property
    def singular_values(self) -> F:
        return self.native.after.singular_values

    @property
    def fully_identified(self) -> bool:
        return self.native.fully_identified

    @property
    def unidentifiable(self) -> list[str]:
        """What the data do not determine, in words (empty when fully identified)."""
        return self.native.unidentifiable

    @property
    def identifiability_before(self) -> _core.Identifiability:
        return self.native.before

    @property
    def identifiability_after(self) -> _core.Identifiability:
        return self.native.after

    # ---------------------------------------------------------------- error statistics
    @property
    def _errors(self) -> tuple[_core.ResidualStats, _core.ResidualStats]:
        """Pose-error statistics on the identification data, before and after."""
        if self._pose_errors is not None:
            return self._pose_errors
        return self.native.residuals_before, self.native.residuals_after

    @property
    def error_before(self) -> _core.NormStats | None:
        """Position-error norms on the identification data at the start (m)."""
        return self._errors[0].position

    @property
    def error_after(self) -> _core.NormStats | None:
        return self._errors[1].position

    @property
    def orientation_before(self) -> _core.NormStats | None:
        """Orientation-error norms on the identification data at the start (rad), pose data only."""
        return self._errors[0].orientation

    @property
    def orientation_after(self) -> _core.NormStats | None:
        return self._errors[1].orientation

    # ---------------------------------------------------------------- presentation
    def parameter_table(self, length_unit: str = "mm", angle_unit: str = "deg") -> str:
        """Free parameters: nominal, identified, change and standard error, in the given units."""
        ls = 1e3 if length_unit == "mm" else 1.0
        aus = 180 / math.pi if angle_unit == "deg" else 1.0
        lines = [f"{'parameter':<14} {'unit':>4} {'nominal':>14} {'identified':>14} {'change':>11} {'std error':>10}"]
        index = {n: i for i, n in enumerate(self.parameter_names)}
        units, nominal, x, initial, std = self.parameter_units, self.nominal, self.x, self.initial, self.std
        at_bound = self.native.at_bound
        for name, ident in zip(self.free, self.identifiable, strict=True):
            i = index[name]
            s, shown = {"m": (ls, length_unit), "rad": (aus, angle_unit)}.get(units[i], (1.0, units[i]))
            se = "not ident." if not ident else ("—" if math.isnan(std[i]) else f"{std[i] * s:.2e}")
            lines.append(
                f"{name:<14} {shown:>4} {nominal[i] * s:>14.5f} {x[i] * s:>14.5f} "
                f"{(x[i] - initial[i]) * s:>+11.5f} {se:>10}{'  (at bound)' if at_bound[i] else ''}"
            )
        return "\n".join(lines)

    def error_table(self, length_unit: str = "mm") -> str:
        """Before/after position-error statistics (mean, RMS, max, std) of the identification and validation sets, and
        orientation-error statistics (arcseconds) when the data have orientations."""
        ls = 1e3 if length_unit == "mm" else 1.0
        rows = [("identification", self.error_before, self.error_after)]
        if self.validation_before is not None and self.validation_after is not None:
            rows.append(("validation", self.validation_before.position, self.validation_after.position))
        u = length_unit
        out = [f"{'position error':<26} {'n':>5} {'mean ' + u:>10} {'RMS ' + u:>10} {'max ' + u:>10} {'std ' + u:>10}"]
        for label, before, after in rows:
            for tag, st in (("before", before), ("after", after)):
                if st is not None:
                    out.append(
                        f"{label + ' ' + tag:<26} {st.n:>5} {st.mean * ls:>10.4f} {st.rms * ls:>10.4f} "
                        f"{st.max * ls:>10.4f} {st.std * ls:>10.4f}"
                    )
        orows = [("identification", self.orientation_before, self.orientation_after)]
        if self.validation_before is not None and self.validation_after is not None:
            orows.append(("validation", self.validation_before.orientation, self.validation_after.orientation))
        if any(b is not None or a is not None for _, b, a in orows):
            arcsec = 180 * 3600 / math.pi
            out.append(f"{'orientation error':<26} {'n':>5} {'mean ″':>10} {'RMS ″':>10} {'max ″':>10} {'std ″':>10}")
            for label, before, after in orows:
                for tag, st in (("before", before), ("after", after)):
                    if st is not None:
                        out.append(
                            f"{label + ' ' + tag:<26} {st.n:>5} {st.mean * arcsec:>10.2f} {st.rms * arcsec:>10.2f} "
                            f"{st.max * arcsec:>10.2f} {st.std * arcsec:>10.2f}"
                        )
        return "\n".join(out)

    def identifiability_text(self) -> str:
        """What the data determine, in plain words: rank, conditioning, weak and undetermined directions."""
        ia = self.identifiability_after
        parts = [
            f"rank {ia.rank} of {ia.n_params} parameters, {ia.n_equations} equations; condition number "
            f"{ia.condition_number:.3g} (columns scaled to unit norm)"
        ]
        if self.unidentifiable:
            parts += ["Not determined by the data:"] + [f"  - {u}" for u in self.unidentifiable]
        if ia.weak_directions:
            parts += ["Weakly determined (large standard errors):"]
            parts += [f"  - {d.description} (σ = {d.singular_value:.2e})" for d in ia.weak_directions]
        return "\n".join(parts)

    def summary(self) -> str:
        """Everything a report needs, as text: the one writer of calibration reports."""
        parts = [self.message, f"verdict: {self.verdict.upper()}"]
        if self.free_source:
            parts.append(f"identified: {len(self.free)} parameters, {self.free_source}")
        parts += [f"{c.level.upper()}: {c.message}" for c in self.checks if c.level in ("fail", "warn")]
        parts += [f"note: {c.message}" for c in self.checks if c.level == "info"]
        parts += ["", self.error_table(), "", self.parameter_table(), "", self.identifiability_text()]
        return "\n".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """The result as plain data: the ``result.json`` format of docs/formats.md (version 2)."""
        n = self.native
        free = set(self.free)
        units, nominal, initial, x, std = self.parameter_units, self.nominal, self.initial, self.x, self.std
        ident, at_bound = n.identifiable, n.at_bound
        params = [
            {
                "name": name,
                "unit": units[i],
                "nominal": float(nominal[i]),
                "initial": float(initial[i]),
                "identified": float(x[i]),
                "std_error": _num(float(std[i])),
                "free": name in free,
                "identifiable": bool(ident[i]),
                "at_bound": bool(at_bound[i]),
            }
            for i, name in enumerate(self.parameter_names)
        ]
        validation = None
        if self.validation_before is not None and self.validation_after is not None:
            validation = _stats_pair(self.validation_before, self.validation_after)
        return {
            "format": "kinecal-calibration-result",
            "version": RESULT_FORMAT_VERSION,
            "robot": self.robot.name,
            "robot_kind": "serial" if isinstance(self.robot, Robot) else "delta",
            "units": "SI (m, rad)",
            # The robot the calibration started from, with its nominal values, as a robot file (a URDF chain: its
            # link-form document, `model_form`): with the identified values of `parameters` it rebuilds the
            # calibrated robot (kinecal.load_result).
            **_model_section(self.nominal_robot.with_values(self.nominal_robot.nominal)),
            "verdict": self.verdict,
            "start": None if self.start is None else self.start.to_dict(),
            "checks": [c.to_dict() for c in self.checks],
            "solver": {
                "method": self.method,
                "loss": self.loss,
                "iterations": self.nit,
                "reweightings": n.reweightings,
                "convergence": self.status,
                "free_source": self.free_source,
                "message": self.message,
                "warnings": self.warnings,
                "sigma2": _num(self.sigma2),
                "dof": self.dof,
                "cost": self.cost,
                "outliers": self.outliers,
                "active_bounds": self.active_bounds,
            },
            "parameters": params,
            "covariance": {
                "parameters": self.free,
                "matrix": [[_num(v) for v in row] for row in self.covariance.tolist()],
                "correlation": [[_num(v) for v in row] for row in self.correlation.tolist()],
            },
            "identifiability": {
                "before": identifiability_dict(n.before),
                "after": identifiability_dict(n.after),
                "fully_identified": self.fully_identified,
                "unidentifiable": self.unidentifiable,
            },
            "residuals": {
                "identification": _stats_pair(*self._errors),
                "validation": validation,
            },
            # per-point errors and data quality for reports (docs/report.md)
            "data": _data_section(self),
        }

    def save_json(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_dict` as JSON (atomically: a temporary file, then a rename). Non-finite numbers (an
        infinite condition number, a missing standard error) are written as ``null``."""
        write_text_atomic(path, self.to_json())

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text (non-finite numbers as ``null``)."""
        return json.dumps(_finite(self.to_dict()), indent=2, allow_nan=False) + "\n"

    def __repr__(self) -> str:
        return f"CalibrationResult(robot={self.robot.name!r}, {self.native!r})"


def _data_section(result: CalibrationResult) -> dict[str, Any]:
    from .report.data import data_section

    return data_section(result)


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def norm_stats_dict(s: _core.NormStats | None) -> dict[str, float] | None:
    """A ``NormStats`` as plain data (``None`` stays ``None``)."""
    return None if s is None else {"n": s.n, "mean": s.mean, "rms": s.rms, "max": s.max, "std": s.std}


def _stats_pair(before: _core.ResidualStats, after: _core.ResidualStats) -> dict[str, Any]:
    return {
        "position_before": norm_stats_dict(before.position),
        "position_after": norm_stats_dict(after.position),
        "orientation_before": norm_stats_dict(before.orientation),
        "orientation_after": norm_stats_dict(after.orientation),
    }


def identifiability_dict(a: _core.Identifiability) -> dict[str, Any]:
    """An ``Identifiability`` as plain data (the ``identifiability`` section of the result JSON)."""

    def direction(d: _core.Direction) -> dict[str, Any]:
        return {
            "description": d.description,
            "singular_value": d.singular_value,
            "terms": [[name, c] for name, c in d.terms],
        }

    return {
        "parameter_names": a.parameter_names,
        "column_scale": a.column_scale.tolist(),
        "singular_values": a.singular_values.tolist(),
        "condition_number": a.condition_number,
        "condition_number_identifiable": a.condition_number_identifiable,
        "rank": a.rank,
        "n_params": a.n_params,
        "n_equations": a.n_equations,
        "threshold": a.threshold,
        "threshold_rule": {"rule": a.threshold_rule, "tolerance": a.threshold_tolerance},
        "null_directions": [direction(d) for d in a.null_directions],
        "weak_directions": [direction(d) for d in a.weak_directions],
        "base_parameters": a.base_parameters,
        "dropped": [
            {
                "name": d.name,
                "zero_column": d.zero_column,
                "combination": [[name, c] for name, c in d.combination],
                "fit_residual": d.fit_residual,
                "description": d.description,
            }
            for d in a.dropped
        ],
    }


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


def serial_robots(result: CalibrationResult | SavedResult, what: str) -> tuple[Robot, Robot]:
    """The nominal and the calibrated robot of a serial arm's result; a Delta robot's result is refused with a
    DataError naming ``what`` (the operation that needs a serial arm)."""
    nominal, robot = result.nominal_robot, result.robot
    if not isinstance(nominal, Robot) or not isinstance(robot, Robot):
        raise DataError(f"{what} needs a serial arm's calibration result; this one is of a Delta robot (kinecal.delta)")
    return nominal, robot


URDF_LINK_FORM = "urdf-link-form"


def _model_section(robot: Robot | DeltaRobot) -> dict[str, str]:
    """`model` (and `model_form` for a URDF chain) of the result JSON: the robot with its nominal values."""
    if isinstance(robot, Robot) and robot.convention == "urdf":
        return {"model_form": URDF_LINK_FORM, "model": robot.to_link_form()}
    return {"model": robot.to_toml("m", "rad")}


class SavedResult:
    """A calibration result read back from its JSON file (:func:`load_result`): the nominal and the calibrated robot,
    and the file's content as plain data (``data``)."""

    __slots__ = ("data", "nominal_robot", "robot", "path")

    nominal_robot: Robot | DeltaRobot
    robot: Robot | DeltaRobot

    def __init__(self, data: dict[str, Any], path: str) -> None:
        self.data = data
        self.path = path
        model = data.get("model")
        if not isinstance(model, str):
            raise DataError(f"{path}: the result has no `model` (written by kinecal before the format had one)")
        kind = data.get("robot_kind", "serial")
        form = data.get("model_form", "robot-file")
        if form not in ("robot-file", URDF_LINK_FORM):
            raise DataError(f'{path}: `model_form` must be "robot-file" or "{URDF_LINK_FORM}", got {form!r}')
        if form == URDF_LINK_FORM:
            if kind != "serial":
                raise DataError(f"{path}: a `{URDF_LINK_FORM}` model is a serial arm, got `robot_kind` {kind!r}")
            self.nominal_robot = Robot.from_link_form(model, f"{path}: model")
        elif kind == "delta":
            from .delta.robot import DeltaRobot

            self.nominal_robot = DeltaRobot.from_toml_str(model, f"{path}: model")
        elif kind == "serial":
            self.nominal_robot = Robot.from_toml_str(model, f"{path}: model")
        else:
            raise DataError(f'{path}: `robot_kind` must be "serial" or "delta", got {kind!r}')
        values = {p["name"]: p["identified"] for p in data.get("parameters", []) if isinstance(p, dict)}
        names = self.nominal_robot.parameter_names
        missing = [n for n in names if n not in values]
        if missing:
            raise DataError(f"{path}: `parameters` lacks {', '.join(missing[:5])}")
        self.robot = self.nominal_robot.with_values(np.array([values[n] for n in names], dtype=float))

    @property
    def verdict(self) -> str:
        return str(self.data.get("verdict", "unknown"))

    def __repr__(self) -> str:
        return f"SavedResult({self.path!r}, robot={self.robot.name!r}, verdict={self.verdict!r})"


def load_result(path: str | os.PathLike[str]) -> SavedResult:
    """Read a calibration result JSON (docs/formats.md, version 2): the nominal and calibrated robots and its data.

    Raises :class:`DataError` naming the file for anything it cannot read.
    """
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as f:
            data = json.load(f)
    except OSError as e:
        raise DataError(f"{p}: cannot read the file: {e.strerror or e}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DataError(f"{p}: not a kinecal result JSON file ({e})") from None
    if not isinstance(data, dict) or data.get("format") != "kinecal-calibration-result":
        raise DataError(f"{p}: not a kinecal calibration result (no `format: kinecal-calibration-result`)")
    if data.get("version") != RESULT_FORMAT_VERSION:
        raise DataError(
            f"{p}: result format version {data.get('version')!r}; this kinecal reads version {RESULT_FORMAT_VERSION}"
        )
    return SavedResult(data, p)
