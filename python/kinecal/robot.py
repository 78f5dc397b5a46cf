"""Serial robot models: load, build, forward kinematics and Jacobians (numpy in, numpy out, SI units)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from . import _core
from ._convert import as_float_array, check_finite, to_bool, to_float, to_int, to_path
from ._params import ParameterAccess
from .exceptions import DataError, ModelError, UnknownParameterError
from .io.csvfile import write_text_atomic

__all__ = ["Robot", "builtin_robots", "as_float_array"]

FloatArray = npt.NDArray[np.float64]


def builtin_robots() -> list[tuple[str, str]]:
    """``(name, description)`` of every built-in robot model (``data/robots/`` in the source tree)."""
    return _core.builtin_robots()


def _seq(x: object, name: str) -> list[object]:
    """``x`` as a list, or :class:`DataError` naming ``name``."""
    if isinstance(x, (str, bytes)):
        raise DataError(f"`{name}` must be a sequence, got {x!r}")
    try:
        out: list[object] = list(x)  # type: ignore[call-overload]
    except TypeError:
        raise DataError(f"`{name}` must be a sequence, got {x!r}") from None
    return out


def _joints(joints: object, n_joints: int) -> tuple[FloatArray, bool]:
    """Normalise joints to (n, J); returns the array and whether the input was a single configuration."""
    q = as_float_array(joints, "joints")
    single = q.ndim == 1
    if single:
        q = q.reshape(1, -1)
    if q.ndim != 2 or q.shape[1] != n_joints:
        raise DataError(f"`joints` must have shape (n, {n_joints}) or ({n_joints},), got {q.shape}")
    check_finite(q, "joints")
    return q, single


def _directions(directions: object, q: FloatArray, single: bool) -> FloatArray | None:
    """Approach directions (n, J) (or (J,) with a single joint vector) as the core takes them; values are checked
    there (−1, 0, +1)."""
    if directions is None:
        return None
    d = as_float_array(directions, "directions")
    if single and d.ndim == 1:
        d = d.reshape(1, -1)
    if d.shape != q.shape:
        raise DataError(f"`directions` must have the shape of the joints {q.shape}, got {d.shape}")
    return np.ascontiguousarray(d)


def _pose6(v: npt.ArrayLike, name: str) -> list[float]:
    f = as_float_array(v, name)
    if f.shape != (6,):
        raise DataError(f"`{name}` must have shape (6,): x, y, z, rz, ry, rx; got {f.shape}")
    check_finite(f, name)
    return [float(x) for x in f]


class Robot(ParameterAccess):
    """A serial robot model: standard DH, modified DH (Craig) or Hayati-β links, base and tool frames, joint offsets
    and gains. Every geometric quantity is a named parameter (``j3.a``, ``j3.alpha``, ``j3.d``, ``j3.theta``,
    ``j3.beta``, ``j3.gain``, ``base.x`` … ``base.rx``, ``tool.x`` … ``tool.rx``), stored in SI units (m, rad).

    Robots are immutable: ``with_parameters``/``with_values``/``with_identify`` return new robots.
    Load one with :meth:`load` (a TOML robot file or a built-in name) or build one with :meth:`from_dh`.
    """

    __slots__ = ("_r",)
    _r: _core.Robot

    def __init__(self, native: _core.Robot) -> None:
        if not isinstance(native, _core.Robot):
            raise ModelError("use Robot.load(), Robot.builtin() or Robot.from_dh() to make a Robot")
        self._r = native

    # ---------------------------------------------------------------- construction
    @classmethod
    def load(cls, robot: str | os.PathLike[str]) -> Robot:
        """A robot from a TOML robot file, or a built-in model by name (see :func:`builtin_robots`)."""
        s = to_path(robot, "robot")
        if os.path.exists(s) or s.endswith(".toml") or os.sep in s:
            return cls.from_toml(s)
        return cls.builtin(s)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Robot:
        """Read a TOML robot description file (docs/formats.md)."""
        return cls(_core.Robot.from_toml(to_path(path, "path")))

    @classmethod
    def from_toml_str(cls, text: str, name: str = "<string>") -> Robot:
        """Parse the text of a TOML robot description; ``name`` is shown in error messages."""
        if not (isinstance(text, str) and isinstance(name, str)):
            raise DataError(f"`text` and `name` must be strings, got {type(text).__name__}, {type(name).__name__}")
        return cls(_core.Robot.from_toml_str(text, name))

    # URDF link form (docs/urdf.md) ---------------------------------------------
    @classmethod
    def from_urdf(
        cls, path: str | os.PathLike[str], base_link: str, tip_link: str, *, form: Literal["urdf", "mdh"] = "urdf"
    ) -> Robot:
        """The serial chain from ``base_link`` to ``tip_link`` of a URDF file (docs/urdf.md): fixed joints folded,
        parameters ``jN.x … jN.yaw, jN.offset`` per moving joint, the fixed joints after the last one as ``tool.*``.
        Malformed XML, unknown links, closed loops, floating/planar/mimic joints raise :class:`ModelError` naming
        the file, line and element. ``form="mdh"`` gives the exact modified-DH equivalent instead (:meth:`to_mdh`)."""
        for name, v in (("base_link", base_link), ("tip_link", tip_link)):
            if not isinstance(v, str):
                raise DataError(f"`{name}` must be a link name, got {v!r}")
        if form not in ("urdf", "mdh"):
            raise DataError(f'`form` must be "urdf" or "mdh", got {form!r}')
        robot = cls(_core.urdf_robot(to_path(path, "path"), base_link, tip_link))
        return robot.to_mdh() if form == "mdh" else robot

    def to_mdh(self) -> Robot:
        """The exact modified-DH equivalent of this robot (any convention; docs/urdf.md, "URDF → MDH"): Craig's
        links with a Hayati β where consecutive joint axes are within 45° of parallel, base and tool frames; the same
        forward kinematics for every joint reading (≤ 1e-12), the same joint readings, gains and limits (an axis
        along −z turns the frame, it does not flip the gain). The link geometry is marked for identification; base
        and tool frames are marked when all of this robot's were; joint compliances keep their values. Masses and
        payload are moved into the MDH frames (the same holding torques)."""
        return Robot(_core.robot_to_mdh(self._r))

    def with_mdh(self, mdh: Robot) -> Robot:
        """This URDF chain with the kinematics of ``mdh``, a changed (e.g. calibrated) copy of :meth:`to_mdh` of it:
        the same joints, parameter names and offsets, placements set so that the forward kinematics are ``mdh``'s
        (≤ 1e-12); a base or tool frame is added only when ``mdh`` needs one the chain lacks. :meth:`save_urdf` then
        writes an MDH calibration into a copy of the original URDF. :class:`ModelError` when this robot is not a
        URDF chain or ``mdh`` is not its MDH form (naming the first differing parameter)."""
        if not isinstance(mdh, Robot):
            raise DataError(f"`mdh` must be a Robot, got {type(mdh).__name__}")
        return Robot(_core.urdf_with_mdh_kinematics(self._r, mdh._r))

    def to_link_form(self) -> str:
        """The URDF link-form document of a URDF robot (TOML, ``format = "kinecal-urdf-link-form"``, docs/formats.md):
        every parameter and identify flag; :meth:`from_link_form` reads it back bit for bit. What a calibration result
        stores for a URDF robot. A DH/MDH robot raises :class:`ModelError` (it has :meth:`to_toml`)."""
        return _core.urdf_link_form(self._r)

    @classmethod
    def from_link_form(cls, text: str, name: str = "<string>") -> Robot:
        """The robot of a URDF link-form document (:meth:`to_link_form`); ``name`` is shown in error messages."""
        if not (isinstance(text, str) and isinstance(name, str)):
            raise DataError(f"`text` and `name` must be strings, got {type(text).__name__}, {type(name).__name__}")
        return cls(_core.urdf_link_form_robot(text, name))

    def save_urdf(
        self, path: str | os.PathLike[str], original: str | os.PathLike[str], base_link: str, tip_link: str
    ) -> None:
        """Write a copy of the URDF file ``original`` with the chain ``base_link`` → ``tip_link`` set to this
        robot's values: only the changed ``origin`` numbers are rewritten (joint offsets folded into the origins),
        every other byte is kept; loading it again gives the same kinematics (≤ 1e-12). The base frame is not
        written (it is the world/instrument frame, not part of the file)."""
        for name, v in (("base_link", base_link), ("tip_link", tip_link)):
            if not isinstance(v, str):
                raise DataError(f"`{name}` must be a link name, got {v!r}")
        text = _core.write_urdf(self._r, to_path(original, "original"), base_link, tip_link)
        write_text_atomic(to_path(path, "path"), text)

    def to_urdf(self) -> str:
        """A new URDF text for this robot, whatever its convention: links ``base_link`` (``world`` → ``base_link`` for
        a base frame), ``link1`` … and ``tip_link`` (the TCP); the constant transforms between joints composed into
        the joints' origins. ``Robot.from_urdf`` of it (``world`` or ``base_link`` → ``tip_link``) gives the same
        kinematics. A joint gain other than 1 raises :class:`ModelError` (URDF has none)."""
        return _core.robot_to_urdf(self._r)

    @classmethod
    def builtin(cls, name: str) -> Robot:
        """A built-in robot model by name."""
        if not isinstance(name, str):
            raise DataError(f"`name` must be a built-in robot's name, got {name!r}")
        return cls(_core.Robot.builtin(name))

    @classmethod
    def from_dh(
        cls,
        a: npt.ArrayLike,
        alpha: npt.ArrayLike,
        d: npt.ArrayLike,
        theta: npt.ArrayLike,
        *,
        convention: Literal["dh", "mdh"] = "dh",
        beta: Sequence[float | None] | None = None,
        joint_types: Sequence[str] | None = None,
        gain: npt.ArrayLike | None = None,
        limits: npt.ArrayLike | None = None,
        base: npt.ArrayLike | None = None,
        tool: npt.ArrayLike | None = None,
        name: str = "robot",
    ) -> Robot:
        """Build a robot from per-link arrays, SI units (metres, radians).

        ``convention`` is ``"dh"`` (link ``Rz(θ) Tz(d) Tx(a) Rx(α)``) or ``"mdh"`` (``Rx(α) Tx(a) [Ry(β)] Rz(θ)
        Tz(d)``; for MDH, row i holds α_{i−1} and a_{i−1}). ``theta`` (revolute) or ``d`` (prismatic) are the constant
        offsets added to the joint variable. ``beta`` gives a Hayati β per link (``None`` for none; MDH only).
        ``joint_types`` per link: ``"revolute"`` (default), ``"prismatic"``, ``"fixed"``. ``limits`` is (L, 2) with
        NaN rows for unknown. ``base``/``tool`` are ``(x, y, z, rz, ry, rx)``: ``Tx Ty Tz Rz Ry Rx``.
        """
        cols = {k: as_float_array(v, k) for k, v in (("a", a), ("alpha", alpha), ("d", d), ("theta", theta))}
        n = cols["a"].size
        for k, v in cols.items():
            if v.ndim != 1 or v.size != n:
                raise DataError(f"`{k}` must have shape ({n},) like `a`, got {v.shape}")
            check_finite(v, k)
        if not isinstance(name, str):
            raise DataError(f"`name` must be a string, got {name!r}")
        betas: list[float | None] = (
            [None] * n
            if beta is None
            else [None if b is None else to_float(b, f"beta[{i}]") for i, b in enumerate(_seq(beta, "beta"))]
        )
        types = (
            ["revolute"] * n
            if joint_types is None
            else [t if isinstance(t, str) else repr(t) for t in _seq(joint_types, "joint_types")]
        )
        if not isinstance(convention, str):
            raise DataError(f'`convention` must be "dh" or "mdh", got {convention!r}')
        g = np.ones(n) if gain is None else as_float_array(gain, "gain")
        if g.shape != (n,):
            raise DataError(f"`gain` must have shape ({n},), got {g.shape}")
        check_finite(g, "gain")
        lower: list[float | None] = [None] * n
        upper: list[float | None] = [None] * n
        if limits is not None:
            lim = as_float_array(limits, "limits")
            if lim.shape != (n, 2):
                raise DataError(f"`limits` must have shape ({n}, 2), got {lim.shape}")
            for i, (lo, hi) in enumerate(lim):
                if not (np.isnan(lo) and np.isnan(hi)):
                    lower[i], upper[i] = float(lo), float(hi)

        def frame(v: npt.ArrayLike | None, k: str) -> list[float] | None:
            if v is None:
                return None
            f = as_float_array(v, k)
            if f.shape != (6,):
                raise DataError(f"`{k}` must have shape (6,): x, y, z, rz, ry, rx; got {f.shape}")
            check_finite(f, k)
            return [float(x) for x in f]

        native = _core.Robot.from_links(
            name,
            convention,
            cols["a"].tolist(),
            cols["alpha"].tolist(),
            cols["d"].tolist(),
            cols["theta"].tolist(),
            betas,
            types,
            g.tolist(),
            lower,
            upper,
            frame(base, "base"),
            frame(tool, "tool"),
        )
        return cls(native)

    # ---------------------------------------------------------------- description
    @property
    def name(self) -> str:
        return self._r.name

    @property
    def convention(self) -> str:
        """``"dh"``, ``"mdh"`` or ``"urdf"`` (a chain read from a URDF file)."""
        return self._r.convention

    @property
    def description(self) -> str | None:
        return self._r.description

    @property
    def n_joints(self) -> int:
        """Number of moving joints: the width of a joint vector."""
        return self._r.n_joints

    @property
    def n_links(self) -> int:
        return self._r.n_links

    @property
    def joint_types(self) -> list[str]:
        return self._r.joint_types

    @property
    def joint_limits(self) -> FloatArray:
        """(J, 2) joint limits in SI units, NaN where unknown."""
        return self._r.joint_limits

    def _columns(self, params: str | Iterable[str] | None) -> list[int]:
        if params is None:
            return [i for i, f in enumerate(self._r.parameters.identify) if f]
        if isinstance(params, str) and params == "all":
            return list(range(len(self._r.parameters.names)))
        return self.select(params)

    # ---------------------------------------------------------------- derived robots
    def with_values(self, values: npt.ArrayLike) -> Robot:
        """A copy with all current values replaced (SI, chain order)."""
        v = as_float_array(values, "values")
        m = len(self._r.parameters.names)
        if v.shape != (m,):
            raise DataError(f"`values` must have shape ({m},), got {v.shape}")
        check_finite(v, "values")
        return Robot(self._r.with_values(v))

    def with_parameters(self, changes: Mapping[str, float] | None = None, /, **kw: float) -> Robot:
        """A copy with some parameters changed by name (SI), e.g. ``robot.with_parameters({"j2.a": 0.026})``."""
        upd = dict(changes or {}, **kw)
        names = self._r.parameters.names
        index = {n: i for i, n in enumerate(names)}
        v = self._r.parameters.values.copy()
        for k, x in upd.items():
            if k not in index:
                raise UnknownParameterError(f"unknown parameter `{k}`; the model has {', '.join(names)}")
            v[index[k]] = to_float(x, f"changes[{k!r}]")
        return self.with_values(v)

    def with_identify(self, patterns: str | Iterable[str], source: str | None = None) -> Robot:
        """A copy whose identified parameters are exactly those matching ``patterns``; ``source`` says where that
        choice comes from (results report it; default: "a set given to Robot.with_identify")."""
        if source is not None and not isinstance(source, str):
            raise DataError(f"`source` must be a string, got {source!r}")
        return Robot(self._r.with_identify(self.select(patterns), source))

    @property
    def identify_source(self) -> str:
        """Where the identify flags come from, in words: a robot file's [identify] table, the default set, …"""
        return self._r.identify_source

    def _frame(self, name: str) -> list[float] | None:
        names = self._r.parameters.names
        if f"{name}.x" not in names:
            return None
        v = self._r.parameters.values
        i = names.index(f"{name}.x")
        return [float(x) for x in v[i : i + 6]]

    def with_tool(self, tool: npt.ArrayLike | None) -> Robot:
        """A copy with the TCP at ``tool = (x, y, z, rz, ry, rx)`` in the flange frame (m, rad; ``Tx Ty Tz Rz Ry
        Rx``), or no tool for ``None``. The tool's parameters are fixed (a tool measured on a CMM); everything else is
        kept."""
        t = None if tool is None else _pose6(tool, "tool")
        return Robot(self._r.with_frames(self._frame("base"), t))

    def with_base(self, base: npt.ArrayLike | None) -> Robot:
        """A copy with the robot base at ``base = (x, y, z, rz, ry, rx)`` in the world frame, or none for ``None``."""
        b = None if base is None else _pose6(base, "base")
        return Robot(self._r.with_frames(b, self._frame("tool")))

    def with_payload(self, mass: float | None, com: npt.ArrayLike | None = None) -> Robot:
        """A copy carrying another payload: ``mass`` (kg) with its centre of mass ``com = (x, y, z)`` in the flange
        frame (m); ``with_payload(None)`` removes it. Only for a robot with masses (joint compliance under gravity,
        parameters ``jN.c``); the robot file's ``[payload]`` is the default."""
        m = None if mass is None else to_float(mass, "payload.mass")
        c = None if com is None else [float(x) for x in as_float_array(com, "payload.com").ravel()]
        return Robot(self._r.with_payload(m, c))

    @property
    def payload(self) -> tuple[float, tuple[float, float, float]] | None:
        """The payload as ``(mass kg, (x, y, z) m in the flange frame)``, or ``None``."""
        p = self._r.payload
        return None if p is None else (p[0], (p[1][0], p[1][1], p[1][2]))

    def gravity_torques(self, joints: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Static holding torques against gravity (N·m), joints (n, J) → (n, J): what the joint compliances
        ``jN.c`` multiply (docs/conventions.md, joint errors). Needs a robot with masses."""
        q, single = _joints(joints, self.n_joints)
        tau = self._r.gravity_torques(q)
        return tau[0] if single else tau

    def values_as_nominal(self) -> Robot:
        """A copy whose current values become the nominal ones (a calibrated robot to save)."""
        return Robot(self._r.values_as_nominal())

    def to_toml(self, length_unit: Literal["m", "mm"] = "mm", angle_unit: Literal["rad", "deg"] = "deg") -> str:
        """The robot (current values) as a TOML robot description that :meth:`from_toml_str` reads back."""
        if not (isinstance(length_unit, str) and isinstance(angle_unit, str)):
            raise DataError(f"`length_unit` and `angle_unit` must be unit names, got {length_unit!r}, {angle_unit!r}")
        if self.convention == "urdf":
            raise ModelError(
                f"robot {self.name!r} is a URDF chain, which the TOML robot file cannot describe: write it back into "
                "its URDF with save_urdf(path, original, base_link, tip_link), or save its exact modified-DH "
                "equivalent, to_mdh()"
            )
        return self._r.to_toml(length_unit, angle_unit)

    def save(
        self,
        path: str | os.PathLike[str],
        length_unit: Literal["m", "mm"] = "mm",
        angle_unit: Literal["rad", "deg"] = "deg",
    ) -> None:
        """Write :meth:`to_toml` to ``path`` (atomically; :class:`DataError` naming the path if it cannot be
        written)."""
        write_text_atomic(path, self.to_toml(length_unit, angle_unit))

    # ---------------------------------------------------------------- kinematics
    def fk(
        self, joints: npt.ArrayLike, *, base: bool = True, tool: bool = True, directions: npt.ArrayLike | None = None
    ) -> FloatArray:
        """Forward kinematics: joints (n, J) in rad (m for prismatic) → poses (n, 4, 4) in the world frame.

        A single joint vector (J,) gives one (4, 4) pose. ``base=False`` leaves out the base frame (poses in the robot
        base frame); ``tool=False`` leaves out the tool frame (flange poses). ``directions`` (n, J) of −1/0/+1: the
        direction each joint approached the configuration from (:meth:`approach_directions`), required when the robot
        has a non-zero backlash ``jN.b``. Batches of 16384 or more configurations run in parallel on
        ``RAYON_NUM_THREADS`` threads (see :meth:`identification_jacobian`).
        """
        q, single = _joints(joints, self.n_joints)
        out = self._r.fk(q, to_bool(base, "base"), to_bool(tool, "tool"), _directions(directions, q, single))
        return out[0] if single else out

    def positions(
        self, joints: npt.ArrayLike, *, base: bool = True, tool: bool = True, directions: npt.ArrayLike | None = None
    ) -> FloatArray:
        """TCP positions (n, 3) in metres, world frame (or (3,) for one joint vector); ``directions`` as in
        :meth:`fk`. Batches of 16384 or more configurations run in parallel on ``RAYON_NUM_THREADS`` threads (see
        :meth:`identification_jacobian`)."""
        q, single = _joints(joints, self.n_joints)
        out = self._r.positions(q, to_bool(base, "base"), to_bool(tool, "tool"), _directions(directions, q, single))
        return out[0] if single else out

    def approach_directions(
        self,
        joints: npt.ArrayLike,
        sets: Sequence[str] | None = None,
        explicit: npt.ArrayLike | None = None,
        thresholds: npt.ArrayLike | None = None,
    ) -> FloatArray:
        """The direction (−1, 0, +1) in which each joint approached each configuration, (n, J), by the order rule
        (docs/formats.md): rows in order within their ``sets`` (one name per row; None: one set), the previous row of
        the same set is where the robot came from; a joint that moved by at most its threshold keeps its previous
        direction; the first row of a set has 0 unless ``explicit`` (n, J; −1/0/+1, NaN where not given) says
        otherwise. ``thresholds`` (J,) default to 1e-5 rad for revolute joints and 1e-6 m for prismatic ones."""
        q, _ = _joints(joints, self.n_joints)
        n = q.shape[0]
        if sets is None:
            set_of_row: list[int] = []
        else:
            names = list(sets)
            if len(names) != n:
                raise DataError(f"`sets` must have {n} entries (one per row), got {len(names)}")
            ids: dict[object, int] = {}
            set_of_row = [ids.setdefault(s, len(ids)) for s in names]
        ex = None if explicit is None else np.ascontiguousarray(as_float_array(explicit, "explicit"))
        if ex is not None and ex.shape != q.shape:
            raise DataError(f"`explicit` must have the shape of the joints {q.shape}, got {ex.shape}")
        thr = None if thresholds is None else [float(x) for x in as_float_array(thresholds, "thresholds").ravel()]
        return _core.approach_directions(self._r, q, set_of_row, ex, thr)

    def with_backlash(self, joints: Iterable[int] | None = None, values: Mapping[int, float] | None = None) -> Robot:
        """A copy with a backlash parameter ``jN.b`` (rad; m for a prismatic joint) on the moving joints ``joints``
        (1-based link numbers; None: every moving joint), nominal 0 or ``values[N]``, fixed (free them by name, e.g.
        ``free=["j*.b"]``). The model is δθⱼ = bⱼ·dⱼ, dⱼ the approach direction (docs/conventions.md). Periodic terms
        the robot has are kept."""
        links = self._term_links(joints, "joints", moving_only=True)
        back, harm = self._terms()
        vals = {} if values is None else {to_int(k, "values"): to_float(v, f"values[{k}]") for k, v in values.items()}
        for i in links:
            back[i] = vals.get(i + 1, back[i] if back[i] is not None else 0.0)
        return Robot(self._r.with_joint_terms(back, harm))

    def with_periodic_errors(self, harmonics: Iterable[int] = (1, 2), joints: Iterable[int] | None = None) -> Robot:
        """A copy with periodic joint errors δθⱼ = Σₕ sⱼₕ·sin(h·qⱼ) + cⱼₕ·cos(h·qⱼ) (rad): parameters ``jN.h{h}s`` and
        ``jN.h{h}c`` for each harmonic number h in ``harmonics`` on the revolute joints ``joints`` (1-based link
        numbers; None: every revolute joint), nominal 0, fixed (free them by name, e.g. ``free=["j*.h*"]``). A
        prismatic joint asked for is a ModelError naming it. Terms already present keep their values."""
        hs = sorted({to_int(h, "harmonics") for h in harmonics})
        if not hs:
            raise DataError("`harmonics` is empty: give harmonic numbers, e.g. (1, 2)")
        types = self._link_types()
        revolute_only = joints is None
        links = self._term_links(joints, "joints", moving_only=True)
        back, harm = self._terms()
        for i in links:
            if revolute_only and types[i] != "revolute":
                continue
            have = {h[0]: h for h in harm[i]}
            harm[i] = sorted([have.get(h, (h, 0.0, 0.0)) for h in hs] + [v for k, v in have.items() if k not in hs])
        return Robot(self._r.with_joint_terms(back, harm))

    def _link_types(self) -> list[str]:
        return list(self._r.link_joint_types)

    def _terms(self) -> tuple[list[float | None], list[list[tuple[int, float, float]]]]:
        back, harm = self._r.joint_terms()
        n = self.n_links
        return (list(back) or [None] * n, [list(h) for h in harm] or [[] for _ in range(n)])

    def _term_links(self, joints: Iterable[int] | None, what: str, *, moving_only: bool) -> list[int]:
        types = self._link_types()
        if joints is None:
            return [i for i, t in enumerate(types) if t != "fixed" or not moving_only]
        out = []
        for j in joints:
            k = to_int(j, what)
            if not 1 <= k <= len(types):
                raise DataError(f"`{what}`: link {k} does not exist (the robot has links 1..{len(types)})")
            out.append(k - 1)
        return out

    @property
    def has_backlash(self) -> bool:
        """Whether the model has backlash parameters ``jN.b`` (then its evaluation takes approach directions)."""
        return any(b is not None for b in self._r.joint_terms()[0])

    def identification_jacobian(
        self,
        joints: npt.ArrayLike,
        params: str | Iterable[str] | None = None,
        *,
        kind: Literal["position", "pose"] = "position",
        base: bool = True,
        tool: bool = True,
        directions: npt.ArrayLike | None = None,
    ) -> FloatArray:
        """Analytic identification Jacobian of the TCP w.r.t. parameters (``directions`` as in :meth:`fk`; needed for
        backlash columns ``jN.b`` and a non-zero backlash).

        ``params``: ``None`` for the parameters marked for identification, ``"all"``, or names/``*``-patterns
        (columns in chain order). Returns (3n, m) for ``kind="position"`` and (6n, m) for ``kind="pose"``: rows
        ``[dp; dω]`` per configuration, world frame; units m per parameter unit and rad per parameter unit.

        Batches of 2048 or more configurations are computed in parallel on rayon's global thread pool (size:
        ``RAYON_NUM_THREADS``, read once per process; default: the CPUs available to it); the result is
        bit-identical to a serial computation.
        """
        q, single = _joints(joints, self.n_joints)
        if not isinstance(kind, str) or kind not in ("position", "pose"):
            raise DataError(f'`kind` must be "position" or "pose", got {kind!r}')
        b, t = to_bool(base, "base"), to_bool(tool, "tool")
        d = _directions(directions, q, single)
        jac, _ = self._r.identification_jacobian(q, self._columns(params), kind, b, t, poses=False, directions=d)
        return jac

    def joint_jacobian(self, joints: npt.ArrayLike, *, base: bool = True, tool: bool = True) -> FloatArray:
        """Geometric joint Jacobian (n, 6, J): rows ``[dp; dω]`` of the TCP in the world frame per unit joint
        variable (joint gains included). One joint vector gives (6, J). Batches of 2048 or more configurations run in
        parallel on ``RAYON_NUM_THREADS`` threads (see :meth:`identification_jacobian`)."""
        q, single = _joints(joints, self.n_joints)
        out = self._r.joint_jacobian(q, to_bool(base, "base"), to_bool(tool, "tool"))
        return out[0] if single else out

    def __repr__(self) -> str:
        return repr(self._r)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Robot):
            return NotImplemented
        if "urdf" in (self.convention, other.convention):
            a, b = self._r.parameters, other._r.parameters
            return bool(
                self.convention == other.convention
                and self.name == other.name
                and list(a.names) == list(b.names)
                and np.array_equal(a.values, b.values)
                and np.array_equal(a.nominal, b.nominal)
                and np.array_equal(self.joint_limits, other.joint_limits, equal_nan=True)
            )
        return self.to_toml("m", "rad") == other.to_toml("m", "rad")

    __hash__ = None  # type: ignore[assignment]
