"""The `calibrate` verb: vehicle mode's wheel-speed scales and steering offset from a log.

    lugre-tire calibrate LOG --params P.yaml -o P_calibrated.yaml [--remap FROM:=TO ...]

Guides: doc/vehicle.md (calibrate), doc/vehicle-fit.md.
"""

from __future__ import annotations

HELP = (
    "estimate vehicle mode's wheel_speed_scale and steering_offset from a log; write a "
    "calibrated parameter file"
)


def add_arguments(parser) -> None:
    parser.add_argument(
        "input", metavar="LOG", help="rosbag2 MCAP bag (.mcap file or bag directory)"
    )
    parser.add_argument(
        "--params",
        required=True,
        metavar="P.yaml",
        help="ROS 2 parameter file of the vehicle (mode: vehicle)",
    )
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="P_calibrated.yaml",
        help="the parameter file with the estimated wheel_speed_scale and steering_offset set",
    )
    parser.add_argument(
        "--remap",
        nargs="+",
        action="extend",
        default=[],
        metavar="FROM:=TO",
        help="read an input topic under another name, e.g. /joint_states:=/vehicle/wheel_speeds",
    )


def run(args) -> int:
    from pathlib import Path

    from ..api.calibrate import calibrate, calibrated_file_text
    from ..api.params_file import load_params
    from ..api.replay import parse_remaps
    from ..api.tables import write_atomically
    from ..bag import open_bag
    from ..errors import UserError
    from ..params import NODE_NAME

    remaps = parse_remaps(args.remap)
    params = load_params(args.params)
    if Path(args.output).resolve() == Path(args.params).resolve():
        raise UserError(f"{args.output}: is the input parameter file; give another output file")
    result = calibrate(open_bag(args.input), params, remaps)
    print(result.summary())
    changes = result.changes()
    if not changes:
        raise UserError(
            f"{args.input}: too little free rolling and straight driving to calibrate; "
            "nothing written"
        )
    text = calibrated_file_text(args.params, changes, NODE_NAME)
    write_atomically(args.output, lambda handle: handle.write(text))
    print(
        f"wrote {args.output}: "
        + ", ".join(f"{name} = {value}" for name, value in changes.items())
    )
    return 0
