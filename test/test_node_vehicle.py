"""The node in vehicle mode: four wheel speeds, body twist and steering in; four tires
and the body out."""

from __future__ import annotations

import time

import numpy as np
import rclpy
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from lugre_tire_ros.inputs import make_estimator, output_values
from test_node import TIMEOUT, beside_the_node, ros_env, wrench_forces, write_params  # noqa: F401

PARAMS = {
    "mode": "vehicle",
    "rate_hz": 200.0,
    "input_timeout": 0.3,
    "wheel_speed_unit": "m/s",
    # a list for a float-or-list parameter
    "wheel_radius": [0.3, 0.3, 0.32, 0.32],
    "steering_offset": 0.01,
}
SPEEDS, VX, STEER = [19.6, 19.7, 19.5, 19.5], 20.0, 0.2  # m/s, m/s, rad (steering wheel)
WHEELS = ("fl", "fr", "rl", "rr", "body")


def expected(params: dict = PARAMS) -> np.ndarray:
    estimator, routes, vehicle = make_estimator(params)
    vehicle.hold_wheel_speeds(SPEEDS)
    vehicle.hold_body_twist(VX, 0.0, 0.0)
    vehicle.hold_steering_wheel_angle(STEER)
    estimator.start(0)
    return output_values(estimator.tick().forces, vehicle)


def published(
    ros_env, params_file: str, node_name: str, changes: dict | None = None
) -> dict[str, list]:
    """The node on params_file fed the car's signals every 10 ms: its messages on each
    output, 20 or more (with changes: 20 or more after one set_parameters request of them,
    which must succeed)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(node_name, context=context)
    received = {wheel: [] for wheel in WHEELS}
    for wheel in WHEELS:
        node.create_subscription(WrenchStamped, f"tire_force/{wheel}", received[wheel].append, 100)
    joints = node.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
    twist = node.create_publisher(TwistStamped, "body_twist", qos_profile_sensor_data)
    steering = node.create_publisher(Float64, "steering_wheel_angle", qos_profile_sensor_data)

    def feed():
        joints.publish(
            JointState(name=["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"], velocity=SPEEDS)
        )
        message = TwistStamped()
        message.twist.linear.x = VX
        twist.publish(message)
        steering.publish(Float64(data=STEER))

    def wait_for(count: int) -> None:
        deadline = time.monotonic() + 2 * TIMEOUT
        while min(len(v) for v in received.values()) < count:
            assert time.monotonic() < deadline, {k: len(v) for k, v in received.items()}
            time.sleep(0.05)

    with beside_the_node(context, node, feed, 0.01, params_file, ros_env):
        wait_for(20)
        if changes:
            client = node.create_client(SetParameters, "/lugre_tire/set_parameters")
            assert client.wait_for_service(timeout_sec=TIMEOUT)
            future = client.call_async(
                SetParameters.Request(
                    parameters=[
                        Parameter(name, value=value).to_parameter_msg()
                        for name, value in changes.items()
                    ]
                )
            )
            deadline = time.monotonic() + TIMEOUT
            while not future.done():
                assert time.monotonic() < deadline, "set_parameters response"
                time.sleep(0.02)
            assert all(result.successful for result in future.result().results), (
                future.result().results
            )
            for messages in received.values():
                messages.clear()
            wait_for(20)
        return {wheel: list(messages) for wheel, messages in received.items()}


def test_vehicle_mode_publishes_four_tires_and_the_body(ros_env, tmp_path):
    received = published(
        ros_env, write_params(tmp_path / "v.yaml", PARAMS), "lugre_tire_vehicle_test"
    )
    want = expected()
    for i, wheel in enumerate(WHEELS):
        np.testing.assert_allclose(
            wrench_forces(received[wheel][-1]), want[i], rtol=1e-6, atol=1e-6
        )
    assert received["fl"][-1].header.frame_id == "wheel_fl"
    assert received["body"][-1].header.frame_id == "base_link"
    assert want[0, 1] > 0.0 and want[4, 2] > 0.0  # steering left: push left, yaw left


def test_per_axle_tires_from_a_nested_parameter_file(ros_env, tmp_path):
    """front: {sigma0: ..} in the parameter file (ROS's nested names) is front.sigma0: the front
    tires publish the front tire's forces, the rear ones their own friction's."""
    want = expected(dict(PARAMS, **{"front.sigma0": [250.0, 250.0], "rear.mu_k": 0.4}))
    assert not np.allclose(want[0], expected()[0])  # the front tires differ from the shared tire
    path = write_params(
        tmp_path / "axles.yaml",
        {**PARAMS, "front": {"sigma0": [250.0, 250.0]}, "rear": {"mu_k": 0.4}},
    )
    received = published(ros_env, path, "lugre_tire_axles_test")
    for i, wheel in enumerate(WHEELS):
        np.testing.assert_allclose(
            wrench_forces(received[wheel][-1]), want[i], rtol=1e-6, atol=1e-6
        )


def test_per_axle_tires_change_at_run_time_through_set_parameters(ros_env, tmp_path):
    """rear.sigma0, unset at start (the shared tire's), set through the node's set_parameters
    service: the rear tires publish the new tire's forces, the front ones keep theirs."""
    changed = dict(PARAMS, **{"rear.sigma0": [300.0, 300.0]})
    want = expected(changed)
    received = published(
        ros_env,
        write_params(tmp_path / "v.yaml", PARAMS),
        "lugre_tire_axles_live_test",
        changes={"rear.sigma0": [300.0, 300.0]},
    )
    for i, wheel in enumerate(WHEELS):
        np.testing.assert_allclose(
            wrench_forces(received[wheel][-1]), want[i], rtol=1e-6, atol=1e-6
        )
    assert not np.allclose(want[2], expected()[2])
    np.testing.assert_allclose(want[0], expected()[0], rtol=1e-12)
