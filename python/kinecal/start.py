"""The start of a calibration from any instrument frame.

A laser tracker measures in its own frame, metres away from the robot and rotated arbitrarily; the point it tracks
(an SMR on the tool) sits at an offset that may not be known. Started from zero, a calibration of the whole model
needs tens of iterations or does not converge. kinecal starts in three steps:

1. a rigid registration (Kabsch 1976) of the nominal model's predictions onto the measurements gives the instrument
   frame — the robot's base frame in the instrument's coordinates;
2. the frame and the point offsets alone are fitted from there;
3. the full model is fitted from that.

:func:`plan` decides whether the data need it (``frame="auto"``): when the nominal predictions are far from the
measurements (RMS above :data:`FAR`) but a rigid transform brings them within a fifth of that, the data are in
another frame. The result records what was done (``result.start``) and says when the start is poor: a registration
residual that stays large means the joint readings do not match the points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from .exceptions import DataError
from .frames import register_frames
from .robot import Robot

__all__ = ["Start", "plan", "FAR", "POOR"]

F = npt.NDArray[np.float64]

#: Nominal-prediction RMS error (m) above which data are taken to be in another frame (when a rigid transform
#: explains them): no calibration error is this large.
FAR = 0.05
#: Registration RMS residual (m) above which the start is reported as poor.
POOR = 0.02

FrameOption = Literal["auto", "known", "unknown"]
PointOption = Literal["known", "unknown"]


@dataclass(frozen=True)
class Start:
    """How a calibration was started."""

    frame: str
    """``"given"`` (the robot's own base frame was used as it is) or ``"registered"`` (from the registration)."""
    registration_rms: float | None = None
    """RMS distance (m) between the nominal predictions mapped by the registration and the measurements."""
    nominal_rms: float | None = None
    """RMS distance (m) between the nominal predictions and the measurements, without registration."""
    frame_values: list[float] | None = None
    """The registered base frame (x, y, z, rz, ry, rx), SI."""
    stage_rms: float | None = None
    """RMS position residual (m) after fitting the frame and point offsets alone."""
    stage_iterations: int = 0
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "frame": self.frame,
            "registration_rms": self.registration_rms,
            "nominal_rms": self.nominal_rms,
            "frame_values": self.frame_values,
            "stage_rms": self.stage_rms,
            "stage_iterations": self.stage_iterations,
            "notes": self.notes,
        }


#: Rows sampled by the "auto" frame check before it predicts every row.
SCREEN_ROWS = 64


def predicted(robot: Robot, joints: F, point_of_row: npt.NDArray[np.intp] | None, offsets: F | None) -> F:
    """The nominal positions of the measured points (the TCP, or each row's point offset on the end frame)."""
    # a start: geometric (directions unknown); the joints are the engine's float64 arrays: the native call directly
    q = np.ascontiguousarray(joints, dtype=np.float64)
    d = robot.unknown_directions(q)
    if point_of_row is None or offsets is None:
        pos: F = robot._r.positions(q, True, True, d)
        return pos
    t = robot._r.fk(q, True, True, d)
    o = offsets[point_of_row]
    out: F = np.einsum("nij,nj->ni", t[:, :3, :3], o) + t[:, :3, 3]
    return out


def plan(
    robot: Robot,
    joints: F,
    measured: F,
    frame: FrameOption,
    point_of_row: npt.NDArray[np.intp] | None = None,
    offsets: F | None = None,
) -> tuple[Robot, Start | None]:
    """The robot to start from and what was done: with ``frame="unknown"`` (or ``"auto"`` when the data are far from
    the nominal model but a rigid transform explains them) the base frame is set from the registration of the
    nominal predictions onto the measurements and marked for identification; with ``"known"`` nothing changes.
    Returns ``(robot, None)`` when no registration was made."""
    if frame not in ("auto", "known", "unknown"):
        raise DataError(f'`frame` must be "auto", "known" or "unknown", got {frame!r}')
    n = len(joints)
    shapes_ok = joints.shape == (n, robot.n_joints) and measured.shape == (n, 3)
    if point_of_row is not None:
        shapes_ok = shapes_ok and point_of_row.shape == (n,) and offsets is not None
    if frame == "known" or n < 3 or not shapes_ok:
        return robot, None  # (bad shapes: the engine names what is wrong with the data)
    if frame == "auto" and n > SCREEN_ROWS:
        # Most data sit near their model: decide that on evenly spaced rows before predicting every row (at
        # n = 10 000 the full check costs ~1 ms, a tenth of the calibration). Half the threshold keeps a margin for
        # the sample's scatter. A NaN anywhere in the sample makes it inconclusive (the checks below see it).
        idx = np.arange(SCREEN_ROWS) * (n - 1) // (SCREEN_ROWS - 1)
        sub_pr = None if point_of_row is None else point_of_row[idx]
        d = (predicted(robot, joints[idx], sub_pr, offsets) - measured[idx]).ravel()
        sub_rms = math.sqrt(float(np.dot(d, d)) / SCREEN_ROWS)  # NaN or inf pass through, without a warning
        if sub_rms <= FAR / 2:  # False for NaN
            return robot, None
    if frame == "auto" and not (np.isfinite(measured).all() and np.isfinite(joints).all()):
        return robot, None  # absurd measurements: the engine and the checks name them
    pred = predicted(robot, joints, point_of_row, offsets)
    with np.errstate(all="ignore"):
        nominal_rms = float(np.sqrt(np.mean(np.sum((pred - measured) ** 2, axis=1))))
    if frame == "auto" and nominal_rms <= FAR:
        return robot, None  # near the model: no registration (the condition below could not hold)
    if not np.isfinite(nominal_rms):
        return robot, None  # absurd measurements: the engine and the checks name them
    try:
        reg = register_frames(pred, measured)
    except DataError:
        if frame == "unknown":
            raise
        return robot, None
    if frame == "auto" and not (nominal_rms > FAR and reg.rms < nominal_rms / 5):
        return robot, None
    # The registration maps world-frame predictions onto the instrument: compose it with the robot's own base.
    z = np.zeros((1, robot.n_joints))
    base_now = robot.fk(z, tool=False, directions=robot.unknown_directions(z))[0] @ np.linalg.inv(
        robot.fk(z, base=False, tool=False, directions=robot.unknown_directions(z))[0]
    )
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = reg.rotation, reg.translation
    new_base = t @ base_now
    values = _frame_of(new_base)
    start = robot.with_base(values)
    start = start.with_identify(
        sorted(set(start.identify) | {f"base.{k}" for k in ("x", "y", "z", "rz", "ry", "rx")}),
        f"{robot.identify_source}, with the registered base frame",
    )
    notes = [
        f"the measurements are in another frame: the nominal model misses them by {nominal_rms * 1e3:.1f} mm RMS, a "
        f"rigid transform by {reg.rms * 1e3:.2f} mm; the base frame was started from that transform"
    ]
    return start, Start(
        "registered",
        registration_rms=reg.rms,
        nominal_rms=nominal_rms,
        frame_values=[float(v) for v in values],
        notes=notes,
    )


def redundant_with_points(robot: Robot) -> list[str]:
    """Robot parameters that unknown point offsets make redundant: a rigid change of the end frame moves every
    measured point as a change of their offsets does, so the parameters after the last moving joint (the tool frame;
    in standard DH the last link's a and α too), that joint's own offset and the translation along its axis (θ and
    d of a revolute joint) cannot be told apart from the offsets."""
    names = set(robot.parameter_names)
    last = max(i for i, t in enumerate(robot.joint_types) if t in ("revolute", "prismatic"))
    # the link number of the last moving joint (fixed links have no joint variable)
    moving = [k for k in range(1, robot.n_links + 1) if f"j{k}.gain" in names]
    link = moving[last]
    out = [f"j{link}.theta", f"j{link}.d"]
    if robot.convention == "dh":
        out += [f"j{link}.a", f"j{link}.alpha"]
    out += [f"j{k}.{p}" for k in range(link + 1, robot.n_links + 1) for p in ("a", "alpha", "d", "theta", "beta")]
    out += [f"tool.{p}" for p in ("x", "y", "z", "rz", "ry", "rx")]
    return [n for n in out if n in names]


def _frame_of(t: F) -> list[float]:
    """(x, y, z, rz, ry, rx) of a 4 × 4 transform, ``Tx Ty Tz Rz Ry Rx`` (ZYX Euler)."""
    r = t[:3, :3]
    ry = float(np.arctan2(-r[2, 0], np.hypot(r[0, 0], r[1, 0])))
    rz = float(np.arctan2(r[1, 0], r[0, 0]))
    rx = float(np.arctan2(r[2, 1], r[2, 2]))
    return [float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), rz, ry, rx]
