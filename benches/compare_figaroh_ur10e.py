"""kinecal and FIGAROH side by side on FIGAROH's own UR10e data: full-pose calibration from the URDF with unknown
camera (base) and checkerboard (tool) frames, the same 23 poses, the same weights, the same residual definition.

* Data: ``/work/shared/datasets/figaroh-ur10e`` (or ``--dataset DIR``; a copy is in data/fixtures/figaroh-ur10e):
  ``calibration.csv`` (x1, y1, z1 [m], phix1, phiy1, phiz1 [rad, XYZ roll-pitch-yaw], six joint angles [rad]),
  ``ur10_robot.urdf``, ``ur10_config.yaml`` (FIGAROH's legacy configuration of this set).
* FIGAROH (PyPI ``figaroh``, with Pinocchio ``pin``; Nguyen et al. 2023): its ``BaseCalibration`` (``initialize``:
  data + QR base-parameter selection; ``solve``: Levenberg–Marquardt with its outlier loop) on the chain
  ``universe`` → ``wrist_3_link``, ``full_params`` (six placement errors per joint, base and tip frames unknown).
  FIGAROH 1.0 reads only its "unified" configuration: the legacy ``ur10_config.yaml`` is converted with FIGAROH's own
  ``figaroh.utils.config_migration`` (the dynamic-identification section dropped: it fails that converter's
  self-check, Nyquist 50 Hz < cut-off 100 Hz, and plays no part here), the data file set and the robot named.
  FIGAROH 1.0.2 reads ``known_baseframe``/``known_tipframe`` but its configuration conversion never sets them (a
  ``KeyError`` in ``create_param_list``): both are set to ``False`` (both frames unknown, as in this data set).
  The cost is FIGAROH's SE(3) log-map residual weighted with ``apply_measurement_weighting(pos_weight=1/σp,
  orient_weight=1/σr)``, the same σ as kinecal's.
* kinecal: ``Robot.from_urdf(ur10_robot.urdf, "base_link", "tool0")`` (``tool0`` is ``wrist_3_link`` and fixed
  joints, which the unknown tool frame absorbs), ``calibrate(free = every joint placement and offset + base.* +
  tool.*, frame="unknown", subspace=True, method="svd")``.
* Residuals, for both: per pose the position error norm and the rotation angle between measured and predicted
  orientation (FIGAROH's ``_compute_per_dof_stats`` "overall" figures, which is the same definition), RMS over the 23
  poses. "Before" is each tool's own start: FIGAROH's nominal model with zero frame parameters, kinecal's nominal
  chain with the frames its start registers (``frame="unknown"``).
* Wall time: the whole calibration call (FIGAROH ``initialize`` + ``solve``; kinecal ``calibrate``), median and range
  of ``--repeat`` runs in one process, OPENBLAS_NUM_THREADS=1.

Run: ``python benches/compare_figaroh_ur10e.py [--dataset DIR] [--repeat N] [--sigma-mm 1] [--sigma-rad 0.01]``
(needs ``pip install figaroh pin`` in the environment that has kinecal).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import contextlib
import csv
import io
import logging
import platform
import statistics
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

import kinecal

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DATA = "/work/shared/datasets/figaroh-ur10e"
FREE = [f"j*.{k}" for k in ("x", "y", "z", "roll", "pitch", "yaw", "offset")] + ["base.*", "tool.*"]


@dataclass
class Run:
    """One tool's figures."""

    tool: str
    version: str
    pos_before_mm: float
    deg_before: float
    pos_after_mm: float
    deg_after: float
    n_free: int
    rank: int
    times: list[float]


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def _quat(m: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        return (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[0] = (m[k, j] - m[j, k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (m[j, i] + m[i, j]) / s
    q[1 + k] = (m[k, i] + m[i, k]) / s
    return (q[0], q[1], q[2], q[3])


def load(dataset: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (n, 3) m, rotation matrices (n, 3, 3), joints (n, 6) rad) of calibration.csv."""
    with open(os.path.join(dataset, "calibration.csv"), newline="") as f:
        rows = list(csv.reader(f))[1:]
    a = np.array(rows, dtype=float)
    return a[:, 0:3], np.array([_rpy_matrix(*r) for r in a[:, 3:6]]), a[:, 6:12]


def rms_errors(p_meas: np.ndarray, r_meas: np.ndarray, p_pred: np.ndarray, r_pred: np.ndarray) -> tuple[float, float]:
    """RMS position error norm (mm) and RMS rotation angle (deg) over the poses."""
    dp = np.linalg.norm(p_pred - p_meas, axis=1)
    rel = np.einsum("nji,njk->nik", r_meas, r_pred)
    ang = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    return 1e3 * float(np.sqrt(np.mean(dp**2))), float(np.degrees(np.sqrt(np.mean(ang**2))))


# ----------------------------------------------------------------------------- kinecal
def run_kinecal(dataset: str, sigma: tuple[float, float], repeat: int) -> Run:
    p, r, q = load(dataset)
    robot = kinecal.Robot.from_urdf(os.path.join(dataset, "ur10_robot.urdf"), "base_link", "tool0")
    data = kinecal.Measurements(kind="pose", joints=q, points=p, quaternions=np.array([_quat(m) for m in r]))
    opts: dict[str, Any] = {
        "free": FREE,
        "sigma": sigma[0],
        "sigma_orientation": sigma[1],
        "frame": "unknown",
        "subspace": True,
        "method": "svd",
    }
    times = []
    res = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = kinecal.calibrate(robot, data, **opts)
        times.append(time.perf_counter() - t0)
    assert res is not None

    def predicted(rb: kinecal.Robot) -> tuple[np.ndarray, np.ndarray]:
        poses = rb.fk(q)  # (n, 4, 4) world ← TCP
        return poses[:, :3, 3], poses[:, :3, :3]

    before = rms_errors(p, r, *predicted(res.nominal_robot.with_values(res.initial)))
    after = rms_errors(p, r, *predicted(res.robot))
    return Run(
        "kinecal",
        kinecal.__version__,
        *before,
        *after,
        n_free=len(res.free),
        rank=int(res.rank),
        times=times,
    )


# ----------------------------------------------------------------------------- FIGAROH
def figaroh_config(dataset: str, out_dir: str) -> str:
    """FIGAROH's unified configuration of the data set, converted from its legacy ``ur10_config.yaml`` by
    FIGAROH's own migration code (calibration task only, data file and robot name set)."""
    import yaml
    from figaroh.utils.config_migration import convert_legacy_to_unified

    with open(os.path.join(dataset, "ur10_config.yaml")) as f:
        legacy = yaml.safe_load(f)
    doc = convert_legacy_to_unified({"calibration": legacy["calibration"]})
    doc.pop("extends", None)
    cal = doc["tasks"]["calibration"]
    cal["data"]["source_file"] = os.path.join(dataset, "calibration.csv")
    cal["data"]["number_of_samples"] = len(load(dataset)[2])
    doc.setdefault("robot", {})["name"] = "ur10e"
    path = os.path.join(out_dir, "ur10_unified.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(doc, f, sort_keys=False)
    return path


def run_figaroh(dataset: str, sigma: tuple[float, float], repeat: int) -> Run:
    import figaroh
    import pinocchio as pin
    from figaroh.calibration.base_calibration import BaseCalibration
    from figaroh.calibration.calibration_tools import calc_updated_fkm

    logging.getLogger("figaroh").setLevel(logging.ERROR)

    class Ur(BaseCalibration):  # type: ignore[misc]
        def cost_function(self, var: np.ndarray) -> np.ndarray:
            pee = calc_updated_fkm(self.model, self.data, var, self.q_measured, self.calib_config)
            raw = self._compute_logmap_residuals(self.PEE_measured, pee)
            return np.asarray(self.apply_measurement_weighting(raw, 1.0 / sigma[0], 1.0 / sigma[1]))

    class Wrapper:
        def __init__(self, model: Any) -> None:
            self.model, self.data, self.q0 = model, model.createData(), pin.neutral(model)

    model = pin.buildModelFromUrdf(os.path.join(dataset, "ur10_robot.urdf"))
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        config = figaroh_config(dataset, tmp)
        for _ in range(repeat):
            robot = Wrapper(model)
            t0 = time.perf_counter()
            cal = Ur(robot, config)
            cal.calib_config["known_baseframe"] = False
            cal.calib_config["known_tipframe"] = False
            with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cal.initialize()
                cal.solve(enable_logging=False)
            times.append(time.perf_counter() - t0)

    def stats(var: np.ndarray) -> tuple[float, float]:
        pee = calc_updated_fkm(cal.model, cal.data, var, cal.q_measured, cal.calib_config)
        res = cal._compute_logmap_residuals(cal.PEE_measured, pee)
        o = cal._compute_per_dof_stats(res, 6, cal.calib_config["NbSample"])["overall"]
        return float(o["pos_rmse_mm"]), float(o["orient_rmse_deg"])

    x = np.asarray(cal.LM_result.x)
    before, after = stats(np.zeros_like(x)), stats(x)
    # full_params: six placement errors per joint and the two unknown frames; QR keeps the base parameters
    n_free, n = 6 * model.nv + 12, len(cal.calib_config["param_name"])
    return Run("FIGAROH", getattr(figaroh, "__version__", "?"), *before, *after, n_free=n_free, rank=n, times=times)


def _row(r: Run) -> str:
    med = statistics.median(r.times)
    span = f"{min(r.times) * 1e3:.1f}–{max(r.times) * 1e3:.1f}"
    return (
        f"| {r.tool} {r.version} | {r.pos_before_mm:.2f} mm / {r.deg_before:.3f}° | "
        f"{r.pos_after_mm:.3f} mm / {r.deg_after:.4f}° | {r.n_free} → {r.rank} | {med * 1e3:.1f} ms ({span}) |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default=DEFAULT_DATA)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sigma-mm", type=float, default=1.0)
    ap.add_argument("--sigma-rad", type=float, default=0.01)
    args = ap.parse_args(argv)
    if not os.path.isdir(args.dataset):
        alt = os.path.join(HERE, "..", "data", "fixtures", "figaroh-ur10e")
        args.dataset = alt if os.path.isfile(os.path.join(alt, "ur10_robot.urdf")) else args.dataset
    sigma = (args.sigma_mm * 1e-3, args.sigma_rad)
    runs = [run_kinecal(args.dataset, sigma, args.repeat)]
    try:
        runs.append(run_figaroh(args.dataset, sigma, args.repeat))
    except ImportError as e:
        print(f"FIGAROH not run: {e} (pip install figaroh pin)", file=sys.stderr)
    with open("/proc/loadavg") as f:
        load_avg = " ".join(f.read().split()[:3])
    cpu = platform.machine()
    with contextlib.suppress(OSError), open("/proc/cpuinfo") as f:
        cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    print(
        f"# {cpu}, {os.cpu_count()} CPUs, Python {platform.python_version()}, load {load_avg}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; σ = {args.sigma_mm} mm, {args.sigma_rad} rad"
    )
    print(
        "| tool | RMS before (position / orientation) | RMS after | parameters: free → identified (rank) | "
        "wall time, median (range) |"
    )
    print("|---|---|---|---|---|")
    for r in runs:
        print(_row(r))
    if len(runs) == 2:
        ratio = statistics.median(runs[1].times) / statistics.median(runs[0].times)
        print(f"# FIGAROH / kinecal wall time (medians): {ratio:.0f}×")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
