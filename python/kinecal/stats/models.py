"""Which error model do the data support: candidate parameter sets compared by k-fold cross-validation on the same
folds, with the held-out error of each, the parameters it adds and what the data can identify of it."""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._convert import to_int
from ..exceptions import DataError, KinecalError
from ..io.measurements import Measurements, model_directions, with_resolved_directions
from ..robot import Robot
from .validation import kfold

__all__ = ["compare_models", "ModelComparison", "ModelScore", "default_models", "candidate_robot", "DEFAULT_HARMONICS"]

Progress = Callable[[int, int], None]

#: The harmonics of the periodic joint errors the default candidates add on every revolute joint (once and twice
#: per joint turn: an eccentric gear or encoder disc, and an elliptic one), parameters ``jN.h1s/c``, ``jN.h2s/c``.
DEFAULT_HARMONICS = (1, 2)

#: The candidate terms beyond the geometric model, in the order they are added, with the parameter patterns that
#: select them. A term is offered only if the robot has parameters it matches.
TERMS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("compliance", ("j*.c",)),
    ("backlash", ("j*.b",)),
    ("periodic", ("j*.h*",)),
)


@dataclass(frozen=True)
class ModelScore:
    """One candidate: its parameters, its held-out error over the folds and how well the whole data set identifies
    it."""

    name: str
    free: tuple[str, ...]
    """The identified parameters."""
    added: tuple[str, ...]
    """Its parameters that the first (simplest) candidate does not have."""
    heldout_rms: float
    """RMS of every held-out point's position-error norm, each from the calibration that did not see it (m)."""
    fold_rms: tuple[float, ...]
    """Held-out RMS per fold (m): the same folds for every candidate."""
    rank: int
    """Numerical rank of the calibration on all the data (== len(free) when every parameter is determined)."""
    not_identified: tuple[str, ...]
    """What the whole data set cannot determine (subspace fit), in words; empty when fully identified."""
    verdict: str
    """The verdict of the calibration on all the data (``pass``/``warn``/``fail``, docs/diagnostics.md)."""
    error: str | None = None
    """Why the candidate could not be fitted (then the numbers are NaN), else None."""

    @property
    def n_parameters(self) -> int:
        return len(self.free)

    def to_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "free": list(self.free),
            "added": list(self.added),
            "heldout_rms": self.heldout_rms,
            "fold_rms": list(self.fold_rms),
            "rank": self.rank,
            "not_identified": list(self.not_identified),
            "verdict": self.verdict,
            "error": self.error,
        }


@dataclass(frozen=True)
class ModelComparison:
    """The candidates, the best by held-out error and the recommendation: the simplest candidate whose held-out error
    is within one standard error (of its paired fold differences) of the best's."""

    models: tuple[ModelScore, ...]
    best: str
    recommended: str
    k: int
    outliers: tuple[int, ...]
    """Rows (0-based) the recommended model's Huber fit on all the data down-weights as gross errors (listed, never
    dropped)."""

    def model(self, name: str) -> ModelScore:
        for m in self.models:
            if m.name == name:
                return m
        raise DataError(f"no candidate model named {name!r} (have {', '.join(m.name for m in self.models)})")

    def summary(self) -> str:
        lines = [f"model comparison ({self.k}-fold cross-validation, the same folds for every candidate):"]
        lines.append(f"  {'model':<24} {'params':>6} {'rank':>5} {'held-out RMS (µm)':>18}  {'± (µm)':>8}  added")
        best = self.model(self.best)
        for m in self.models:
            if m.error is not None:
                why = m.error.splitlines()[0].split(": ", 1)[-1].split(" — ")[0]
                lines.append(f"  {m.name:<24} {m.n_parameters:>6} {'—':>5} {'—':>18}  {'':>8}  not fitted: {why}")
                continue
            se = _paired_se(m, best)
            added = ", ".join(m.added[:6]) + (" …" if len(m.added) > 6 else "")
            mark = " *" if m.name == self.recommended else ""
            lines.append(
                f"  {m.name + mark:<24} {m.n_parameters:>6} {m.rank:>5} {m.heldout_rms * 1e6:>18.2f}  "
                f"{se * 1e6:>8.2f}  {added}"
            )
            if m.not_identified:
                lines.append(f"  {'':<24} not identified: {'; '.join(m.not_identified[:3])}")
        lines.append(
            f"recommended (*): {self.recommended} — the simplest model within one standard error of the best "
            f"({self.best})"
        )
        if self.outliers:
            rows = ", ".join(str(r) for r in self.outliers[:12]) + (" …" if len(self.outliers) > 12 else "")
            lines.append(f"suspected gross errors (Huber fit of {self.recommended}, rows 0-based, kept): {rows}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        return {
            "k": self.k,
            "models": [m.to_dict() for m in self.models],
            "best": self.best,
            "recommended": self.recommended,
            "outliers": list(self.outliers),
        }


def candidate_robot(robot: Robot) -> Robot:
    """``robot`` with the terms the default candidates need (fixed at their nominal values, so that nothing changes
    until a candidate frees them): backlash ``jN.b`` on every moving joint and periodic errors of
    :data:`DEFAULT_HARMONICS` on every revolute joint, unless the robot has such terms already."""
    if not isinstance(robot, Robot):
        raise DataError("`robot` must be a kinecal.Robot")
    r = robot
    names = r.parameter_names
    if not r.has_backlash:
        r = r.with_backlash()
    if not any(_match("j*.h*", n) for n in names) and "revolute" in r.joint_types:
        r = r.with_periodic_errors(DEFAULT_HARMONICS)
    return r


def default_models(robot: Robot, data: Measurements | None = None) -> dict[str, list[str]]:
    """The geometric model (the robot's identify set) and, cumulatively, each of compliance, backlash and periodic
    terms: compliance where the robot has masses, backlash on every moving joint and periodic errors of
    :data:`DEFAULT_HARMONICS` on every revolute joint (added by :func:`candidate_robot` where the robot has none;
    :func:`compare_models` calibrates that robot). With ``data``, a term's parameters that cannot affect these
    measurements at all (an identically zero Jacobian column, e.g. the compliance of a joint whose axis is parallel to
    gravity, or the backlash of a joint that never moved) are left out."""
    robot = candidate_robot(robot)
    base = list(robot.identify)
    out = {"geometric": base}
    names = robot.parameter_names
    current = list(base)
    label = "geometric"
    for term, patterns in TERMS:
        extra = [n for n in names if any(_match(p, n) for p in patterns) and n not in current]
        if extra and data is not None and data.kind in ("position", "pose"):
            jac = robot.identification_jacobian(data.joints, extra, directions=model_directions(robot, data))
            norms = np.linalg.norm(jac, axis=0)
            extra = [n for n, v in zip(extra, norms, strict=True) if v > 1e-12 * max(float(norms.max()), 1e-300)]
        if extra:
            current = current + extra
            label = f"{label} + {term}"
            out[label] = list(current)
    return out


def compare_models(
    robot: Robot,
    data: Measurements,
    models: Mapping[str, str | Iterable[str]] | None = None,
    *,
    k: int = 5,
    seed: int = 0,
    groups: str = "row",
    progress: Progress | None = None,
    **options: Any,
) -> ModelComparison:
    """Compare candidate error models on ``data`` by ``k``-fold cross-validation (the same folds for all).

    ``models``: ``{name: parameter names or patterns}``; default :func:`default_models` (geometric, then adding
    compliance where the robot has masses, backlash and periodic terms). The candidates are calibrated on
    :func:`candidate_robot` of ``robot`` (its backlash and periodic terms fixed at zero unless freed), with the
    approach directions of the whole data set (the order rule, docs/formats.md). Each candidate is calibrated ``k`` times on
    the data without one fold and tested on that fold; the held-out position errors are pooled. The recommendation
    is the candidate with the fewest parameters whose mean fold error exceeds the best's by less than one standard
    error of the paired fold differences (the one-standard-error rule). ``options`` go to
    :func:`kinecal.calibrate` (e.g. ``sigma``, ``loss``); ``free`` is set by each candidate.
    """
    from ..calibration import calibrate  # here: calibration imports the stats package

    if "free" in options:
        raise DataError("`free` is set by each candidate model: give the candidates as `models`")
    kk = to_int(k, "k")
    robot = candidate_robot(robot)
    data = with_resolved_directions(robot, data)
    cands = default_models(robot, data) if models is None else {str(n): _patterns(p, n) for n, p in models.items()}
    if not cands:
        raise DataError("`models` is empty: give at least one candidate")
    resolved: dict[str, tuple[str, ...]] = {}
    for name, patterns in cands.items():
        try:
            resolved[name] = tuple(robot.parameter_names[i] for i in robot.select(patterns))
        except KinecalError as e:
            raise type(e)(f"candidate model {name!r}: {e}") from e
    first = next(iter(resolved.values()))
    total = kk * len(resolved)
    scores: list[ModelScore] = []
    for i, (name, free) in enumerate(resolved.items()):
        added = tuple(p for p in free if p not in first)

        def step(done: int, _k: int, i: int = i) -> None:
            if progress is not None:
                progress(i * kk + done, total)

        try:
            cv = kfold(robot, data, kk, seed=seed, groups=groups, progress=step, free=list(free), **options)
            full = calibrate(robot, data, free=list(free), subspace=True, **options)
        except KinecalError as e:
            scores.append(ModelScore(name, free, added, math.nan, (), 0, (), "fail", f"{type(e).__name__}: {e}"))
            continue
        scores.append(
            ModelScore(
                name,
                free,
                added,
                cv.pooled_after.norm.rms,
                tuple(f.after.norm.rms for f in cv.folds),
                full.rank,
                tuple(full.unidentifiable),
                full.verdict,
            )
        )
    fitted = [m for m in scores if m.error is None]
    if not fitted:
        raise DataError("no candidate model could be fitted: " + "; ".join(f"{m.name}: {m.error}" for m in scores))
    best = min(fitted, key=lambda m: float(np.mean(m.fold_rms)))
    ok = [m for m in fitted if float(np.mean(m.fold_rms)) - float(np.mean(best.fold_rms)) <= _paired_se(m, best)]
    recommended = min(ok, key=lambda m: (m.n_parameters, float(np.mean(m.fold_rms))))
    outliers: tuple[int, ...] = ()
    try:
        chosen = list(recommended.free)
        robust = calibrate(robot, data, free=chosen, subspace=True, loss="huber", **_without_loss(options))
        outliers = tuple(int(r) for r in robust.outliers)
    except KinecalError:
        pass
    return ModelComparison(tuple(scores), best.name, recommended.name, kk, outliers)


def _paired_se(m: ModelScore, best: ModelScore) -> float:
    """Standard error of the mean of the paired fold differences (0 for the best itself)."""
    if m is best or len(m.fold_rms) != len(best.fold_rms) or len(m.fold_rms) < 2:
        return 0.0
    d = np.asarray(m.fold_rms) - np.asarray(best.fold_rms)
    return float(np.std(d, ddof=1) / math.sqrt(len(d)))


def _without_loss(options: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in options.items() if k not in ("loss", "huber_k")}


def _patterns(p: str | Iterable[str], name: str) -> list[str]:
    if isinstance(p, str):
        return [p]
    out = list(p)
    if not all(isinstance(x, str) for x in out):
        raise DataError(f"candidate model {name!r}: parameters must be names or patterns (strings)")
    return out


def _match(pattern: str, name: str) -> bool:
    return fnmatch.fnmatchcase(name, pattern)
