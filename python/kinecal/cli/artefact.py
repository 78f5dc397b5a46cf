"""``kinecal artefact``: the datum-ball artefact calibration of a KR6 R700 sixx in simulation (Icli 2020, Table 5.2),
then fake-target compensation (kinecal.artefact)."""

from __future__ import annotations

import argparse

from ._common import add_command, emit_json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser], common: argparse.ArgumentParser) -> None:
    s = add_command(
        sub,
        common,
        "artefact",
        "simulate the four-ball artefact calibration of a KR6 R700 sixx (probe, identify, validate, compensate)",
    )
    s.add_argument("--per-ball", type=int, default=20, help="touches per datum ball (default 20: 80 in all)")
    s.add_argument("--seed", type=int, default=2004, help="random seed of the simulation")
    s.add_argument("--validation", type=int, default=500, help="random validation configurations (default 500)")
    s.add_argument("--targets", type=int, default=200, help="desired poses to compensate (default 200)")
    s.add_argument(
        "--geometric",
        action="store_true",
        help="leave the joint compliances out of the true robot and the model (geometric-only simulation)",
    )
    s.add_argument("-o", "--output", help="also write the calibration result as JSON")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import artefact

    r = artefact.run(
        per_ball=args.per_ball,
        seed=args.seed,
        n_validation=args.validation,
        n_targets=args.targets,
        compliance=not args.geometric,
    )
    mms = ("mean", "max", "std")
    if args.output:
        r.calibration.save_json(args.output)
    if args.json:
        emit_json(
            {
                "touches": len(r.touches),
                "compliance": r.compliance,
                "identified": len(r.calibration.free),
                "success": r.calibration.success,
                "validation_mm": {
                    "nominal": dict(zip(mms, r.validation_nominal.mm(), strict=True)),
                    "geometric": None
                    if r.validation_geometric is None
                    else dict(zip(mms, r.validation_geometric.mm(), strict=True)),
                    "identified": dict(zip(mms, r.validation_identified.mm(), strict=True)),
                    "icli_2020_table_5_2": artefact.TABLE_5_2,
                },
                "compensation_mm": {
                    "targets": r.n_targets,
                    "compensated": r.compensated,
                    "without": dict(zip(mms, r.compensation_without.mm(), strict=True)),
                    "with": dict(zip(mms, r.compensation_with.mm(), strict=True)),
                },
                "output": args.output,
            }
        )
    else:
        print(r.summary())
        if args.output:
            print(f"\nresult written to {args.output}")
    return 0 if r.calibration.success and r.compensated == r.n_targets else 1
