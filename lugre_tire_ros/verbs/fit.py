"""The `fit` verb: tire parameters from a log with measured forces, or from a .tir file.

    lugre-tire fit INPUT --params P.yaml --free mu_s,mu_k,sigma0,... -o FITTED.yaml
        [--measured TOPIC] [--remap ...] [--start-offset S] [--duration S] [--holdout F]
        [--smooth-inputs HZ] [--fuse-sideslip HZ] [--force] [--plot fit.png]
    lugre-tire fit TIRE.tir -o FITTED.yaml [--params P.yaml] [--load FZ] [--speed V]
        [--free NAMES] [--plot fit.png]

Guides: doc/friction.md (fit), doc/vehicle-fit.md, doc/tir.md.
"""

from __future__ import annotations

import sys

HELP = (
    "fit tire parameters to a log with measured forces (CSV or bag; vehicle mode: body "
    "acceleration and mass), or to a Magic Formula tire's steady-state curves (.tir)"
)


def add_arguments(parser) -> None:
    parser.add_argument(
        "input",
        metavar="INPUT",
        help="CSV (t, omega, vx, vy[, normal_force] and any of fx, fy, mz) "
        "or a bag (with --measured, or vehicle mode with an "
        "acceleration_source), or a Magic Formula tire file TIRE.tir",
    )
    parser.add_argument(
        "--params", metavar="P.yaml", help="ROS 2 parameter file: the start and the fixed values"
    )
    parser.add_argument(
        "--free",
        metavar="NAMES",
        help="comma-separated parameters to fit, e.g. sigma0,mu_k,mu_s,stribeck_velocity or "
        "front.sigma0,rear.sigma0,mu_k (an array name frees all its components, sigma0[1] one); "
        "required but for a .tir, whose default is sigma0,mu_k,mu_s,stribeck_velocity",
    )
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="FITTED.yaml",
        help="the parameters with the fitted values (loadable by the node)",
    )
    parser.add_argument(
        "--measured",
        metavar="TOPIC",
        help="wheel-mode bag: topic of the measured geometry_msgs/msg/WrenchStamped",
    )
    parser.add_argument(
        "--remap",
        nargs="+",
        action="extend",
        default=[],
        metavar="FROM_IN_BAG:=TO",
        help="read a bag topic as another, as replay does, e.g. /vehicle/imu:=/imu",
    )
    parser.add_argument(
        "--start-offset", type=float, default=0.0, metavar="S", help="skip the first S seconds"
    )
    parser.add_argument(
        "--duration", type=float, metavar="S", help="fit only S seconds of the log"
    )
    parser.add_argument(
        "--holdout",
        type=float,
        metavar="FRACTION",
        help="leave this share of the log (interleaved 2 s blocks) out of the fit and score the "
        "start and the fitted parameters on it",
    )
    parser.add_argument(
        "--smooth-inputs",
        type=float,
        default=0.0,
        metavar="HZ",
        help="fit on the held inputs low-passed at HZ forward and backward (zero phase): cuts the "
        "inputs' noise (quantised wheel speeds, a noisy sideslip), which biases the fit",
    )
    parser.add_argument(
        "--fuse-sideslip",
        type=float,
        default=0.0,
        metavar="HZ",
        help="vehicle mode: fit on a lateral velocity from the accelerometer and gyro above HZ "
        "and the twist's below it (a complementary filter): cuts a sideslip sensor's "
        "noise, e.g. 0.2",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write FITTED.yaml even when a free parameter is not determined by the log",
    )
    parser.add_argument("--plot", metavar="fit.png", help="plot measured against fitted forces")
    parser.add_argument(
        "--load", type=float, metavar="FZ", help=".tir: the load to fit at, N (default FNOMIN)"
    )
    parser.add_argument(
        "--speed", type=float, metavar="V", help=".tir: the forward speed, m/s (default LONGVL)"
    )


def run(args) -> int:
    from ..api.fit import report_text, run_fit
    from ..api.params_file import load_params
    from ..api.replay import parse_remaps
    from ..errors import UserError
    from ..identification.fit import free_parameters

    if args.start_offset < 0 or (args.duration is not None and args.duration <= 0):
        raise UserError("--start-offset must be >= 0 and --duration > 0")
    params = load_params(args.params)
    if args.input.lower().endswith(".tir"):
        from ..api.fit_tir import report_text as tir_report, run_tir_fit

        if (
            args.measured
            or args.remap
            or args.start_offset
            or args.duration is not None
            or args.holdout is not None
            or args.smooth_inputs
            or args.fuse_sideslip
        ):
            raise UserError(
                "--measured, --remap, --start-offset, --duration, --holdout, --smooth-inputs and "
                "--fuse-sideslip are for a log, not a .tir"
            )
        print(
            tir_report(
                run_tir_fit(
                    args.input, params, args.free, args.output, args.load, args.speed, args.plot
                )
            )
        )
        return 0
    if args.free is None:
        raise UserError("--free NAMES is required (but for a .tir input)")
    if args.load is not None or args.speed is not None:
        raise UserError("--load and --speed are for a .tir input only")
    free = free_parameters(args.free)
    outcome = run_fit(
        args.input,
        params,
        free,
        args.output,
        args.measured,
        args.plot,
        remaps=parse_remaps(args.remap),
        start_offset=args.start_offset,
        duration=args.duration,
        holdout=args.holdout,
        force=args.force,
        smoothing_hz=args.smooth_inputs,
        sideslip_hz=args.fuse_sideslip,
    )
    print(report_text(outcome))
    if outcome.determined:
        return 0
    undetermined = [
        p.name for p, v in zip(outcome.result.free, outcome.verdicts) if v.status != "determined"
    ]
    if args.force:
        print(
            f"warning: {', '.join(undetermined)} not determined by this log; written "
            "anyway (--force)",
            file=sys.stderr,
        )
        return 0
    print(
        f"lugre-tire fit: {', '.join(undetermined)} not determined by this log: {args.output} "
        "not written (--force writes it anyway)",
        file=sys.stderr,
    )
    return 1
