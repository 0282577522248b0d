"""Launch the lugre_tire node (tire_force_node) with a parameter file.

    ros2 launch lugre_tire_ros lugre_tire.launch.py [params_file:=FILE] [use_sim_time:=true|false]
        [name:=NODE] [namespace:=NS] [log_level:=debug|info|warn|error|fatal]
        [joint_states:=TOPIC] [wheel_velocity:=TOPIC] [tire_force:=TOPIC]

params_file defaults to the installed config/lugre_tire.yaml (every parameter at its default,
each documented; its key is lugre_tire: with another name give a file keyed by it, or by /**);
use_sim_time (default false) steps the node on /clock, e.g. under `ros2 bag play --clock` or
`lugre-tire play --clock`; the topic arguments remap the node's inputs and output.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

#: The node's topics a launch argument of the same name remaps.
TOPICS = ("joint_states", "wheel_velocity", "tire_force")


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(
        get_package_share_directory("lugre_tire_ros"), "config", "lugre_tire.yaml"
    )
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file",
                default_value=default_params,
                description="ROS 2 parameter file with a 'lugre_tire: ros__parameters:' section",
            ),
            DeclareLaunchArgument(
                "use_sim_time",
                default_value="false",
                choices=["true", "false"],
                description="step on /clock (simulation or bag time) instead of the system clock",
            ),
            DeclareLaunchArgument(
                "name", default_value="lugre_tire", description="the node's name"
            ),
            DeclareLaunchArgument(
                "namespace", default_value="", description="the node's namespace"
            ),
            DeclareLaunchArgument(
                "log_level",
                default_value="info",
                choices=["debug", "info", "warn", "error", "fatal"],
                description="the node's logger level",
            ),
            *(
                DeclareLaunchArgument(
                    topic,
                    default_value=topic,
                    description=f"the topic the node's {topic} is remapped to",
                )
                for topic in TOPICS
            ),
            Node(
                package="lugre_tire_ros",
                executable="tire_force_node",
                name=LaunchConfiguration("name"),
                namespace=LaunchConfiguration("namespace"),
                output="screen",
                arguments=["--ros-args", "--log-level", LaunchConfiguration("log_level")],
                remappings=[(topic, LaunchConfiguration(topic)) for topic in TOPICS],
                parameters=[
                    LaunchConfiguration("params_file"),
                    {
                        "use_sim_time": ParameterValue(
                            LaunchConfiguration("use_sim_time"), value_type=bool
                        )
                    },
                ],
            ),
        ]
    )
