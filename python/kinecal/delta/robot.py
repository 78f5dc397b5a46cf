"""The Delta parallel robot model (Vischer & Clavel 1998 models 24 and 54): load, change, direct and inverse problems
(numpy in, numpy out, SI units)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Literal, overload

import numpy as np
import numpy.typing as npt

from .. import _core
from .._convert import as_float_array, to_bool, to_float, to_int, to_path
from .._params import ParameterAccess
from ..exceptions import DataError, ModelError, UnknownParameterError
from ..io.csvfile import write_text_atomic

__all__ = ["DeltaRobot", "builtin_delta_robots", "ROTATION_TOLERANCE"]

F = npt.NDArray[np.float64]
Assembly = Literal["below", "above"]
Branch = Literal["out", "in"]
DirectMethod = Literal["cascaded", "newton", "newton_fixed"]
OnError = Literal["raise", "nan"]

#: Default largest angle (rad) between the rotation of a target pose given to :meth:`DeltaRobot.ik` and the rotation
#: the platform takes at that position (a Delta robot has three degrees of freedom: the position fixes the rotation).
ROTATION_TOLERANCE = 1e-8

#: The amplifying parameter set P2 of model 54 (per chain), fixed at nominal by default.
_P2 = ("dz", "bx", "by", "bz")


def builtin_delta_robots() -> list[tuple[str, str]]:
    """``(name, description)`` of every built-in Delta robot (``data/robots/delta/`` in the source tree)."""
    return _core.builtin_delta_robots()


def _opt_int(v: object, name: str) -> int | None:
    return None if v is None else to_int(v, name)


def _opt_float(v: object, name: str) -> float | None:
    return None if v is None else to_float(v, name)


def _name(v: object, name: str) -> str:
    if not isinstance(v, str):
        raise DataError(f"`{name}` must be a name, got {v!r}")
    return v


def _raise_errors(on_error: object) -> bool:
    if on_error not in ("raise", "nan"):
        raise DataError(f'`on_error` must be "raise" or "nan", got {on_error!r}')
    return on_error == "raise"


def _motors(motors: object) -> tuple[F, bool]:
    """Motor angles as (n, 3); whether a single (3,) triple was given."""
    q = as_float_array(motors, "motors")
    single = q.ndim == 1
    if single:
        q = q.reshape(1, -1)
    if q.ndim != 2 or q.shape[1] != 3:
        raise DataError(
            f"`motors` must have shape (n, 3) or (3,): one angle per chain (a Delta robot has 3 motors), got "
            f"{as_float_array(motors, 'motors').shape}"
        )
    return q, single


class DeltaRobot(ParameterAccess):
    """A rotary Delta robot after Vischer & Clavel, "Kinematic calibration of the parallel Delta robot" (1998).

    ``model`` is 24 (perfect parallelograms, 8 parameters per chain) or 54 (18 per chain: also the motor-axis angles,
    the errors of the spherical-joint pairs and forearm lengths, and the platform geometry). Parameters are named
    ``chainN.<name>`` (``chain2.Lb``, ``chain3.dCx``, docs/delta.md), chain-major, SI units (m, rad). Base frame: z up,
    the platform works at z < 0.

    Robots are immutable: ``with_values``/``with_parameters``/``with_identify`` return new robots. Load one with
    :meth:`load` (a Delta robot file or a built-in name, :func:`builtin_delta_robots`).
    """

    __slots__ = ("_r", "_identify_source")
    _r: _core.DeltaRobot

    def __init__(self, native: _core.DeltaRobot, identify_source: str | None = None) -> None:
        if not isinstance(native, _core.DeltaRobot):
            raise ModelError("use DeltaRobot.load(), DeltaRobot.builtin() or DeltaRobot.from_toml() to make one")
        self._r = native
        self._identify_source = identify_source

    def _derived(self, native: _core.DeltaRobot) -> DeltaRobot:
        """A robot derived from this one, keeping where its identify flags come from if they are unchanged."""
        same = native.parameters.identify == self._r.parameters.identify
        return DeltaRobot(native, self._identify_source if same else None)

    # ---------------------------------------------------------------- construction
    @classmethod
    def load(cls, robot: str | os.PathLike[str]) -> DeltaRobot:
        """A Delta robot from a robot file (TOML, docs/delta.md), or a built-in model by name."""
        s = to_path(robot, "robot")
        if os.path.exists(s) or s.endswith(".toml") or os.sep in s:
            return cls.from_toml(s)
        return cls.builtin(s)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> DeltaRobot:
        """Read a Delta robot file (errors name the file, line and field)."""
        return cls(_core.DeltaRobot.from_toml(to_path(path, "path")))

    @classmethod
    def from_toml_str(cls, text: str, name: str = "<string>") -> DeltaRobot:
        """Parse the text of a Delta robot file; ``name`` is shown in error messages."""
        if not (isinstance(text, str) and isinstance(name, str)):
            raise DataError(f"`text` and `name` must be strings, got {type(text).__name__}, {type(name).__name__}")
        return cls(_core.DeltaRobot.from_toml_str(text, name))

    @classmethod
    def builtin(cls, name: str) -> DeltaRobot:
        """A built-in Delta robot: ``vischer_clavel_1998_nominal`` (Table I, model 54), ``…_model24`` (Table II),
        ``…_model54`` (Table IV)."""
        return cls(_core.DeltaRobot.builtin(_name(name, "name")))

    # ---------------------------------------------------------------- description
    @property
    def name(self) -> str:
        return self._r.name

    @property
    def model(self) -> int:
        """The calibration model: 24 or 54."""
        return self._r.model

    @property
    def description(self) -> str | None:
        return self._r.description

    @property
    def source(self) -> str | None:
        return self._r.source

    @property
    def identify_source(self) -> str:
        """Where the identify flags come from, in words (results report it as ``free_source``): the default set
        (all of model 24; all of model 54 but the nearly unobservable amplifying set ``dz``, ``bx``, ``by``, ``bz``) or
        the robot file's [identify] table."""
        if self._identify_source is not None:
            return self._identify_source
        t = self._r.parameters
        if self.model == 24:
            default = [True] * len(t)
            text = "the default set of model 24 (every parameter)"
        else:
            default = [n.split(".", 1)[1] not in _P2 for n in t.names]
            text = (
                "the default set of model 54 (every parameter but the amplifying set P2: dz, bx, by, bz, fixed at "
                "nominal as Vischer & Clavel 1998 do)"
            )
        return text if t.identify == default else "the robot file's [identify] table"

    # ---------------------------------------------------------------- derived robots
    def with_values(self, values: npt.ArrayLike) -> DeltaRobot:
        """A copy with all current values replaced (SI, chain-major); nominal values kept."""
        v = as_float_array(values, "values")
        m = len(self._r.parameters.names)
        if v.shape != (m,):
            raise DataError(f"`values` must have shape ({m},), got {v.shape}")
        return self._derived(self._r.with_values(v))

    def with_parameters(self, changes: Mapping[str, float] | None = None, /, **kw: float) -> DeltaRobot:
        """A copy with some parameters changed by name (SI), e.g. ``robot.with_parameters({"chain2.Lb": 0.2401})``."""
        upd = dict(changes or {}, **kw)
        names = self._r.parameters.names
        index = {n: i for i, n in enumerate(names)}
        v = self._r.parameters.values.copy()
        for k, x in upd.items():
            if k not in index:
                raise UnknownParameterError(f"unknown parameter `{k}`; the model has {', '.join(names)}")
            v[index[k]] = to_float(x, f"changes[{k!r}]")
        return self.with_values(v)

    def with_identify(self, patterns: str | Iterable[str], source: str | None = None) -> DeltaRobot:
        """A copy whose identified parameters are exactly those matching ``patterns``; ``source`` says where that
        choice comes from (results report it)."""
        if source is not None and not isinstance(source, str):
            raise DataError(f"`source` must be a string, got {source!r}")
        native = self._r.with_identify(self.select(patterns))
        return DeltaRobot(native, source or "a set given to DeltaRobot.with_identify")

    def with_name(self, name: str) -> DeltaRobot:
        return self._derived(self._r.with_name(_name(name, "name")))

    def values_as_nominal(self) -> DeltaRobot:
        """A copy whose current values become the nominal ones (a calibrated robot to save)."""
        return self._derived(self._r.values_as_nominal())

    def to_model24(self) -> DeltaRobot:
        """The robot as model 24 sees it: the first eight parameters of each chain (nominal and current)."""
        return DeltaRobot(self._r.to_model24())

    def to_model54(self, p2: DeltaRobot) -> DeltaRobot:
        """A model-54 robot with this robot's model-24 parameters (and its P1 if it is model 54) and the amplifying
        set P2 (``dz``, ``bx``, ``by``, ``bz``: platform size and forearm spacing) of ``p2``, a model-54 robot."""
        if not isinstance(p2, DeltaRobot):
            raise DataError(f"`p2` must be a DeltaRobot (model 54), got {type(p2).__name__}")
        return DeltaRobot(self._r.to_model54(p2._r))

    def to_toml(self, length_unit: Literal["m", "mm"] = "mm", angle_unit: Literal["rad", "deg"] = "deg") -> str:
        """The robot (current values) as a Delta robot file; ``("m", "rad")`` reads back bit for bit, ``("mm",
        "deg")`` (the paper's units) to a few ulps."""
        return self._r.to_toml(_name(length_unit, "length_unit"), _name(angle_unit, "angle_unit"))

    def save(
        self,
        path: str | os.PathLike[str],
        length_unit: Literal["m", "mm"] = "mm",
        angle_unit: Literal["rad", "deg"] = "deg",
    ) -> None:
        """Write :meth:`to_toml` to ``path`` atomically (:class:`DataError` naming the path if it cannot be written)."""
        write_text_atomic(path, self.to_toml(length_unit, angle_unit))

    # ---------------------------------------------------------------- direct and inverse problems
    def fk(
        self,
        motors: npt.ArrayLike,
        *,
        poses: bool | None = None,
        assembly: Assembly = "below",
        method: DirectMethod = "cascaded",
        tolerance: float | None = None,
        max_iterations: int | None = None,
        half_steps: int | None = None,
        steps: int | None = None,
        on_error: OnError = "raise",
    ) -> F:
        """The direct problem: motor angles (n, 3) rad → platform positions (n, 3) m (model 24) or poses (n, 4, 4)
        (model 54), base frame; one triple (3,) gives one result. ``poses`` forces either output (model 24: R = I).

        ``assembly``: ``"below"`` (the working assembly, forearms hanging below the elbows) or ``"above"``.
        Model 54 (model 24 is solved in closed form and ignores these): ``method="cascaded"`` (the paper's cascaded
        algorithm, to ``tolerance`` 1e-14 in at most ``max_iterations`` 30 full steps; or exactly ``half_steps``
        half steps, 3 = the paper's "one and a half steps"), ``"newton"`` (Newton–Raphson to ``tolerance``) or
        ``"newton_fixed"`` (``steps`` steps, default 5, with the Jacobian factored once).

        Motor angles that close no chain, a singular configuration or a solver that does not converge raise
        :class:`~kinecal.DataError` / :class:`~kinecal.ConvergenceError` naming the row (0-based as the exception's
        ``row``); with ``on_error="nan"`` such rows are NaN instead. Never NaN otherwise.
        """
        q, single = _motors(motors)
        want_poses = self.model == 54 if poses is None else poses
        if not isinstance(want_poses, bool):
            raise DataError(f"`poses` must be True, False or None, got {poses!r}")
        out, _ = self._r.fk(
            q,
            poses=want_poses,
            assembly=_name(assembly, "assembly"),
            method=_name(method, "method"),
            tolerance=_opt_float(tolerance, "tolerance"),
            max_iterations=_opt_int(max_iterations, "max_iterations"),
            half_steps=_opt_int(half_steps, "half_steps"),
            steps=_opt_int(steps, "steps"),
            raise_errors=_raise_errors(on_error),
        )
        return out[0] if single else out

    def positions(self, motors: npt.ArrayLike, **options: object) -> F:
        """Platform positions (n, 3) m for motor angles (n, 3) rad (options as :meth:`fk`)."""
        return self.fk(motors, poses=False, **options)  # type: ignore[arg-type]

    @overload
    def ik(
        self,
        targets: npt.ArrayLike,
        *,
        branch: Branch = ...,
        tolerance: float | None = ...,
        max_iterations: int | None = ...,
        rotation_tolerance: float = ...,
        return_poses: Literal[False] = ...,
        on_error: OnError = ...,
    ) -> F: ...
    @overload
    def ik(
        self,
        targets: npt.ArrayLike,
        *,
        branch: Branch = ...,
        tolerance: float | None = ...,
        max_iterations: int | None = ...,
        rotation_tolerance: float = ...,
        return_poses: Literal[True],
        on_error: OnError = ...,
    ) -> tuple[F, F]: ...
    def ik(
        self,
        targets: npt.ArrayLike,
        *,
        branch: Branch = "out",
        tolerance: float | None = None,
        max_iterations: int | None = None,
        rotation_tolerance: float = ROTATION_TOLERANCE,
        return_poses: bool = False,
        on_error: OnError = "raise",
    ) -> F | tuple[F, F]:
        """The inverse problem: platform positions (n, 3) m, or poses (n, 4, 4), → motor angles (n, 3) rad; one
        target ((3,) or (4, 4)) gives one (3,) result.

        A Delta robot has three degrees of freedom: the position fixes the motor angles and, for model 54, the
        platform rotation. A target pose's rotation is therefore not an input but a condition: it must be the one
        the platform takes there within ``rotation_tolerance`` rad (e.g. poses from :meth:`fk`), else the row fails.
        ``return_poses=True`` also returns the poses (n, 4, 4) the platform takes.

        ``branch``: ``"out"`` (the working arm configuration, elbows outwards) or ``"in"``. Model 54: Newton–Raphson
        to ``tolerance`` (default 1e-14 rad) in at most ``max_iterations`` (20).

        A position outside the workspace raises :class:`~kinecal.DataError` naming the row and the chain that cannot
        reach it (a singular configuration: :class:`~kinecal.DataError`; no convergence:
        :class:`~kinecal.ConvergenceError`); with ``on_error="nan"`` such rows are NaN instead.
        """
        t = as_float_array(targets, "targets")
        single = t.ndim == 1 or (t.ndim == 2 and t.shape == (4, 4))
        if single:
            t = t.reshape((1,) + t.shape)
        opts = {
            "branch": _name(branch, "branch"),
            "tolerance": _opt_float(tolerance, "tolerance"),
            "max_iterations": _opt_int(max_iterations, "max_iterations"),
            "return_poses": to_bool(return_poses, "return_poses"),
            "raise_errors": _raise_errors(on_error),
        }
        if t.ndim == 2 and t.shape[1] == 3:
            motors, _, poses = self._r.ik(t, **opts)  # type: ignore[arg-type]
        elif t.ndim == 3 and t.shape[1:] == (4, 4):
            rtol = to_float(rotation_tolerance, "rotation_tolerance")
            motors, _, poses = self._r.ik_poses(t, rotation_tolerance=rtol, **opts)  # type: ignore[arg-type]
        else:
            shape = as_float_array(targets, "targets").shape
            raise DataError(
                f"`targets` must be positions (n, 3) or (3,), or poses (n, 4, 4) or (4, 4), got shape {shape}"
            )
        if single:
            motors = motors[0]
            poses = None if poses is None else poses[0]
        if return_poses:
            assert poses is not None
            return motors, poses
        return motors

    def __repr__(self) -> str:
        return repr(self._r)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DeltaRobot):
            return NotImplemented
        return self.to_toml("m", "rad") == other.to_toml("m", "rad") and bool(
            np.array_equal(self.nominal, other.nominal)
        )

    __hash__ = None  # type: ignore[assignment]
