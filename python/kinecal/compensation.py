"""Compensation for controllers that keep their nominal kinematics: desired TCP poses and a calibration
→ the joints that reach them on the calibrated model (the joint-level correction) and the "fake targets" FK_nominal
(those joints) to send instead (Geuens et al. 1997). A controller sent a fake target computes the calibrated joints
on the same branch, so the real robot lands on the desired pose up to the calibrated model's own error. Joint
compliance under gravity (with the payload) is compensated too: inverse kinematics inverts the joint-error layer.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from . import _core
from ._convert import as_float_array, to_bool, to_int
from .calibration import CalibrationResult
from .exceptions import DataError
from .inverse import configuration_code, pose_rows, readonly, tolerance_pair
from .result import SavedResult, serial_robots
from .robot import Robot

__all__ = ["compensate", "CompensationResult"]

F = npt.NDArray[np.float64]


class CompensationResult:
    """The outcome of :func:`compensate` for n desired poses (read-only).

    ``joints`` (n, J): the calibrated model's joints that reach each desired pose — the joint-level correction for
    controllers that accept joint targets. ``fake_targets`` (n, 4, 4): FK of those joints on the nominal model — the
    poses to send to a controller that only knows the nominal kinematics, which then commands exactly ``joints``.
    ``nominal_joints`` (n, J): what the nominal controller would have commanded for the desired pose.
    ``position_shift`` (n,) m and ``rotation_shift`` (n,) rad: how far each target moved. ``status`` per target:
    ``"ok"`` or why it could not be compensated (``"unreachable"``, ``"outside_limits"``, ``"not_converged"``), the
    reason in full in ``messages``; such rows are NaN.
    """

    __slots__ = (
        "native",
        "joints",
        "nominal_joints",
        "fake_targets",
        "position_shift",
        "rotation_shift",
        "status",
        "messages",
    )

    native: _core.Compensation
    joints: F
    nominal_joints: F
    fake_targets: F
    position_shift: F
    rotation_shift: F
    status: list[str]
    messages: list[str]

    def __init__(self, native: _core.Compensation) -> None:
        set_ = object.__setattr__
        set_(self, "native", native)
        for name in ("joints", "nominal_joints", "fake_targets", "position_shift", "rotation_shift"):
            set_(self, name, getattr(native, name))
        set_(self, "status", native.status)
        set_(self, "messages", native.messages)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("CompensationResult is read-only")

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> npt.NDArray[np.bool_]:
        """(n,) whether each target was compensated."""
        return readonly(np.array([s == "ok" for s in self.status], dtype=bool))

    @property
    def n_ok(self) -> int:
        return int(self.ok.sum())

    @property
    def failed(self) -> list[int]:
        """0-based indices of the targets that could not be compensated."""
        return [i for i, s in enumerate(self.status) if s != "ok"]

    @property
    def joint_shift(self) -> F:
        """(n, J) ``joints − nominal_joints``: the joint-level correction, rad (m)."""
        return readonly(self.joints - self.nominal_joints)

    def summary(self, length_unit: Literal["mm", "m"] = "mm") -> str:
        """How many targets were compensated, how far they moved (mean and max), and every one that was not."""
        s = 1e3 if length_unit == "mm" else 1.0
        ok = self.ok
        lines = [f"{len(self)} targets: {int(ok.sum())} compensated, {len(self) - int(ok.sum())} not"]
        if ok.any():
            dp, dr = self.position_shift[ok] * s, np.degrees(self.rotation_shift[ok])
            dq = np.degrees(np.abs(self.joint_shift[ok]).max(axis=1))
            lines.append(
                f"target shift: position mean {dp.mean():.4f} {length_unit}, max {dp.max():.4f} {length_unit}; "
                f"rotation mean {dr.mean():.4f} deg, max {dr.max():.4f} deg; joints up to {dq.max():.4f} deg"
            )
        for i in self.failed:
            lines.append(f"target {i + 1}: {self.status[i]}: {self.messages[i]}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"CompensationResult(n={len(self)}, ok={self.n_ok})"


def _model_pair(result_or_robots: object) -> tuple[Robot, Robot]:
    if isinstance(result_or_robots, (CalibrationResult, SavedResult)):
        return serial_robots(result_or_robots, "compensation")
    if isinstance(result_or_robots, (tuple, list)) and len(result_or_robots) == 2:
        nom, cal = result_or_robots
        if isinstance(nom, Robot) and isinstance(cal, Robot):
            return nom, cal
    raise DataError(
        "`result_or_robots` must be a CalibrationResult, a SavedResult (kinecal.load_result) or a "
        f"(nominal, calibrated) pair of Robots, got {type(result_or_robots).__name__}"
    )


def compensate(
    result_or_robots: CalibrationResult | SavedResult | tuple[Robot, Robot],
    desired_poses: npt.ArrayLike,
    *,
    approach: npt.ArrayLike | None = None,
    reference: npt.ArrayLike | None = None,
    sequence: bool = False,
    configuration: int | str | None = None,
    limits: bool = True,
    tolerance: float | tuple[float, float] = 1e-10,
    max_iterations: int = 100,
) -> CompensationResult:
    """Compensate desired TCP poses (n, 4, 4) or (4, 4) (world frame, m) for a controller that knows only the nominal
    model while the robot behaves like the calibrated one → :class:`CompensationResult`.

    For each pose: the nominal controller's solution (its branch), the calibrated model's joints on the same branch
    (numerical inverse kinematics from the nominal joints), and the fake target FK_nominal(those joints).

    Which nominal solution (the controller program's configuration): the one nearest to ``reference`` — (J,) for
    every target or (n, J) one per target, e.g. the joints a robot program stores with each pose; default zeros —
    or, with ``sequence=True``, targets in motion order, each nearest to the previous one's compensated joints (the
    first to ``reference``), or the one with ``configuration`` (index 0–7 or words, :func:`configuration_code`).

    Both models are evaluated with their joint errors: a calibration with joint compliance (and its payload) gives
    joints whose *deflected* configuration reaches the desired pose (the inverse kinematics inverts the joint-error
    layer), and the fake target is the nominal model's full forward kinematics of them.

    ``approach`` (n, J) of −1, 0 or +1: the direction from which each joint reaches each target, handed to the
    joint-error layers for direction-dependent terms such as backlash (compliance does not depend on it).

    Targets that cannot be reached are reported in ``status`` (their rows NaN), never dropped. Batches of 256 targets
    or more (not in sequence) run in parallel, bit-identical to a serial run.
    """
    nominal, calibrated = _model_pair(result_or_robots)
    p = pose_rows(desired_poses, "desired_poses")
    n, nj = len(p), nominal.n_joints
    seq = to_bool(sequence, "sequence")
    ref = None
    if reference is not None:
        r = as_float_array(reference, "reference")
        if r.shape == (nj,):
            r = r.reshape(1, nj)
        elif r.shape != (n, nj) or seq:
            want = f"({nj},)" if seq else f"({nj},) or ({n}, {nj})"
            raise DataError(f"`reference` must have shape {want}, got {r.shape}")
        if not np.isfinite(r).all():
            raise DataError("`reference` must be finite")
        ref = r
    a = None
    if approach is not None:
        a = as_float_array(approach, "approach")
        if a.shape != (n, nj):
            raise DataError(f"`approach` must have shape ({n}, {nj}) (−1, 0 or +1 per joint and target), got {a.shape}")
    code = None if configuration is None else configuration_code(configuration)
    if code is not None and (seq or ref is not None):
        raise DataError("give one of `reference`/`sequence` and `configuration`, not both")
    selection = "configuration" if code is not None else ("sequence" if seq else "nearest")
    native = _core.compensate(
        nominal._r,
        calibrated._r,
        p,
        approach=a,
        selection=selection,
        reference=ref,
        configuration=code,
        limits=to_bool(limits, "limits"),
        tolerance=tolerance_pair(tolerance),
        max_iterations=to_int(max_iterations, "max_iterations"),
    )
    return CompensationResult(native)
