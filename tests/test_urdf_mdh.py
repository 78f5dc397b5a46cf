"""URDF → modified DH (Hayati β) → URDF, exactly; URDF results that save and load; the `kinecal urdf` outputs."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import kinecal
from kinecal import DataError, KinecalError, ModelError

HERE = os.path.dirname(os.path.abspath(__file__))
FIX = os.path.join(HERE, "..", "data", "fixtures")
sys.path.insert(0, os.path.join(HERE, "..", "data", "examples"))
import urdf_datasets as study  # noqa: E402

CHAINS = [
    ("iiwa14.urdf", "base_link", "ball_link"),
    ("panda.urdf", "panda_link0", "ball_link"),
    ("gen3lite.urdf", "kinova_base_link", "ball_link"),
    ("ur10e.urdf", "base_link", "tool0"),
]


def _configs(robot: kinecal.Robot, n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, robot.n_joints))


def _pose_gap(a: kinecal.Robot, b: kinecal.Robot, q: np.ndarray) -> float:
    return float(np.abs(a.fk(q) - b.fk(q)).max())


@pytest.mark.parametrize(("file", "base", "tip"), CHAINS)
def test_urdf_to_mdh_and_back(file: str, base: str, tip: str, tmp_path: object) -> None:
    path = os.path.join(FIX, "urdf", file)
    robot = kinecal.Robot.from_urdf(path, base, tip)
    mdh = kinecal.Robot.from_urdf(path, base, tip, form="mdh")
    assert mdh.convention == "mdh" and mdh == robot.to_mdh()
    q = _configs(robot, 200, 1)
    assert _pose_gap(robot, mdh, q) < 1e-12
    # the MDH robot as a robot file, and back into a new URDF
    f = os.path.join(str(tmp_path), "mdh.toml")
    mdh.save(f, "m", "rad")
    assert _pose_gap(robot, kinecal.Robot.from_toml(f), q) < 1e-12
    u = os.path.join(str(tmp_path), "back.urdf")
    with open(u, "w") as fh:
        fh.write(mdh.to_urdf())
    assert _pose_gap(robot, kinecal.Robot.from_urdf(u, "world", "tip_link"), q) < 1e-12


def test_every_builtin_robot_to_mdh() -> None:
    names = [n for n, _ in kinecal.builtin_robots()]
    assert len(names) > 3
    with_masses = 0
    for name in names:
        robot = kinecal.Robot.builtin(name)
        mdh = robot.to_mdh()
        q = _configs(robot, 100, 2)
        assert _pose_gap(robot, mdh, q) < 1e-12, name
        try:
            tau = robot.gravity_torques(q)
        except ModelError:  # no masses
            continue
        with_masses += 1
        # the masses moved into the MDH frames: the same holding torques
        assert np.abs(mdh.gravity_torques(q) - tau).max() < 1e-9 * (1 + np.abs(tau).max()), name
    assert with_masses > 0


def test_ur10e_parallel_axes_are_hayati_links() -> None:
    mdh = kinecal.Robot.from_urdf(os.path.join(FIX, "urdf", "ur10e.urdf"), "base_link", "tool0", form="mdh")
    names = list(mdh.parameters.names)
    assert [n for n in names if n.endswith(".beta")] == ["j3.beta", "j4.beta"]
    v = dict(zip(names, mdh.values, strict=True))
    assert abs(abs(v["j3.a"]) - 0.6127) < 1e-9 and abs(abs(v["j4.a"]) - 0.57155) < 1e-9


def _panda_result() -> tuple[kinecal.Robot, kinecal.CalibrationResult]:
    robot = kinecal.Robot.from_urdf(os.path.join(FIX, "urdf", "panda.urdf"), "panda_link0", "ball_link")
    names = study.placements("panda_3")
    data = study.load_placements("panda_3", names[:-2])
    res = kinecal.calibrate(robot, data, free=[*study.FREE, "socket.*"], subspace=True, method="svd", rank_rtol=1e-3)
    return robot, res


def test_urdf_result_saves_and_loads(tmp_path: object) -> None:
    robot, res = _panda_result()
    path = os.path.join(str(tmp_path), "panda.json")
    res.save_json(path)
    with open(path) as f:
        doc = json.load(f)
    assert doc["model_form"] == "urdf-link-form" and doc["version"] == 2
    saved = kinecal.load_result(path)
    q = _configs(robot, 200, 4)
    assert _pose_gap(saved.robot, res.robot, q) < 1e-12
    assert _pose_gap(saved.nominal_robot, robot, q) < 1e-12
    assert saved.robot.convention == "urdf" and list(saved.robot.parameters.names) == list(res.robot.parameters.names)
    # a result of a DH/MDH robot keeps its robot file (no model_form)
    doc["model_form"] = "xml"
    bad = os.path.join(str(tmp_path), "bad.json")
    with open(bad, "w") as f:
        json.dump(doc, f)
    with pytest.raises(DataError, match="model_form"):
        kinecal.load_result(bad)
    doc["model_form"] = "urdf-link-form"
    doc["model"] = doc["model"].replace('type = "revolute"', 'type = "floating"', 1)
    with open(bad, "w") as f:
        json.dump(doc, f)
    with pytest.raises(KinecalError, match="floating"):
        kinecal.load_result(bad)


def test_link_form_and_refusals() -> None:
    robot = kinecal.Robot.from_urdf(os.path.join(FIX, "urdf", "iiwa14.urdf"), "base_link", "ball_link")
    back = kinecal.Robot.from_link_form(robot.to_link_form())
    assert back == robot
    with pytest.raises(ModelError, match="not a URDF chain"):
        kinecal.Robot.builtin("kuka_kr6_r700_sixx").to_link_form()
    with pytest.raises(ModelError, match="format"):
        kinecal.Robot.from_link_form("format = 'x'\nname = 'a'\njoints = []\n", "doc.toml")
    with pytest.raises(DataError, match="text"):
        kinecal.Robot.from_link_form(3)  # type: ignore[arg-type]
    with pytest.raises(DataError, match="form"):
        kinecal.Robot.from_urdf(os.path.join(FIX, "urdf", "iiwa14.urdf"), "base_link", "ball_link", form="dh")  # type: ignore[arg-type]
    with pytest.raises(ModelError, match="to_mdh"):
        robot.to_toml()


def test_cli_urdf_mdh_and_result_json(tmp_path: object) -> None:
    urdf = os.path.join(FIX, "urdf", "iiwa14.urdf")
    mdh = os.path.join(str(tmp_path), "mdh.toml")
    cli = [sys.executable, "-m", "kinecal.cli", "urdf", urdf, "base_link", "ball_link"]
    r = subprocess.run([*cli, "--mdh", mdh], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    nominal = kinecal.Robot.from_urdf(urdf, "base_link", "ball_link")
    q = _configs(nominal, 100, 5)
    assert _pose_gap(nominal, kinecal.Robot.from_toml(mdh), q) < 1e-12
    r = subprocess.run([*cli, "--result-json", "x.json"], capture_output=True, text=True, check=False)
    assert r.returncode == 2 and "--result-json" in r.stderr
    # calibrating: the URDF copy, the result JSON and the MDH robot describe the same calibrated chain
    data = study.load_placements("kuka_14", study.placements("kuka_14")[:2])
    csvp = os.path.join(str(tmp_path), "sockets.csv")
    with open(csvp, "w") as f:
        f.write("socket," + ",".join(f"q{i + 1}_rad" for i in range(7)) + "\n")
        for s, row in zip(data.targets or [], data.joints, strict=True):
            f.write(s + "," + ",".join(repr(float(v)) for v in row) + "\n")
    dist = [f"--distance={a},{b},50" for a, b, _ in data.distances or []]
    out, res = os.path.join(str(tmp_path), "cal.urdf"), os.path.join(str(tmp_path), "cal.json")
    r = subprocess.run(
        [*cli, csvp, *dist, "-o", out, "--result-json", res, "--mdh", mdh, "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode in (0, 1), r.stderr
    report = json.loads(r.stdout)
    assert report["result_json"] == res and report["mdh"] == mdh
    cal = kinecal.Robot.from_urdf(out, "base_link", "ball_link")
    saved = kinecal.load_result(res).robot
    assert _pose_gap(cal, saved, q) < 1e-12
    assert _pose_gap(cal, kinecal.Robot.from_toml(mdh), q) < 1e-11


def test_ur10e_result_with_unknown_frames_saves_and_loads(tmp_path: object) -> None:
    # the UR10e camera data: base (camera) and tool (target) frames added by the unknown-frame start
    robot = kinecal.Robot.from_urdf(os.path.join(FIX, "urdf", "ur10e.urdf"), "base_link", "tool0")
    with open(os.path.join(FIX, "figaroh-ur10e", "calibration.csv")) as f:
        a = np.loadtxt(f, delimiter=",", skiprows=1)
    quats = np.array([study._quat_rpy(*r) for r in a[:, 3:6]])
    data = kinecal.Measurements(kind="pose", joints=a[:, 6:12], points=a[:, 0:3], quaternions=quats)
    free = [*study.FREE[:-3], "base.*", "tool.*"]
    res = kinecal.calibrate(
        robot, data, free=free, sigma=1e-3, sigma_orientation=1e-2, frame="unknown", subspace=True, method="svd"
    )
    path = os.path.join(str(tmp_path), "ur10e.json")
    res.save_json(path)
    saved = kinecal.load_result(path)
    q = _configs(robot, 100, 6)
    assert _pose_gap(saved.robot, res.robot, q) < 1e-12
    # and its exact MDH equivalent
    assert _pose_gap(saved.robot.to_mdh(), res.robot, q) < 1e-12


def test_mdh_calibration_back_into_the_original_urdf(tmp_path: object) -> None:
    path = os.path.join(FIX, "urdf", "iiwa14.urdf")
    robot = kinecal.Robot.from_urdf(path, "base_link", "ball_link")
    mdh = robot.to_mdh()
    names = list(mdh.parameters.names)
    v = mdh.values.copy()
    rng = np.random.default_rng(8)
    for k, n in enumerate(names):
        if not (n.startswith("base.") or n.endswith(".gain")):
            v[k] += 1e-3 * rng.uniform(-1, 1)
    cal = mdh.with_values(v)
    back = robot.with_mdh(cal)
    assert list(back.parameters.names) == list(robot.parameters.names)
    q = _configs(robot, 100, 9)
    assert _pose_gap(back, cal, q) < 1e-12
    out = os.path.join(str(tmp_path), "cal.urdf")
    back.save_urdf(out, path, "base_link", "ball_link")
    assert _pose_gap(kinecal.Robot.from_urdf(out, "base_link", "ball_link"), cal, q) < 1e-12
    with pytest.raises(ModelError, match="MDH form"):
        robot.with_mdh(kinecal.Robot.builtin("kuka_kr6_r700_sixx"))
    with pytest.raises(DataError, match="mdh"):
        robot.with_mdh("x")  # type: ignore[arg-type]
