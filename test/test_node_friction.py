"""The node with estimate_friction: wheel_torque in, friction_level (Vector3Stamped) out, the
model at the estimate."""

from __future__ import annotations

import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from lugre_tire_ros.estimator import TireForceEstimator
from lugre_tire_ros.ros.node import STATUS_NAME
from test_node import TIMEOUT, beside_the_node, ros_env, write_params  # noqa: F401

# 200 Hz as test_node: on a loaded machine a node that cannot keep up with its step timer (always
# overdue) starves its 1 Hz diagnostics timer (seen at 500 Hz with load 9 on 2 cores: no
# diagnostics for 25 s).
PARAMS = {"rate_hz": 200.0, "input_timeout": 0.3, "estimate_friction": True}
OMEGA, VX, ROAD = 60.0, 20.0, 0.7  # rad/s, m/s (10 % braking slip), the road's theta


def road_force() -> float:
    """fx of the steady state on the road (theta = ROAD):
    the torque T = r fx holds omega constant."""
    estimator = TireForceEstimator(dict(PARAMS, friction_level=ROAD))
    estimator.hold_spin(OMEGA)
    estimator.hold_velocity(VX, 0.0)
    estimator.start(0)
    return float(estimator.tick().forces[0, 0])


def test_the_node_tracks_the_road_friction_level_from_the_wheel_torque(ros_env, tmp_path):
    fx = road_force()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("lugre_tire_friction_test", context=context)
    levels, forces, statuses = [], [], []
    node.create_subscription(Vector3Stamped, "friction_level", levels.append, 100)
    node.create_subscription(WrenchStamped, "tire_force", forces.append, 100)
    node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda msg: statuses.extend(s for s in msg.status if s.name == STATUS_NAME),
        10,
    )
    joints = node.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
    twist = node.create_publisher(TwistStamped, "wheel_velocity", qos_profile_sensor_data)
    torque = node.create_publisher(Float64, "wheel_torque", qos_profile_sensor_data)

    def feed():
        joints.publish(JointState(name=["wheel"], velocity=[OMEGA]))
        message = TwistStamped()
        message.twist.linear.x = VX
        twist.publish(message)
        torque.publish(Float64(data=0.3 * fx))

    def updating() -> bool:  # a diagnostics message from after the first estimate
        return (
            bool(statuses)
            and {kv.key: kv.value for kv in statuses[-1].values}.get("friction level updating")
            == "True"
        )

    with beside_the_node(
        context, node, feed, 0.005, write_params(tmp_path / "f.yaml", PARAMS), ros_env
    ):
        deadline = time.monotonic() + 3 * TIMEOUT
        while not (levels and abs(levels[-1].vector.x - ROAD) < 0.01 * ROAD and updating()):
            assert time.monotonic() < deadline, (
                levels[-1].vector if levels else "no friction_level",
                len(statuses),
                statuses[-1].values if statuses else None,
            )
            time.sleep(0.05)
        last = levels[-1]
        assert 0.0 < last.vector.y < 0.3 and last.vector.z > 100.0
        assert last.header.frame_id == "wheel"
        # the model runs at the estimate
        while abs(forces[-1].wrench.force.x - fx) > 0.02 * abs(fx):
            assert time.monotonic() < deadline, (forces[-1].wrench.force.x, fx)
            time.sleep(0.05)
        values = {kv.key: kv.value for kv in statuses[-1].values}
        assert float(values["friction excitation (N per unit theta)"]) > 100.0
        assert 0.0 < float(values["friction level std"]) < 0.3
