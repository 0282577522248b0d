"""The ROS 2 layer: parameter bridge, message conversions and the tire force node.

Everything rclpy-specific lives here; the model and the estimator below it do not import rclpy.
Guide: doc/node.md.
"""
