"""Measurements in any instrument frame, several points per pose (issue 10): a tracker 3 m away and rotated 150°, three
SMRs of unknown offsets, started from zero — the calibration converges, to the same result as a start from its own
solution, with a quarter of the points missing too; and a robot without a base frame gets one from the data."""

from __future__ import annotations

import numpy as np
import pytest

import kinecal
from kinecal import Robot, UnknownParameterError, calibrate
from kinecal.simulate import random_joints

OFFSETS = {"a": np.array([0.03, 0.02, -0.10]), "b": np.array([-0.04, 0.03, -0.12]), "c": np.array([0.0, -0.05, -0.09])}


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@pytest.fixture(scope="module")
def tracker() -> tuple[Robot, Robot, kinecal.Measurements, np.ndarray, np.ndarray]:
    nominal = Robot.load("kuka_kr6_r700_sixx")
    truth = Robot.load("kuka_kr6_r700_sixx_icli2020")
    rng = np.random.default_rng(1)
    q = random_joints(truth, 80, rng)
    rot, trans = _rotation(np.array([0.3, -0.5, 0.8]), np.radians(150)), np.array([2.1, -1.5, 1.4])
    t = truth.fk(q)
    rows_q, rows_p, ids = [], [], []
    for i in range(len(q)):
        for name, o in OFFSETS.items():
            p = t[i, :3, :3] @ o + t[i, :3, 3]
            rows_q.append(q[i])
            rows_p.append(rot @ p + trans + rng.normal(0, 10e-6, 3))
            ids.append(name)
    data = kinecal.Measurements("position", np.array(rows_q), np.array(rows_p), point_ids=ids)
    return nominal, truth, data, rot, trans


def test_far_frame_and_unknown_points_converge_from_zero(tracker) -> None:
    nominal, _, data, rot, trans = tracker
    assert np.linalg.norm(trans) > 2.9
    r = calibrate(nominal, data, point="unknown")
    assert r.start is not None and r.start.frame == "registered" and r.start.nominal_rms > 1.0
    assert r.error_after.rms < 20e-6 and r.verdict in ("pass", "warn") and r.fully_identified
    # the tracker frame is the identified base composed with the truth's own base, and the offsets are the SMRs'
    i = r.parameters.index
    for name in OFFSETS:
        got = np.array([r.x[i(f"point.{name}.{a}")] for a in "xyz"])
        # j6.theta/d are held (redundant with the offsets): the offsets absorb the truth's j6 deviations (< 1 mm)
        assert np.linalg.norm(got - OFFSETS[name]) < 1e-3
    names = [c.name for c in r.checks]
    assert "start" in names and "start.poor" not in names
    # the same result from a start at the solution, to 1e-9 relative
    sol = {p: [r.x[i(f"point.{p}.{a}")] for a in "xyz"] for p in OFFSETS}
    again = calibrate(r.robot.values_as_nominal(), data, point="unknown", point_offsets=sol, frame="known")
    assert np.max(np.abs(again.x - r.x) / np.maximum(1.0, np.abs(r.x))) < 1e-9


def test_a_quarter_of_the_points_missing(tracker) -> None:
    nominal, _, data, _, _ = tracker
    keep = np.random.default_rng(2).random(len(data)) > 0.25
    part = kinecal.Measurements(
        "position",
        data.joints[keep],
        data.points[keep],
        point_ids=[p for p, k in zip(data.point_ids, keep, strict=False) if k],
    )
    r = calibrate(nominal, part, point="unknown")
    full = calibrate(nominal, data, point="unknown")
    assert r.error_after.rms < 20e-6
    assert np.max(np.abs(r.x - full.x)[: len(nominal.parameter_names)]) < 1e-4


def test_a_robot_without_a_base_frame_gets_one(tracker) -> None:
    _, truth, _, rot, trans = tracker
    irb = Robot.load("abb_irb120").with_tool((0.0, 0.0, 0.05, 0.0, 0.0, 0.0))
    q = random_joints(irb, 60, np.random.default_rng(4))
    p = irb.positions(q) @ rot.T + trans
    data = kinecal.Measurements("position", q, p)
    assert "base.x" not in irb.parameter_names
    r = calibrate(irb, data, subspace=True)  # the built-in's first-link parameters are redundant with a base frame
    assert r.start is not None and "base.x" in r.robot.parameter_names and r.error_after.rms < 1e-9
    with pytest.raises(UnknownParameterError, match="frame='unknown'"):
        calibrate(irb, data, free=["base.*"], frame="known")


def test_known_offsets_are_required_or_declared_unknown(tracker) -> None:
    nominal, _, data, _, _ = tracker
    with pytest.raises(kinecal.DataError, match="point='unknown'"):
        calibrate(nominal, data)
    r = calibrate(nominal, data, point_offsets=OFFSETS)
    assert r.error_after.rms < 0.5e-3  # the offsets are right; the truth's j6 deviations remain in the residual


def test_points_column_in_a_measurement_file(tmp_path) -> None:
    text = "point,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm\n"
    text += "a,0,-90,90,0,0,0,1,2,3\nb,0,-90,90,0,0,0,4,5,6\na,10,-80,90,0,30,0,7,8,9\n"
    p = tmp_path / "smr.csv"
    p.write_text(text)
    m = kinecal.read_measurements_csv(p, ["revolute"] * 6)
    assert m.point_ids == ["a", "b", "a"] and m.kind == "position"


def test_point_ids_edited_in_place_are_seen_by_the_next_calibration(tracker) -> None:
    # the point index per row is kept on the data between calibrations; editing the ids must not reuse a stale one
    nominal, _, data, _, _ = tracker
    ids = list(data.point_ids)
    m = kinecal.Measurements("position", data.joints, data.points, point_ids=list(ids))
    first = calibrate(nominal, m, point_offsets=OFFSETS)
    again = calibrate(nominal, m, point_offsets=OFFSETS)
    np.testing.assert_array_equal(first.x, again.x)
    # rename point a in place: the next calibration sees the new name (and that no offset is given for it)
    m.point_ids[:] = ["z" if p == "a" else p for p in ids]
    with pytest.raises(kinecal.DataError, match=r"no offsets given for point\(s\) z"):
        calibrate(nominal, m, point_offsets=OFFSETS)
    m.point_ids[:] = ids
    np.testing.assert_array_equal(calibrate(nominal, m, point_offsets=OFFSETS).x, first.x)
