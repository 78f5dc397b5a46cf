"""kinecal.Robot: building, parameters, FK and Jacobians (mirrors crates/kinecal-py/src/robot.rs).

External checks (numbers printed in the seeds, an independent implementation's poses, data-sheet dimensions) and
central-difference checks of every analytic Jacobian from Python.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import kinecal
from kinecal import DataError, ModelError, Robot

DEG = math.pi / 180


def rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (small-angle accurate)."""
    v = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    s = np.linalg.norm(v)
    c = 0.5 * (np.trace(r) - 1)
    return v if s == 0 else v * math.atan2(s, c) / s


# ------------------------------------------------------------------ external FK checks
def test_cube_vertex_report_calculated_positions() -> None:
    """The cube-vertex report: nominal DH + measured joints reproduce the printed 'Calculated Position' (1e-6 m)."""
    robot = Robot.load("cube_vertex_arm")
    q = [
        [-0.866, 2.598, -1.511, -0.119, 2.021, 0.000],
        [-0.696, 2.836, -2.055, -0.085, 2.156, 0.000],
        [-0.459, 2.734, -1.817, -0.085, 2.293, 0.000],
        [-0.662, 2.395, -1.036, 0.000, 1.851, 0.000],
    ]
    printed = [
        [0.166135, -0.202510, -0.066710],
        [0.233609, -0.200674, -0.064574],
        [0.242110, -0.125286, -0.067012],
        [0.165790, -0.129202, -0.067162],
    ]
    np.testing.assert_allclose(robot.positions(q), printed, rtol=0, atol=0.5e-6 + 1e-12)


def test_pybotics_ur10_twenty_poses(data_dir) -> None:
    """pybotics' UR10 MDH model (an independent implementation): all 20 poses to 1e-9 mm."""
    a = [0, 0, 612.7e-3, 571.6e-3, 0, 0]
    alpha = [0, math.pi / 2, 0, 0, -math.pi / 2, math.pi / 2]
    theta = [0, math.pi, 0, 0, 0, math.pi]
    d = [118e-3, 0, 0, 163.9e-3, 115.7e-3, 92.2e-3]
    robot = Robot.from_dh(a, alpha, d, theta, convention="mdh", name="pybotics_ur10")
    table = np.loadtxt(data_dir / "fixtures/pybotics-ur10-fk/ur10-joints-poses.csv", delimiter=",")
    assert table.shape == (20, 22)
    poses = robot.fk(np.radians(table[:, :6]))
    want = table[:, 6:].reshape(20, 4, 4)
    np.testing.assert_allclose(poses[:, :3, 3] * 1e3, want[:, :3, 3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(poses[:, :3, :3], want[:, :3, :3], rtol=0, atol=1e-12)


def test_irb120_zero_pose() -> None:
    """ABB IRB 120 at q = 0: flange at (374, 0, 630) mm (data sheet: 302 + 72, 290 + 270 + 70)."""
    p = Robot.load("abb_irb120").positions(np.zeros(6))
    np.testing.assert_allclose(p * 1e3, [374, 0, 630], atol=1e-9)


def test_kr6_home_in_base_frame() -> None:
    """KR6 R700 sixx at (0, −90°, 90°, 0, 0, 0): flange at (470, 0, 750) mm in its base frame."""
    robot = Robot.load("kuka_kr6_r700_sixx")
    q = np.array([0, -90, 90, 0, 0, 0]) * DEG
    np.testing.assert_allclose(robot.positions(q, base=False) * 1e3, [470, 0, 750], atol=1e-9)
    world = robot.fk(q)
    base = robot.fk(q, tool=False) @ np.linalg.inv(robot.fk(q, base=False, tool=False))
    np.testing.assert_allclose(base[:3, 3] * 1e3, [-536.320, -21.901, -58.349], atol=1e-9)
    np.testing.assert_allclose(world, base @ robot.fk(q, base=False), atol=1e-14)


def test_builtin_robots_all_load() -> None:
    names = [n for n, _ in kinecal.builtin_robots()]
    for required in [
        "kuka_kr15_2",
        "cube_vertex_arm",
        "springerplus2016_3dof",
        "kuka_kr6_r700_sixx",
        "abb_irb120",
        "ur5",
        "ur10",
        "ur10e",
        "puma560",
        "meca500",
        "kuka_iiwa14",
    ]:
        assert required in names
    for n in names:
        r = Robot.builtin(n)
        assert r.fk(np.zeros((2, r.n_joints))).shape == (2, 4, 4)
    assert Robot.load("springerplus2016_3dof").n_joints == 3
    assert Robot.load("kuka_iiwa14").n_joints == 7


def test_springerplus2016_eq_11_to_16() -> None:
    """SpringerPlus 2016 writes the FK of its 3-DOF arm as eq. 11–16: check one configuration against those matrices."""
    t1, t2, t3 = 0.3, -0.4, 0.7

    def a(theta: float, d: float, L: float, alpha: float) -> np.ndarray:
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        return np.array(
            [[ct, -st * ca, st * sa, L * ct], [st, ct * ca, -ct * sa, L * st], [0, sa, ca, d], [0, 0, 0, 1]]
        )

    t = a(t1, 0.076, 0, 90 * DEG) @ a(90 * DEG + t2, 0, 0.4, 0) @ a(t3, -0.012, 0, 90 * DEG) @ a(0, 0.3543, 0, 90 * DEG)
    np.testing.assert_allclose(Robot.load("springerplus2016_3dof").fk([t1, t2, t3]), t, atol=1e-15)


# ------------------------------------------------------------------ Jacobians vs central differences
def random_robot(rng: np.random.Generator, convention: str) -> Robot:
    n = int(rng.integers(3, 8))
    types = list(rng.choice(["revolute", "revolute", "revolute", "prismatic"], n))
    beta = [float(rng.uniform(-0.2, 0.2)) if convention == "mdh" and rng.random() < 0.4 else None for _ in range(n)]
    return Robot.from_dh(
        rng.uniform(-0.5, 0.5, n),
        rng.uniform(-math.pi, math.pi, n),
        rng.uniform(-0.5, 0.5, n),
        rng.uniform(-math.pi, math.pi, n),
        convention=convention,  # type: ignore[arg-type]
        beta=beta,
        joint_types=types,
        gain=rng.uniform(0.95, 1.05, n),
        base=rng.uniform(-1, 1, 6),
        tool=rng.uniform(-0.3, 0.3, 6),
    )


@pytest.mark.parametrize("convention", ["dh", "mdh"])
@pytest.mark.parametrize("seed", range(4))
def test_identification_jacobian_central_differences(convention: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = random_robot(rng, convention)
    q = rng.uniform(-math.pi, math.pi, (5, robot.n_joints))
    jac = robot.identification_jacobian(q, "all", kind="pose")
    m = len(robot.parameter_names)
    assert jac.shape == (6 * 5, m)
    np.testing.assert_array_equal(robot.identification_jacobian(q, "all").reshape(5, 3, m), jac.reshape(5, 6, m)[:, :3])
    h = 1e-6
    v0 = robot.values
    fd = np.zeros((5, 6, m))
    for k in range(m):
        vp, vm = v0.copy(), v0.copy()
        vp[k] += h
        vm[k] -= h
        tp, tm = robot.with_values(vp).fk(q), robot.with_values(vm).fk(q)
        fd[:, :3, k] = (tp[:, :3, 3] - tm[:, :3, 3]) / (2 * h)
        for i in range(5):
            fd[i, 3:, k] = rotvec(tp[i, :3, :3] @ tm[i, :3, :3].T) / (2 * h)
    an = jac.reshape(5, 6, m)
    scale = np.maximum(np.abs(fd).max(axis=1), 1.0)
    assert (np.abs(an - fd).max(axis=1) / scale).max() < 1e-7


def test_joint_jacobian_central_differences() -> None:
    rng = np.random.default_rng(11)
    robot = random_robot(rng, "mdh")
    q = rng.uniform(-math.pi, math.pi, (3, robot.n_joints))
    jq = robot.joint_jacobian(q)
    h = 1e-6
    for j in range(robot.n_joints):
        dq = np.zeros(robot.n_joints)
        dq[j] = h
        tp, tm = robot.fk(q + dq), robot.fk(q - dq)
        np.testing.assert_allclose(jq[:, :3, j], (tp[:, :3, 3] - tm[:, :3, 3]) / (2 * h), atol=1e-8)
        for i in range(3):
            np.testing.assert_allclose(jq[i, 3:, j], rotvec(tp[i, :3, :3] @ tm[i, :3, :3].T) / (2 * h), atol=1e-8)


WIDE_OUTPUT_CHECK = """
import math, sys
import numpy as np
from kinecal import Robot

# A 3 000-joint chain: its joint Jacobian has 6 x 3 000 = 18 000 values per configuration, more than the 16 384 values
# of one piece of the binding's batch scheduler.
rng = np.random.default_rng(3)
nj = 3000
robot = Robot.from_dh(
    rng.uniform(0, 0.01, nj), rng.uniform(-1, 1, nj), rng.uniform(0, 0.01, nj), np.zeros(nj), name="long"
)
q = rng.uniform(-0.1, 0.1, (3, nj))
jq = robot.joint_jacobian(q)
assert jq.shape == (3, 6, nj), jq.shape
h = 1e-6
for j in (0, 1234, nj - 1):
    dq = np.zeros(nj)
    dq[j] = h
    tp, tm = robot.positions(q + dq), robot.positions(q - dq)
    np.testing.assert_allclose(jq[:, :3, j], (tp - tm) / (2 * h), atol=1e-8)
# A pose identification Jacobian of 3 000 columns (18 000 values per configuration) goes through the same pieces.
short = Robot.from_dh(*(rng.uniform(0, 0.01, 600) for _ in range(4)), convention="mdh", name="short")
cols = list(range(len(short.parameter_names)))
assert len(cols) == 3000
jac = short.identification_jacobian(rng.uniform(-1, 1, (2, 600)), params="all", kind="pose")
assert jac.shape == (12, 3000), jac.shape
print("ok")
"""


def test_outputs_wider_than_a_scheduler_piece_return() -> None:
    """Regression: an output wider than one piece of the batch scheduler (16 384 values per configuration) made the
    piece 0 configurations long and the call loop forever with the GIL released. In a subprocess, so that a hang
    fails the test at the timeout instead of stopping the suite (the call itself takes a fraction of a second)."""
    r = subprocess.run([sys.executable, "-c", WIDE_OUTPUT_CHECK], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stdout + r.stderr


def test_parameter_subsets_by_name() -> None:
    robot = Robot.load("kuka_kr6_r700_sixx")
    q = np.radians([[10, -80, 95, 20, 40, 60]])
    full = robot.identification_jacobian(q, "all")
    names = robot.parameter_names
    sub = robot.identification_jacobian(q, ["j*.theta", "base.x"])
    cols = [i for i, n in enumerate(names) if n.endswith(".theta") or n == "base.x"]
    np.testing.assert_array_equal(sub, full[:, cols])
    assert robot.identification_jacobian(q).shape == (3, 26)
    # a base translation moves the TCP one-for-one
    np.testing.assert_allclose(robot.identification_jacobian(q, ["base.x"])[:, 0], [1, 0, 0])


# ------------------------------------------------------------------ model values, files
def test_with_parameters_and_round_trip(tmp_path) -> None:
    robot = Robot.load("kuka_kr6_r700_sixx")
    r2 = robot.with_parameters({"j2.a": 0.02524, "base.rz": 0.254 * DEG})
    assert r2.params["j2.a"] == 0.02524
    assert robot.params["j2.a"] == 0.025  # immutable
    np.testing.assert_array_equal(r2.nominal, robot.nominal)
    path = tmp_path / "cal.toml"
    r2.values_as_nominal().save(path)
    r3 = Robot.load(path)
    q = np.random.default_rng(0).uniform(-1, 1, (20, 6))
    np.testing.assert_allclose(r3.fk(q), r2.fk(q), atol=1e-15)
    assert r3.identify == robot.identify
    assert Robot.from_toml_str(r2.to_toml("m", "rad")) == r2
    with pytest.raises(ModelError, match="unknown parameter `j9.a`"):
        robot.with_parameters({"j9.a": 1.0})


def test_from_dh_matches_file() -> None:
    a = [0, 0.27, 0.07, 0, 0, 0]
    alpha = np.radians([-90, 0, -90, 90, -90, 0])
    d = [0.29, 0, 0, 0.302, 0, 0.072]
    file_robot = Robot.load("abb_irb120")
    theta = [file_robot.params[f"j{i}.theta"] for i in range(1, 7)]
    built = Robot.from_dh(a, alpha, d, theta)
    q = np.random.default_rng(1).uniform(-2, 2, (7, 6))
    np.testing.assert_allclose(built.fk(q), file_robot.fk(q), atol=1e-14)


def test_robot_file_errors_name_file_line_field(tmp_path) -> None:
    good = Robot.load("kuka_kr6_r700_sixx").to_toml()
    p = tmp_path / "bad.toml"
    p.write_text(good.replace('angle = "deg"', 'angle = "degrees"'))
    with pytest.raises(ModelError, match=r"bad\.toml:\d+: field `units.angle`"):
        Robot.load(p)
    p.write_text(good.replace("[units]\n", "[unitz]\n"))
    with pytest.raises(ModelError, match="unknown field `unitz`"):
        Robot.load(p)
    with pytest.raises(ModelError, match="no built-in robot named `nope`"):
        Robot.load("nope")
    with pytest.raises(ModelError, match="cannot read"):
        Robot.load(tmp_path / "missing.toml")


def test_single_and_batch_shapes() -> None:
    robot = Robot.load("ur5")
    assert robot.fk(np.zeros(6)).shape == (4, 4)
    assert robot.positions(np.zeros((0, 6))).shape == (0, 3)
    assert robot.joint_jacobian(np.zeros(6)).shape == (6, 6)
    with pytest.raises(DataError, match=r"`joints` must have shape \(n, 6\)"):
        robot.fk(np.zeros((3, 7)))


def test_simd_and_scalar_paths_agree() -> None:
    """Batches run four configurations at a time (SIMD) and the remainder one by one: both must agree."""
    robot = Robot.load("kuka_iiwa14")
    q = np.random.default_rng(3).uniform(-2, 2, (19, 7))
    batch = robot.fk(q)
    single = np.array([robot.fk(qi) for qi in q])
    np.testing.assert_allclose(batch, single, atol=1e-15)


# ------------------------------------------------------------------ parallel batches
# Batches of >= 2048 configurations (16384 for fk and positions) run in parallel chunks (crates/kinecal-py/src/robot.rs,
# `chunk_len`); chunks start at multiples of 32 configurations, so slices of 1024 (serial: below the threshold)
# concatenated must give the very same bits. n is not a multiple of the SIMD width: the scalar remainder is covered.
PARALLEL_CHECK = """
import sys
import numpy as np
from kinecal import DataError, Robot

for name in ("kuka_kr6_r700_sixx", "kuka_iiwa14"):
    robot = Robot.load(name)
    lim = np.nan_to_num(np.asarray(robot.joint_limits), nan=3.0)
    q = np.random.default_rng(11).uniform(np.maximum(lim[:, 0], -3), np.minimum(lim[:, 1], 3), (16421, robot.n_joints))
    def serial(f):
        return np.concatenate([f(q[i : i + 1024]) for i in range(0, len(q), 1024)])
    calls = {
        "fk": robot.fk,
        "positions": lambda x: robot.positions(x, tool=False),
        "joint_jacobian": robot.joint_jacobian,
        "jac position": lambda x: robot.identification_jacobian(x, "all"),
        "jac pose": lambda x: robot.identification_jacobian(x, "all", kind="pose", base=False),
        "native poses": lambda x: robot._r.identification_jacobian(x, robot._columns("all"), "pose", True, True)[1],
    }
    for what, f in calls.items():
        if not np.array_equal(f(q), serial(f)):
            sys.exit(f"{name} {what}: parallel != serial")
    bad = q.copy()
    bad[12001, 1] = np.nan  # in a later chunk: the error must name the global row, as a serial call does
    bad[15000, 0] = np.inf
    for f in (robot._r.fk, robot._r.positions, robot._r.joint_jacobian):
        try:
            f(bad, True, True)
            sys.exit("no error for NaN joints")
        except DataError as e:
            if "row 12002, column 2" not in str(e):
                sys.exit(f"error does not name the first bad row as a serial call does: {e}")
    try:
        robot._r.identification_jacobian(bad, [0, 1], "position", True, True, poses=False)
        sys.exit("no error for NaN joints")
    except DataError as e:
        if "row 12002, column 2" not in str(e):
            sys.exit(f"error does not name the first bad row as a serial call does: {e}")
print("ok")
"""


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_parallel_batches_bit_identical_to_serial(threads: int) -> None:
    """In a fresh interpreter (rayon's pool size is fixed per process) with RAYON_NUM_THREADS threads."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    r = subprocess.run([sys.executable, "-c", PARALLEL_CHECK], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stdout + r.stderr


def test_identification_jacobian_poses_only_on_request() -> None:
    robot = Robot.load("kuka_kr6_r700_sixx")
    q = np.random.default_rng(5).uniform(-1, 1, (9, 6))
    cols = robot._columns(None)
    jac, poses = robot._r.identification_jacobian(q, cols, "position", True, True)
    assert poses is not None
    np.testing.assert_array_equal(poses, robot.fk(q))
    jac2, none = robot._r.identification_jacobian(q, cols, "position", True, True, poses=False)
    assert none is None
    np.testing.assert_array_equal(jac2, jac)
    np.testing.assert_array_equal(robot.identification_jacobian(q), jac)


def test_parameter_table_is_shared_and_its_name_lists_are_copies() -> None:
    # The table is made once per robot and its names once per table; each read still returns a new list, so a
    # caller that edits it changes nothing else.
    robot = kinecal.Robot.load("kuka_kr6_r700_sixx")
    names = robot.parameter_names
    expected = list(names)
    names.append("j9.a")
    names[0] = "changed"
    assert robot.parameter_names == expected
    assert robot.parameters.names == expected
    assert robot.parameters.names is not robot.parameters.names
    moved = robot.with_parameters({"j2.a": 0.261})
    assert moved.parameter_names == expected
    assert moved.params["j2.a"] == 0.261
    assert robot.params["j2.a"] != 0.261
