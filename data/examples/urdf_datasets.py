"""Calibration from URDF files on two public data sets (docs/urdf.md).

1. Sphere-in-socket data of Platonics Delft ("MUKCa", MIT): a KUKA iiwa14 and a Franka Panda, the ball on the flange
   held in one of two sockets 50 mm apart, many joint configurations per socket, several placements of the fixture.
   Fixed unknown points + the 50 mm distance; consistency error before/after on held-out placements.
2. FIGAROH's UR10e camera data (Apache-2.0): 23 full poses of a checkerboard, unknown base (camera) and target frames.

Run: ``python data/examples/urdf_datasets.py`` (uses data/fixtures/, copies of the data sets' files).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence

import numpy as np

import kinecal

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures")
MUKCA = {  # robot set: (URDF, base link, tip link)
    "kuka_14": ("iiwa14.urdf", "base_link", "ball_link"),
    "panda_3": ("panda.urdf", "panda_link0", "ball_link"),
}
# what the placement is free to do: robot geometry, the ball offset, the socket centres
FREE = [f"j*.{k}" for k in ("x", "y", "z", "roll", "pitch", "yaw", "offset")] + ["tool.x", "tool.y", "tool.z"]


def placements(robot_set: str) -> list[str]:
    return sorted(os.listdir(os.path.join(ROOT, "mukca", robot_set)))


def load_placements(robot_set: str, names: Sequence[str]) -> kinecal.ConstraintMeasurements:
    """The rows of the given placements: sockets ``<placement>/hole_0`` and ``…/hole_1``, 50 mm apart."""
    q, sockets, dist = [], [], []
    for p in names:
        for h in ("hole_0", "hole_1"):
            rows = np.loadtxt(os.path.join(ROOT, "mukca", robot_set, p, f"{h}.csv"), delimiter=",", ndmin=2)
            q.append(rows)
            sockets += [f"{p}/{h}"] * len(rows)
        dist.append((f"{p}/hole_0", f"{p}/hole_1", 0.050))
    return kinecal.fixed_point_measurements(np.vstack(q), sockets, dist)


def consistency(robot: kinecal.Robot, data: kinecal.ConstraintMeasurements) -> tuple[float, float]:
    """Mean absolute consistency error (m): the mean distance of the predicted ball centres from their socket's
    centroid, and the mean |distance between a placement's two centroids − 50 mm|."""
    assert data.targets is not None and data.distances is not None
    p = robot.positions(data.joints)
    labels = np.array(data.targets)
    centre = {s: p[labels == s].mean(axis=0) for s in set(data.targets)}
    spread = float(np.mean([np.linalg.norm(p[i] - centre[s]) for i, s in enumerate(data.targets)]))
    derr = float(np.mean([abs(np.linalg.norm(centre[a] - centre[b]) - d) for a, b, d in data.distances]))
    return spread, derr


def mukca(robot_set: str, n_test: int) -> dict[str, float]:
    urdf, base, tip = MUKCA[robot_set]
    robot = kinecal.Robot.from_urdf(os.path.join(ROOT, "urdf", urdf), base, tip)
    names = placements(robot_set)
    train, test = load_placements(robot_set, names[:-n_test]), load_placements(robot_set, names[-n_test:])
    res = kinecal.calibrate(robot, train, free=[*FREE, "socket.*"], subspace=True, method="svd", rank_rtol=1e-3)
    fails = [c.name for c in res.checks if c.level == "fail"]
    out = {"rank": float(res.rank), "n_free": float(len(res.free)), "failed_checks": float(len(fails))}
    for tag, data in (("train", train), ("test", test)):
        for when, r in (("before", robot), ("after", res.robot)):
            s, d = consistency(r, data)
            out[f"{tag}_{when}_spread_mm"], out[f"{tag}_{when}_distance_mm"] = 1e3 * s, 1e3 * d
    return out


def error_models(robot_set: str, n_test: int) -> dict[str, dict[str, float]]:
    """The geometric calibration of :func:`mukca` (in the robot's modified-DH form, the same kinematics) next to the
    same with backlash jN.b on every joint (approach directions by the order rule: the rows are in recording order,
    one set per socket) and with first-harmonic periodic errors jN.h1s/c: rank and consistency error (mm) on the fit
    and the held-out placements."""
    urdf, base, tip = MUKCA[robot_set]
    robot = kinecal.Robot.from_urdf(os.path.join(ROOT, "urdf", urdf), base, tip, form="mdh")
    names = placements(robot_set)
    train, test = load_placements(robot_set, names[:-n_test]), load_placements(robot_set, names[-n_test:])
    out = {}
    for label, r, extra in (
        ("geometric", robot, []),
        ("+ backlash", robot.with_backlash(), ["j*.b"]),
        ("+ periodic h1", robot.with_periodic_errors((1,)), ["j*.h*"]),
    ):
        free = [*r.identify, "tool.x", "tool.y", "tool.z", *extra, "socket.*"]
        res = kinecal.calibrate(r, train, free=free, subspace=True, method="svd", rank_rtol=1e-3)
        cal = res.robot
        out[label] = {
            "rank": float(res.rank),
            "n_free": float(len(res.free)),
            "train_mm": 1e3 * _spread(cal, train),
            "test_mm": 1e3 * _spread(cal, test),
        }
    return out


def _spread(robot: kinecal.Robot, data: kinecal.ConstraintMeasurements) -> float:
    """:func:`consistency`'s spread, with the approach directions of a robot with backlash (order rule per socket)."""
    assert data.targets is not None
    d = robot.approach_directions(data.joints, data.targets) if robot.has_backlash else None
    p = robot.positions(data.joints, directions=d)
    labels = np.array(data.targets)
    centre = {s: p[labels == s].mean(axis=0) for s in set(data.targets)}
    return float(np.mean([np.linalg.norm(p[i] - centre[s]) for i, s in enumerate(data.targets)]))


def ur10e(n_test: int = 6) -> dict[str, float]:
    """Full-pose calibration of the UR10e with unknown camera (base) and target (tool) frames: the frames alone on
    the nominal geometry, then the chain too; the last ``n_test`` poses held out."""
    path = os.path.join(ROOT, "figaroh-ur10e", "calibration.csv")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))[1:]
    a = np.array(rows, dtype=float)
    xyz, rpy, q = a[:, 0:3], a[:, 3:6], a[:, 6:12]
    # measured orientation: XYZ roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) → quaternion (w, x, y, z)
    quats = np.array([_quat_rpy(*r) for r in rpy])
    robot = kinecal.Robot.from_urdf(os.path.join(ROOT, "urdf", "ur10e.urdf"), "base_link", "tool0")

    def part(rows: slice) -> kinecal.Measurements:
        return kinecal.Measurements(kind="pose", joints=q[rows], points=xyz[rows], quaternions=quats[rows])

    everything, train, test = part(slice(None)), part(slice(None, -n_test)), part(slice(-n_test, None))
    out: dict[str, float] = {}
    sig = {"sigma": 1e-3, "sigma_orientation": 1e-2, "frame": "unknown", "subspace": True, "method": "svd"}
    for tag, free in (("frames", ["base.*", "tool.*"]), ("full", [*FREE[:-3], "base.*", "tool.*"])):
        res = kinecal.calibrate(robot, everything, free=free, **sig)  # type: ignore[arg-type]
        out[f"{tag}_rank"], out[f"{tag}_free"] = float(res.rank), float(len(res.free))
        out[f"{tag}_mm"], out[f"{tag}_deg"] = 1e3 * _rms(res, "after"), float(np.degrees(_orms(res)))
        held = kinecal.calibrate(robot, train, free=free, validate=test, **sig)  # type: ignore[arg-type]
        va = held.validation_after
        out[f"{tag}_test_mm"] = float("nan") if va is None or va.position is None else 1e3 * va.position.rms
    return out


def _orms(res: kinecal.CalibrationResult) -> float:
    s = res.orientation_after
    return float("nan") if s is None else float(s.rms)


def _rms(res: kinecal.CalibrationResult, when: str) -> float:
    s = res.error_before if when == "before" else res.error_after
    return float("nan") if s is None else float(s.rms)


def _quat_rpy(r: float, p: float, y: float) -> tuple[float, float, float, float]:
    cr, sr, cp, sp, cy, sy = np.cos(r / 2), np.sin(r / 2), np.cos(p / 2), np.sin(p / 2), np.cos(y / 2), np.sin(y / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


if __name__ == "__main__":
    for s, n in (("kuka_14", 1), ("panda_3", 2)):
        r = mukca(s, n)
        print(f"{s}: rank {r['rank']:.0f} of {r['n_free']:.0f} free")
        for tag in ("train", "test"):
            print(
                f"  {tag}: spread {r[f'{tag}_before_spread_mm']:.3f} → {r[f'{tag}_after_spread_mm']:.3f} mm, "
                f"distance error {r[f'{tag}_before_distance_mm']:.3f} → {r[f'{tag}_after_distance_mm']:.3f} mm"
            )
        for label, m in error_models(s, n).items():
            print(
                f"  {label}: rank {m['rank']:.0f} of {m['n_free']:.0f}, consistency {m['train_mm']:.3f} mm (fit), "
                f"{m['test_mm']:.3f} mm (held out)"
            )
    u = ur10e()
    for tag in ("frames", "full"):
        print(
            f"ur10e {tag}: rank {u[f'{tag}_rank']:.0f} of {u[f'{tag}_free']:.0f}, RMS {u[f'{tag}_mm']:.2f} mm / "
            f"{u[f'{tag}_deg']:.3f} deg on all 23 poses; held-out 6 poses {u[f'{tag}_test_mm']:.2f} mm"
        )
