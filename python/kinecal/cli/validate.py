"""``kinecal validate MODEL DATA.csv``: the validation statistics of a (calibrated) robot model on measurements."""

from __future__ import annotations

import argparse
import sys

from ..robot import Robot
from ._common import ROBOT_HELP, add_command, emit_json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser], common: argparse.ArgumentParser) -> None:
    s = add_command(sub, common, "validate", "validation statistics of a robot model on a measurement CSV")
    s.add_argument(
        "model",
        help=ROBOT_HELP + " (e.g. the calibrated robot of `kinecal calibrate --model-out`), or a result JSON "
        "(`kinecal calibrate -o`): its calibrated robot, and its nominal one for before/after unless --nominal "
        "is given",
    )
    s.add_argument("data", help="measurement CSV (docs/formats.md)")
    s.add_argument("--nominal", help="the model before calibration, for before/after and the improvement")
    s.add_argument("--targets", help="CSV of known target points for target measurements")
    s.add_argument("--tool", help="TCP in the flange frame for both models: x,y,z in mm (a mounted target)")
    s.add_argument(
        "--kfold",
        type=int,
        metavar="K",
        help="also k-fold cross-validate a calibration of --nominal on DATA (K calibrations)",
    )
    s.add_argument("--iso", action="store_true", help="ISO 9283 AP/RP for configurations measured repeatedly")
    s.set_defaults(func=run)


def _tool(text: str | None) -> tuple[float, ...] | None:
    from ..exceptions import DataError

    if text is None:
        return None
    try:
        v = [float(x) * 1e-3 for x in text.split(",")]
    except ValueError:
        raise DataError(f"--tool {text!r}: expected x,y,z in mm") from None
    if len(v) != 3:
        raise DataError(f"--tool {text!r}: expected x,y,z in mm")
    return (*v, 0.0, 0.0, 0.0)


def run(args: argparse.Namespace) -> int:
    from ..exceptions import DataError
    from ..io.measurements import model_directions, read_measurements_csv, read_targets_csv
    from ..stats import group_by_joints, kfold, pose_characteristics, validate
    from ..stats.errors import table
    from ._progress import progress

    tool = _tool(args.tool)
    nominal = Robot.load(args.nominal) if args.nominal else None
    points: dict[str, list[float]] | None = None
    if str(args.model).lower().endswith(".json"):
        from ..result import load_result, serial_robots

        saved = load_result(args.model)
        saved_nominal, model = serial_robots(saved, "kinecal validate")
        nominal = nominal or saved_nominal
        # several points per pose: the identified offsets `point.<name>.x/y/z` of the result
        for p in saved.data.get("parameters", []):
            name = str(p.get("name", "")) if isinstance(p, dict) else ""
            if name.startswith("point.") and name.count(".") >= 2:
                pid, axis = name[len("point.") :].rsplit(".", 1)
                if axis in ("x", "y", "z"):
                    points = points or {}
                    points.setdefault(pid, [0.0, 0.0, 0.0])["xyz".index(axis)] = float(p["identified"])
    else:
        model = Robot.load(args.model)
    if tool is not None:
        model = model.with_tool(tool)
        nominal = nominal.with_tool(tool) if nominal is not None else None
    targets = read_targets_csv(args.targets) if args.targets else None
    data = read_measurements_csv(args.data, model.joint_types, targets)
    v = validate(model, data, nominal, points=points)
    out: dict[str, object] = {"model": model.name, "data": data.source, "n": len(data), **v.to_dict()}
    rows = {"model": v.stats_after}
    if v.stats_before is not None:
        rows = {"nominal (before)": v.stats_before, "model (after)": v.stats_after}
    text = [table(rows)]
    if v.improvement is not None:
        imp = v.improvement
        text.append(
            f"improvement: mean ×{imp.factor_mean:.2f}, RMS ×{imp.factor_rms:.2f}, max ×{imp.factor_max:.2f} "
            f"({imp.reduction_percent:.1f} % lower mean)"
        )
    if args.iso:
        cmd = model.positions(data.joints, directions=model_directions(model, data))
        poses = pose_characteristics(cmd, data.points, group_by_joints(data.joints))
        out["iso9283"] = [p.to_dict() for p in poses]
        if not poses:
            text.append("ISO 9283: no configuration was measured more than once")
        for p in poses:
            text.append(f"ISO 9283 {p.pose}: n = {p.n}, AP = {p.ap * 1e3:.4f} mm, RP = {p.rp * 1e3:.4f} mm")
    if args.kfold is not None:
        if nominal is None:
            raise DataError("--kfold calibrates --nominal on the data; give --nominal")
        with progress(args.kfold, "k-fold", enabled=not args.json) as step:
            cv = kfold(nominal, data, args.kfold, progress=lambda done, total: step())
        out["kfold"] = cv.to_dict()
        text.append("")
        text.append(f"{args.kfold}-fold cross-validation (held-out errors of calibrations of the nominal model):")
        text.append(table({"held out, before": cv.pooled_before, "held out, after": cv.pooled_after}))
    if args.json:
        emit_json(out)
    else:
        sys.stdout.write("\n".join(text) + "\n")
    return 0
