"""URDF in and out, and constraint measurements (fixed points, distances, planes) through kinecal.calibrate."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

import kinecal
from kinecal import DataError, IdentifiabilityError, ModelError

HERE = os.path.dirname(os.path.abspath(__file__))
FIX = os.path.join(HERE, "..", "data", "fixtures")
sys.path.insert(0, os.path.join(HERE, "..", "data", "examples"))

import urdf_datasets as study  # noqa: E402

PANDA = os.path.join(FIX, "urdf", "panda.urdf")


def test_from_urdf_and_round_trip(tmp_path: object) -> None:
    robot = kinecal.Robot.from_urdf(PANDA, "panda_link0", "ball_link")
    assert robot.n_joints == 7 and robot.convention == "urdf"
    assert {"j1.x", "j1.yaw", "j7.offset", "tool.z"} <= set(robot.parameter_names)
    out = os.path.join(str(tmp_path), "same.urdf")
    robot.save_urdf(out, PANDA, "panda_link0", "ball_link")
    with open(out, "rb") as a, open(PANDA, "rb") as b:
        assert a.read() == b.read()
    v = robot.values.copy()
    names = robot.parameter_names
    for k, n in enumerate(names):
        if n.endswith((".x", ".offset", ".roll")):
            v[k] += 1e-3 * np.sin(k)
    cal = robot.with_values(v)
    robot.save_urdf(out, PANDA, "panda_link0", "ball_link")
    cal.save_urdf(out, PANDA, "panda_link0", "ball_link")
    back = kinecal.Robot.from_urdf(out, "panda_link0", "ball_link")
    q = np.random.default_rng(1).uniform(-2, 2, (50, 7))
    assert np.abs(back.fk(q) - cal.fk(q)).max() < 1e-12


def test_urdf_refusals(tmp_path: object) -> None:
    with pytest.raises(ModelError, match="panda_link9"):
        kinecal.Robot.from_urdf(PANDA, "panda_link0", "panda_link9")
    with pytest.raises(ModelError, match="mimic"):
        kinecal.Robot.from_urdf(PANDA, "panda_link0", "panda_rightfinger")
    bad = os.path.join(str(tmp_path), "bad.urdf")
    with open(bad, "w") as f:
        f.write("<robot name='r'><link name='a'/>")
    with pytest.raises(ModelError, match="malformed XML"):
        kinecal.Robot.from_urdf(bad, "a", "a")
    with pytest.raises(DataError, match="base_link"):
        kinecal.Robot.from_urdf(PANDA, 3, "ball_link")  # type: ignore[arg-type]


def _simulated(robot: kinecal.Robot, truth: kinecal.Robot) -> kinecal.ConstraintMeasurements:
    """Two sockets 50 mm apart reached by damped position IK on ``truth``."""
    rng = np.random.default_rng(4)
    q0 = np.array([0.0, 0.3, 0.0, -2.0, 0.0, 2.2, 0.7])
    centres = {"s0": np.array([0.5, 0.0, 0.2]), "s1": np.array([0.5, 0.05, 0.2])}
    rows, labels = [], []
    for name, c in centres.items():
        for _ in range(15):
            q = q0 + rng.uniform(-0.4, 0.4, 7)
            for _ in range(60):
                p = truth.positions(q)
                j = truth.joint_jacobian(q)[:3]
                q = q + j.T @ np.linalg.solve(j @ j.T + 1e-12 * np.eye(3), c - p)
            assert np.linalg.norm(truth.positions(q) - c) < 1e-12
            rows.append(q)
            labels.append(name)
    return kinecal.fixed_point_measurements(np.array(rows), labels, [("s0", "s1", 0.05)])


def test_fixed_points_through_calibrate() -> None:
    robot = kinecal.Robot.from_urdf(PANDA, "panda_link0", "ball_link")
    v = robot.values.copy()
    for k, n in enumerate(robot.parameter_names):
        if n.endswith((".x", ".y", ".offset")) and n.startswith("j"):
            v[k] += 5e-4 * np.cos(3 * k)
    truth = robot.with_values(v)
    data = _simulated(robot, truth)
    res = kinecal.calibrate(robot, data, free=[*study.FREE, "socket.*"], subspace=True, method="svd")
    assert res.error_before is not None and res.error_after is not None
    assert res.error_before.rms > 1e-4 and res.error_after.rms < 1e-9
    # the base frame is never determined by fixed points, and the message says it plainly
    based = robot.with_base((0, 0, 0, 0, 0, 0))
    with pytest.raises(IdentifiabilityError, match="base frame is not determined"):
        kinecal.calibrate(based, data, free=[*study.FREE, "base.*", "socket.*"])
    # also where the subspace would confine the update: the rotations are fitted to nothing but the misfit
    with pytest.raises(IdentifiabilityError, match="base.rz"):
        kinecal.calibrate(based, data, free=[*study.FREE, "base.*", "socket.*"], subspace=True, method="svd")
    # without the distance the scale is not determined
    nodist = kinecal.fixed_point_measurements(data.joints, data.targets or [], None)
    with pytest.raises(IdentifiabilityError, match="scale is not determined"):
        kinecal.calibrate(robot, nodist, free=[*study.FREE, "socket.*"])


def test_planes_through_calibrate() -> None:
    robot = kinecal.Robot.builtin("kuka_kr6_r700_sixx")
    k = robot.parameter_names.index("j2.a")
    v = robot.values.copy()
    v[k] += 1e-3
    truth = robot.with_values(v)
    q = np.random.default_rng(2).uniform(-1, 1, (40, 6))
    p = truth.positions(q)
    # two known planes (z = const through half the points each, tilted normals for the rest)
    n1 = np.array([0.0, 0.6, 0.8])
    rows = [f"p{i}" for i in range(len(q))]
    planes = {f"p{i}": (0.0, 0.0, 1.0, float(p[i, 2])) if i % 2 else (*n1, float(n1 @ p[i])) for i in range(len(q))}
    data = kinecal.plane_measurements(q, rows, planes)
    res = kinecal.calibrate(robot, data, free=["j2.a"])
    assert abs(res.x[res.parameter_names.index("j2.a")] - v[k]) < 1e-9
    with pytest.raises(DataError, match="planes"):
        kinecal.calibrate(robot, kinecal.plane_measurements(q, ["x"] * len(q), {}))


def test_constraints_csv(tmp_path: object) -> None:
    path = os.path.join(str(tmp_path), "c.csv")
    with open(path, "w") as f:
        f.write("socket,q1_deg,q2_deg\na,10,20\nb,30,40\n")
    m = kinecal.read_constraints_csv(path, distances=[("a", "b", 0.05)])
    assert m.kind == "fixed_point" and m.targets == ["a", "b"]
    assert np.allclose(m.joints, np.radians([[10, 20], [30, 40]]))
    with open(path, "w") as f:
        f.write("socket,q1\na,10\n")
    with pytest.raises(DataError, match="q1"):
        kinecal.read_constraints_csv(path)


def test_mukca_and_figaroh_figures() -> None:
    for s, n in (("kuka_14", 1), ("panda_3", 2)):
        r = study.mukca(s, n)
        assert r["train_after_spread_mm"] < 0.5 * r["train_before_spread_mm"], r
        assert r["test_after_spread_mm"] < r["test_before_spread_mm"], r
    u = study.ur10e()
    assert u["full_mm"] < u["frames_mm"] < 4.0, u


def test_error_models_on_real_sphere_in_socket_data() -> None:
    """Backlash (order-rule directions on hand-guided rows) changes nothing on the harmonic-drive arms; first-harmonic
    terms help the Panda's held-out placements and overfit the iiwa's two fit placements (docs/urdf.md)."""
    for s, n in (("panda_3", 2), ("kuka_14", 1)):
        m = study.error_models(s, n)
        geo, back, per = m["geometric"], m["+ backlash"], m["+ periodic h1"]
        assert back["rank"] == geo["rank"] + 7 and per["rank"] == geo["rank"] + 14, m
        assert abs(back["test_mm"] - geo["test_mm"]) < 0.02 * geo["test_mm"], m
        assert back["train_mm"] <= geo["train_mm"] + 1e-6 and per["train_mm"] < geo["train_mm"], m
        if s == "panda_3":
            assert per["test_mm"] < 0.92 * geo["test_mm"], m
        else:
            assert per["test_mm"] > 1.1 * geo["test_mm"], m


def test_cli_urdf(tmp_path: object) -> None:
    import json
    import subprocess

    data = study.load_placements("kuka_14", study.placements("kuka_14")[:2])
    csvp = os.path.join(str(tmp_path), "sockets.csv")
    with open(csvp, "w") as f:
        f.write("socket," + ",".join(f"q{i + 1}_rad" for i in range(7)) + "\n")
        for s, q in zip(data.targets or [], data.joints, strict=True):
            f.write(s + "," + ",".join(repr(float(v)) for v in q) + "\n")
    urdf = os.path.join(FIX, "urdf", "iiwa14.urdf")
    out = os.path.join(str(tmp_path), "cal.urdf")
    dist = [f"--distance={a},{b},50" for a, b, _ in data.distances or []]
    args = [sys.executable, "-m", "kinecal.cli", "urdf", urdf, "base_link", "ball_link", csvp, *dist, "--tool"]
    r = subprocess.run([*args, "-o", out, "--json"], capture_output=True, text=True, check=False)
    assert r.returncode in (0, 1), r.stderr  # 1: a check failed (real data: an outlier row), named in the report
    report = json.loads(r.stdout)
    assert (r.returncode == 0) == (report["verdict"] != "fail")
    assert report["rms_after_m"] < 0.3 * report["rms_before_m"]
    cal = kinecal.Robot.from_urdf(out, "base_link", "ball_link")
    nominal = kinecal.Robot.from_urdf(urdf, "base_link", "ball_link")
    assert study.consistency(cal, data)[0] < 0.3 * study.consistency(nominal, data)[0]
    r = subprocess.run([*args[:7], "nowhere"], capture_output=True, text=True, check=False)
    assert r.returncode == 2 and "nowhere" in r.stderr


def test_urdf_robot_is_not_a_toml_robot() -> None:
    robot = kinecal.Robot.from_urdf(PANDA, "panda_link0", "ball_link")
    with pytest.raises(ModelError, match="save_urdf"):
        robot.to_toml()
    assert robot == kinecal.Robot.from_urdf(PANDA, "panda_link0", "ball_link")
    assert robot != robot.with_values(robot.values + 1e-6)
    assert robot != kinecal.Robot.builtin("kuka_kr6_r700_sixx")


def test_builtin_robot_to_urdf(tmp_path: object) -> None:
    robot = kinecal.Robot.builtin("kuka_kr6_r700_sixx")  # MDH + Hayati beta, with a base frame
    path = os.path.join(str(tmp_path), "kr6.urdf")
    with open(path, "w") as f:
        f.write(robot.to_urdf())
    back = kinecal.Robot.from_urdf(path, "world", "tip_link")
    q = np.random.default_rng(3).uniform(-2, 2, (30, 6))
    assert np.abs(back.fk(q) - robot.fk(q)).max() < 1e-12
