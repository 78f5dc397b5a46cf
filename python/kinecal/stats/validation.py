"""Validation of a calibration: before/after statistics on a held-out set, hold-out and k-fold cross-validation,
and the comparison of two calibrated models on one validation set."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .._convert import to_float, to_int
from ..exceptions import DataError
from ..io.measurements import Measurements, with_resolved_directions
from ..robot import Robot
from .errors import ErrorStats, Improvement, error_stats, improvement
from .points import PointErrors, prediction_errors

__all__ = [
    "subset",
    "validate",
    "Validation",
    "holdout",
    "kfold",
    "CrossValidation",
    "Fold",
    "compare",
    "Comparison",
]

Progress = Callable[[int, int], None]


def subset(data: Measurements, rows: Sequence[int]) -> Measurements:
    """The rows ``rows`` of ``data`` (in that order), every per-row field kept."""
    idx = [int(r) for r in rows]
    if any(not 0 <= r < len(data) for r in idx):
        raise DataError(f"`rows` must be between 0 and {len(data) - 1}")

    def pick(seq: list[str] | None) -> list[str] | None:
        return None if seq is None else [seq[r] for r in idx]

    return replace(
        data,
        joints=data.joints[idx],
        points=data.points[idx],
        quaternions=None if data.quaternions is None else data.quaternions[idx],
        sigma=None if data.sigma is None else data.sigma[idx],
        targets=pick(data.targets),
        samples=pick(data.samples),
        sets=pick(data.sets),
        point_ids=pick(data.point_ids),
        directions=None if data.directions is None else data.directions[idx],
        lines=[data.lines[r] for r in idx] if len(data.lines) == len(data) else [],
    )


@dataclass(frozen=True)
class Validation:
    """A model's errors on a validation set, and the starting model's for comparison."""

    after: PointErrors
    before: PointErrors | None
    stats_after: ErrorStats
    stats_before: ErrorStats | None
    improvement: Improvement | None

    def to_dict(self) -> dict[str, object]:
        return {
            "after": self.stats_after.to_dict(),
            "before": None if self.stats_before is None else self.stats_before.to_dict(),
            "improvement": None if self.improvement is None else self.improvement.to_dict(),
        }


def validate(
    model: Robot,
    data: Measurements,
    nominal: Robot | None = None,
    points: Mapping[str, npt.ArrayLike] | None = None,
) -> Validation:
    """Errors of ``model`` on ``data`` (and of ``nominal``, the model before calibration, with the improvement).

    Data with several points per pose need ``points``, each point's offset in the end frame (m), used for both
    models (see :func:`~kinecal.stats.prediction_errors`)."""
    after = prediction_errors(model, data, points=points)
    sa = after.stats()
    before = sb = imp = None
    if nominal is not None:
        before = prediction_errors(nominal, data, points=points)
        sb = before.stats()
        imp = improvement(sb, sa)
    return Validation(after, before, sa, sb, imp)


@dataclass(frozen=True)
class Fold:
    """One split: which rows trained and which tested, and the held-out errors before and after."""

    train: list[int]
    test: list[int]
    before: ErrorStats
    after: ErrorStats
    rank: int
    verdict: str

    def to_dict(self) -> dict[str, object]:
        return {
            "n_train": len(self.train),
            "n_test": len(self.test),
            "before": self.before.to_dict(),
            "after": self.after.to_dict(),
            "rank": self.rank,
            "verdict": self.verdict,
        }


@dataclass(frozen=True)
class CrossValidation:
    """Held-out errors of k calibrations, each on the data without one fold; ``pooled_*``: every row's error from
    the one calibration that did not see it."""

    folds: list[Fold]
    pooled_before: ErrorStats
    pooled_after: ErrorStats
    improvement: Improvement

    def to_dict(self) -> dict[str, object]:
        return {
            "folds": [f.to_dict() for f in self.folds],
            "pooled_before": self.pooled_before.to_dict(),
            "pooled_after": self.pooled_after.to_dict(),
            "improvement": self.improvement.to_dict(),
        }


def _units(data: Measurements, groups: str) -> list[list[int]]:
    """Rows grouped into units that stay together in a split (one row each, or the rows of a ``set``)."""
    if data.kind == "relative" or groups == "set":
        if data.sets is None:
            if data.kind == "relative":
                raise DataError("relative data without `set`s are one sequence and cannot be split")
            raise DataError("`groups='set'` needs data with a `set` column")
        order: dict[str, list[int]] = {}
        for r, s in enumerate(data.sets):
            order.setdefault(s, []).append(r)
        return list(order.values())
    if groups != "row":
        raise DataError(f"`groups` must be 'row' or 'set', got {groups!r}")
    return [[r] for r in range(len(data))]


def _fit(
    robot: Robot, train: Measurements, test: Measurements, options: dict[str, Any]
) -> tuple[Fold, PointErrors, PointErrors]:
    from ..calibration import calibrate
    from ..result import serial_robots

    result = calibrate(robot, train, **options)
    before = prediction_errors(robot, test)
    after = prediction_errors(serial_robots(result, "cross-validation")[1], test)
    fold = Fold([], [], before.stats(), after.stats(), result.rank, result.verdict)
    return fold, before, after


def holdout(
    robot: Robot, data: Measurements, fraction: float = 0.25, *, seed: int = 0, groups: str = "row", **options: Any
) -> CrossValidation:
    """Calibrate on a random ``1 − fraction`` of the rows (or ``set``s) and test on the rest (one fold).
    ``options`` go to :func:`kinecal.calibrate`."""
    f = to_float(fraction, "fraction")
    if not 0 < f < 1:
        raise DataError(f"`fraction` must be between 0 and 1, got {fraction!r}")
    units = _units(data, groups)
    rng = np.random.default_rng(to_int(seed, "seed"))
    perm = rng.permutation(len(units))
    n_test = max(1, int(round(f * len(units))))
    if n_test >= len(units):
        raise DataError(f"{len(units)} rows/sets are too few to hold {fraction:.0%} out")
    return _cross(robot, data, [sorted(int(i) for i in perm[:n_test])], units, options, None)


def kfold(
    robot: Robot,
    data: Measurements,
    k: int = 5,
    *,
    seed: int = 0,
    groups: str = "row",
    progress: Progress | None = None,
    **options: Any,
) -> CrossValidation:
    """k-fold cross-validation: the rows (or ``set``s) shuffled with ``seed`` into ``k`` folds; each calibration
    leaves one out and is tested on it. ``progress(done, k)`` is called after each fold. ``options`` go to
    :func:`kinecal.calibrate`."""
    kk = to_int(k, "k")
    units = _units(data, groups)
    if not 2 <= kk <= len(units):
        raise DataError(f"`k` must be between 2 and the number of rows/sets ({len(units)}), got {k!r}")
    perm = np.random.default_rng(to_int(seed, "seed")).permutation(len(units))
    folds = [sorted(int(i) for i in part) for part in np.array_split(perm, kk)]
    return _cross(robot, data, folds, units, options, progress)


def _cross(
    robot: Robot,
    data: Measurements,
    folds: list[list[int]],
    units: list[list[int]],
    options: dict[str, Any],
    progress: Progress | None,
) -> CrossValidation:
    # backlash: the approach directions come from the whole sequence of rows, not from a fold's
    data = with_resolved_directions(robot, data)
    out: list[Fold] = []
    pooled_b: list[npt.NDArray[np.float64]] = []
    pooled_a: list[npt.NDArray[np.float64]] = []
    for i, fold_units in enumerate(folds):
        held = set(fold_units)
        test = sorted(r for u in fold_units for r in units[u])
        train = sorted(r for j, u in enumerate(units) if j not in held for r in u)
        fold, before, after = _fit(robot, subset(data, train), subset(data, test), options)
        out.append(replace(fold, train=train, test=test))
        pooled_b.append(before.position)
        pooled_a.append(after.position)
        if progress is not None:
            progress(i + 1, len(folds))
    pb = error_stats(np.vstack(pooled_b))
    pa = error_stats(np.vstack(pooled_a))
    return CrossValidation(out, pb, pa, improvement(pb, pa))


@dataclass(frozen=True)
class Comparison:
    """Two models on one validation set, point by point (``a`` − ``b`` of the error norms)."""

    names: tuple[str, str]
    a: ErrorStats
    b: ErrorStats
    mean_difference: float
    """mean(|e_a| − |e_b|), m: negative when ``a`` is better."""
    median_difference: float
    a_better: int
    b_better: int
    ties: int
    sign_test_p: float
    """Two-sided exact sign-test p-value of "neither is better" (ties left out)."""

    def to_dict(self) -> dict[str, object]:
        return {
            "names": list(self.names),
            "a": self.a.to_dict(),
            "b": self.b.to_dict(),
            "mean_difference": self.mean_difference,
            "median_difference": self.median_difference,
            "a_better": self.a_better,
            "b_better": self.b_better,
            "ties": self.ties,
            "sign_test_p": self.sign_test_p,
        }


def sign_test_p(wins: int, losses: int) -> float:
    """Two-sided exact binomial sign-test p-value for ``wins`` against ``losses`` (p = 1/2)."""
    n = wins + losses
    if n == 0:
        return 1.0
    k = min(wins, losses)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def compare(a: Robot, b: Robot, data: Measurements, names: tuple[str, str] = ("A", "B")) -> Comparison:
    """Compare two calibrated models on the same validation data."""
    ea, eb = prediction_errors(a, data), prediction_errors(b, data)
    d = ea.norms - eb.norms
    wins, losses = int((d < 0).sum()), int((d > 0).sum())
    return Comparison(
        (str(names[0]), str(names[1])),
        ea.stats(),
        eb.stats(),
        float(d.mean()),
        float(np.median(d)),
        wins,
        losses,
        int(len(d) - wins - losses),
        sign_test_p(wins, losses),
    )


__all__ += ["sign_test_p"]
