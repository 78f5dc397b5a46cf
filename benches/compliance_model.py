"""The identification benchmark with joint compliance under gravity and three measured points per pose, for
``bench_identify.py``: kinecal against SciPy ``least_squares`` with a vectorised numpy model of the same thing.

Problem: ``kuka_kr6_r700_sixx_trical31`` (the 31 parameters of Icli 2020, Tables 3.4/3.5: 26 geometric and the joint
compliances c2..c6; link masses of its Table 3.3, the 6 kg tool as payload, gravity along -z of the world frame).
Truth: Icli 2020 Table 5.1 (geometric and compliance values). Data: ``n`` random configurations, three SMRs on the tool
measured in every pose (offsets ``SMR_OFFSETS`` in the TCP frame, known), 10 um noise per axis, pose-major rows with
a point name per row (``Measurements.point_ids``). Both fits start from nominal and free the same 31 parameters.

The numpy model is the engine's, written independently (Icli 2020 eq. 3.37-3.56; Craig 2005 for the static
Newton-Euler pass): joint j's effective angle is the reading plus ``c_j tau_j``, ``tau_j = z_j . (D_j x a)`` the torque
it holds, ``D_j`` the first mass moment of everything it carries about a point of its axis, ``a = -g``, evaluated at
the readings. The Jacobian is analytic: the geometric columns at the effective angles plus the coupling through the
torques, ``sum_j c_j col_j dtau_j/dp`` (``col_j`` the point's motion per radian of joint j): an element upstream of
joint j turns gravity relative to it (``dtau_j = -(w x a) . (z_j x D_j)``), one downstream moves the masses after it
(``dtau_j = z_j . ((w x C_e) x a)`` for a rotation about ``w``, ``z_j . ((M_e w) x a)`` for a translation);
``d/dc_j = col_j tau_j``. The masses are read from the robot file; before timing, the torques are checked against
``Robot.gravity_torques`` and positions and Jacobian (every column, every point) against ``Robot.positions`` and
``Robot.identification_jacobian``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

import kinecal

FloatArray = npt.NDArray[np.float64]

ROBOT = "kuka_kr6_r700_sixx_trical31"
ROBOT_FILE = os.path.join(os.path.dirname(__file__), "..", "data", "robots", f"{ROBOT}.toml")
TABLE51 = "kuka_kr6_r700_sixx_icli2020"  # Icli 2020 Table 5.1 geometric values
TABLE51_C = {"j2.c": 2.987, "j3.c": -3.238, "j4.c": -8.723, "j5.c": -25.489, "j6.c": -28.161}  # 1e-3 deg/(N m)
# Three SMRs on the tool, in its TCP frame (m): the TCP and two reflectors 45-80 mm from it.
SMR_OFFSETS = {"smr1": (0.0, 0.0, 0.0), "smr2": (-0.0443, -0.0138, 0.0174), "smr3": (0.0107, -0.0738, 0.0374)}
SEED, NOISE = 2004, 10e-6
TORQUE_TOL, FK_TOL, JAC_TOL = 1e-9, 1e-10, 1e-9  # N m, m, m per parameter unit (compliance columns: m N m / rad)
GRAVITY = np.array([0.0, 0.0, -9.80665])


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of (3, n) arrays (or a (3,) / (3, 1) one broadcast)."""
    return np.stack(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
    )


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    out: FloatArray = (a * b).sum(axis=0)
    return out


class ComplianceChain:
    """Positions of several points on the tool and their analytic identification Jacobian, with joint compliance."""

    def __init__(self, robot: kinecal.Robot, chain_ops: Callable[[kinecal.Robot], list[Any]], path: str) -> None:
        self.ops = chain_ops(robot)
        names = robot.parameter_names
        index = {n: i for i, n in enumerate(names)}
        try:
            import tomllib  # Python >= 3.11
        except ImportError:  # pragma: no cover
            raise SystemExit("compliance_model: reading the robot file's masses needs Python >= 3.11") from None
        with open(path, "rb") as f:
            spec = tomllib.load(f)
        units = spec.get("units", {})
        if units.get("length", "m") != "mm" or "gravity" in spec:
            raise SystemExit("compliance_model: expected a robot file in mm with the default gravity")
        # The elements of the gravity pass: everything before the tool; joint j's element is its theta rotation.
        tool_ops = {index[n] for n in names if n.startswith("tool.")}
        self.ne = next((e for e, op in enumerate(self.ops) if op.index in tool_ops), len(self.ops))
        self.joint_elem = [e for e, op in enumerate(self.ops) if op.joint >= 0]
        # Masses: link l's in its own frame (after its last element, Tz(d)), the payload in the flange frame.
        self.masses: list[tuple[int, float, FloatArray]] = []
        d_elem = [next(e for e, op in enumerate(self.ops) if op.index == index[f"j{j + 1}.d"]) for j in range(6)]
        for j, link in enumerate(spec["joints"]):
            if "mass" in link:
                self.masses.append((d_elem[j], float(link["mass"]), np.asarray(link["com"], dtype=float) * 1e-3))
        pay = robot.payload
        if pay is not None:
            self.masses.append((self.ne - 1, float(pay[0]), np.asarray(pay[1], dtype=float)))
        self.comp = [index.get(f"j{j + 1}.c", -1) for j in range(robot.n_joints)]
        self.gain = [index[f"j{j + 1}.gain"] for j in range(robot.n_joints)]
        self.acc = -GRAVITY

    # ------------------------------------------------------------------ frames
    @staticmethod
    def _start(n: int) -> list[FloatArray]:
        eye = np.eye(4)[:3]
        return [np.repeat(eye[:, k : k + 1], n, axis=1) for k in range(4)]

    @staticmethod
    def _apply(cols: list[FloatArray], op: Any, v: FloatArray, q: FloatArray) -> None:
        if op.kind == "T":
            cols[3] = cols[3] + v[op.index] * cols[op.axis]
            return
        angle = v[op.index] if op.joint < 0 else v[op.index] + v[op.gain_index] * q[:, op.joint]
        c, s = np.cos(angle), np.sin(angle)
        i, j = (op.axis + 1) % 3, (op.axis + 2) % 3
        ci, cj = cols[i], cols[j]
        cols[i] = c * ci + s * cj
        cols[j] = c * cj - s * ci

    def _gravity(self, v: FloatArray, q: FloatArray) -> tuple[list[FloatArray], list[FloatArray], Any, Any]:
        """Per element before the tool, at the readings: axis and origin (world, (3, n)), mass after it and first
        moment about the world origin (suffix sums over the masses it moves)."""
        n = q.shape[0]
        cols = self._start(n)
        axes: list[FloatArray] = []
        orgs: list[FloatArray] = []
        mass = np.zeros(self.ne + 1)
        first = np.zeros((self.ne + 1, 3, n))
        attach = {e: [(m, c) for (ee, m, c) in self.masses if ee == e] for e in range(self.ne)}
        for e in range(self.ne):
            op = self.ops[e]
            self._apply(cols, op, v, q)
            axes.append(cols[op.axis])
            orgs.append(cols[3])
            for m, c in attach[e]:
                point = cols[3] + cols[0] * c[0] + cols[1] * c[1] + cols[2] * c[2]
                mass[e] += m
                first[e] += m * point
        for e in range(self.ne - 1, -1, -1):
            mass[e] += mass[e + 1]
            first[e] += first[e + 1]
        return axes, orgs, mass, first

    def torques(self, v: FloatArray, q: FloatArray, grav: Any = None) -> FloatArray:
        """(n, J) holding torques at the readings ``q`` (``grav``: the gravity pass there, if already made)."""
        axes, orgs, mass, first = self._gravity(v, q) if grav is None else grav
        out = np.zeros(q.shape)
        for j, e in enumerate(self.joint_elem):
            d = first[e] - mass[e] * orgs[e]
            out[:, j] = _dot(axes[e], _cross(d, self.acc[:, None]))
        return out

    def _effective(self, v: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray, Any]:
        """Effective joint values, torques and the gravity pass at the readings."""
        grav = self._gravity(v, q)
        tau = self.torques(v, q, grav)
        qe = q.copy()
        for j, c in enumerate(self.comp):
            if c >= 0:
                qe[:, j] += v[c] * tau[:, j] / v[self.gain[j]]
        return qe, tau, grav

    def positions(self, v: FloatArray, q: FloatArray, offsets: FloatArray) -> FloatArray:
        """(n, k, 3) positions of the k points (``offsets`` (k, 3), TCP frame) at the readings ``q``."""
        qe, _, _ = self._effective(v, q)
        cols = self._start(q.shape[0])
        for op in self.ops:
            self._apply(cols, op, v, qe)
        pts = [cols[3] + cols[0] * o[0] + cols[1] * o[1] + cols[2] * o[2] for o in offsets]
        return np.stack(pts, axis=2).transpose(1, 2, 0)

    def jacobian(self, v: FloatArray, q: FloatArray, offsets: FloatArray, free: list[int]) -> FloatArray:
        """(3 n k, m) d(point positions)/d(v[free]): rows ``[x, y, z]`` of point 0, 1, ... of configuration 0, then
        configuration 1, ...; columns in the order of ``free``. Gains may not be free (not needed here)."""
        n, k, m = q.shape[0], len(offsets), len(free)
        if any(g in free for g in self.gain):
            raise ValueError("ComplianceChain.jacobian: joint gains are not modelled as free parameters")
        col_of = {p: c for c, p in enumerate(free)}
        qe, tau, (axes, orgs, mass, first) = self._effective(v, q)
        # Geometric part at the effective angles: the axis w and origin o just before every op; points (3, k, n).
        cols = self._start(n)
        rec: list[tuple[FloatArray, FloatArray]] = []
        for op in self.ops:
            rec.append((cols[op.axis], cols[3]))
            self._apply(cols, op, v, qe)
        pts = cols[3][:, None, :] + sum(cols[i][:, None, :] * offsets[:, i][None, :, None] for i in range(3))

        def motion(e: int) -> FloatArray:
            w, o = rec[e]
            if self.ops[e].kind == "T":
                return np.broadcast_to(w[:, None, :], pts.shape)
            return _cross(w[:, None, :], pts - o[:, None, :])

        jac = np.zeros((m, 3, k, n))
        for e, op in enumerate(self.ops):
            if op.index in col_of:
                jac[col_of[op.index]] = motion(e)
        comp = [(j, c) for j, c in enumerate(self.comp) if c >= 0]
        if comp:
            # Coupling through the torques (at the readings): dtau[col, t] for every free element column.
            acc = self.acc[:, None]
            ej = np.array([self.joint_elem[j] for j, _ in comp])
            cv = np.array([v[c] for _, c in comp])
            z = np.stack([axes[e] for e in ej])  # (t, 3, n)
            u = np.stack([_cross(axes[e], first[e] - mass[e] * orgs[e]) for e in ej])
            colj = np.stack([motion(e) for e in ej])  # (t, 3, k, n), per radian of each compliant joint
            dtau = np.zeros((m, len(comp), n))
            for e in range(self.ne):
                op = self.ops[e]
                if op.index not in col_of:
                    continue
                w = axes[e]
                if op.kind == "R":
                    up = -(_cross(w, acc)[None] * u).sum(axis=1)
                    down = (_cross(_cross(w, first[e] - mass[e] * orgs[e]), acc)[None] * z).sum(axis=1)
                else:
                    up = np.zeros((len(comp), n))
                    down = (_cross(mass[e] * w, acc)[None] * z).sum(axis=1)
                dtau[col_of[op.index]] = np.where((e < ej)[:, None], up, down)
            jac += np.einsum("tdkn,ctn->cdkn", colj, dtau * cv[None, :, None])
            for t, (j, c) in enumerate(comp):
                if c in col_of:
                    jac[col_of[c]] = colj[t] * tau[:, j]
        out: FloatArray = jac.transpose(3, 2, 1, 0).reshape(3 * n * k, m)
        return out


def problem(n: int) -> tuple[kinecal.Robot, kinecal.Robot, Any, FloatArray]:
    """Nominal and true robot, the measurements (3 points per pose) and the offsets (3, 3)."""
    nominal = kinecal.Robot.load(ROBOT)
    table = kinecal.Robot.load(TABLE51).params
    names = nominal.parameter_names
    v = np.array([table.get(p, x) for p, x in zip(names, nominal.values, strict=True)])
    for p, c in TABLE51_C.items():
        v[names.index(p)] = np.radians(c * 1e-3)
    truth = nominal.with_values(v)
    rng = np.random.default_rng(SEED)
    from kinecal.simulate import random_joints

    q = random_joints(truth, n, rng)
    offsets = np.array(list(SMR_OFFSETS.values()))
    tool = np.array([truth.params[f"tool.{a}"] for a in ("x", "y", "z")])
    pts = np.stack([truth.with_tool((*(tool + o), 0.0, 0.0, 0.0)).positions(q) for o in offsets], axis=1)
    pts = pts + rng.normal(0.0, NOISE, pts.shape)
    k = len(offsets)
    data = kinecal.Measurements(
        "position",
        np.repeat(q, k, axis=0),
        pts.reshape(-1, 3),
        point_ids=[p for _ in range(n) for p in SMR_OFFSETS],
        source=f"<simulated {ROBOT}, 3 SMRs, seed {SEED}>",
    )
    return nominal, truth, data, offsets


def verify(chain: ComplianceChain, robot: kinecal.Robot, q: FloatArray, offsets: FloatArray, free: list[int]) -> str:
    """The numpy model against kinecal's at ``robot`` (torques, positions and Jacobian of every point)."""
    v = np.asarray(robot.values, dtype=float)
    t_err = float(np.abs(chain.torques(v, q) - robot.gravity_torques(q)).max())
    p_np = chain.positions(v, q, offsets)
    j_np = chain.jacobian(v, q, offsets, free).reshape(len(q), len(offsets), 3, len(free))
    tool = np.array([robot.params[f"tool.{a}"] for a in ("x", "y", "z")])
    names = [robot.parameter_names[i] for i in free]
    p_err = j_err = 0.0
    for s, o in enumerate(offsets):
        r = robot.with_tool((*(tool + o), 0.0, 0.0, 0.0))
        p_err = max(p_err, float(np.abs(p_np[:, s] - r.positions(q)).max()))
        jk = r.identification_jacobian(q, names).reshape(len(q), 3, len(free))
        j_err = max(j_err, float(np.abs(j_np[:, s] - jk).max()))
    if not (t_err < TORQUE_TOL and p_err < FK_TOL and j_err < JAC_TOL):
        raise SystemExit(
            f"compliance_model: numpy model != kinecal (torques {t_err:.1e} N m, positions {p_err:.1e} m, "
            f"Jacobian {j_err:.1e}); not timing"
        )
    return f"torques max |err| {t_err:.1e} N m, positions {p_err:.1e} m, Jacobian {j_err:.1e} (31 columns, 3 points)"


def scipy_identify(
    chain: ComplianceChain,
    v0: FloatArray,
    free: list[int],
    q: FloatArray,
    offsets: FloatArray,
    p: FloatArray,
    method: str,
) -> Any:
    """``least_squares`` on the free parameters: residuals = model - measured (m), analytic Jacobian."""
    from scipy.optimize import least_squares

    def full(x: FloatArray) -> FloatArray:
        v = v0.copy()
        v[free] = x
        return v

    def fun(x: FloatArray) -> FloatArray:
        out: FloatArray = (chain.positions(full(x), q, offsets).reshape(-1, 3) - p).ravel()
        return out

    def jac(x: FloatArray) -> FloatArray:
        return chain.jacobian(full(x), q, offsets, free)

    # x_scale="jac": the compliances (1e-5 rad/(N m)) and lengths differ by orders of magnitude, as kinecal's
    # column scaling handles; lm's default diagonal scaling is the same rule.
    return least_squares(fun, v0[free], jac=jac, method=method, x_scale="jac")
