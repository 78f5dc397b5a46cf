"""``kinecal calibrate ROBOT DATA.csv``: identification from a measurement file."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from ..robot import Robot
from ._common import ROBOT_HELP, add_command, parse_bound


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser], common: argparse.ArgumentParser) -> None:
    s = add_command(sub, common, "calibrate", "identify a robot's parameters from a measurement CSV")
    s.add_argument("robot", help=ROBOT_HELP)
    s.add_argument("data", help="measurement CSV (docs/formats.md): joints q1_deg… and x_mm,y_mm,z_mm (or target/dx…)")
    s.add_argument("-o", "--output", help="write the result as JSON (docs/formats.md)")
    s.add_argument("--model-out", help="write the calibrated robot as a TOML robot file")
    s.add_argument("--method", choices=["lm", "svd", "tikhonov"], default="lm")
    s.add_argument("--validate", help="a held-out measurement CSV for before/after statistics")
    s.add_argument("--targets", help="CSV of known target points (target,x_mm,y_mm,z_mm) for target measurements")
    s.add_argument("--free", nargs="+", help="parameters to identify (names or patterns; default: the robot's)")
    s.add_argument("--subspace", action="store_true", help="update only what the data determine instead of refusing")
    s.add_argument("--rank-rtol", type=float, help="relative singular-value threshold of the rank (default 1e-5)")
    s.add_argument("--loss", choices=["squared", "huber", "l1"], default="squared")
    s.add_argument(
        "--bound", action="append", help="NAME=E<unit>: |value − nominal| ≤ E, e.g. j2.a=0.5mm, j3.alpha=0.2deg"
    )
    s.add_argument("--damping", type=float, default=1e-6, help="λ of --method tikhonov")
    s.add_argument("--sigma-mm", type=float, help="measurement standard deviation per coordinate, mm")
    s.add_argument("--sigma-orientation-deg", type=float, help="orientation standard deviation (pose data), degrees")
    s.add_argument(
        "--keep-repeats", action="store_true", help="fit every row instead of averaging repeated configurations"
    )
    s.add_argument(
        "--frame",
        choices=["auto", "known", "unknown"],
        default="auto",
        help="the measurements' frame: registered from the data when far from the model (auto, default), always "
        "(unknown) or never (known)",
    )
    s.add_argument(
        "--point",
        choices=["known", "unknown"],
        default="known",
        help="identify the measured point's offset on the tool too (unknown), e.g. an SMR whose mount was not measured",
    )
    s.add_argument(
        "--payload",
        nargs=4,
        type=float,
        metavar=("KG", "X_MM", "Y_MM", "Z_MM"),
        help="the load the data were measured with: mass (kg) and centre of mass in the flange frame (mm), for a robot "
        "with masses (joint compliance jN.c); default: the robot file's [payload]",
    )
    s.add_argument(
        "--backlash",
        nargs="*",
        type=int,
        metavar="N",
        help="add a backlash parameter jN.b on joints N (1-based; none given: every moving joint) and identify it; "
        "the approach directions come from the row order within each set or the dir1…dirJ columns (docs/formats.md)",
    )
    s.add_argument(
        "--harmonics",
        nargs="+",
        type=int,
        metavar="H",
        help="add periodic joint errors jN.hHs/jN.hHc of harmonics H (e.g. 1 2) on every revolute joint and identify "
        "them",
    )
    s.add_argument(
        "--compare",
        nargs="?",
        type=int,
        const=5,
        metavar="K",
        help="first compare the candidate error models (geometric; + compliance, backlash, periodic terms where the "
        "robot has them; the --free set) by K-fold cross-validation (default 5), then calibrate the recommended one",
    )
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..calibration import calibrate
    from ..io.measurements import read_measurements_csv, read_targets_csv

    robot = Robot.load(args.robot)
    targets = read_targets_csv(args.targets) if args.targets else None
    data = read_measurements_csv(args.data, robot.joint_types, targets)
    valid = read_measurements_csv(args.validate, robot.joint_types, targets) if args.validate else None
    bounds: dict[str, float] | None = dict(parse_bound(b) for b in args.bound) if args.bound else None
    # the options the model comparison and the final calibration share
    common: dict[str, Any] = {
        "method": args.method,
        "rank_rtol": args.rank_rtol,
        "sigma": None if args.sigma_mm is None else args.sigma_mm * 1e-3,
        "sigma_orientation": None if args.sigma_orientation_deg is None else math.radians(args.sigma_orientation_deg),
        "repeats": "keep" if args.keep_repeats else "average",
        "frame": args.frame,
        "point": args.point,
    }
    if args.payload is not None:
        mass, *com = args.payload
        robot = robot.with_payload(mass, [c * 1e-3 for c in com])
    robot = _with_joint_terms(robot, args.backlash, args.harmonics)
    free = args.free
    comparison = None
    if args.compare is not None:
        from ..stats.models import candidate_robot, compare_models, default_models

        robot = candidate_robot(robot)  # the backlash and periodic terms the candidates free
        models: dict[str, list[str]] = default_models(robot, data)
        if args.free:
            models["--free"] = list(args.free)
        comparison = compare_models(robot, data, models, k=args.compare, **common)
        free = list(comparison.model(comparison.recommended).free)
        if not args.json:
            print(comparison.summary(), end="\n\n")
    result = calibrate(
        robot,
        data,
        validate=valid,
        free=free,
        subspace=args.subspace,
        loss=args.loss,
        bounds=bounds,
        damping=args.damping,
        **common,
    )
    if args.json:
        if comparison is not None:
            import json

            doc = json.loads(result.to_json())
            doc["model_comparison"] = comparison.to_dict()
            sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        else:
            sys.stdout.write(result.to_json())
    else:
        print(result.summary())
    if args.output:
        result.save_json(args.output)
        if not args.json:
            print(f"\nresult written to {args.output}")
    if args.model_out:
        result.robot.values_as_nominal().save(args.model_out)
        if not args.json:
            print(f"calibrated robot written to {args.model_out}")
    return 0 if result.success else 1


def _with_joint_terms(robot: Robot, backlash: list[int] | None, harmonics: list[int] | None) -> Robot:
    """The robot with the backlash and periodic terms the options ask for, added to its identify set."""
    before = set(robot.parameter_names)
    if backlash is not None:
        robot = robot.with_backlash(backlash or None)
    if harmonics is not None:
        robot = robot.with_periodic_errors(harmonics)
    added = [n for n in robot.parameter_names if n not in before]
    if not added:
        return robot
    source = f"{robot.identify_source}, and {', '.join(added)} (--backlash, --harmonics)"
    return robot.with_identify(robot.identify + added, source=source)
