"""Forward kinematics and identification Jacobian benchmark: kinecal vs Pinocchio vs vectorised numpy.

Same robot (kinecal's built-in KUKA KR6 R700 sixx, modified DH + Hayati beta, world base frame), same joint
configurations (uniform inside the joint limits, fixed seed), one run. Three tasks per implementation:

* ``fk``: flange/TCP poses (n, 4, 4) in the world frame;
* ``positions``: TCP positions (n, 3);
* ``fk+jacobian``: FK plus the 3x31 position identification Jacobian (26 geometric parameters + 5 joint gains).
  Pinocchio has no identification Jacobian for DH parameters; its closest comparable work is the frame kinematic
  regressor (6 x 6(njoints) derivative of the frame pose w.r.t. all joint placements), computed per configuration.

kinecal is timed through its public Python API, so its times include input conversion and output allocation.
kinecal runs large batches in parallel on rayon's thread pool (``RAYON_NUM_THREADS`` threads, default the usable
logical CPUs): it is timed twice, each time in a fresh subprocess (the pool size is fixed per process), with the
thread count of this process and with ``RAYON_NUM_THREADS=1``; both subprocesses set ``OPENBLAS_NUM_THREADS=1`` so
that numpy's idle BLAS threads, which busy-wait after start-up and after BLAS calls, do not compete for its cores.
Pinocchio is timed as a Python user writes it: a per-configuration loop, results stored into a preallocated array,
one thread.

Run: ``python benches/bench_fk.py [--n N] [--repeats R] [--rounds K] [--quick]``; ``RAYON_NUM_THREADS=k python
benches/bench_fk.py`` times kinecal with k threads (and 1).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import numpy.typing as npt

import kinecal

FloatArray = npt.NDArray[np.float64]

ROBOT = "kuka_kr6_r700_sixx"
SEED = 20240611
FK_TOL = 1e-12
JAC_TOL = 1e-10
AXES = {"x": 0, "y": 1, "z": 2}


# ----------------------------------------------------------------------------- elementary transforms
def rot(axis: int, angle: float | FloatArray) -> FloatArray:
    """Rotation about coordinate axis ``axis`` (0, 1, 2) as (4, 4), or (n, 4, 4) for an array of angles."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (4, 4))
    m[..., 3, 3] = 1.0
    m[..., axis, axis] = 1.0
    i, j = [k for k in range(3) if k != axis]
    if axis == 1:  # Ry: z -> x is the positive sense
        i, j = j, i
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def trans(axis: int, dist: float) -> FloatArray:
    """Translation along coordinate axis ``axis`` (0, 1, 2) as (4, 4)."""
    m = np.eye(4)
    m[axis, 3] = dist
    return m


@dataclass(frozen=True)
class Op:
    """One elementary transform of the chain: ``R<axis>(value [+ gain * q[joint]])`` or ``T<axis>(value)``."""

    kind: str  # "R" or "T"
    axis: int
    param: str  # parameter name holding ``value``
    value: float
    joint: int = -1  # joint index for the joint variable (theta), -1 for constant
    gain: float = 1.0
    gain_param: str = ""


def chain_ops(robot: kinecal.Robot) -> list[Op]:
    """The elementary-transform sequence of the robot, read from ``robot.params`` (modified DH + optional beta)."""
    if robot.convention != "mdh" or any(t != "revolute" for t in robot.joint_types):
        raise SystemExit(f"bench_fk: expected a revolute modified-DH robot, got {robot.convention} {robot.joint_types}")
    p = robot.params
    ops: list[Op] = []

    def frame(prefix: str) -> None:
        for kind, name in [("T", "x"), ("T", "y"), ("T", "z"), ("R", "z"), ("R", "y"), ("R", "x")]:
            pname = f"{prefix}.{kind.lower() + name if kind == 'R' else name}"
            if pname in p:
                ops.append(Op(kind, AXES[name], pname, p[pname]))

    frame("base")
    for j in range(robot.n_joints):
        k = f"j{j + 1}"
        ops.append(Op("R", 0, f"{k}.alpha", p[f"{k}.alpha"]))
        ops.append(Op("T", 0, f"{k}.a", p[f"{k}.a"]))
        if f"{k}.beta" in p:
            ops.append(Op("R", 1, f"{k}.beta", p[f"{k}.beta"]))
        ops.append(Op("R", 2, f"{k}.theta", p[f"{k}.theta"], j, p[f"{k}.gain"], f"{k}.gain"))
        ops.append(Op("T", 2, f"{k}.d", p[f"{k}.d"]))
    frame("tool")
    return ops


def op_matrix(op: Op, q: FloatArray | None = None) -> FloatArray:
    """(4, 4) for a constant op, (n, 4, 4) for a joint op evaluated at joints ``q`` (n, J)."""
    if op.kind == "T":
        return trans(op.axis, op.value)
    if op.joint < 0:
        return rot(op.axis, op.value)
    assert q is not None
    return rot(op.axis, op.value + op.gain * q[:, op.joint])


# ----------------------------------------------------------------------------- numpy implementation
class NumpyKinematics:
    """Vectorised numpy batch FK and analytic position identification Jacobian (all configurations at once)."""

    def __init__(self, robot: kinecal.Robot) -> None:
        self.ops = chain_ops(robot)
        # FK: fold the constant ops between joints into one (4, 4) each; segments[j] precedes joint op j.
        self.segments: list[FloatArray] = []
        self.joint_ops: list[Op] = []
        acc = np.eye(4)
        for op in self.ops:
            if op.joint >= 0:
                assert op.kind == "R" and op.axis == 2, "joint variables are Rz(theta + gain q) in modified DH"
                self.segments.append(acc)
                self.joint_ops.append(op)
                acc = np.eye(4)
            else:
                acc = acc @ op_matrix(op)
        self.tail = acc
        self.constants = [None if op.joint >= 0 else op_matrix(op) for op in self.ops]

    def fk(self, q: FloatArray) -> FloatArray:
        t: FloatArray | None = None
        for seg, op in zip(self.segments, self.joint_ops, strict=True):
            # seg @ Rz(v) for all configurations without a matmul: only columns 0 and 1 change.
            v = op.value + op.gain * q[:, op.joint]
            c, s = np.cos(v)[:, None], np.sin(v)[:, None]
            link = np.empty((q.shape[0], 4, 4))
            link[:, :, 0] = c * seg[:, 0] + s * seg[:, 1]
            link[:, :, 1] = c * seg[:, 1] - s * seg[:, 0]
            link[:, :, 2:] = seg[:, 2:]
            t = link if t is None else t @ link
        assert t is not None
        return t @ self.tail

    def positions(self, q: FloatArray) -> FloatArray:
        out: FloatArray = self.fk(q)[:, :3, 3].copy()
        return out

    def identification_jacobian(self, q: FloatArray, columns: list[str]) -> FloatArray:
        """(3n, m) position Jacobian, rows ``[x, y, z]`` per configuration, columns in the order of ``columns``."""
        n = q.shape[0]
        wanted = set(columns)
        frames: dict[str, tuple[Op, FloatArray]] = {}  # param -> (op, world frame just before the op)
        t = np.broadcast_to(np.eye(4), (n, 4, 4))
        for op, const in zip(self.ops, self.constants, strict=True):
            if op.param in wanted or op.gain_param in wanted:
                frames[op.param] = (op, t)
            t = t @ (op_matrix(op, q) if const is None else const)
        p = t[:, :3, 3]
        jac = np.empty((n, 3, len(columns)))
        theta_col: dict[str, FloatArray] = {}
        for op, before in frames.values():
            w = before[:, :3, op.axis]
            col = np.cross(w, p - before[:, :3, 3]) if op.kind == "R" else w
            if op.gain_param:
                theta_col[op.gain_param] = col * q[:, op.joint, None]
            if op.param in wanted:
                jac[:, :, columns.index(op.param)] = col
        for name, col in theta_col.items():
            if name in wanted:
                jac[:, :, columns.index(name)] = col
        return jac.reshape(3 * n, len(columns))


# ----------------------------------------------------------------------------- pinocchio implementation
def pinocchio_model(robot: kinecal.Robot) -> tuple[Any, int]:
    """A ``pin.Model`` equal to the kinecal robot: 6 RZ joints, placements from the constant transforms, and a
    ``flange`` frame. Joint i's variable is ``gain_i * q_i`` (the theta offsets live in the placements)."""
    import pinocchio as pin  # type: ignore[import-untyped]

    model = pin.Model()
    parent = 0
    placement = np.eye(4)  # constant transforms accumulated since the last joint
    for op in chain_ops(robot):
        if op.joint >= 0:
            placement = placement @ rot(op.axis, op.value)
            parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(placement), f"j{op.joint + 1}")
            placement = np.eye(4)
        else:
            placement = placement @ op_matrix(op)
    fid = model.addFrame(pin.Frame("flange", parent, 0, pin.SE3(placement), pin.FrameType.OP_FRAME))
    return model, fid


def pinocchio_gains(robot: kinecal.Robot) -> FloatArray:
    return np.array([robot.params[f"j{j + 1}.gain"] for j in range(robot.n_joints)])


def verify_pinocchio(robot: kinecal.Robot, q: FloatArray) -> tuple[float, float]:
    import pinocchio as pin

    model, fid = pinocchio_model(robot)
    data = model.createData()
    qp = q * pinocchio_gains(robot)
    ref = robot.fk(q)
    err_p = err_r = 0.0
    for k in range(q.shape[0]):
        pin.forwardKinematics(model, data, qp[k])
        m = pin.updateFramePlacement(model, data, fid)
        err_p = max(err_p, float(np.abs(m.translation - ref[k, :3, 3]).max()))
        err_r = max(err_r, float(np.abs(m.rotation - ref[k, :3, :3]).max()))
    if not (err_p < FK_TOL and err_r < FK_TOL):
        raise SystemExit(f"bench_fk: pinocchio FK != kinecal FK: max |dp| = {err_p:.3e} m, max |dR| = {err_r:.3e}")
    return err_p, err_r


def pinocchio_tasks(robot: kinecal.Robot) -> dict[str, Callable[[FloatArray], object]]:
    import pinocchio as pin

    model, fid = pinocchio_model(robot)
    data = model.createData()
    gains = pinocchio_gains(robot)
    ncols = 6 * (model.njoints - 1)

    def fk(q: FloatArray) -> FloatArray:
        qp = q * gains
        out = np.empty((q.shape[0], 4, 4))
        for k in range(q.shape[0]):
            pin.forwardKinematics(model, data, qp[k])
            out[k] = pin.updateFramePlacement(model, data, fid).homogeneous
        return out

    def positions(q: FloatArray) -> FloatArray:
        qp = q * gains
        out = np.empty((q.shape[0], 3))
        for k in range(q.shape[0]):
            pin.forwardKinematics(model, data, qp[k])
            out[k] = pin.updateFramePlacement(model, data, fid).translation
        return out

    def fk_regressor(q: FloatArray) -> FloatArray:
        qp = q * gains
        out = np.empty((q.shape[0], 6, ncols))
        for k in range(q.shape[0]):
            pin.forwardKinematics(model, data, qp[k])
            out[k] = pin.computeFrameKinematicRegressor(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        return out

    return {"fk": fk, "positions": positions, "fk+jacobian": fk_regressor}


# ----------------------------------------------------------------------------- timing
WARMUP_S = 0.2


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """Best wall time (s) of ``repeats`` calls after warming up: calls for ``WARMUP_S`` seconds (at least one), so
    that idle cores of a virtual or power-managed machine are awake and clocked up before timing starts."""
    t_end = time.perf_counter() + WARMUP_S
    fn()
    while time.perf_counter() < t_end:
        fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_lines() -> list[str]:
    try:
        import pinocchio as pin

        pin_version = pin.__version__
    except ImportError:
        pin_version = "not installed"
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 0
    lines = [
        f"CPU: {cpu_model()}, {os.cpu_count()} logical cores ({usable} usable)",
        f"OS: {platform.platform()}",
        f"Python {platform.python_version()}, numpy {np.__version__}, pinocchio {pin_version}, "
        f"kinecal {getattr(kinecal, '__version__', 'unknown')}",
        f"Date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
    ]
    if "OPENBLAS_CORETYPE" in os.environ:
        lines.append(f"OPENBLAS_CORETYPE={os.environ['OPENBLAS_CORETYPE']}")
    return lines


def usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def rayon_threads() -> tuple[int, str]:
    """Size of rayon's global pool in this process and where it comes from (rayon's own rule: a positive
    ``RAYON_NUM_THREADS``, else the available parallelism)."""
    env = os.environ.get("RAYON_NUM_THREADS", "")
    if env.isdigit() and int(env) > 0:
        return int(env), f"RAYON_NUM_THREADS={env}"
    return usable_cpus(), "usable logical CPUs (RAYON_NUM_THREADS unset)"


def kinecal_timings(robot: kinecal.Robot, q: FloatArray, params: list[str], repeats: int) -> dict[str, float]:
    """Best time per configuration (ns) of each kinecal task, public API."""
    n = q.shape[0]
    tasks: dict[str, Callable[[], object]] = {
        "fk": lambda: robot.fk(q),
        "positions": lambda: robot.positions(q),
        "fk+jacobian": lambda: robot.identification_jacobian(q, params),
    }
    return {task: best_time(fn, repeats) / n * 1e9 for task, fn in tasks.items()}


def subprocess_timings(argv: list[str], rayon_num_threads: str | None) -> dict[str, float]:
    """:func:`kinecal_timings` in a fresh interpreter (rayon's pool size is fixed per process) with
    ``RAYON_NUM_THREADS=rayon_num_threads`` (``None``: as in this process) and ``OPENBLAS_NUM_THREADS=1``: kinecal
    does not use BLAS, and this keeps numpy's idle BLAS threads from spinning on the cores kinecal's workers use
    (OpenBLAS threads busy-wait for a while after start-up and after each BLAS call)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    if rayon_num_threads is not None:
        env["RAYON_NUM_THREADS"] = rayon_num_threads
    cmd = [sys.executable, os.path.abspath(__file__), "--kinecal-only", *argv]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    result: dict[str, float] = json.loads(out.strip().splitlines()[-1])
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None, help="number of joint configurations (default 10000)")
    ap.add_argument("--quick", action="store_true", help="small n and few repeats (smoke test)")
    ap.add_argument(
        "--repeats", type=int, default=None, help="timed calls per task, best kept (default 20; pinocchio 5)"
    )
    ap.add_argument(
        "--rounds", type=int, default=None, help="alternating timing rounds, best kept (default 3; --quick 1)"
    )
    ap.add_argument("--kinecal-only", action="store_true", help=argparse.SUPPRESS)  # kinecal timing subprocesses
    args = ap.parse_args(argv)
    n = args.n if args.n is not None else (1000 if args.quick else 10_000)
    # Best of 20: one call of a parallel batch is ~1 ms, and a shared or virtual machine's scheduling noise (waking
    # idle worker threads) makes single calls vary by ±50%; the best of many is the repeatable figure.
    repeats = args.repeats if args.repeats is not None else (2 if args.quick else 20)
    rounds = args.rounds if args.rounds is not None else (1 if args.quick else 3)
    pin_n, pin_repeats = (min(n, 200), 2) if args.quick else (min(n, 2000), max(3, repeats // 4))

    robot = kinecal.Robot.load(ROBOT)
    lim = np.asarray(robot.joint_limits)
    rng = np.random.default_rng(SEED)
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(n, robot.n_joints))
    params = list(robot.identify) + [f"j{j}.gain" for j in range(2, 7)]
    columns = [robot.parameter_names[i] for i in robot.select(params)]  # kinecal's column order (chain order)
    if args.kinecal_only:
        print(json.dumps(kinecal_timings(robot, q, params, repeats)))
        return 0
    threads, threads_from = rayon_threads()

    print(f"# bench_fk: {ROBOT}, n = {n} configurations (seed {SEED}), {len(columns)} Jacobian columns")
    for line in machine_lines():
        print(line)
    print(f"kinecal threads: {threads} ({threads_from}), and 1 (RAYON_NUM_THREADS=1); both in subprocesses")

    # ---- verification
    npk = NumpyKinematics(robot)
    fk_err = float(np.abs(npk.fk(q) - robot.fk(q)).max())
    jac_ref = robot.identification_jacobian(q, params)
    jac_err = float(np.abs(npk.identification_jacobian(q, columns) - jac_ref).max())
    print(f"verify numpy vs kinecal: FK max |err| = {fk_err:.2e}, Jacobian {jac_ref.shape} max |err| = {jac_err:.2e}")
    if not (fk_err < FK_TOL and jac_err < JAC_TOL):
        raise SystemExit("bench_fk: numpy implementation disagrees with kinecal; not timing")
    have_pin = True
    try:
        err_p, err_r = verify_pinocchio(robot, q[:100])
        print(f"verify pinocchio vs kinecal (100 configs): max |dp| = {err_p:.2e} m, max |dR| = {err_r:.2e}")
    except ImportError:
        have_pin = False
        print("pinocchio not installed: skipping")

    # ---- timing (ns per configuration)
    nv: dict[str, Callable[[], object]] = {
        "fk": lambda: npk.fk(q),
        "positions": lambda: npk.positions(q),
        "fk+jacobian": lambda: npk.identification_jacobian(q, columns),
    }
    sub_argv = ["--n", str(n), "--repeats", str(repeats)] + (["--quick"] if args.quick else [])
    results: dict[str, dict[str, float]] = {"kinecal": {}, "kinecal1": {}, "numpy": {}, "pinocchio": {}}

    def keep_best(implementation: str, timings: dict[str, float]) -> None:
        best = results[implementation]
        for task, t in timings.items():
            best[task] = min(best.get(task, float("inf")), t)

    # Alternating rounds, best per implementation and task: the machine's speed drifts from minute to minute, and
    # interleaving gives every implementation the same chances.
    for _ in range(rounds):
        keep_best("kinecal", subprocess_timings(sub_argv, None))
        if threads != 1:
            keep_best("kinecal1", subprocess_timings(sub_argv, "1"))
        keep_best("numpy", {task: best_time(fn, repeats) / n * 1e9 for task, fn in nv.items()})
        if have_pin:
            qp = q[:pin_n]
            tasks = pinocchio_tasks(robot).items()
            keep_best("pinocchio", {task: best_time(partial(fn, qp), pin_repeats) / pin_n * 1e9 for task, fn in tasks})
    if threads == 1:
        results["kinecal1"] = results["kinecal"]

    labels = {
        "fk": "FK, pose (4x4)",
        "positions": "FK, position only",
        "fk+jacobian": f"FK + 3x{len(columns)} identification Jacobian",
    }
    print()
    print(
        f"{rounds} alternating rounds (kinecal, kinecal 1 thread, numpy, pinocchio), best kept; per round "
        f"kinecal/numpy: n = {n}, best of {repeats}; pinocchio: Python loop over {pin_n} configurations, "
        f"best of {pin_repeats}. kinecal times include input conversion (public API); kinecal is timed in fresh "
        f"subprocesses with {threads} thread{'s' if threads != 1 else ''} ({threads_from}) and with 1 "
        f"(RAYON_NUM_THREADS=1), both with OPENBLAS_NUM_THREADS=1 (no idle BLAS threads spinning on its cores); "
        f"numpy and pinocchio are timed in this process, pinocchio on one thread. Pinocchio's Jacobian task is "
        f"forwardKinematics + computeFrameKinematicRegressor (6x{6 * robot.n_joints}, LOCAL_WORLD_ALIGNED)."
    )
    print()
    kt = f"kinecal, {threads} thread{'s' if threads != 1 else ''}"
    print(
        f"| Task | {kt} (ns/config) | kinecal, 1 thread (ns/config) | numpy vectorised (ns/config) "
        f"| pinocchio loop (ns/config) | numpy / kinecal | pinocchio / kinecal ({threads} thr) "
        "| pinocchio / kinecal (1 thr) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for task, label in labels.items():
        k = results["kinecal"][task]
        k1 = results["kinecal1"][task]
        v = results["numpy"][task]
        pn = results["pinocchio"].get(task)
        pin_ns = f"{pn:,.0f}" if pn is not None else "n/a"
        pin_ratio = f"{pn / k:,.1f}x" if pn is not None else "n/a"
        pin_ratio1 = f"{pn / k1:,.1f}x" if pn is not None else "n/a"
        print(f"| {label} | {k:,.0f} | {k1:,.0f} | {v:,.0f} | {pin_ns} | {v / k:,.1f}x | {pin_ratio} | {pin_ratio1} |")
    print()
    for line in machine_lines():
        print(f"- {line}")
    print(
        f"- kinecal threads: {threads} ({threads_from}); load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
