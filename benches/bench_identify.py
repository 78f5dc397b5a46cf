"""Identification benchmark: kinecal vs SciPy least_squares (analytic numpy Jacobian) vs FIGAROH.

Same problem, same data, one run. The problem is kinecal's demo: identify the 26 geometric parameters of the KUKA KR6
R700 sixx (``kinecal.demo.robots()``: nominal and true model, both carrying the tracker target at (30, 20, -100) mm
in the flange frame; ``nominal.identify`` lists the 26 free parameters: base frame, alpha, a, theta, d, and beta of
joint 3) from simulated laser-tracker positions of the target (``simulate_positions(truth, n, seed, noise=10e-6)``),
starting from nominal.

* ``kinecal``: ``kinecal.calibrate(nominal, data)`` end to end from Python (Levenberg-Marquardt, with its
  identifiability analysis, covariance and before/after statistics).
* ``SciPy``: ``scipy.optimize.least_squares`` (methods "lm" and "trf") on the same 26 parameters, with a vectorised
  numpy forward kinematics and analytic identification Jacobian written here (modified DH + Hayati beta, base frame
  Tx Ty Tz Rz Ry Rx, tool frame), checked against kinecal before timing. Its solution is checked against kinecal's.
* ``FIGAROH`` (PyPI ``figaroh``): its own geometric calibration API (``BaseCalibration`` subclass, unified YAML
  config, data CSV) on a URDF of the same nominal robot generated here (each MDH link a fixed origin and a revolute
  joint about z, the target a fixed joint). FIGAROH parametrises differently: ``full_params`` (6 placement errors per
  joint, in the joint frame) reduced by its structural QR to base parameters. The world-to-robot frame is carried by
  joint 1's placement errors (``base_frame: universe``, ``known_baseframe = True``: the URDF's fixed base joint is
  merged into joint 1's placement, so its 6 placement errors are exactly a base-frame error); the target frame is
  known (``known_tipframe = True``), as in kinecal. Its parameters cannot be compared one to one with kinecal's, so
  the two are compared by what they predict: target positions on the identification set and on 500 held-out
  configurations. With ``known_baseframe = False`` (its examples' setting: a separate world frame ``base_*``) FIGAROH
  1.0.2 renames the first six selected parameters to ``base_*`` assuming they are joint 1's; when its QR picks only
  five of joint 1's (it does here at n = 80 and 200) a link parameter is lost and the fit stalls near 0.16 mm RMS;
  that run is shown as an extra row at n <= 1000. Timed: the identification step
  (``solve_optimisation``: a closed-form guess of unknown frames, none here, then SciPy LM with finite differences
  over FIGAROH's per-sample Pinocchio FK) and, separately, the whole pipeline (URDF, YAML and CSV loading,
  ``initialize`` = structural parameter selection, ``solve`` = fit, evaluation and quality report).

A second problem (``compliance_model.py``): the 31 parameters of the TriCal thesis with joint compliance under
gravity (26 geometric + c2..c6, ``kuka_kr6_r700_sixx_trical31``, 6 kg payload), three SMRs measured in every pose,
kinecal ``calibrate`` against SciPy ``least_squares`` with an analytic numpy Jacobian of the same model (geometry,
compliance columns and the coupling of the compliances with the geometry through the gravity torques), checked against
kinecal before timing; both free the same 31 parameters and start from nominal.

Timing: ``time.perf_counter``. kinecal and SciPy: three rounds of one timing block per implementation, alternating
(so that each sees the machine in several states: its speed drifts from second to second on this VM); a block is one
warm-up call (first round) and the best of at least 5 (n <= 1000) or 3 calls, more for fast calls up to 0.5 s.
FIGAROH: best of 5 or 3 at n <= 1000, one run without warm-up at n > 1000 (it takes tens of seconds). Single
process. ``OPENBLAS_NUM_THREADS`` defaults to 1 here (set it to override): numpy's idle OpenBLAS threads
busy-wait and take a core from the other implementations' threads, and these problems are too small for threaded
BLAS to help SciPy.

Run: ``python benches/bench_identify.py [--n N [N ...]] [--quick] [--no-figaroh] [--no-compliance]
[--no-geometric]`` (needs ``scipy``; ``pin`` and
``figaroh`` for the FIGAROH rows: ``pip install figaroh``).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported; see the module docstring

import argparse
import contextlib
import datetime
import io
import platform
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

import kinecal
from kinecal import demo
from kinecal.simulate import simulate_positions

FloatArray = npt.NDArray[np.float64]

SEED = 2004  # the demo's identification seed: n = 80 is exactly `kinecal demo`'s identification set
NOISE = 10e-6  # m per axis
VALID_N, VALID_SEED = 500, 2005  # the demo's validation set, for comparing FIGAROH's predictions
FK_TOL = JAC_TOL = 1e-10
MATCH_LENGTH, MATCH_ANGLE, MATCH_REL = 5e-9, 5e-9, 1e-9  # SciPy vs kinecal parameters: m, rad, relative
AXES = {"x": 0, "y": 1, "z": 2}


# ----------------------------------------------------------------------------- numpy kinematics
@dataclass(frozen=True)
class Op:
    """One elementary transform: ``R<axis>(v[index] [+ v[gain_index] * q[joint]])`` or ``T<axis>(v[index])``."""

    kind: str  # "R" or "T"
    axis: int
    index: int  # into the robot's parameter vector
    joint: int = -1  # joint index of the joint variable, -1 for constant
    gain_index: int = -1


def chain_ops(robot: kinecal.Robot) -> list[Op]:
    """The robot's elementary-transform sequence in chain order (modified DH + optional Hayati beta)."""
    if robot.convention != "mdh" or any(t != "revolute" for t in robot.joint_types):
        raise SystemExit(f"bench_identify: expected a revolute MDH robot, got {robot.convention} {robot.joint_types}")
    index = {name: i for i, name in enumerate(robot.parameter_names)}
    ops: list[Op] = []

    def frame(prefix: str) -> None:
        for kind, ax in [("T", "x"), ("T", "y"), ("T", "z"), ("R", "z"), ("R", "y"), ("R", "x")]:
            name = f"{prefix}.{ax}" if kind == "T" else f"{prefix}.r{ax}"
            if name in index:
                ops.append(Op(kind, AXES[ax], index[name]))

    frame("base")
    for j in range(robot.n_joints):
        k = f"j{j + 1}"
        ops.append(Op("R", 0, index[f"{k}.alpha"]))
        ops.append(Op("T", 0, index[f"{k}.a"]))
        if f"{k}.beta" in index:
            ops.append(Op("R", 1, index[f"{k}.beta"]))
        ops.append(Op("R", 2, index[f"{k}.theta"], j, index[f"{k}.gain"]))
        ops.append(Op("T", 2, index[f"{k}.d"]))
    frame("tool")
    return ops


class NumpyChain:
    """Vectorised batch TCP positions and analytic position identification Jacobian.

    A frame is carried as its four columns (x, y, z axes and origin), each a (3, n) array over all configurations,
    so every elementary transform is a few whole-array operations: a rotation about axis k mixes the other two axis
    columns, a translation along k adds a multiple of column k to the origin.
    """

    def __init__(self, robot: kinecal.Robot) -> None:
        self.ops = chain_ops(robot)

    @staticmethod
    def _apply(cols: list[FloatArray], op: Op, v: FloatArray, q: FloatArray) -> None:
        if op.kind == "T":
            cols[3] = cols[3] + v[op.index] * cols[op.axis]
            return
        angle = v[op.index] if op.joint < 0 else v[op.index] + v[op.gain_index] * q[:, op.joint]
        c, s = np.cos(angle), np.sin(angle)
        i, j = (op.axis + 1) % 3, (op.axis + 2) % 3  # cyclic: R[j, i] = +sin
        ci, cj = cols[i], cols[j]
        cols[i] = c * ci + s * cj
        cols[j] = c * cj - s * ci

    @staticmethod
    def _start(n: int) -> list[FloatArray]:
        eye = np.eye(4)[:3]
        return [np.repeat(eye[:, k : k + 1], n, axis=1) for k in range(4)]

    def positions(self, v: FloatArray, q: FloatArray) -> FloatArray:
        """(n, 3) TCP positions for the full parameter vector ``v`` at joints ``q`` (n, J)."""
        cols = self._start(q.shape[0])
        for op in self.ops:
            self._apply(cols, op, v, q)
        return cols[3].T

    def jacobian(self, v: FloatArray, q: FloatArray, free: list[int]) -> FloatArray:
        """(3n, m) d(position)/d(v[free]), rows ``[x, y, z]`` per configuration, columns in the order of ``free``."""
        n = q.shape[0]
        col_of = {p: c for c, p in enumerate(free)}
        cols = self._start(n)
        records: list[tuple[Op, FloatArray, FloatArray]] = []  # (op, axis w, origin o) just before the op
        for op in self.ops:
            if op.index in col_of or op.gain_index in col_of:
                records.append((op, cols[op.axis], cols[3]))
            self._apply(cols, op, v, q)
        p = cols[3]
        jac = np.empty((n, 3, len(free)))
        for op, w, o in records:
            col = np.cross(w, p - o, axis=0) if op.kind == "R" else w  # w x (p - o) for rotations, w for translations
            if op.index in col_of:
                jac[:, :, col_of[op.index]] = col.T
            if op.gain_index in col_of:
                jac[:, :, col_of[op.gain_index]] = (col * q[:, op.joint]).T
        return jac.reshape(3 * n, len(free))


def verify_numpy(chain: NumpyChain, robot: kinecal.Robot, q: FloatArray, free: list[int]) -> tuple[float, float]:
    v = np.asarray(robot.values, dtype=float)
    fk_err = float(np.abs(chain.positions(v, q) - robot.positions(q)).max())
    jac_err = float(np.abs(chain.jacobian(v, q, free) - robot.identification_jacobian(q)).max())
    if not (fk_err < FK_TOL and jac_err < JAC_TOL):
        raise SystemExit(f"bench_identify: numpy FK/Jacobian != kinecal ({fk_err:.2e} m, {jac_err:.2e}); not timing")
    return fk_err, jac_err


def scipy_identify(
    chain: NumpyChain, v0: FloatArray, free: list[int], q: FloatArray, p: FloatArray, method: str
) -> Any:
    """``least_squares`` on the free parameters, residuals = model - measured positions (m), analytic Jacobian."""
    from scipy.optimize import least_squares

    def full(x: FloatArray) -> FloatArray:
        v = v0.copy()
        v[free] = x
        return v

    def fun(x: FloatArray) -> FloatArray:
        out: FloatArray = (chain.positions(full(x), q) - p).ravel()
        return out

    def jac(x: FloatArray) -> FloatArray:
        return chain.jacobian(full(x), q, free)

    return least_squares(fun, v0[free], jac=jac, method=method)


def rms_of_residuals(r: FloatArray) -> float:
    """RMS of per-point error norms from (n, 3) residuals."""
    return float(np.sqrt((np.asarray(r).reshape(-1, 3) ** 2).sum(axis=1).mean()))


# ----------------------------------------------------------------------------- FIGAROH
def _rot(axis: int, angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    m = np.eye(4)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    m[i, i] = m[j, j] = c
    m[j, i], m[i, j] = s, -s
    return m


def _trans(axis: int, dist: float) -> FloatArray:
    m = np.eye(4)
    m[axis, 3] = dist
    return m


def _frame(p: dict[str, float], prefix: str) -> FloatArray:
    t = np.eye(4)
    for axis, name in enumerate("xyz"):
        t = t @ _trans(axis, p.get(f"{prefix}.{name}", 0.0))
    for axis, name in [(2, "rz"), (1, "ry"), (0, "rx")]:
        t = t @ _rot(axis, p.get(f"{prefix}.{name}", 0.0))
    return t


def kr6_urdf(robot: kinecal.Robot) -> str:
    """URDF of the robot at its current values: world -(fixed, base frame)- base_link -(j1..j6: fixed origin
    Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d), revolute about z)- link6 -(fixed, tool frame)- target.

    Moving Tz(d) before the joint rotation is exact (both act along z). Joint gains must be 1 (a URDF has none).
    """
    import pinocchio as pin  # type: ignore[import-untyped]

    p = robot.params
    if any(abs(p[f"j{j + 1}.gain"] - 1.0) > 0 for j in range(robot.n_joints)):
        raise ValueError("kr6_urdf: joint gains other than 1 have no URDF equivalent")

    def origin(t: FloatArray) -> str:
        xyz = " ".join(f"{x:.17g}" for x in t[:3, 3])
        rpy = " ".join(f"{x:.17g}" for x in pin.rpy.matrixToRpy(t[:3, :3]))
        return f'<origin xyz="{xyz}" rpy="{rpy}"/>'

    lines = [
        '<?xml version="1.0"?>',
        f'<robot name="{robot.name}">',
        '  <link name="world"/>',
        '  <link name="base_link"/>',
    ]
    lines.append(
        f'  <joint name="base_joint" type="fixed"><parent link="world"/><child link="base_link"/>'
        f"{origin(_frame(p, 'base'))}</joint>"
    )
    parent = "base_link"
    lim = np.asarray(robot.joint_limits, dtype=float)
    for j in range(robot.n_joints):
        k = f"j{j + 1}"
        t = _rot(0, p[f"{k}.alpha"]) @ _trans(0, p[f"{k}.a"]) @ _rot(1, p.get(f"{k}.beta", 0.0))
        t = t @ _rot(2, p[f"{k}.theta"]) @ _trans(2, p[f"{k}.d"])
        lo, hi = (-np.pi, np.pi) if np.isnan(lim[j]).any() else lim[j]
        lines.append(f'  <link name="link{j + 1}"/>')
        lines.append(
            f'  <joint name="{k}" type="revolute"><parent link="{parent}"/><child link="link{j + 1}"/>{origin(t)}'
            f'<axis xyz="0 0 1"/><limit lower="{lo:.17g}" upper="{hi:.17g}" effort="100" velocity="1"/></joint>'
        )
        parent = f"link{j + 1}"
    lines.append('  <link name="target"/>')
    lines.append(
        f'  <joint name="target_joint" type="fixed"><parent link="{parent}"/><child link="target"/>'
        f"{origin(_frame(p, 'tool'))}</joint>"
    )
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


FIGAROH_CONFIG = """\
robot:
  name: {name}
tasks:
  calibration:
    enabled: true
    type: kinematic_calibration
    parameters:
      calibration_level: full_params
      include_non_geometric: false
      outlier_threshold: 0.05
    kinematics:
      base_frame: universe
      tool_frame: target
    measurements:
      markers:
        - name: target
          measurable_dof: [true, true, true, false, false, false]
      poses:
        base_pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        tool_pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    data:
      source_file: {data}
      number_of_samples: {n}
"""


def import_figaroh() -> tuple[str, Any]:
    """(version, calibration class) or raise ImportError. The class is FIGAROH's ``BaseCalibration`` with the
    robot-specific cost function its docs ask for: world-frame target position residuals in metres, unweighted (the
    position-only form of its ``_compute_logmap_residuals``), counting its calls."""
    with warnings.catch_warnings():  # ndcurves' boost converters warn on import
        warnings.simplefilter("ignore")
        import figaroh  # type: ignore[import-untyped]
        from figaroh.calibration import BaseCalibration  # type: ignore[import-untyped]
        from figaroh.calibration.calibration_tools import calc_updated_fkm  # type: ignore[import-untyped]

    class KR6Calibration(BaseCalibration):  # type: ignore[misc]
        calls = 0

        def cost_function(self, var: FloatArray) -> FloatArray:
            self.calls += 1
            pee = calc_updated_fkm(self.model, self.data, var, self.q_measured, self.calib_config)
            out: FloatArray = self._compute_logmap_residuals(self.PEE_measured, pee, position_frame="world")
            return out

    try:
        from importlib.metadata import version

        fg_version = version("figaroh")
    except Exception:
        fg_version = getattr(figaroh, "__version__", "unknown")
    return fg_version, KR6Calibration


def write_figaroh_inputs(workdir: str, robot: kinecal.Robot, data: Any) -> tuple[str, str]:
    """URDF, data CSV (columns x1, y1, z1 in m and one per joint name in rad) and unified YAML config."""
    urdf = os.path.join(workdir, "kr6.urdf")
    with open(urdf, "w", encoding="utf-8") as f:
        f.write(kr6_urdf(robot))
    csv = os.path.join(workdir, f"kr6_n{len(data)}.csv")
    names = [f"j{j + 1}" for j in range(robot.n_joints)]
    with open(csv, "w", encoding="utf-8") as f:
        f.write(",".join(["x1", "y1", "z1", *names]) + "\n")
        for pt, q in zip(data.points, data.joints, strict=True):
            f.write(",".join(f"{x:.17g}" for x in (*pt, *q)) + "\n")
    cfg = os.path.join(workdir, f"kr6_n{len(data)}.yaml")
    with open(cfg, "w", encoding="utf-8") as f:
        f.write(FIGAROH_CONFIG.format(name=robot.name, data=csv, n=len(data)))
    return urdf, cfg


def figaroh_pipeline(cls: Any, urdf: str, cfg: str, known_baseframe: bool = True) -> Any:
    """FIGAROH's whole calibration: load URDF, YAML config and CSV, select the parameters, fit, evaluate, report."""
    from figaroh.tools.robot import Robot  # type: ignore[import-untyped]

    robot = Robot(urdf, package_dirs="")
    calib = cls(robot, cfg)
    # Not read from the YAML by FIGAROH: set as its examples do.
    # known_baseframe = True: the world -> robot base error is joint 1's placement error (d_*_j1); False adds a
    # separate world frame (base_px ... base_phiz).
    calib.calib_config["known_baseframe"] = known_baseframe
    calib.calib_config["known_tipframe"] = True  # the target on its measured bracket (kinecal's fixed tool)
    calib.initialize()
    with contextlib.redirect_stdout(io.StringIO()):  # its quality report
        calib.solve(method="lm", enable_logging=False)
    return calib


def figaroh_identify(calib: Any) -> tuple[Any, int]:
    """FIGAROH's identification step on an initialized calibration: (least_squares result, cost-function calls)."""
    calib.calls = 0
    result, _excluded = calib.solve_optimisation(method="lm")
    return result, calib.calls


def figaroh_positions(calib: Any, x: FloatArray, q: FloatArray) -> FloatArray:
    """(n, 3) target positions predicted by FIGAROH's calibrated model (parameters ``x``) at joints ``q``."""
    from figaroh.calibration.calibration_tools import calc_updated_fkm

    cfg = dict(calib.calib_config, NbSample=len(q))
    qf = np.tile(np.asarray(cfg["q0"], dtype=float), (len(q), 1))
    qf[:, cfg["config_idx"]] = q
    flat = calc_updated_fkm(calib.model, calib.data, x, qf, cfg)
    out: FloatArray = np.asarray(flat).reshape(3, -1).T
    return out


# ----------------------------------------------------------------------------- timing and report
MIN_TIMED_SECONDS = 0.5  # fast calls repeat until this much time is spent, so "best of" is not a best of 5 noise draws


BLOCK_ROUNDS = 3  # timing blocks per implementation, alternating between implementations


def timed_rounds(fns: list[Callable[[], Any]], repeats: int) -> list[tuple[float, Any]]:
    """Best wall time and last result of each of ``fns``: ``BLOCK_ROUNDS`` rounds, each timing every function in a
    block of its own (:func:`timed`: warm caches, as in a loop of calls), alternating between functions. On a machine
    whose speed drifts from second to second every implementation gets the same number of chances; interleaving
    single calls instead would hand the shortest call cold caches after each long one."""
    best: list[tuple[float, Any]] = [(float("inf"), None)] * len(fns)
    for r in range(BLOCK_ROUNDS):
        for i, fn in enumerate(fns):
            t, out = timed(fn, repeats, warmup=r == 0)
            if t < best[i][0]:
                best[i] = (t, out)
    return best


def timed(fn: Callable[[], Any], repeats: int, warmup: bool = True) -> tuple[float, Any]:
    """(best wall time in s, the last call's result): after an optional warm-up call, at least ``repeats`` calls
    and, for fast calls, as many more as fit in ``MIN_TIMED_SECONDS`` (at most 2000). Same rule for every
    implementation."""
    out = fn() if warmup else None
    best = float("inf")
    start = time.perf_counter()
    k = 0
    while k < repeats or (time.perf_counter() - start < MIN_TIMED_SECONDS and k < 2000):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        k += 1
    return best, out


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def package_version(name: str) -> str:
    try:
        from importlib.metadata import version

        return version(name)
    except Exception:
        return "not installed"


def machine_lines() -> list[str]:
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 0
    lines = [
        f"CPU: {cpu_model()}, {os.cpu_count()} logical cores ({usable} usable)",
        f"OS: {platform.platform()}",
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy {package_version('scipy')}, "
        f"pinocchio {package_version('pin')}, figaroh {package_version('figaroh')}, "
        f"kinecal {getattr(kinecal, '__version__', 'unknown')}",
        f"Date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
    ]
    threads = [
        f"{k}={os.environ[k]}"
        for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
        if k in os.environ
    ]
    if threads:
        lines.append(" ".join(threads))
    return lines


@dataclass
class Row:
    n: int
    impl: str
    seconds: float | None
    work: str
    rms: float | None  # m
    note: str = ""


def bench_n(n: int, repeats: int, use_figaroh: bool, workdir: str, rows: list[Row]) -> None:
    nominal, truth = demo.robots()
    data = simulate_positions(truth, n, SEED, noise=NOISE)
    valid = simulate_positions(truth, VALID_N, VALID_SEED, noise=NOISE)
    q, p = data.joints, data.points
    free = list(nominal.select(nominal.identify))
    units = [nominal.parameter_units[i] for i in free]
    print(f"\n## n = {n} (seed {SEED}, noise {NOISE * 1e6:g} um per axis), {len(free)} free parameters")

    # ---- kinecal and SciPy, timed in alternating blocks
    have_scipy = True
    try:
        import scipy  # noqa: F401
    except ImportError:
        have_scipy = False
        print("scipy not installed: SciPy rows skipped (pip install scipy)")
    chain = NumpyChain(nominal)
    v0 = np.asarray(nominal.values, dtype=float)
    fns: list[Callable[[], Any]] = [lambda: kinecal.calibrate(nominal, data)]
    if have_scipy:
        fk_err, jac_err = verify_numpy(chain, nominal, q, free)
        print(f"verify numpy vs kinecal (n = {n}): positions max |err| = {fk_err:.1e} m, Jacobian {jac_err:.1e}")
        fns += [lambda m=method: scipy_identify(chain, v0, free, q, p, m) for method in ("lm", "trf")]
    timings = timed_rounds(fns, repeats)
    t_kc, res = timings[0]
    x_kc = np.asarray(res.x)[free]
    rows.append(Row(n, "kinecal `calibrate` (LM, end to end)", t_kc, f"{res.nit} it", res.error_after.rms))
    print(
        f"kinecal: {res.status}, {res.nit} iterations, RMS {res.error_before.rms * 1e3:.3f} mm -> "
        f"{res.error_after.rms * 1e6:.4f} um"
    )

    # ---- SciPy
    if have_scipy:
        for method, (t_sp, sol) in zip(("lm", "trf"), timings[1:], strict=True):
            dx = sol.x - x_kc
            lengths = [i for i, u in enumerate(units) if u == "m"]
            angles = [i for i, u in enumerate(units) if u == "rad"]
            dl, da = float(np.abs(dx[lengths]).max()), float(np.abs(dx[angles]).max())
            rel = float((np.abs(dx) / np.maximum(np.abs(x_kc), 1e-3)).max())
            ok = dl < MATCH_LENGTH and da < MATCH_ANGLE or rel < MATCH_REL
            print(
                f"SciPy {method} vs kinecal parameters: max |dx| lengths {dl * 1e9:.1e} nm, angles {da * 1e6:.1e} "
                f"urad, relative (to max(|x|, 1e-3)) {rel:.1e} ({'match' if ok else 'MISMATCH'}); status {sol.status}"
            )
            rows.append(
                Row(
                    n,
                    f"SciPy `least_squares` {method}, analytic numpy Jacobian",
                    t_sp,
                    f"{sol.nfev} fev / {sol.njev} jev",
                    rms_of_residuals(sol.fun),
                    "" if ok else "solution differs from kinecal",
                )
            )

    # ---- FIGAROH
    if not use_figaroh:
        return
    try:
        _, cls = import_figaroh()
    except ImportError as e:
        print(f"FIGAROH skipped: not importable ({type(e).__name__}: {e}); pip install figaroh")
        rows.append(Row(n, "FIGAROH", None, "n/a", None, "not installed"))
        return
    try:
        urdf, cfg = write_figaroh_inputs(workdir, nominal, data)
        slow = n > 1000
        t_pipe, calib = timed(lambda: figaroh_pipeline(cls, urdf, cfg), 1 if slow else max(1, repeats - 2), not slow)
        t_id, (fres, calls) = timed(lambda: figaroh_identify(calib), 1 if slow else repeats, not slow)
        pnames = list(calib.calib_config["param_name"])
        print(f"FIGAROH identified {len(pnames)} parameters ({calib.calib_config['calib_model']}): {', '.join(pnames)}")
        absorbed = calib.calib_config.get("absorbed_param_name") or []
        print(
            f"FIGAROH absorbed by the frames (dropped): {absorbed or 'none'}; excluded samples: {calib.outlier_indices}"
        )
        dp_ident = float(np.abs(figaroh_positions(calib, fres.x, q) - res.robot.positions(q)).max())
        dp_valid = float(
            np.abs(figaroh_positions(calib, fres.x, valid.joints) - res.robot.positions(valid.joints)).max()
        )
        print(
            f"FIGAROH vs kinecal calibrated models, predicted target positions: max |dp| {dp_ident * 1e9:.1e} nm "
            f"(identification set), {dp_valid * 1e9:.1e} nm ({VALID_N} held-out configurations)"
        )
        fig_rms = rms_of_residuals(np.asarray(fres.fun).reshape(3, -1).T)
        work = f"{fres.nfev} fev ({calls} calls incl. FD)"
        rep = "1 run" if slow else ""
        rows.append(Row(n, "FIGAROH identification (`solve_optimisation`, LM + FD)", t_id, work, fig_rms, rep))
        pipe_rms = float(calib.evaluation_metrics["rmse"])
        rows.append(Row(n, "FIGAROH whole pipeline (load, `initialize`, `solve`)", t_pipe, work, pipe_rms, rep))
        if slow:
            print("FIGAROH with known_baseframe = False: skipped at n > 1000 (a pipeline run takes about a minute)")
            return
        t_alt, alt = timed(lambda: figaroh_pipeline(cls, urdf, cfg, known_baseframe=False), 1, False)
        alt_names = list(alt.calib_config["param_name"])
        alt_rms = float(alt.evaluation_metrics["rmse"])
        print(
            f"FIGAROH with known_baseframe = False: {len(alt_names)} parameters "
            f"(dropped as absorbed: {alt.calib_config.get('absorbed_param_name') or 'none'}), "
            f"RMS {alt_rms * 1e6:.2f} um: {', '.join(alt_names)}"
        )
        label = f"FIGAROH whole pipeline, `known_baseframe = False`: {len(alt_names)} parameters"
        rows.append(Row(n, label, t_alt, f"{alt.LM_result.nfev} fev", alt_rms, "1 run"))
    except Exception as e:  # report, never fake
        print(f"FIGAROH failed at n = {n}: {type(e).__name__}: {e}")
        rows.append(Row(n, "FIGAROH", None, "n/a", None, f"failed: {type(e).__name__}"))


def bench_compliance(n: int, repeats: int, rows: list[Row]) -> None:
    """The 31-parameter problem with joint compliance and three points per pose (compliance_model.py)."""
    import compliance_model as cm

    nominal, truth, data, offsets = cm.problem(n)
    free = list(nominal.select(nominal.identify))
    units = [nominal.parameter_units[i] for i in free]
    q = data.joints[:: len(offsets)]
    p = data.points
    label = f"{n} poses x {len(offsets)} points"
    print(f"\n## compliance, {label} (seed {cm.SEED}, noise {cm.NOISE * 1e6:g} um per axis), {len(free)} free")
    fns: list[Callable[[], Any]] = [lambda: kinecal.calibrate(nominal, data, point_offsets=cm.SMR_OFFSETS)]
    try:
        import scipy  # noqa: F401

        have_scipy = True
    except ImportError:
        have_scipy = False
        print("scipy not installed: SciPy rows skipped (pip install scipy)")
    chain = cm.ComplianceChain(nominal, chain_ops, cm.ROBOT_FILE)
    v0 = np.asarray(nominal.values, dtype=float)
    if have_scipy:
        # at the truth: compliances non-zero, so the torque coupling of every geometric column is exercised
        print(f"verify numpy vs kinecal at the true model (n = {n}): {cm.verify(chain, truth, q, offsets, free)}")
        fns += [lambda m=method: cm.scipy_identify(chain, v0, free, q, offsets, p, m) for method in ("lm", "trf")]
    timings = timed_rounds(fns, repeats)
    t_kc, res = timings[0]
    x_kc = np.asarray(res.x)[free]
    rows.append(Row(n, f"kinecal `calibrate`, compliance, {label}", t_kc, f"{res.nit} it", res.error_after.rms))
    print(
        f"kinecal: {res.status}, {res.nit} iterations, RMS {res.error_before.rms * 1e3:.3f} mm -> "
        f"{res.error_after.rms * 1e6:.4f} um"
    )
    if not have_scipy:
        return
    for method, (t_sp, sol) in zip(("lm", "trf"), timings[1:], strict=True):
        dx = sol.x - x_kc
        lengths = [i for i, u in enumerate(units) if u == "m"]
        angles = [i for i, u in enumerate(units) if u == "rad"]
        comp = [i for i, u in enumerate(units) if u not in ("m", "rad")]
        dl, da = float(np.abs(dx[lengths]).max()), float(np.abs(dx[angles]).max())
        dc = float((np.abs(dx[comp]) / np.abs(x_kc[comp])).max())
        rel = float((np.abs(dx) / np.maximum(np.abs(x_kc), 1e-3)).max())
        ok = (dl < MATCH_LENGTH and da < MATCH_ANGLE or rel < MATCH_REL) and dc < 1e-5
        print(
            f"SciPy {method} vs kinecal parameters: max |dx| lengths {dl * 1e9:.1e} nm, angles {da * 1e6:.1e} urad, "
            f"compliances {dc:.1e} relative ({'match' if ok else 'MISMATCH'}); status {sol.status}"
        )
        rows.append(
            Row(
                n,
                f"SciPy `least_squares` {method}, analytic numpy Jacobian, compliance, {label}",
                t_sp,
                f"{sol.nfev} fev / {sol.njev} jev",
                rms_of_residuals(sol.fun),
                "" if ok else "solution differs from kinecal",
            )
        )


def print_table(rows: list[Row]) -> None:
    print()
    print("| n | implementation | time (ms) | iterations / evaluations | final RMS residual (um) | time / kinecal |")
    print("|---:|---|---:|---|---:|---:|")
    base: dict[tuple[int, bool], float] = {}
    for r in rows:
        if r.impl.startswith("kinecal") and r.seconds is not None:
            base[r.n, "compliance" in r.impl] = r.seconds
    for r in rows:
        t = "n/a" if r.seconds is None else f"{r.seconds * 1e3:,.3g}" if r.seconds < 1 else f"{r.seconds * 1e3:,.0f}"
        rms = "n/a" if r.rms is None else f"{r.rms * 1e6:.4f}"
        key = (r.n, "compliance" in r.impl)
        ratio = "n/a" if r.seconds is None or key not in base else f"{r.seconds / base[key]:,.1f}x"
        impl = r.impl + (f" ({r.note})" if r.note else "")
        print(f"| {r.n:,} | {impl} | {t} | {r.work} | {rms} | {ratio} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=None, help="measurement counts (default 80 10000)")
    ap.add_argument("--quick", action="store_true", help="n = 80 200, 2 repeats (smoke test)")
    ap.add_argument("--no-figaroh", action="store_true", help="skip the FIGAROH rows")
    ap.add_argument("--no-compliance", action="store_true", help="skip the joint-compliance rows")
    ap.add_argument("--no-geometric", action="store_true", help="skip the 26-parameter geometric rows")
    args = ap.parse_args(argv)
    sizes = args.n if args.n is not None else ([80, 200] if args.quick else [80, 10_000])

    print(
        "# bench_identify: KUKA KR6 R700 sixx + tracker target, 26 geometric parameters, simulated positions; "
        "31 parameters with joint compliance, three points per pose (compliance_model.py)"
    )
    for line in machine_lines():
        print(line)
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="bench_identify_") as workdir:
        for n in sizes:
            repeats = 2 if args.quick else (5 if n <= 1000 else 3)
            if not args.no_geometric:
                bench_n(n, repeats, not args.no_figaroh, workdir, rows)
            if not args.no_compliance:
                bench_compliance(n, repeats, rows)

    print()
    print(
        "Times: kinecal and SciPy best of 3 alternating blocks of >= 5 (n <= 1000) or 3 calls (more for fast calls, up "
        "to 0.5 s per block) after one warm-up; FIGAROH pipeline best of 3 at n <= 1000, and one run "
        "without warm-up for FIGAROH at n > 1000. kinecal includes its identifiability analysis, covariance and "
        "statistics. SciPy: fev/jev = residual/Jacobian evaluations. FIGAROH: fev as least_squares reports it, calls "
        "= all cost-function evaluations including its finite-difference Jacobian; the pipeline row counts its fit. "
        "RMS: of the per-point 3-D error norms on the identification set."
    )
    print_table(rows)
    print()
    for line in machine_lines():
        print(f"- {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
