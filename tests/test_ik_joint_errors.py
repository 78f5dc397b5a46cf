"""Inverse kinematics and compensation of a robot with joint compliance under gravity (and its 6 kg payload) go
through the joint-error layer: the full forward kinematics (``Robot.fk``, deflections included) of every solution
reaches the target, and compensated joints land the calibrated, deflected model on the desired poses."""

from __future__ import annotations

import numpy as np

import kinecal
from kinecal import Robot

# Icli 2020, Table 5.1: identified compliances c2..c6, 10⁻³ °/(N·m)
COMPLIANCE = {"j2.c": 2.987, "j3.c": -3.238, "j4.c": -8.723, "j5.c": -25.489, "j6.c": -28.161}


def compliant(robot: Robot, scale: float = 1.0) -> Robot:
    v = robot.values.copy()
    names = list(robot.params)
    for name, c in COMPLIANCE.items():
        v[names.index(name)] = scale * np.deg2rad(c * 1e-3)
    return robot.with_values(v)


def joints_inside(robot: Robot, n: int, seed: int) -> np.ndarray:
    lim = robot.joint_limits
    return np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], (n, robot.n_joints))


def wrapped(d: np.ndarray) -> np.ndarray:
    """Joint differences modulo whole turns."""
    return np.asarray((d + np.pi) % (2 * np.pi) - np.pi)


def pose_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max())


def test_ik_of_a_compliant_robot_reaches_the_target() -> None:
    nominal = Robot.load("kuka_kr6_r700_sixx")
    robot = compliant(nominal)
    q = joints_inside(robot, 300, 1)
    poses = robot.fk(q)
    # the deflection matters: the geometry alone at the readings misses by millimetres
    assert np.abs(nominal.fk(q)[:, :3, 3] - poses[:, :3, 3]).max() > 1e-3
    res = kinecal.ik(robot, poses)
    assert res.method == "closed_form" and res.joint_errors
    assert all(s == "solved" for s in res.status)
    for i in range(len(res)):
        k = int(res.count[i])
        assert pose_error(robot.fk(res.joints[i, :k]), poses[i]) < 1e-9
        assert (res.flags[i, :k] & kinecal.inverse.FLAG_JOINT_ERRORS).all()
        assert np.abs(wrapped(res.joints[i, :k] - q[i])).max(axis=1).min() < 1e-9
    near = kinecal.ik(robot, poses, all_solutions=False, reference=q)
    assert np.abs(wrapped(near.joints[:, 0] - q)).max() < 1e-9
    # a calibrated geometry with compliance: seeded numerical, same check
    cal = compliant(nominal.with_values(Robot.load("kuka_kr6_r700_sixx_icli2020").values))
    cq = joints_inside(cal, 200, 2)
    cposes = cal.fk(cq)
    cres = kinecal.ik(cal, cposes, all_solutions=False, reference=cq)
    assert cres.method == "seeded_numerical" and cres.joint_errors
    ok = cres.count > 0
    assert ok.mean() > 0.97
    assert pose_error(cal.fk(cres.joints[ok, 0]), cposes[ok]) < 1e-9
    # no compliance: the geometric path, flag unset
    plain = kinecal.ik(nominal, nominal.fk(q[:10]))
    assert not plain.joint_errors
    assert not (plain.flags & kinecal.inverse.FLAG_JOINT_ERRORS).any()


def test_compensation_through_compliance() -> None:
    nominal = Robot.load("kuka_kr6_r700_sixx")
    cal = compliant(nominal.with_values(Robot.load("kuka_kr6_r700_sixx_icli2020").values))
    q = joints_inside(nominal, 100, 3)
    desired = nominal.fk(q)
    c = kinecal.compensate((nominal, cal), desired, reference=q)
    ok = c.ok
    assert ok.mean() > 0.9
    # round trip: the calibrated model with its deflections lands on the desired poses
    assert np.abs(cal.fk(c.joints[ok])[:, :3, 3] - desired[ok][:, :3, 3]).max() < 1e-9
    # the fake targets are the nominal model's FK of those joints
    assert pose_error(nominal.fk(c.joints[ok]), c.fake_targets[ok]) < 1e-12
    # the compliance moved them: a geometric-only calibration gives other joints
    geometric = nominal.with_values(Robot.load("kuka_kr6_r700_sixx_icli2020").values)
    g = kinecal.compensate((nominal, geometric), desired, reference=q)
    both = ok & g.ok
    assert np.abs(c.joints[both] - g.joints[both]).max() > 1e-3
