"""`lugre-tire VERB ...`: one thin module per verb in lugre_tire_ros.verbs
(replay-many: replay_many).

Each verb module has HELP (one line), add_arguments(parser) and run(args) -> exit status.
User errors (UserError, ParameterError, BagError, OSError on inputs) print one line on
stderr and exit with status 2, never a traceback.
Guides: doc/offline.md, doc/node.md, doc/fleet.md, doc/friction.md, doc/vehicle-fit.md.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .errors import UserError

VERBS = (
    "simulate",
    "replay",
    "replay-many",
    "play",
    "node",
    "fit",
    "figures",
    "demo",
    "bench",
    "calibrate",
)


def ensure_ament_prefix() -> None:
    """In a venv with the ROS 2 PyPI wheels nothing is sourced: point the ament index at it."""
    if not os.environ.get("AMENT_PREFIX_PATH") and os.path.isdir(
        os.path.join(sys.prefix, "share", "ament_index")
    ):
        os.environ["AMENT_PREFIX_PATH"] = sys.prefix


def _user_error_types():
    from .params import ParameterError

    types = [UserError, ParameterError]
    try:
        from .bag import BagError

        types.append(BagError)
    except ImportError:
        pass
    return tuple(types)


class UsageError(Exception):
    """A command line argparse refuses: the message, for one line."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as UsageError (one line, no usage block) instead of an exit."""

    def error(self, message: str):
        raise UsageError(f"{self.prog}: error: {message} (see {self.prog} --help)")


def main(argv: list[str] | None = None) -> int:
    ensure_ament_prefix()
    argv = sys.argv[1:] if argv is None else argv
    parser = _Parser(prog="lugre-tire", description="Exact aggregate LuGre tire force estimation.")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    # Only the chosen verb's arguments are set up (some import their options' choices).
    chosen = next((a for a in argv if not a.startswith("-")), None)
    modules = {}
    for name in VERBS:
        module = importlib.import_module(f".verbs.{name.replace('-', '_')}", __package__)
        modules[name] = module
        verb_parser = sub.add_parser(name, help=module.HELP, description=module.HELP)
        if chosen not in VERBS or name == chosen:
            module.add_arguments(verb_parser)
    # Everything from --ros-args on belongs to rclpy.
    ros_args: list[str] = []
    if "--ros-args" in argv:
        cut = argv.index("--ros-args")
        argv, ros_args = argv[:cut], argv[cut:]
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.verb is None:
        parser.print_help()
        return 2
    args.ros_args = ros_args
    try:
        return int(modules[args.verb].run(args) or 0)
    except _user_error_types() as exc:
        print(f"lugre-tire {args.verb}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def tire_force_node() -> int:
    """The `tire_force_node` console script
    (`ros2 run lugre_tire_ros tire_force_node --ros-args ...`): the node's main with this module's
    environment set-up."""
    ensure_ament_prefix()
    from .ros.node import main as node_main

    return node_main()


if __name__ == "__main__":
    sys.exit(main())
