"""The `simulate` verb: the estimator over a CSV of inputs, written to a CSV of forces.

    lugre-tire simulate --params P.yaml --input IN.csv --output OUT.csv [--model M]

Guide: doc/offline.md.
"""

from __future__ import annotations

HELP = "step the tire model through a CSV of wheel inputs (t, omega, vx, vy[, normal_force])"


def add_arguments(parser) -> None:
    parser.add_argument(
        "--params", metavar="P.yaml", help="ROS 2 parameter file (lugre_tire: ros__parameters)"
    )
    parser.add_argument(
        "--input",
        required=True,
        metavar="IN.csv",
        help="columns t, omega, vx, vy [, normal_force] [, torque (with estimate_friction)]",
    )
    parser.add_argument(
        "--output",
        required=True,
        metavar="OUT.csv",
        help="written as t,fx,fy,mz (ROS signs) [, friction_level, friction_level_std]",
    )
    parser.add_argument(
        "--model", choices=("exact", "kappa", "kappa_ss", "distributed"), help="override 'model'"
    )


def run(args) -> int:
    from ..api.params_file import load_params
    from ..api.simulate import TORQUE, simulate, simulate_friction_level
    from ..api.tables import read_inputs, write_forces

    params = load_params(args.params, {"model": args.model} if args.model else {})
    if params["estimate_friction"]:
        t, forces, level = simulate_friction_level(
            params, read_inputs(args.input, extra=(TORQUE,))
        )
        write_forces(args.output, t, forces, extra=level)
        return 0
    t, forces, _ = simulate(params, read_inputs(args.input))
    write_forces(args.output, t, forces)
    return 0
