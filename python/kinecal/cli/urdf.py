"""``kinecal urdf ROBOT.urdf BASE TIP [CONSTRAINTS.csv]``: a URDF chain's parameters, or its calibration from
tracker-free constraint measurements written back into a copy of the URDF (``-o``), as a result JSON
(``--result-json``) and as the exact modified-DH robot file (``--mdh``; docs/urdf.md)."""

from __future__ import annotations

import argparse

from ..calibration import calibrate
from ..constraints import read_constraints_csv
from ..exceptions import DataError
from ..result import serial_robots
from ..robot import Robot
from ._common import add_command, emit_json

FREE = [f"j*.{k}" for k in ("x", "y", "z", "roll", "pitch", "yaw", "offset")]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser], common: argparse.ArgumentParser) -> None:
    s = add_command(sub, common, "urdf", "a URDF chain's parameters, or its calibration from constraint measurements")
    s.add_argument("urdf", help="URDF file")
    s.add_argument("base_link", help="first link of the chain")
    s.add_argument("tip_link", help="last link of the chain (the TCP)")
    s.add_argument("constraints", nargs="?", help="constraint CSV: a `socket` column and q1_rad … (docs/formats.md)")
    s.add_argument(
        "--distance",
        action="append",
        default=[],
        metavar="A,B,MM",
        help="known distance between sockets A and B in millimetres (repeatable)",
    )
    s.add_argument("--tool", action="store_true", help="identify the tool point (tool.x, tool.y, tool.z) too")
    s.add_argument(
        "--rank-rtol",
        type=float,
        default=1e-3,
        help="relative singular-value threshold of the identifiable subspace (default 1e-3: weak directions are left)",
    )
    s.add_argument("-o", "--output", help="write the calibrated chain into a copy of the URDF here")
    s.add_argument("--result-json", metavar="PATH", help="write the calibration result as JSON (docs/formats.md) here")
    s.add_argument(
        "--mdh",
        metavar="OUT.toml",
        help="write the chain's exact modified-DH equivalent (the calibrated chain when calibrating) as a robot file",
    )
    s.set_defaults(func=run)


def _distance(text: str) -> tuple[str, str, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise DataError(f"`--distance` must be A,B,MM, got {text!r}")
    try:
        return parts[0].strip(), parts[1].strip(), float(parts[2]) * 1e-3
    except ValueError:
        raise DataError(f"`--distance`: {parts[2]!r} is not a number of millimetres") from None


def run(args: argparse.Namespace) -> int:
    robot = Robot.from_urdf(args.urdf, args.base_link, args.tip_link)
    if args.constraints is None:
        for flag, v in (("--output", args.output), ("--result-json", args.result_json)):
            if v is not None:
                raise DataError(f"`{flag}` needs constraint measurements to calibrate from")
        if args.mdh is not None:
            robot.to_mdh().save(args.mdh)
        table = robot.parameters
        if args.json:
            emit_json(
                {"name": robot.name, "n_joints": robot.n_joints, "parameters": list(table.names), "mdh": args.mdh}
            )
        else:
            print(f"{robot.name}: {robot.n_joints} joints, {len(table.names)} parameters")
            print(", ".join(table.names))
            if args.mdh is not None:
                print(f"modified-DH equivalent written to {args.mdh}")
        return 0
    data = read_constraints_csv(args.constraints, distances=[_distance(d) for d in args.distance])
    free = [*FREE, "socket.*"] + (["tool.x", "tool.y", "tool.z"] if args.tool else [])
    res = calibrate(robot, data, free=free, subspace=True, method="svd", rank_rtol=args.rank_rtol)
    calibrated = serial_robots(res, "kinecal urdf")[1]
    if args.output is not None:
        calibrated.save_urdf(args.output, args.urdf, args.base_link, args.tip_link)
    if args.result_json is not None:
        res.save_json(args.result_json)
    if args.mdh is not None:
        calibrated.to_mdh().save(args.mdh)
    if args.json:
        emit_json(
            {
                "rank": res.rank,
                "free": res.free,
                "rms_before_m": None if res.error_before is None else res.error_before.rms,
                "rms_after_m": None if res.error_after is None else res.error_after.rms,
                "unidentifiable": res.unidentifiable,
                "verdict": res.verdict,
                "output": args.output,
                "result_json": args.result_json,
                "mdh": args.mdh,
            }
        )
    else:
        print(res.summary())
        for what, v in (("calibrated chain", args.output), ("result", args.result_json), ("MDH robot", args.mdh)):
            if v is not None:
                print(f"{what} written to {v}")
    return 0 if res.success else 1
