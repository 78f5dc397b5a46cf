"""Simulated measurement campaigns: a "true" robot, random joint readings inside the joint limits, an instrument with
Gaussian noise. Deterministic for a given seed (numpy's PCG64 generator).
"""

from __future__ import annotations

import math

import numpy as np

from ._convert import to_float, to_int
from .exceptions import DataError
from .io.measurements import Measurements
from .robot import Robot

__all__ = ["random_joints", "simulate_positions", "write_measurements_csv", "MAX_DRAWS_PER_CONFIGURATION"]

#: Candidate configurations drawn per requested one before :func:`random_joints` gives up.
MAX_DRAWS_PER_CONFIGURATION = 1000


def random_joints(
    robot: Robot,
    n: int,
    rng: np.random.Generator,
    *,
    fraction: float = 0.8,
    min_height: float = 0.1,
    resolution_deg: float = 1e-4,
) -> np.ndarray:
    """``n`` joint vectors uniform inside ``fraction`` of the joint ranges (±π where a joint has no limits), rounded to
    the controller resolution ``resolution_deg``, keeping those whose flange is ``min_height`` m above the robot base
    plane.

    Candidates are drawn one by one, at most ``MAX_DRAWS_PER_CONFIGURATION × n`` of them (and at least 10 000): if
    too few are admissible, :class:`~kinecal.DataError` says how many were found instead of looping forever.
    """
    n = to_int(n, "n")
    f = to_float(fraction, "fraction")
    h = to_float(min_height, "min_height")
    res = to_float(resolution_deg, "resolution_deg")
    # a resolution below 1e-12° is no controller's (and angle / 1e-320 overflows)
    if not (0 < f <= 1) or not (1e-12 <= res < 360) or not np.isfinite(h):
        raise DataError(
            f"`fraction` must be in (0, 1], `resolution_deg` in [1e-12, 360) and `min_height` finite; got "
            f"{fraction!r}, {resolution_deg!r}, {min_height!r}"
        )
    lim = np.where(np.isnan(robot.joint_limits), [[-np.pi, np.pi]], robot.joint_limits) * f
    budget = max(10_000, MAX_DRAWS_PER_CONFIGURATION * n)
    found: list[np.ndarray] = []
    drawn = 0
    # the height test is geometric: a backlash (µrad) does not matter, its direction is taken as unknown (0)
    rest = np.zeros(robot.n_joints) if robot.has_backlash else None
    # One candidate per draw, so that the random stream (and so every simulated data set) does not depend on how
    # many candidates are rejected in a batch.
    while len(found) < n and drawn < budget:
        q = np.radians(np.round(np.degrees(rng.uniform(lim[:, 0], lim[:, 1])) / res) * res)
        drawn += 1
        if robot.positions(q, base=False, tool=False, directions=rest)[2] > h:
            found.append(q)
    if len(found) < n:
        raise DataError(
            f"only {len(found)} of the {n} requested configurations have the flange more than {h} m above the robot "
            f"base plane ({drawn} drawn inside {f:.0%} of the joint ranges): lower `min_height` or check the joint "
            "limits"
        )
    return np.array(found).reshape(n, robot.n_joints)


def simulate_positions(
    truth: Robot,
    n: int,
    seed: int,
    *,
    noise: float = 10e-6,
    prefix: str = "p",
    sets: int | None = None,
    explicit_directions: bool = False,
    **joint_options: float,
) -> Measurements:
    """A laser-tracker-like position campaign: the TCP of ``truth`` measured in the world frame with ``noise`` (m,
    per axis, Gaussian) at ``n`` random configurations (see :func:`random_joints`), visited in row order.

    The motion order is recorded: with ``sets`` (a number), the rows are split into that many consecutive sets
    ``s1``, ``s2``, … (each starts from an unknown direction); a truth with backlash (``jN.b``) is measured with
    the approach directions of that order (:meth:`Robot.approach_directions`; one set when ``sets`` is None).
    ``explicit_directions`` also records those directions in ``directions`` (as a file's ``dir1`` … columns would)."""
    if not isinstance(truth, Robot):
        raise DataError("`truth` must be a kinecal.Robot")
    n = to_int(n, "n")
    sd = to_float(noise, "noise")
    if not (math.isfinite(sd) and sd >= 0):
        raise DataError(f"`noise` must be finite and ≥ 0 (m), got {noise!r}")
    k = None if sets is None else to_int(sets, "sets")
    if k is not None and not 1 <= k <= max(n, 1):
        raise DataError(f"`sets` must be between 1 and n = {n}, got {sets!r}")
    rng = np.random.default_rng(to_int(seed, "seed"))
    q = random_joints(truth, n, rng, **joint_options)
    set_names = None if k is None else [f"s{i * k // n + 1}" for i in range(n)]
    d = truth.approach_directions(q, set_names) if truth.has_backlash or explicit_directions else None
    p = truth.positions(q, directions=d) + rng.normal(0.0, sd, (n, 3))
    samples = [f"{prefix}{i + 1}" for i in range(n)]
    return Measurements(
        "position",
        q,
        p,
        samples=samples,
        sets=set_names,
        source=f"<simulated {truth.name}, seed {seed}>",
        directions=d if explicit_directions else None,
    )


def write_measurements_csv(path: str, m: Measurements, header_comment: str = "", decimals: int = 4) -> None:
    """Write a position measurement set as a measurement CSV (degrees and millimetres, ``decimals`` places)."""
    if m.kind != "position":
        raise NotImplementedError("only position sets are written for now")
    nj = m.joints.shape[1]
    with open(path, "w", encoding="utf-8") as f:
        for line in header_comment.splitlines():
            f.write(f"# {line}\n")
        f.write("sample," + ",".join(f"q{j + 1}_deg" for j in range(nj)) + ",x_mm,y_mm,z_mm\n")
        for i in range(len(m)):
            name = m.samples[i] if m.samples else str(i + 1)
            qd = ",".join(f"{x:.{decimals}f}" for x in np.degrees(m.joints[i]))
            pm = ",".join(f"{x:.{decimals}f}" for x in m.points[i] * 1e3)
            f.write(f"{name},{qd},{pm}\n")
