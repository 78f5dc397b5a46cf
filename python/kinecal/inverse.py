"""Inverse kinematics of n TCP poses at once: closed form for six-axis arms with a spherical wrist or
three parallel axes (KUKA, ABB, Fanuc, Stäubli, PUMA, Meca500, Universal Robots), Levenberg–Marquardt seeded by that
closed form for calibrated models, Levenberg–Marquardt from given seeds for any chain.

A robot with joint errors (joint compliance under gravity, with its payload) is solved through its joint-error layer
by every method: the geometry is solved for the effective joint values, the layer is inverted for the joint readings
(a fixed-point iteration to 1e-13 rad), and every solution is checked by the full forward kinematics and the joint
limits of the readings (:data:`FLAG_JOINT_ERRORS`, ``IkResult.joint_errors``).

Poses are (n, 4, 4) homogeneous matrices (or one (4, 4)) of the TCP in the world frame, metres; joints are radians
(metres for prismatic joints). Batches of 512 poses or more run in parallel on ``RAYON_NUM_THREADS`` threads with the
interpreter released, bit-identical to a serial run.

>>> import numpy as np, kinecal
>>> robot = kinecal.Robot.load("abb_irb120")
>>> q = np.array([0.3, -0.4, 0.2, 0.5, 0.7, -0.2])
>>> res = kinecal.ik(robot, robot.fk(q))
>>> res.method, int(res.count[0])
('closed_form', 8)
>>> bool(np.abs(res.joints[0, : res.count[0]] - q).max(axis=1).min() < 1e-9)
True Documented in docs/conventions.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np
import numpy.typing as npt

from . import _core
from ._convert import as_float_array, to_bool, to_float, to_int
from .exceptions import ConvergenceError, DataError
from .robot import Robot

__all__ = [
    "ik",
    "IkResult",
    "IkSolution",
    "configuration_name",
    "configuration_code",
    "FLAG_SINGULAR",
    "FLAG_NO_CONFIGURATION",
    "FLAG_JOINT_ERRORS",
    "FLAG_EMPTY",
]

F = npt.NDArray[np.float64]

#: Flag bit of a solution at (or within ``singular_tolerance`` of) a singularity.
FLAG_SINGULAR = 8
#: Flag bit of a solution without configuration flags (a numerical solution from given seeds).
FLAG_NO_CONFIGURATION = 16
#: Flag bit of a solution solved through the joint-error layer (compliance): the readings were found by inverting
#: the layer and checked by the full forward kinematics.
FLAG_JOINT_ERRORS = 32
#: Flag of an empty slot (its joints are NaN).
FLAG_EMPTY = 128

_SHOULDER = ("front", "back")
_ELBOW = ("up", "down")
_WRIST = ("no_flip", "flip")


def configuration_name(code: int) -> str:
    """The configuration index 0–7 in words, ``"shoulder/elbow/wrist"``: e.g. 0 → ``"front/up/no_flip"``, 6 →
    ``"front/down/flip"`` (bits: 1 shoulder back, 2 elbow down, 4 wrist flip; docs/conventions.md defines each)."""
    c = to_int(code, "code")
    if c > 7:
        raise DataError(f"`code` must be a configuration index 0–7, got {c}")
    return f"{_SHOULDER[c & 1]}/{_ELBOW[(c >> 1) & 1]}/{_WRIST[(c >> 2) & 1]}"


def configuration_code(configuration: int | str) -> int:
    """A configuration index 0–7 from an index or its words in any order, separated by ``/`` or ``,``:
    ``"back/up/flip"`` → 5. Every one of shoulder (front, back), elbow (up, down) and wrist (no_flip, flip) must be
    named."""
    if not isinstance(configuration, str):
        c = to_int(configuration, "configuration")
        if c > 7:
            raise DataError(f"`configuration` must be 0–7, got {c}")
        return c
    words = [w.strip().lower().replace("-", "_").replace(" ", "_") for w in configuration.replace(",", "/").split("/")]
    code, seen = 0, set()
    for w in words:
        for bit, part, names in ((1, "shoulder", _SHOULDER), (2, "elbow", _ELBOW), (4, "wrist", _WRIST)):
            if w in names:
                if bit in seen:
                    raise DataError(f"`configuration` {configuration!r} names the {part} twice")
                seen.add(bit)
                code |= bit * names.index(w)
                break
        else:
            raise DataError(
                f"`configuration` {configuration!r}: {w!r} is not one of front, back, up, down, no_flip, flip"
            )
    if seen != {1, 2, 4}:
        raise DataError(f"`configuration` {configuration!r} must name the shoulder, the elbow and the wrist")
    return code


@dataclass(frozen=True)
class IkSolution:
    """One inverse-kinematics solution."""

    joints: F
    """(J,) joint values, rad (m for prismatic joints)."""
    configuration: int | None
    """Configuration index 0–7 (see :func:`configuration_name`), or ``None`` for a numerical solution from a seed."""
    singular: bool
    """At or near a singularity (the solution is valid, but not isolated)."""

    @property
    def name(self) -> str | None:
        """The configuration in words, ``"front/up/no_flip"``."""
        return None if self.configuration is None else configuration_name(self.configuration)


_T = TypeVar("_T", bound=np.generic)


def readonly(a: npt.NDArray[_T]) -> npt.NDArray[_T]:
    a.flags.writeable = False
    return a


class IkResult:
    """The solutions of :func:`ik` for n poses (read-only).

    ``joints`` (n, k, J): k is the largest number of solutions any pose has (at least 1); the slots of a pose past
    ``count[i]`` are NaN. ``flags`` (n, k) are bytes: bits 0–2 the configuration index (1 shoulder back, 2 elbow
    down, 4 wrist flip), :data:`FLAG_SINGULAR`, :data:`FLAG_NO_CONFIGURATION`, :data:`FLAG_JOINT_ERRORS`,
    :data:`FLAG_EMPTY`. ``status`` per
    pose is ``"solved"``, ``"truncated"`` (more solutions than ``max_solutions``), or why there is none:
    ``"unreachable"``, ``"outside_limits"``, ``"singular"`` (with ``reject_singular``), ``"not_converged"``; the
    reason in full is in ``messages``. ``method`` is ``"closed_form"``, ``"seeded_numerical"`` or ``"numerical"``;
    ``joint_errors`` whether the robot's joint-error layer (compliance) was inverted.
    """

    __slots__ = ("native", "joints", "count", "flags", "_status", "_messages", "method", "joint_errors")

    native: _core.IkBatch
    joints: F
    count: npt.NDArray[np.int64]
    flags: npt.NDArray[np.uint8]
    method: str
    joint_errors: bool
    _status: list[str] | None
    _messages: list[str] | None

    def __init__(self, native: _core.IkBatch) -> None:
        set_ = object.__setattr__
        set_(self, "native", native)
        set_(self, "joints", native.joints)
        set_(self, "count", native.count)
        set_(self, "flags", native.flags)
        # status and messages (n Python strings each) are built on first access, not per call
        set_(self, "_status", None)
        set_(self, "_messages", None)
        set_(self, "method", native.method)
        set_(self, "joint_errors", native.joint_errors)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("IkResult is read-only")

    @property
    def status(self) -> list[str]:
        """Per pose: ``"solved"``, ``"truncated"`` or why there is no solution (see the class documentation)."""
        s: list[str] | None = self._status
        if s is None:
            s = self.native.status
            object.__setattr__(self, "_status", s)
        return s

    @property
    def messages(self) -> list[str]:
        """Per pose: ``""`` when solved, the number found when truncated, the reason otherwise."""
        m: list[str] | None = self._messages
        if m is None:
            m = self.native.messages
            object.__setattr__(self, "_messages", m)
        return m

    def __len__(self) -> int:
        return len(self.count)

    @property
    def solved(self) -> npt.NDArray[np.bool_]:
        """(n,) whether each pose has at least one solution."""
        return readonly(self.count > 0)

    @property
    def failed(self) -> list[int]:
        """0-based indices of the poses without a solution."""
        return [int(i) for i in np.flatnonzero(self.count == 0)]

    @property
    def configuration(self) -> npt.NDArray[np.int8]:
        """(n, k) configuration index 0–7 per slot, −1 where unknown or empty."""
        f = self.flags
        c = (f & 7).astype(np.int8)
        c[(f & (FLAG_NO_CONFIGURATION | FLAG_EMPTY)) != 0] = -1
        return readonly(c)

    @property
    def singular(self) -> npt.NDArray[np.bool_]:
        """(n, k) whether each slot's solution is at or near a singularity (False for empty slots)."""
        f = self.flags
        return readonly(((f & FLAG_SINGULAR) != 0) & ((f & FLAG_EMPTY) == 0))

    def solutions(self, i: int) -> list[IkSolution]:
        """The solutions of pose ``i`` (0-based), in slot order."""
        n = len(self)
        k = to_int(i, "i") if not (isinstance(i, (int, np.integer)) and i < 0) else int(i) + n
        if not 0 <= k < n:
            raise DataError(f"`i` must index one of the {n} poses, got {i}")
        f = self.flags[k]
        return [
            IkSolution(
                joints=self.joints[k, s].copy(),
                configuration=None if f[s] & FLAG_NO_CONFIGURATION else int(f[s] & 7),
                singular=bool(f[s] & FLAG_SINGULAR),
            )
            for s in range(int(self.count[k]))
        ]

    def __repr__(self) -> str:
        n = len(self)
        return (
            f"IkResult(n={n}, solved={n - len(self.failed)}, solutions={int(self.count.sum())}, method={self.method!r})"
        )


def tolerance_pair(tolerance: float | tuple[float, float]) -> tuple[float, float]:
    if isinstance(tolerance, (tuple, list)):
        if len(tolerance) != 2:
            raise DataError(f"`tolerance` must be a number or (position m, orientation rad), got {tolerance!r}")
        return to_float(tolerance[0], "tolerance[0]"), to_float(tolerance[1], "tolerance[1]")
    t = to_float(tolerance, "tolerance")
    return t, t


def pose_rows(poses: npt.ArrayLike, name: str, points: bool = False) -> F:
    """Poses (n, 4, 4) or (4, 4) — or with ``points``, positions (n, 3) or (3,) — as (n, 16) row-major."""
    p = as_float_array(poses, name)
    if points and p.ndim in (1, 2) and p.shape[-1] == 3:
        pts = p.reshape(-1, 3)
        out = np.tile(np.eye(4).ravel(), (len(pts), 1))
        out[:, [3, 7, 11]] = pts
        return out
    if p.shape == (4, 4):
        p = p.reshape(1, 4, 4)
    if p.ndim != 3 or p.shape[1:] != (4, 4):
        want = "(n, 4, 4), (4, 4), (n, 3) or (3,)" if points else "(n, 4, 4) or (4, 4)"
        raise DataError(f"`{name}` must have shape {want}, got {p.shape}")
    return np.ascontiguousarray(p.reshape(-1, 16))


def robot_native(robot: object, name: str) -> _core.Robot:
    if not isinstance(robot, Robot):
        raise DataError(f"`{name}` must be a kinecal.Robot, got {type(robot).__name__}")
    return robot._r


def _solve(
    robot: Robot,
    poses: npt.ArrayLike,
    *,
    all_solutions: bool = True,
    position_only: bool = False,
    limits: bool = True,
    turns: Literal["nearest", "all"] = "nearest",
    reference: npt.ArrayLike | None = None,
    seeds: npt.ArrayLike | None = None,
    tolerance: float | tuple[float, float] = 1e-10,
    max_iterations: int = 100,
    method: Literal["auto", "closed_form", "numerical"] = "auto",
    seed_robot: Robot | None = None,
    max_solutions: int | None = None,
    reject_singular: bool = False,
    singular_tolerance: float = 1e-6,
) -> IkResult:
    """:func:`ik` without the all-failed check (the command line reports every pose itself)."""
    r = robot_native(robot, "robot")
    po = to_bool(position_only, "position_only")
    p = pose_rows(poses, "poses", points=po)
    for name, v in (("turns", turns), ("method", method)):
        if not isinstance(v, str):
            raise DataError(f"`{name}` must be a string, got {v!r}")
    native = _core.ik(
        r,
        p,
        mode="all" if to_bool(all_solutions, "all_solutions") else "near",
        method=method,
        seed_robot=None if seed_robot is None else robot_native(seed_robot, "seed_robot"),
        reference=None if reference is None else as_float_array(reference, "reference"),
        seeds=None if seeds is None else as_float_array(seeds, "seeds"),
        position_only=po,
        limits=to_bool(limits, "limits"),
        turns=turns,
        tolerance=tolerance_pair(tolerance),
        max_iterations=to_int(max_iterations, "max_iterations"),
        max_solutions=None if max_solutions is None else to_int(max_solutions, "max_solutions"),
        reject_singular=to_bool(reject_singular, "reject_singular"),
        singular_tolerance=to_float(singular_tolerance, "singular_tolerance"),
    )
    return IkResult(native)


def ik(
    robot: Robot,
    poses: npt.ArrayLike,
    *,
    all_solutions: bool = True,
    position_only: bool = False,
    limits: bool = True,
    turns: Literal["nearest", "all"] = "nearest",
    reference: npt.ArrayLike | None = None,
    seeds: npt.ArrayLike | None = None,
    tolerance: float | tuple[float, float] = 1e-10,
    max_iterations: int = 100,
    method: Literal["auto", "closed_form", "numerical"] = "auto",
    seed_robot: Robot | None = None,
    max_solutions: int | None = None,
    reject_singular: bool = False,
    singular_tolerance: float = 1e-6,
) -> IkResult:
    """Inverse kinematics of n TCP poses: ``poses`` (n, 4, 4) or (4, 4), world frame, metres → :class:`IkResult`.

    How (``method="auto"``): a robot whose model has a closed form gets every closed-form solution (up to 8 per
    turn; ``method`` "closed_form"); a calibrated robot whose nominal values have one (or whose axes are within
    millimetres of meeting, a degree of parallel) gets the numerical solver from every branch of that closed form
    (``"seeded_numerical"``); any other chain gets the numerical solver from ``reference`` (``"numerical"``).
    ``method="closed_form"`` refuses a robot without a closed form (:class:`ModelError` naming the failing
    condition); ``method="numerical"`` always runs the numerical solver from ``seeds`` (else ``reference``, else
    zeros).

    ``all_solutions=False``: the one solution nearest (max-norm over joints) to ``reference`` (default zeros).
    ``reference`` is (J,) for every pose or (n, J) one per pose; it also chooses the turns of joints with more than
    one turn inside their limits (``turns="all"`` returns every turn instead) and the free joint at a singularity.
    ``seeds`` (k, J) for every pose or (n, k, J): numerical solutions from these starts (every distinct one).
    ``position_only``: only the TCP position is matched (numerical, one solution per seed); ``poses`` may then be
    points (n, 3). ``limits=False`` ignores joint limits. ``tolerance``: the numerical solver's convergence test,
    one number (m and rad) or (position m, orientation rad). ``seed_robot``: the model whose closed form seeds the
    numerical solver (default: ``robot`` at its nominal values). ``reject_singular``: drop solutions within
    ``singular_tolerance`` (a sine) of a singularity. ``max_solutions``: slots per pose (default: all there can be).

    A pose that cannot be reached is reported in ``status``/``messages`` with empty slots; if no pose at all is
    reached, :class:`ConvergenceError` is raised with the first pose's reason. Bad arguments raise
    :class:`DataError`. Batches of 512 poses or more run in parallel on ``RAYON_NUM_THREADS`` threads, with the
    interpreter released, bit-identical to a serial run.
    """
    res = _solve(
        robot,
        poses,
        all_solutions=all_solutions,
        position_only=position_only,
        limits=limits,
        turns=turns,
        reference=reference,
        seeds=seeds,
        tolerance=tolerance,
        max_iterations=max_iterations,
        method=method,
        seed_robot=seed_robot,
        max_solutions=max_solutions,
        reject_singular=reject_singular,
        singular_tolerance=singular_tolerance,
    )
    n = len(res)
    if n and not res.count.any():
        raise ConvergenceError(
            f"inverse kinematics found no solution for any of the {n} poses ({_tally(res.status)}); "
            f"pose 1: {res.messages[0]}"
        )
    return res


def _tally(status: Sequence[str]) -> str:
    counts: dict[str, int] = {}
    for s in status:
        counts[s] = counts.get(s, 0) + 1
    return ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))
