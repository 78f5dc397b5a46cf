"""Calibration with a datum-ball artefact, in simulation at model level (``kinecal artefact``): the TriCal procedure of
Icli 2020 ("New Method and Portable Measurement Device for the Calibration of Industrial Robots", M.A.Sc. thesis,
ÉTS) on a KUKA KR6 R700 sixx, end to end from Python.

* True robot: the nominal KR6 with the identified values of Icli's Table 5.1, geometric and the joint compliances
  c2…c6 (``TABLE_5_1_COMPLIANCE``), carrying the probe and the TriCal's 6 kg (Table 3.3) as payload;
  ``compliance=False`` leaves the compliances out (the geometric-only simulation).
* Probe (TCP) in the flange frame: ``PROBE_TOOL`` — (14.3, 33.8, −97.443) mm, the TriCal tool's centre of mass of
  Icli's Table 3.3 used as a plausible off-axis TCP (the thesis measures its TCP on a CMM and does not print it);
  known, not identified, as in the thesis.
* Datum balls: ``BALLS``, Icli's Table 2.1 (world = artefact frame); the robot base in it: Table 5.1 "Nominal" (the
  robot file's base).
* Configurations: per ball, the probe pool of :func:`kinecal.probe_configurations` on the nominal model (tool axis
  within ``cone_deg`` of the world vertical, 4 tool rotations per direction, σ_min ≥ 0.05), ``per_ball`` of them at
  distinct directions drawn at random: 80 in all by default.
* Touches: the true robot is brought onto the ball centre plus a random offset of at most ``touch_noise`` (3 µm, the
  auto-centring tolerance of the TriCal) from the nominal configuration (position-only inverse kinematics on the true
  model), and its joints are read with ``joint_noise`` (5 µrad ≈ 3 µm at the probe) per joint (repeatability).
* Identification: from the touches (measurement kind ``target``: the TCP on a known point), Levenberg–Marquardt, of
  the 31 parameters of Icli's Tables 3.4/3.5 (26 geometric and c2…c6, robot file ``kuka_kr6_r700_sixx_trical31``);
  for comparison the 26 geometric ones alone (``kuka_kr6_r700_sixx``), which cannot follow the sag under gravity.
  Without compliance in the truth, only the 26.
* Validation: 500 random configurations (:func:`kinecal.simulate.random_joints`); TCP position error of the nominal,
  the geometric-only and the full identified model against the true robot — Icli's Table 5.2 reports 2.423 / 4.235 /
  0.828 mm (mean / max / std) before and 0.326 / 0.624 / 0.107 mm after, measured on the real cell with a laser
  tracker.
* Compensation: ``n_targets`` desired poses, fake targets from the identified model (:func:`kinecal.compensate`)
  sent to a controller that knows only the nominal model, executed by the true robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._convert import to_float, to_int
from .calibration import CalibrationResult, calibrate
from .compensation import compensate
from .exceptions import DataError
from .inverse import ik
from .io.measurements import Measurements
from .probing import probe_configurations
from .result import serial_robots
from .robot import Robot
from .simulate import random_joints

__all__ = [
    "BALLS",
    "PROBE_TOOL",
    "TABLE_5_1_COMPLIANCE",
    "TABLE_5_2",
    "ErrorStats",
    "ArtefactReport",
    "robots",
    "simulate_touches",
    "run",
]

F = npt.NDArray[np.float64]

BALLS: dict[str, tuple[float, float, float]] = {
    "ball1": (-0.079539, -0.330141, 0.017531),
    "ball2": (-0.079193, 0.287805, 0.018740),
    "ball3": (-0.079650, -0.021958, 0.276388),
    "ball4": (0.026379, -0.021676, 0.170489),
}
"""Datum-ball centres of the TriCal artefact (Icli 2020, Table 2.1), world frame, m."""
PROBE_TOOL = (0.0143, 0.0338, -0.097443, 0.0, 0.0, 0.0)
"""Probe centre in the flange frame: x, y, z (m), rz, ry, rx (rad)."""
NOMINAL = "kuka_kr6_r700_sixx"
NOMINAL_31 = "kuka_kr6_r700_sixx_trical31"
TRUTH = "kuka_kr6_r700_sixx_icli2020"
TABLE_5_1_COMPLIANCE = {"j2.c": 2.987, "j3.c": -3.238, "j4.c": -8.723, "j5.c": -25.489, "j6.c": -28.161}
"""Joint compliances c2…c6 identified by Icli 2020 (Table 5.1), 10⁻³ °/(N·m)."""
TABLE_5_2 = {"nominal": (2.423, 4.235, 0.828), "identified": (0.326, 0.624, 0.107)}
"""Icli 2020 Table 5.2: validation error mean / max / std (mm) of the nominal and the identified model."""


@dataclass(frozen=True)
class ErrorStats:
    """Mean, max and sample standard deviation of a set of distances, m."""

    mean: float
    max: float
    std: float

    @classmethod
    def of(cls, d: F) -> ErrorStats:
        return cls(float(d.mean()), float(d.max()), float(d.std(ddof=1)) if len(d) > 1 else 0.0)

    def mm(self) -> tuple[float, float, float]:
        """(mean, max, std) in mm."""
        return (self.mean * 1e3, self.max * 1e3, self.std * 1e3)


@dataclass(frozen=True)
class ArtefactReport:
    """What :func:`run` found."""

    calibration: CalibrationResult
    """The identification from the touches (its ``robot`` is the calibrated model): with ``compliance``, the 31
    parameters (26 geometric and c2…c6), otherwise the 26 geometric ones."""
    compliance: bool
    """Whether the true robot has the joint compliances of Table 5.1 (and the model identifies them)."""
    validation_geometric: ErrorStats | None
    """With ``compliance``: the TCP position error of the geometric-only identification (26 parameters from the same
    touches) on the validation configurations; None otherwise."""
    touches: Measurements
    """The simulated touches (kind ``target``)."""
    validation_nominal: ErrorStats
    """TCP position error of the nominal model against the true robot on the validation configurations."""
    validation_identified: ErrorStats
    """The same for the identified model."""
    compensation_without: ErrorStats
    """Distance of the true robot's TCP to the desired poses when the controller is sent the desired poses."""
    compensation_with: ErrorStats
    """The same when it is sent the fake targets."""
    compensated: int
    """Targets compensated (of ``n_targets``)."""
    n_targets: int
    n_validation: int
    """Validation configurations."""

    def summary(self) -> str:
        vn, vi = self.validation_nominal.mm(), self.validation_identified.mm()
        tn, ti = TABLE_5_2["nominal"], TABLE_5_2["identified"]
        cw, cc = self.compensation_without.mm(), self.compensation_with.mm()
        truth = "Table 5.1 geometry and joint compliances" if self.compliance else "Table 5.1 geometry only"
        geo = []
        if self.validation_geometric is not None:
            vg = self.validation_geometric.mm()
            geo = [f"  geometric  {vg[0]:.3f} / {vg[1]:.3f} / {vg[2]:.3f}   (26 geometric parameters only)"]
        return "\n".join(
            [
                f"true robot: {truth}; {len(self.touches)} touches of {len(BALLS)} datum balls; "
                f"{len(self.calibration.free)} parameters identified, converged: {self.calibration.success}",
                f"validation on {self.n_validation} configurations, TCP position error mean / max / std (mm):",
                f"  nominal    {vn[0]:.3f} / {vn[1]:.3f} / {vn[2]:.3f}   (Icli 2020 Table 5.2: "
                f"{tn[0]} / {tn[1]} / {tn[2]})",
                *geo,
                f"  identified {vi[0]:.4f} / {vi[1]:.4f} / {vi[2]:.4f}   (Table 5.2: {ti[0]} / {ti[1]} / {ti[2]}, "
                "real cell with a laser tracker)",
                f"compensation of {self.n_targets} targets ({self.compensated} compensated), distance of the true TCP "
                "to the desired poses mean / max (mm):",
                f"  desired poses sent {cw[0]:.3f} / {cw[1]:.3f}; fake targets sent {cc[0]:.4f} / {cc[1]:.4f}",
            ]
        )


def robots(compliance: bool = True) -> tuple[Robot, Robot]:
    """(nominal, truth), both carrying the probe and the 6 kg TriCal payload; the truth's parameters are Icli's
    Table 5.1 identified values, with its joint compliances unless ``compliance`` is False. The nominal model's
    identify set: the 31 parameters of Icli's Tables 3.4/3.5 with compliance, the 26 geometric ones without."""
    nominal = Robot.load(NOMINAL_31 if compliance else NOMINAL).with_tool(PROBE_TOOL)
    truth = Robot.load(TRUTH).with_tool(PROBE_TOOL)
    if compliance:
        truth = truth.with_parameters({k: float(np.deg2rad(v * 1e-3)) for k, v in TABLE_5_1_COMPLIANCE.items()})
    return nominal, truth


def simulate_touches(
    nominal: Robot,
    truth: Robot,
    *,
    per_ball: int = 20,
    seed: int = 2004,
    cone_deg: float = 70.0,
    touch_noise: float = 3e-6,
    joint_noise: float = 5e-6,
) -> Measurements:
    """Touches of every ball of ``BALLS`` by ``truth``: ``per_ball`` configurations per ball from the nominal
    probe pool (distinct tool directions), the true TCP brought within ``touch_noise`` (m) of the centre by
    position-only inverse kinematics from the nominal configuration, joints read with ``joint_noise`` (rad, Gaussian
    per joint). Returns target measurements (``targets`` the ball names, ``points`` their centres)."""
    per = to_int(per_ball, "per_ball")
    tn, jn = to_float(touch_noise, "touch_noise"), to_float(joint_noise, "joint_noise")
    if per < 1 or not (np.isfinite(tn) and tn >= 0 and np.isfinite(jn) and jn >= 0):
        raise DataError("`per_ball` must be ≥ 1 and `touch_noise`, `joint_noise` finite and ≥ 0")
    rng = np.random.default_rng(to_int(seed, "seed"))
    q_nom: list[F] = []
    names: list[str] = []
    for b, (name, centre) in enumerate(BALLS.items()):
        pool = probe_configurations(
            nominal, centre, n_directions=10 * per, n_rotations=4, axis=(0, 0, 1), cone_deg=cone_deg, seed=b + seed
        )
        seen: set[int] = set()
        for i in rng.permutation(len(pool)):
            d = int(pool.direction_index[i])
            if d not in seen:
                seen.add(d)
                q_nom.append(np.asarray(pool.joints[i]))
                names.append(name)
                if len(seen) == per:
                    break
        if len(seen) < per:
            raise DataError(f"{name}: only {len(seen)} tool directions reach it, {per} asked for")
    qn = np.array(q_nom)
    n = len(qn)
    # random offsets uniform in a ball of radius touch_noise
    u = rng.normal(size=(n, 3))
    off = u / np.linalg.norm(u, axis=1, keepdims=True) * (tn * np.cbrt(rng.uniform(size=n)))[:, None]
    centres = np.array([BALLS[k] for k in names])
    res = ik(truth, centres + off, position_only=True, seeds=qn[:, None, :], max_solutions=1)
    q = res.joints[:, 0]
    if np.abs(q - qn).max() > 0.05:
        raise DataError("a touch left the branch of its nominal configuration")  # pragma: no cover
    joints = q + rng.normal(0.0, jn, q.shape)
    return Measurements(
        "target",
        joints,
        centres,
        targets=names,
        samples=[f"t{i + 1}" for i in range(n)],
        source=f"<simulated touches of {truth.name}, seed {seed}>",
    )


def run(
    *,
    per_ball: int = 20,
    seed: int = 2004,
    n_validation: int = 500,
    n_targets: int = 200,
    compliance: bool = True,
) -> ArtefactReport:
    """Simulate, identify, validate and compensate (module docstring) → :class:`ArtefactReport`; ``compliance=False``
    runs the geometric-only simulation (no joint compliance in the truth or the model)."""
    if not isinstance(compliance, bool):
        raise DataError(f"`compliance` must be True or False, got {compliance!r}")
    nominal, truth = robots(compliance)
    touches = simulate_touches(nominal, truth, per_ball=per_ball, seed=seed)
    result = calibrate(nominal, touches)
    cal = serial_robots(result, "the artefact simulation")[1]
    rng = np.random.default_rng(to_int(seed, "seed") + 1)
    nv = to_int(n_validation, "n_validation")
    qv = random_joints(truth, nv, rng, fraction=1.0)
    pt = truth.positions(qv)
    before = ErrorStats.of(np.linalg.norm(nominal.positions(qv) - pt, axis=1))
    after = ErrorStats.of(np.linalg.norm(cal.positions(qv) - pt, axis=1))
    geometric = None
    if compliance:
        geo = serial_robots(calibrate(robots(False)[0], touches), "the artefact simulation")[1]
        geometric = ErrorStats.of(np.linalg.norm(geo.positions(qv) - pt, axis=1))
    # desired poses: a program's, away from the joint limits and singularities, taught on the nominal model
    nt = to_int(n_targets, "n_targets")
    qt = random_joints(nominal, 3 * nt, rng, fraction=0.8)
    sv = np.linalg.svd(nominal.joint_jacobian(qt), compute_uv=False)[:, -1]
    qt = qt[sv > 0.02][:nt]
    desired = nominal.fk(qt)
    comp = compensate((nominal, cal), desired, reference=qt)
    ok = comp.ok
    sent = ik(nominal, comp.fake_targets[ok], all_solutions=False, reference=comp.joints[ok]).joints[:, 0]
    target_p = desired[ok, :3, 3]
    without = ErrorStats.of(np.linalg.norm(truth.positions(qt[ok]) - target_p, axis=1))
    with_ = ErrorStats.of(np.linalg.norm(truth.positions(sent) - target_p, axis=1))
    return ArtefactReport(
        calibration=result,
        compliance=compliance,
        validation_geometric=geometric,
        touches=touches,
        validation_nominal=before,
        validation_identified=after,
        compensation_without=without,
        compensation_with=with_,
        compensated=int(ok.sum()),
        n_targets=len(qt),
        n_validation=nv,
    )
