"""The `replay` verb: the estimator over a recorded bag, written to a bag (and a CSV).

    lugre-tire replay INPUT -o OUTPUT.mcap [--params P.yaml] [--remap FROM_IN_BAG:=TO ...]
        [--csv OUT.csv] ...

Guide: doc/offline.md.
"""

from __future__ import annotations

import sys

from . import ProgressBar

HELP = "run the estimator over a recorded bag; write the bag plus /tire_force (and a CSV)"


def add_arguments(parser) -> None:
    parser.add_argument(
        "input", metavar="INPUT", help="rosbag2 MCAP bag (.mcap file or bag directory)"
    )
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUTPUT.mcap",
        help="the input's messages unchanged plus /tire_force (geometry_msgs/msg/WrenchStamped)",
    )
    parser.add_argument(
        "--params", metavar="P.yaml", help="ROS 2 parameter file (lugre_tire: ros__parameters)"
    )
    parser.add_argument(
        "--remap",
        nargs="+",
        action="extend",
        default=[],
        metavar="FROM_IN_BAG:=TO",
        help="read a bag topic as another, as ros2 bag play does, e.g. "
        "/robot/joint_states:=/joint_states",
    )
    parser.add_argument(
        "--csv",
        metavar="OUT.csv",
        help="also write t,fx,fy,mz (t in bag time, s) [, friction_level, "
        "friction_level_std with estimate_friction]",
    )
    parser.add_argument(
        "--decimate",
        type=int,
        metavar="N",
        help="write every N-th step to OUTPUT and the CSV (default: publish_decimation, 1)",
    )
    parser.add_argument(
        "--start-offset",
        type=float,
        default=0.0,
        metavar="S",
        help="skip the first S seconds of the bag",
    )
    parser.add_argument("--duration", type=float, metavar="S", help="replay only S seconds")


def run(args) -> int:
    from ..api.params_file import load_params
    from ..api.replay import parse_remaps, replay
    from ..errors import UserError

    if args.start_offset < 0 or (args.duration is not None and args.duration <= 0):
        raise UserError("--start-offset must be >= 0 and --duration > 0")
    if args.decimate is not None and args.decimate < 1:
        raise UserError("--decimate must be >= 1")
    result = replay(
        args.input,
        load_params(args.params),
        args.output,
        parse_remaps(args.remap),
        args.start_offset,
        args.duration,
        ProgressBar() if sys.stderr.isatty() else None,
        csv=args.csv,
        decimate=args.decimate,
        keep_forces=False,
    )
    for line in result.warnings:
        print(f"warning: {line}", file=sys.stderr)
    print(result.summary())
    return 0
