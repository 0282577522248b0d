"""The `play` verb: publish a bag's messages as `ros2 bag play` does.

    lugre-tire play INPUT [--rate R] [--clock [HZ]] [--loop] [--remap FROM_IN_BAG:=TO ...]
        [--ros-args ...]

Guide: doc/offline.md.
"""

from __future__ import annotations

HELP = "publish a bag's messages over ROS 2 in real time (optionally /clock in bag time)"


def add_arguments(parser) -> None:
    parser.add_argument(
        "input", metavar="INPUT", help="rosbag2 MCAP bag (.mcap file or bag directory)"
    )
    parser.add_argument(
        "--rate", type=float, default=1.0, metavar="R", help="playback speed factor (default 1)"
    )
    parser.add_argument(
        "--clock",
        type=float,
        nargs="?",
        const=100.0,
        metavar="HZ",
        help="publish /clock in bag time at HZ (default 100 when given)",
    )
    parser.add_argument("--loop", action="store_true", help="play the bag again and again")
    parser.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="before playing, wait up to S seconds for every topic to have a subscriber",
    )
    parser.add_argument(
        "--remap",
        nargs="+",
        action="extend",
        default=[],
        metavar="FROM_IN_BAG:=TO",
        help="publish a bag topic under another name, e.g. /robot/joint_states:=/joint_states",
    )


def run(args) -> int:
    import signal
    import threading

    stop = threading.Event()  # SIGINT / SIGTERM: stop after the current message, exit 0
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: stop.set())

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..api.play import Player
    from ..api.replay import check_remaps, parse_remaps
    from ..bag import open_bag
    from ..errors import UserError

    if args.rate <= 0 or (args.clock is not None and args.clock <= 0):
        raise UserError("--rate and --clock must be > 0")
    remaps = parse_remaps(args.remap)
    reader = open_bag(args.input)
    reader.messages()  # checks every topic's encoding before anything is published
    check_remaps(reader, remaps)
    rclpy.init(args=["lugre-tire", *args.ros_args], signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("lugre_tire_play")
        player = Player(node, reader, remaps, args.rate, args.clock, stop)
        if args.wait_for_subscribers > 0 and not player.wait_for_subscribers(
            args.wait_for_subscribers
        ):
            print(
                f"not every topic had a subscriber after {args.wait_for_subscribers:g} s; "
                "playing anyway"
            )
        while not stop.is_set():
            stats = player.play_once()
            print(
                f"published {stats.messages} messages"
                + (f", {stats.clock_ticks} /clock ticks" if args.clock else "")
            )
            if not args.loop:
                break
    finally:
        rclpy.try_shutdown()
    return 0
