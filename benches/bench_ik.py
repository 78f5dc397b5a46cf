"""Inverse kinematics benchmark: kinecal vs Robotics Toolbox for Python (C++ ``ik_LM``) vs ikpy, same poses, same
acceptance test, success rates and time per pose.

Robots: kinecal's built-in KUKA KR6 R700 sixx (modified DH, world base frame; flange as TCP) — nominal (kinecal has a
closed form for it) and calibrated (the identified values of Icli 2020 Table 5.1: axes 4–6 no longer meet, Hayati β
on axes 2–3, so no closed form). Both peers get the exact same kinematics, built from kinecal's parameter table as
an elementary-transform sequence (rtb ``ETS``) or URDF-style links (ikpy), checked against kinecal's FK to 1e-12
before anything is timed.

Poses: FK of joint vectors uniform inside the joint limits (fixed seed), so every pose is reachable. A solution is
accepted, for every solver alike, when kinecal's FK of the returned joints is within 1e-9 m and 1e-9 rad of the
pose and the joints are inside the limits. Seeds: ``q0 = q_true + U(−0.2, 0.2)`` rad per joint (a "nearby" seed, as
a controller's previous position), the same for every solver.

Tasks (per pose; kinecal through its public batch API, so times include conversions and output allocation; the
peers in a Python loop over poses, as their users write it):

* kinecal ``closed form, all``: every solution (up to 8) of the nominal model;
* kinecal ``nearest``: the one solution nearest to the seed (closed form on the nominal model; on the calibrated
  model, the numerical solver from the nominal closed form's branch nearest to the seed);
* kinecal ``all`` (calibrated): every solution, by the numerical solver from each branch of the nominal closed form;
* kinecal ``LM from q0``: Levenberg–Marquardt from the seed alone (``method="numerical"``), tolerance 1e-10;
* rtb ``ik_LM from q0``: one search (``slimit=1``) from the seed, 100 iterations, ``tol`` = ½(1e-10)² on rtb's
  ½‖e‖², joint limits on;
* rtb ``ik_LM random restarts``: rtb's default strategy (random seeds, up to 100 searches);
* ikpy from q0: ``inverse_kinematics_frame`` with full orientation (scipy least squares), on a subsample.

A third robot, ``compliant``: the calibrated KR6 with Icli's identified joint compliances c2…c6 (Table 5.1) and the
robot file's 6 kg payload — joint deflections of a few millirad under gravity. Poses are its full FK (deflections
included) and acceptance uses it too; kinecal solves the geometry and inverts the joint-error layer. The peers have
no joint-error model (their chains are the geometry), so only kinecal rows are timed; a second ``compliant`` row set
on the nominal geometry (``compliant nominal``) shows the closed form through the layer.

kinecal runs batches of ≥ 512 poses in parallel on rayon's pool: it is timed in this process (all cores) and, with
``--threads1``, reported as measured in a child with ``RAYON_NUM_THREADS=1``.

``OPENBLAS_NUM_THREADS`` defaults to 1 here (set it to override), as in the other benches: after the peers' numpy
calls, idle OpenBLAS threads busy-wait and take a core from kinecal's threads in the rows that follow; the peers'
3 × 3 and 6 × 6 products gain nothing from threaded BLAS.

Run: ``python benches/bench_ik.py [--n N] [--n-ikpy M] [--repeats R]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported; see the module docstring

import argparse
import datetime
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

import kinecal

F = npt.NDArray[np.float64]
SEED = 20251216
POS_TOL = 1e-9
ROT_TOL = 1e-9


# ----------------------------------------------------------------------------- the same kinematics for the peers
def _rot(axis: str, a: float) -> F:
    c, s = np.cos(a), np.sin(a)
    m = np.eye(4)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    m[i, i] = m[j, j] = c
    m[i, j], m[j, i] = -s, s
    return m


def _trans(axis: str, d: float) -> F:
    m = np.eye(4)
    m["xyz".index(axis), 3] = d
    return m


def chain_of(robot: kinecal.Robot) -> tuple[F, list[F], F]:
    """(base, [fixed transform before joint i], after the last joint) of an MDH robot of revolute joints with unit
    gains: T = base · Π_i (F_i · Rz(q_i)) · F_end."""
    if robot.convention != "mdh" or set(robot.joint_types) != {"revolute"}:
        raise SystemExit(f"{robot.name}: the peers' chains are built for revolute MDH robots")
    p = robot.params
    base = _trans("x", p["base.x"]) @ _trans("y", p["base.y"]) @ _trans("z", p["base.z"])
    base = base @ _rot("z", p["base.rz"]) @ _rot("y", p["base.ry"]) @ _rot("x", p["base.rx"])
    fixed, carry = [], np.eye(4)
    for j in range(1, robot.n_joints + 1):
        if p.get(f"j{j}.gain", 1.0) != 1.0:
            raise SystemExit(f"{robot.name}: joint {j} has a gain ≠ 1")
        f = carry @ _rot("x", p[f"j{j}.alpha"]) @ _trans("x", p[f"j{j}.a"])
        f = f @ _rot("y", p.get(f"j{j}.beta", 0.0)) @ _rot("z", p[f"j{j}.theta"])
        fixed.append(f)
        carry = _trans("z", p[f"j{j}.d"])
    return base, fixed, carry


def check_fk(name: str, fk: Callable[[F], F], robot: kinecal.Robot, q: F) -> None:
    err = max(float(np.abs(fk(qi) - robot.fk(qi)).max()) for qi in q[:50])
    if err > 1e-12:
        raise SystemExit(f"{name}: FK differs from kinecal's by {err:.1e}")


def rtb_robot(robot: kinecal.Robot) -> Any:
    import roboticstoolbox as rtb

    base, fixed, end = chain_of(robot)
    lim = robot.joint_limits
    ets = rtb.ETS(rtb.ET.SE3(base))
    for j, f in enumerate(fixed):
        ets = ets * rtb.ET.SE3(f) * rtb.ET.Rz(qlim=lim[j])
    ets = ets * rtb.ET.SE3(end)
    ets.qlim = lim.T
    return ets


def ikpy_chain(robot: kinecal.Robot) -> Any:
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink
    from scipy.spatial.transform import Rotation

    base, fixed, end = chain_of(robot)
    links: list[Any] = [OriginLink()]
    lim = robot.joint_limits
    for j, f in enumerate([base @ fixed[0], *fixed[1:]]):
        rpy = Rotation.from_matrix(f[:3, :3]).as_euler("xyz")
        links.append(URDFLink(f"j{j + 1}", f[:3, 3], rpy, rotation=np.array([0, 0, 1.0]), bounds=tuple(lim[j])))
    links.append(URDFLink("tcp", end[:3, 3], np.zeros(3), joint_type="fixed"))
    return Chain(links, active_links_mask=[False] + [True] * robot.n_joints + [False])


# ----------------------------------------------------------------------------- acceptance and timing
def accepted(robot: kinecal.Robot, q: F, poses: F) -> npt.NDArray[np.bool_]:
    """(n,) whether the joints q (n, J) (NaN: no answer) reach the poses (n, 4, 4) within the tolerances."""
    ok = np.isfinite(q).all(axis=1)
    lim = robot.joint_limits
    ok &= ((q >= lim[:, 0] - 1e-12) & (q <= lim[:, 1] + 1e-12)).all(axis=1, where=np.isfinite(q))
    t = robot.fk(np.where(np.isfinite(q), q, 0.0))
    dp = np.linalg.norm(t[:, :3, 3] - poses[:, :3, 3], axis=1)
    c = (np.einsum("nij,nij->n", t[:, :3, :3], poses[:, :3, :3]) - 1) / 2
    dr = np.arccos(np.clip(c, -1, 1))
    # arccos loses precision near 0: use the skew part there
    s = t[:, :3, :3] @ poses[:, :3, :3].transpose(0, 2, 1)
    skew = np.stack([s[:, 2, 1] - s[:, 1, 2], s[:, 0, 2] - s[:, 2, 0], s[:, 1, 0] - s[:, 0, 1]], axis=1)
    dr = np.where(dr < 1e-4, np.linalg.norm(skew, axis=1) / 2, dr)
    return np.asarray(ok & (dp <= POS_TOL) & (dr <= ROT_TOL))


def timed(f: Callable[[], F], repeats: int) -> tuple[F, list[float]]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    assert out is not None
    return out, times


def loop(solve: Callable[[F, F], F | None], poses: F, q0: F, nj: int) -> F:
    out = np.full((len(poses), nj), np.nan)
    for i in range(len(poses)):
        q = solve(poses[i], q0[i])
        if q is not None:
            out[i] = q
    return out


def rtb_solver(ets: Any, *, restarts: bool) -> Callable[[F, F], F | None]:
    tol = 0.5 * 1e-10**2

    def solve(t: F, q0: F) -> F | None:
        if restarts:
            s = ets.ik_LM(t, ilimit=100, slimit=100, tol=tol, joint_limits=True)
        else:
            s = ets.ik_LM(t, q0=q0, ilimit=100, slimit=1, tol=tol, joint_limits=True)
        return np.asarray(s.q) if s.success else None

    return solve


def ikpy_solver(chain: Any) -> Callable[[F, F], F | None]:
    def solve(t: F, q0: F) -> F | None:
        q = chain.inverse_kinematics_frame(
            t, initial_position=np.r_[0.0, q0, 0.0], orientation_mode="all", max_iter=100
        )
        return np.asarray(q[1:-1])

    return solve


# ----------------------------------------------------------------------------- the run
def bench_robot(label: str, robot: kinecal.Robot, args: argparse.Namespace, rng: np.random.Generator) -> None:
    """Time every solver on ``args.n`` poses of ``robot`` and print one row each."""
    lim = robot.joint_limits
    q = rng.uniform(lim[:, 0], lim[:, 1], (args.n, 6))
    poses = robot.fk(q)
    q0 = np.clip(q + rng.uniform(-0.2, 0.2, q.shape), lim[:, 0], lim[:, 1])
    rows: list[tuple[str, Callable[[], F], int]] = []
    if label.endswith("nominal"):
        rows.append(("kinecal closed form, all (first)", lambda: kinecal.ik(robot, poses).joints[:, 0], args.n))
    else:
        rows.append(("kinecal all (seeded LM), first", lambda: kinecal.ik(robot, poses).joints[:, 0], args.n))
    rows.append(
        (
            "kinecal nearest to q0",
            lambda: kinecal.ik(robot, poses, all_solutions=False, reference=q0).joints[:, 0],
            args.n,
        )
    )
    rows.append(
        (
            "kinecal LM from q0",
            lambda: kinecal.ik(robot, poses, method="numerical", seeds=q0[:, None, :], max_solutions=1).joints[:, 0],
            args.n,
        )
    )
    if not args.no_peers and not label.startswith("compliant"):
        ets = rtb_robot(robot)
        check_fk("rtb", lambda x: np.asarray(ets.fkine(x).A), robot, q)
        chain = ikpy_chain(robot)
        check_fk("ikpy", lambda x: np.asarray(chain.forward_kinematics(np.r_[0.0, x, 0.0])), robot, q)
        rows.append(("rtb ik_LM from q0 (C++)", lambda: loop(rtb_solver(ets, restarts=False), poses, q0, 6), args.n))
        rows.append(
            ("rtb ik_LM random restarts (C++)", lambda: loop(rtb_solver(ets, restarts=True), poses, q0, 6), args.n)
        )
        m = args.n_ikpy
        rows.append(("ikpy from q0", lambda: loop(ikpy_solver(chain), poses[:m], q0[:m], 6), m))
    for name, run, count in rows:
        out, times = timed(run, args.repeats if count == args.n else 1)
        ok = accepted(robot, out, poses[:count])
        us = [1e6 * t / count for t in times]
        print(f"  {label:<17} {name:<34} {ok.mean():>7.1%} {min(us):>15.3f} {min(us):>8.3f}–{max(us):<8.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="poses per robot (kinecal and rtb)")
    ap.add_argument("--n-ikpy", type=int, default=100, help="poses for ikpy (slow)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-peers", action="store_true")
    args = ap.parse_args()

    import warnings

    warnings.filterwarnings("ignore")
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "?")
    print(
        f"# {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; {cpu}, {os.cpu_count()} logical CPUs; "
        f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', '(all)')}; "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; Python {platform.python_version()}; "
        f"kinecal {kinecal.__version__}"
    )
    if not args.no_peers:
        import ikpy
        import roboticstoolbox as rtb

        print(f"# peers: roboticstoolbox-python {rtb.__version__}, ikpy {ikpy.__version__}")
    print(f"# {args.n} poses per robot (ikpy: {args.n_ikpy}); accepted: FK within {POS_TOL} m and {ROT_TOL} rad")
    print(f"# {'robot':<17} {'solver':<34} {'success':>8} {'µs/pose (best)':>15} {'range':>17}")
    nominal = kinecal.Robot.load("kuka_kr6_r700_sixx")
    calibrated = nominal.with_values(kinecal.Robot.load("kuka_kr6_r700_sixx_icli2020").values)
    rng = np.random.default_rng(SEED)
    names = list(calibrated.params)
    compliances = {"j2.c": 2.987, "j3.c": -3.238, "j4.c": -8.723, "j5.c": -25.489, "j6.c": -28.161}

    def compliant(robot: kinecal.Robot) -> kinecal.Robot:
        v = robot.values.copy()
        for name, c in compliances.items():
            v[names.index(name)] = np.deg2rad(c * 1e-3)  # Icli 2020 Table 5.1, 10⁻³ °/(N·m)
        return robot.with_values(v)

    robots = (
        ("nominal", nominal),
        ("calibrated", calibrated),
        ("compliant nominal", compliant(nominal)),
        ("compliant", compliant(calibrated)),
    )
    for label, robot in robots:
        bench_robot(label, robot, args, rng)
        sys.stdout.flush()
    if os.environ.get("RAYON_NUM_THREADS") is None:
        env = dict(os.environ, RAYON_NUM_THREADS="1")
        print("# the same with RAYON_NUM_THREADS=1 (kinecal rows only):")
        r = subprocess.run(
            [sys.executable, __file__, "--no-peers", "--n", str(args.n)], env=env, text=True, capture_output=True
        )
        print("\n".join(ln for ln in r.stdout.splitlines() if not ln.startswith("#")))


if __name__ == "__main__":
    main()
