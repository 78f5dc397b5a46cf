"""Backlash (direction-dependent joint errors, ``jN.b``) and periodic joint errors (``jN.h{h}s/c``) identified like any
other parameter (issue 10): recovered within their reported standard errors from a simulated tracker campaign with the
motion order recorded; the approach directions by one rule everywhere (files, calibration, FK); and the typed errors
for what a user can get wrong."""

from __future__ import annotations

import json

import numpy as np
import pytest

import kinecal
from kinecal import DataError, ModelError, demo
from kinecal.cli import main
from kinecal.io.measurements import approach_directions, read_measurements_csv, write_measurements_csv
from kinecal.simulate import simulate_positions

BACKLASH = {1: 2e-4, 2: -3e-4, 3: 1.5e-4, 4: 4e-4, 5: -2e-4, 6: 3e-4}  # rad
NOISE = 20e-6  # m, per axis


@pytest.fixture(scope="module")
def robots() -> tuple[kinecal.Robot, kinecal.Robot]:
    return demo.robots()


def _z(result: kinecal.CalibrationResult, truth: dict[str, float]) -> dict[str, float]:
    x = dict(zip(result.parameter_names, result.x, strict=True))
    s = dict(zip(result.parameter_names, result.std, strict=True))
    return {n: (x[n] - v) / s[n] for n, v in truth.items()}


@pytest.mark.parametrize("seed", [3, 4])
def test_backlash_is_recovered_within_its_standard_errors(robots, seed: int) -> None:
    """KR6 R700 sixx (geometric errors of Icli 2020 Table 5.1) with backlash on every joint, 80 poses measured in
    order with 20 µm noise: every jN.b within 3 reported standard errors, and the fit is as good as the noise."""
    nominal, truth = robots
    data = simulate_positions(truth.with_backlash(values=BACKLASH), 80, seed=seed, noise=NOISE)
    nb = nominal.with_backlash()
    r = kinecal.calibrate(nb, data, free=[*nb.identify, "j*.b"], sigma=NOISE)
    assert r.verdict == "pass" and r.fully_identified
    z = _z(r, {f"j{j}.b": v for j, v in BACKLASH.items()})
    assert max(abs(v) for v in z.values()) <= 3.0, z
    # the standard errors are meaningful: well below the values (the wrist joints, with the shortest lever arms, are
    # the least determined)
    s = dict(zip(r.parameter_names, r.std, strict=True))
    assert all(s[f"j{j}.b"] < 0.35 * abs(v) for j, v in BACKLASH.items()), s
    # without the backlash terms the same data fit far worse
    plain = kinecal.calibrate(nominal, data, sigma=NOISE)
    assert plain.error_after.rms > 3 * r.error_after.rms


def test_periodic_errors_are_recovered_within_their_standard_errors(robots) -> None:
    nominal, truth = robots
    true = {"j1.h1c": 2e-4, "j2.h1s": 3e-4, "j2.h1c": 0.0, "j3.h2s": 0.0, "j3.h2c": -2e-4, "j1.h1s": 0.0}
    data = simulate_positions(truth.with_periodic_errors((1, 2)).with_parameters(true), 80, seed=7, noise=NOISE)
    np_ = nominal.with_periodic_errors((1, 2))
    r = kinecal.calibrate(np_, data, free=[*np_.identify, *true], sigma=NOISE)
    assert r.verdict == "pass" and r.fully_identified
    z = _z(r, true)
    assert max(abs(v) for v in z.values()) <= 3.0, z


def test_directions_follow_the_order_rule_everywhere(robots, tmp_path) -> None:
    """Simulation, files, FK and calibration take the directions from one rule: rows in order within their set,
    explicit dir1..dirJ cells overriding it; a CSV round trip keeps the explicit cells."""
    nominal, truth = robots
    tb = truth.with_backlash(values=BACKLASH)
    data = simulate_positions(tb, 30, seed=5, noise=0.0, sets=3, explicit_directions=True)
    assert data.sets is not None and data.sets[0] == "s1" and data.sets[-1] == "s3"
    d = approach_directions(tb, data)
    assert np.array_equal(d, data.directions)
    assert not d[[0, 10, 20]].any()  # each set starts unknown
    assert np.array_equal(d[1], np.sign(data.joints[1] - data.joints[0]))
    # the measured points are the truth evaluated with these directions (noise 0)
    assert np.allclose(tb.positions(data.joints, directions=d), data.points, atol=1e-12)
    off = tb.positions(data.joints, directions=np.zeros_like(d))
    assert np.abs(off - data.points).max() > 1e-5  # and the directions matter
    # a file with explicit directions, some cells empty: read back, the rule fills the empty ones
    explicit = d.copy()
    explicit[5, 2] = np.nan
    explicit[6, :] = -explicit[6, :]
    m = kinecal.Measurements("position", data.joints, data.points, sets=data.sets, directions=explicit)
    path = tmp_path / "dirs.csv"
    write_measurements_csv(path, m, tb.joint_types)
    text = path.read_text()
    assert ",dir1,dir2,dir3,dir4,dir5,dir6\n" in text.splitlines(keepends=True)[0]
    back = read_measurements_csv(path, tb.joint_types)
    assert back.directions is not None
    assert np.array_equal(back.directions, explicit, equal_nan=True)
    got = approach_directions(tb, back)
    assert got[5, 2] == d[5, 2] and np.array_equal(got[6], -d[6])
    # calibration uses them: with the flipped row 6 the truth no longer fits exactly
    nb = nominal.with_backlash()
    exact = kinecal.calibrate(nb, data, free=[*nb.identify, "j*.b"])
    flipped = kinecal.calibrate(nb, back, free=[*nb.identify, "j*.b"])
    assert exact.error_after.rms < 1e-9 < flipped.error_after.rms


def test_terms_survive_the_robot_file_and_the_result_json(robots, tmp_path) -> None:
    nominal, truth = robots
    data = simulate_positions(truth.with_backlash(values=BACKLASH).with_periodic_errors((2,)), 80, seed=9)
    nb = nominal.with_backlash().with_periodic_errors((2,), joints=[2, 3])
    r = kinecal.calibrate(nb, data, free=[*nb.identify, "j*.b", "j2.h2*"], sigma=10e-6)
    text = r.robot.to_toml()
    assert "backlash = " in text and "harmonics = [2]" in text
    back = kinecal.Robot.from_toml_str(text)
    assert back.parameter_names == r.robot.parameter_names
    assert np.allclose(back.values, r.robot.values, rtol=1e-12, atol=1e-15)
    path = tmp_path / "r.json"
    r.save_json(path)
    saved = kinecal.load_result(path)
    assert saved.robot.parameter_names == r.robot.parameter_names
    assert np.allclose(saved.robot.values, r.robot.values, rtol=1e-12, atol=1e-15)
    doc = json.loads(path.read_text())
    assert "j4.b" in json.dumps(doc)


def test_bad_input_is_a_typed_error(robots, tmp_path) -> None:
    nominal, _ = robots
    # harmonics on a prismatic joint: named
    toml = """links = 2
convention = "mdh"
[units]
length = "mm"
angle = "deg"
[[joints]]
a = 0
alpha = 0
d = 100
theta = 0
[[joints]]
type = "prismatic"
a = 300
alpha = 90
d = 0
theta = 0
[identify]
"""
    lin = kinecal.Robot.from_toml_str(toml, "lin.toml")
    with pytest.raises(ModelError, match=r"j2\.harmonics.*joint 2 is prismatic"):
        lin.with_periodic_errors((1,), joints=[2])
    assert "j1.h1s" in lin.with_periodic_errors((1,)).parameter_names  # default: revolute joints only
    with pytest.raises(kinecal.KinecalError, match=r"joints\[2\]\.harmonics.*prismatic"):
        kinecal.Robot.from_toml_str(toml.replace("theta = 0\n[identify]", "theta = 0\nharmonics = [1]\n[identify]"))
    # a non-zero or free backlash without directions: named
    nb = nominal.with_backlash(values={2: 1e-4})
    with pytest.raises(ModelError, match="`directions`"):
        nb.positions(np.zeros(6))
    with pytest.raises(ModelError, match="`directions`"):
        nominal.with_backlash().identification_jacobian(np.zeros((2, 6)), ["j2.b"])
    with pytest.raises(kinecal.KinecalError, match="directions"):
        nb.positions(np.zeros(6), directions=np.full(6, 2.0))
    # a malformed direction cell: file, line, column
    path = tmp_path / "bad.csv"
    rows = ["q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm,dir1,dir2,dir3,dir4,dir5,dir6"]
    rows += ["0,-90,90,0,0,0,500,0,600,1,-1,0,,1,1", "1,-90,90,0,0,0,500,9,600,1,x,0,1,1,1"]
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(DataError, match=r"bad\.csv:3: column 11 `dir2`.*-1, 0 or \+1.*'x'"):
        read_measurements_csv(path, nominal.joint_types)
    path.write_text("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm,dir1\n0,0,0,0,0,0,1,2,3,1\n")
    with pytest.raises(DataError, match="missing dir2"):
        read_measurements_csv(path, nominal.joint_types)
    with pytest.raises(DataError, match="harmonics"):
        nominal.with_periodic_errors(())


def test_freeing_terms_the_robot_does_not_have_says_how_to_add_them(robots) -> None:
    nominal, truth = robots
    data = simulate_positions(truth, 20, seed=1)
    with pytest.raises(kinecal.UnknownParameterError, match=r"with_backlash\(\).*backlash = 0"):
        kinecal.calibrate(nominal, data, free=["j*.b"])
    # compliance on a robot without masses: says that masses are what is missing
    ur5 = kinecal.Robot.load("ur5")
    ur_data = simulate_positions(ur5, 20, seed=2)
    with pytest.raises(kinecal.UnknownParameterError, match=r"`j2\.c`.*only on a robot with masses.*`mass` and `com`"):
        kinecal.calibrate(ur5, ur_data, free=[*ur5.identify, "j2.c"])


def test_zero_terms_change_nothing(robots) -> None:
    """Backlash and periodic terms at zero and fixed: the same calibration, to the last bit of the geometry (the
    geometric kernels' fast path), and the directions are not needed."""
    nominal, truth = robots
    data = simulate_positions(truth, 60, seed=2)
    a = kinecal.calibrate(nominal, data, sigma=10e-6)
    nt = nominal.with_backlash().with_periodic_errors((1, 2))
    b = kinecal.calibrate(nt, data, sigma=10e-6)
    assert a.free == b.free and np.array_equal(a.x[: len(a.x)], b.x[: len(a.x)])
    q = data.joints
    assert np.array_equal(nt.positions(q), nominal.positions(q))


def test_repeats_keep_their_direction_and_a_revisit_from_the_other_side_is_no_repeat(robots) -> None:
    """A pose measured three times in a row keeps its approach direction (the repeats are averaged, the backlash is
    still recovered exactly); the same pose reached later from the other side is not averaged with it."""
    nominal, truth = robots
    tb = truth.with_backlash(values=BACKLASH)
    base = simulate_positions(tb, 40, seed=12, noise=0.0)
    rows = [0, 1, 1, 1, *range(2, 40)]
    q = base.joints[rows]
    d = tb.approach_directions(q)
    assert np.array_equal(d[1], d[2]) and np.array_equal(d[2], d[3])
    m = kinecal.Measurements("position", q, tb.positions(q, directions=d))
    nb = nominal.with_backlash()
    r = kinecal.calibrate(nb, m, free=[*nb.identify, "j*.b"])
    assert r.error_after.rms < 1e-9
    x = dict(zip(r.parameter_names, r.x, strict=True))
    assert max(abs(x[f"j{j}.b"] - v) for j, v in BACKLASH.items()) < 1e-9
    # row 1's pose again at the end, reached from wherever row 39 was: not a repeat for a model with backlash
    q2 = np.vstack([q, q[1]])
    d2 = tb.approach_directions(q2)
    assert not np.array_equal(d2[-1], d2[1])
    m2 = kinecal.Measurements("position", q2, tb.positions(q2, directions=d2))
    with pytest.raises(DataError, match=r"repeats=\"keep\""):
        kinecal.calibrate(nb, m2, free=[*nb.identify, "j*.b"])
    r2 = kinecal.calibrate(nb, m2, free=[*nb.identify, "j*.b"], repeats="keep")
    assert r2.error_after.rms < 1e-9


def test_several_points_per_pose_share_the_pose_direction(robots) -> None:
    """Two reflectors measured in every pose (rows with equal joints are one pose): the pose's direction serves both,
    and the backlash is recovered exactly from noise-free data."""
    nominal, truth = robots
    tb = truth.with_backlash(values=BACKLASH)
    q = simulate_positions(tb, 30, seed=13, noise=0.0).joints
    qq = np.repeat(q, 2, axis=0)
    d = tb.approach_directions(qq)
    assert np.array_equal(d[0::2], d[1::2])
    offsets = {"A": np.array([0.03, 0.0, 0.0]), "B": np.array([0.0, 0.04, 0.01])}
    ids = ["A", "B"] * len(q)
    t = tb.fk(qq, directions=d)
    o = np.array([offsets[p] for p in ids])
    pts = np.einsum("nij,nj->ni", t[:, :3, :3], o) + t[:, :3, 3]
    m = kinecal.Measurements("position", qq, pts, point_ids=ids)
    nb = nominal.with_backlash()
    r = kinecal.calibrate(nb, m, free=[*nb.identify, "j*.b"], point_offsets=offsets)
    x = dict(zip(r.parameter_names, r.x, strict=True))
    assert r.error_after.rms < 1e-9
    assert max(abs(x[f"j{j}.b"] - v) for j, v in BACKLASH.items()) < 1e-9


def test_a_calibrated_model_with_backlash_is_recalibrated_and_validated(robots, tmp_path) -> None:
    """A model whose backlash is non-zero (a calibrated one, saved and loaded) goes through the whole pipeline again:
    the start, the screens, the fit, the validation and `kinecal validate`."""
    nominal, truth = robots
    tb = truth.with_backlash(values=BACKLASH)
    data = simulate_positions(tb, 80, seed=14, noise=10e-6)
    valid = simulate_positions(tb, 60, seed=15, noise=10e-6)
    nb = nominal.with_backlash()
    first = kinecal.calibrate(nb, data, free=[*nb.identify, "j*.b"], sigma=10e-6)
    path = tmp_path / "cal.toml"
    path.write_text(first.robot.to_toml())
    again = kinecal.Robot.load(path)
    assert again.has_backlash and abs(again.params["j4.b"] - BACKLASH[4]) < 1e-4
    second = kinecal.calibrate(again, data, free=[*nb.identify, "j*.b"], sigma=10e-6, validate=valid)
    assert second.fully_identified and second.error_after.rms < 1.05 * first.error_after.rms
    v = kinecal.stats.validate(second.robot, valid)
    assert v.stats_after.norm.rms < 30e-6  # 10 µm per axis: ≈ 17 µm per point
    saved = tmp_path / "second.json"
    second.save_json(saved)
    code = main(["validate", str(saved), str(_csv(valid, again, tmp_path)), "--iso"])
    assert code in (0, 1)


def _csv(m: kinecal.Measurements, robot: kinecal.Robot, tmp_path) -> object:
    path = tmp_path / "valid.csv"
    write_measurements_csv(path, m, robot.joint_types)
    return path


def test_parallel_jacobian_batches_take_the_directions_of_their_rows(robots) -> None:
    """A batch large enough to run in parallel pieces equals the same rows evaluated in small calls, bit for bit:
    each piece takes the directions of its own rows."""
    from kinecal.simulate import random_joints

    nominal, _ = robots
    nb = nominal.with_backlash(values={1: 1e-4, 3: -2e-4}).with_periodic_errors((1,))
    q = random_joints(nb, 4200, np.random.default_rng(1))
    d = nb.approach_directions(q)
    cols = [*nb.identify, "j*.b", "j*.h*"]
    big = nb.identification_jacobian(q, cols, directions=d)
    parts = [nb.identification_jacobian(q[i : i + 700], cols, directions=d[i : i + 700]) for i in range(0, 4200, 700)]
    assert np.array_equal(big, np.vstack(parts))
    one = nb.positions(q[3210], directions=d[3210])  # a single row (the scalar kernel: equal to rounding)
    assert np.allclose(nb.positions(q, directions=d)[3210], one, rtol=0, atol=1e-15)
    # FK and positions make the effective joints per parallel chunk: the same, bit for bit, with compliance too
    # (slices of a multiple of the kernels' 4 SIMD lanes: a partial lane group at a slice's end rounds differently)
    nc = nb.with_parameters({"j2.c": 1e-5, "j5.c": -4e-4})
    for f in (nc.fk, nc.positions, nb.positions):
        whole = f(q, directions=d)
        assert np.array_equal(
            whole, np.concatenate([f(q[i : i + 600], directions=d[i : i + 600]) for i in range(0, 4200, 600)])
        )
    # a bad direction is named by its row in the whole array, not in a chunk
    bad = d.copy()
    bad[3333, 2] = 0.5
    with pytest.raises(kinecal.KinecalError, match=r"row 3334, column 3"):
        nc.positions(q, directions=bad)


def test_cli_adds_and_identifies_backlash_and_periodic_terms_on_a_builtin(robots, tmp_path, capsys) -> None:
    """`kinecal calibrate ROBOT data.csv --backlash` on data from a truth with backlash, ROBOT a robot file without
    any backlash: the terms are added, identified (within 3 standard errors) and reported; `--harmonics 1` adds
    jN.h1s/c on the revolute joints."""
    import json

    nominal, truth = robots
    robot = tmp_path / "kr6.toml"
    nominal.save(robot)
    data = simulate_positions(truth.with_backlash(values=BACKLASH), 80, seed=21, noise=NOISE)
    path = _csv(data, truth, tmp_path)
    out = tmp_path / "r.json"
    assert main(["calibrate", str(robot), str(path), "--backlash", "--sigma-mm", "0.02", "-o", str(out)]) == 0
    assert "j4.b" in capsys.readouterr().out
    params = {p["name"]: p for p in json.loads(out.read_text())["parameters"]}
    assert {n for n, p in params.items() if p["free"] and n.endswith(".b")} == {f"j{j}.b" for j in range(1, 7)}
    for j, v in BACKLASH.items():
        p = params[f"j{j}.b"]
        assert abs(p["identified"] - v) <= 3 * p["std_error"], (j, p, v)
    assert kinecal.load_result(out).robot.has_backlash
    # only some joints, and periodic terms: added and freed by name
    assert main(["calibrate", str(robot), str(path), "--backlash", "2", "3", "--harmonics", "1", "--json"]) in (
        0,
        1,
    )
    doc = json.loads(capsys.readouterr().out)
    free = {p["name"] for p in doc["parameters"] if p["free"]}
    assert {"j2.b", "j3.b", "j1.h1s", "j6.h1c"} <= free and "j4.b" not in free
    assert main(["calibrate", str(robot), str(path), "--backlash", "9"]) == 2
