"""The `node` verb: run the tire force estimator node (lugre_tire_ros.ros.node).

    lugre-tire node --ros-args ...

Guide: doc/node.md.
"""

from __future__ import annotations

HELP = "run the tire force estimator node"


def add_arguments(parser) -> None:
    parser.epilog = (
        "ROS arguments follow --ros-args, e.g. lugre-tire node --ros-args --params-file "
        "config/lugre_tire.yaml -r joint_states:=/wheel_states"
    )


def run(args) -> int:
    from ..ros.node import main

    return main(["lugre-tire", *args.ros_args])
