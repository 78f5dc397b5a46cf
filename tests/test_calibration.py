"""kinecal.calibrate and `kinecal calibrate`/`kinecal demo` (mirrors crates/kinecal-py/src/identify.rs).

The engine itself is tested in crates/kinecal-identify/tests (Hayes' simulation, noise coverage, the cube-vertex
report, solver agreement, bounds, robust losses); here: the Python path end to end on the shipped data, the refusal
of the cube-vertex report, the result file and the calibrated robot file.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import kinecal
from kinecal import IdentifiabilityError, Robot, calibrate, demo
from kinecal.cli import main
from kinecal.io.measurements import read_measurements_csv
from kinecal.simulate import simulate_positions


@pytest.fixture(scope="module")
def demo_result() -> kinecal.CalibrationResult:
    return demo.run(verbose=False)


def test_demo_recovers_the_truth(demo_result) -> None:
    r = demo_result
    assert r.fully_identified and r.rank == 26 and r.dof == 240 - 26
    assert r.status in ("small_step", "small_reduction", "no_further_reduction")
    assert r.validation_before is not None and r.validation_after is not None
    vb, va = r.validation_before.position, r.validation_after.position
    assert vb is not None and va is not None
    assert vb.mean > 3e-3  # millimetres before
    assert va.rms < 30e-6  # tens of micrometres after (10 µm tracker noise)
    assert 0.5 < r.sigma2 / (10e-6) ** 2 < 2  # σ̂ agrees with the simulated tracker noise
    _, truth = demo.robots()
    index = {n: i for i, n in enumerate(r.parameter_names)}
    z = [(r.x[index[n]] - truth.values[index[n]]) / r.std[index[n]] for n in r.free]
    assert np.mean(np.abs(z) < 3) >= 0.9, z  # identified within 3 reported standard errors


def test_shipped_files_are_the_demo_data(data_dir) -> None:
    nominal, ident, _ = demo.datasets()
    shipped = Robot.load(data_dir / "examples/kr6_tracker_robot.toml")
    np.testing.assert_allclose(shipped.values, nominal.values, rtol=1e-14, atol=1e-15)
    m = read_measurements_csv(data_dir / "examples/kr6_tracker_ident.csv", nominal.joint_types)
    np.testing.assert_allclose(m.joints, ident.joints, atol=1e-6)
    np.testing.assert_allclose(m.points, ident.points, atol=1e-7)


def test_cube_vertex_report_is_refused_then_confined(data_dir) -> None:
    robot = Robot.load("cube_vertex_arm")
    data = read_measurements_csv(data_dir / "examples/cube_vertex_report.csv", robot.joint_types)
    free = ["j*.a", "j*.alpha", "j*.d", "j*.theta"]
    with pytest.raises(IdentifiabilityError, match=r"numerical rank 12 < 24 free parameters \(12 equations"):
        calibrate(robot, data, free=free)
    r = calibrate(robot, data, free=free, subspace=True)
    assert not r.fully_identified and len(r.unidentifiable) == 12
    moved = np.abs(r.x - r.initial)
    units = np.array(r.parameter_units)
    assert moved[units == "m"].max() < 0.05  # not the cube-vertex report's 3.36 m drift along d2 + d3
    assert "NOT FULLY IDENTIFIED" in r.message


def test_result_json_and_model_out(tmp_path, data_dir, capsys) -> None:
    out, model = tmp_path / "result.json", tmp_path / "cal.toml"
    ex = data_dir / "examples"
    args = ["calibrate", str(ex / "kr6_tracker_robot.toml"), str(ex / "kr6_tracker_ident.csv")]
    args += ["--validate", str(ex / "kr6_tracker_valid.csv"), "-o", str(out), "--model-out", str(model)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "validation after" in text and "j3.beta" in text
    res = json.loads(out.read_text())
    assert res["format"] == "kinecal-calibration-result" and res["version"] == 2
    assert res["solver"]["convergence"] in ("small_step", "small_reduction", "no_further_reduction")
    assert res["identifiability"]["after"]["threshold_rule"] == {"rule": "relative", "tolerance": 1e-5}
    params = {p["name"]: p for p in res["parameters"]}
    assert params["j2.a"]["unit"] == "m" and params["j2.a"]["std_error"] > 0
    assert res["identifiability"]["after"]["rank"] == 26
    assert res["residuals"]["validation"]["position_after"]["rms"] < 30e-6
    # the calibrated robot file reproduces the result
    cal = Robot.load(model)
    valid = read_measurements_csv(ex / "kr6_tracker_valid.csv", cal.joint_types)
    err = np.linalg.norm(cal.positions(valid.joints) - valid.points, axis=1)
    assert err.mean() == pytest.approx(res["residuals"]["validation"]["position_after"]["mean"], rel=1e-9)


def test_demo_command(capsys) -> None:
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "validation before" in out and "validation after" in out


def test_methods_agree_on_well_posed_data() -> None:
    nominal, truth = demo.robots()
    data = simulate_positions(truth, 60, seed=7, noise=0.0)
    xs = [calibrate(nominal, data, method=m).x for m in ("lm", "svd")]
    xs.append(calibrate(nominal, data, method="tikhonov", damping=1e-12).x)
    np.testing.assert_allclose(xs[1], xs[0], atol=1e-9)
    np.testing.assert_allclose(xs[2], xs[0], atol=1e-9)
    np.testing.assert_allclose(xs[0], truth.values, atol=1e-9)


def test_bad_arguments_are_typed_errors() -> None:
    nominal, truth = demo.robots()
    data = simulate_positions(truth, 10, seed=1)
    with pytest.raises(kinecal.DataError, match="`method`"):
        calibrate(nominal, data, method="newton")  # type: ignore[arg-type]
    with pytest.raises(kinecal.DataError, match="unknown parameter"):
        calibrate(nominal, data, bounds={"j9.a": 1e-3})
    with pytest.raises(kinecal.DataError, match="Measurements"):
        calibrate(nominal, np.zeros((3, 6)))  # type: ignore[arg-type]


# ------------------------------------------------------------------ every measurement kind, end to end
def _reach(robot: Robot, q0: np.ndarray, p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Another configuration of `robot` whose TCP is at `p` (Gauss–Newton on the joint Jacobian from a perturbed q0)."""
    q = q0 + rng.normal(0, 0.3, q0.shape)
    for _ in range(50):
        e = p - robot.positions(q)
        if np.linalg.norm(e) < 1e-13:
            break
        q = q + np.linalg.lstsq(robot.joint_jacobian(q)[:3], e, rcond=None)[0]
    assert np.linalg.norm(p - robot.positions(q)) < 1e-12
    return q


def test_target_measurements_tricalstyle(tmp_path) -> None:
    """Known datum balls (Icli 2020 Table 2.1 centres): each is touched from several configurations."""
    nominal, truth = demo.robots()
    balls = {
        "ball1": [-0.079539, -0.330141, 0.017531],
        "ball2": [-0.079193, 0.287805, 0.018740],
        "ball3": [-0.079650, -0.021958, 0.276388],
        "ball4": [0.026379, -0.021676, 0.170489],
    }
    rng = np.random.default_rng(4)
    rows = []
    for name, c in balls.items():
        # from one start configuration, several different configurations are pulled onto the ball
        q0 = np.radians([0.0, -60.0, 80.0, 0.0, 40.0, 0.0])
        for _ in range(20):
            rows.append((name, _reach(truth, q0, np.asarray(c), rng)))
    text = "target," + ",".join(f"q{j}_rad" for j in range(1, 7)) + "\n"
    text += "".join(f"{n}," + ",".join(repr(float(v)) for v in q) + "\n" for n, q in rows)
    (tmp_path / "balls.csv").write_text(
        "target,x_mm,y_mm,z_mm\n" + "".join(f"{n},{','.join(str(v * 1e3) for v in c)}\n" for n, c in balls.items())
    )
    (tmp_path / "touch.csv").write_text(text)
    targets = kinecal.read_targets_csv(tmp_path / "balls.csv")
    data = read_measurements_csv(tmp_path / "touch.csv", nominal.joint_types, targets)
    assert data.kind == "target" and len(data) == 80
    r = calibrate(nominal, data, subspace=True)
    assert r.error_before.mean > 1e-3 and r.error_after.max < 1e-9  # perfect touches are explained
    valid = simulate_positions(truth, 200, seed=9, noise=0.0)
    err = np.linalg.norm(r.robot.positions(valid.joints) - valid.points, axis=1)
    err0 = np.linalg.norm(nominal.positions(valid.joints) - valid.points, axis=1)
    assert err.mean() < 0.2 * err0.mean()  # four balls calibrate the whole workspace much better


def test_pose_measurements() -> None:
    nominal, truth = demo.robots()
    m = simulate_positions(truth, 40, seed=3, noise=0.0)
    t = truth.fk(m.joints)
    r = t[:, :3, :3]
    w = 0.5 * np.sqrt(np.maximum(1 + r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2], 0))
    quat = np.stack(
        [
            w,
            (r[:, 2, 1] - r[:, 1, 2]) / (4 * w),
            (r[:, 0, 2] - r[:, 2, 0]) / (4 * w),
            (r[:, 1, 0] - r[:, 0, 1]) / (4 * w),
        ],
        axis=1,
    )
    data = kinecal.Measurements("pose", m.joints, t[:, :3, 3], quaternions=quat)
    res = calibrate(nominal, data, sigma=10e-6, sigma_orientation=1e-5)
    assert res.orientation_before is not None and res.orientation_after is not None
    assert res.orientation_after.max < 1e-10 and res.error_after.max < 1e-10
    np.testing.assert_allclose(res.x, truth.values, atol=1e-9)
    with pytest.raises(kinecal.DataError, match="both"):
        calibrate(nominal, data, sigma=10e-6)


def test_relative_measurements_name_what_they_lose() -> None:
    """Displacements do not see the measuring frame's position: base.x/y/z are named as undetermined."""
    nominal, truth = demo.robots()
    m = simulate_positions(truth, 60, seed=5, noise=0.0)
    d = np.full_like(m.points, np.nan)
    d[1:] = np.diff(m.points, axis=0)
    data = kinecal.Measurements("relative", m.joints, d, sets=["a"] * 60)
    with pytest.raises(IdentifiabilityError, match="base.x"):
        calibrate(nominal, data)
    r = calibrate(nominal, data, free=[n for n in nominal.identify if n not in ("base.x", "base.y", "base.z")])
    assert r.fully_identified and r.error_after.max < 1e-10


def test_return_jacobian_is_the_identification_jacobian_at_the_solution() -> None:
    nominal, ident, _ = demo.datasets()
    r = kinecal.calibrate(nominal, ident, return_jacobian=True)
    assert r.jac is not None and r.jac.shape == (3 * len(ident), len(r.free))
    expected = r.robot.identification_jacobian(ident.joints, r.free)  # columns in chain order, as `free`
    np.testing.assert_allclose(r.jac, expected, rtol=0, atol=1e-12)
    assert kinecal.calibrate(nominal, ident).jac is None
