"""`play`: publish a bag's messages over ROS 2 in log-time order, paced in (scaled) real time.

Publishers are created with each topic's message class and publish the recorded CDR bytes
unchanged (rclpy publish_raw). With a clock rate, rosgraph_msgs/msg/Clock on /clock follows
bag time at that rate, as `ros2 bag play --clock` does.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ..bag import BagError, BagReader, message_class
from ..bag.typesupport import stamp
from ..estimator import NS
from .replay import check_remaps

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_TOPIC = "/clock"


@dataclass
class PlayStats:
    """What one pass over the bag published."""

    messages: int = 0
    clock_ticks: int = 0


class Player:
    """Publishes a bag's messages on a node; topics renamed by remaps {FROM_IN_BAG: TO} (BagError,
    naming the bag's topics, for a FROM_IN_BAG it does not have)."""

    def __init__(
        self,
        node: Node,
        reader: BagReader,
        remaps: dict[str, str] | None = None,
        rate: float = 1.0,
        clock_hz: float | None = None,
        stop: threading.Event | None = None,
    ):
        if rate <= 0:
            raise ValueError("rate must be > 0")
        self.reader, self.rate, self.node = reader, rate, node
        self.stop = (
            stop or threading.Event()
        )  # set it (e.g. from a signal handler) to stop playing
        remaps = remaps or {}
        check_remaps(reader, remaps)
        self._publishers = {}
        for info in reader.topics():
            try:
                cls = message_class(info.type_name)
            except (LookupError, ValueError) as exc:
                raise BagError(reader.path, f"topic {info.name}: {exc}") from None
            self._publishers[info.name] = node.create_publisher(
                cls, remaps.get(info.name, info.name), QOS
            )
        self._clock = node.create_publisher(Clock, CLOCK_TOPIC, QOS) if clock_hz else None
        self._clock_period_ns = round(NS / clock_hz) if clock_hz else 0

    def wait_for_subscribers(self, timeout: float) -> bool:
        """Wait up to timeout (s, wall) until every topic has a subscriber; True if they all do."""
        deadline = time.monotonic() + timeout
        while not self.stop.is_set():
            if all(
                publisher.get_subscription_count() > 0 for publisher in self._publishers.values()
            ):
                return True
            if time.monotonic() >= deadline:
                return False
            self.stop.wait(0.05)
        return False

    def play_once(self) -> PlayStats:
        """One pass over the bag in log-time order, each message after the /clock ticks before it.

        A message goes out before a tick of the same bag time, so a node stepping on /clock
        holds it before it steps at that time, as replay does (if DDS, which does not order
        messages across topics, delivers it first).
        """
        stats = PlayStats()
        origin_ns = wall_origin = next_tick_ns = None
        for message in self.reader.messages():
            if self.stop.is_set():
                break
            if origin_ns is None:
                origin_ns = next_tick_ns = message.log_time_ns
                wall_origin = time.monotonic()
            while self._clock is not None and next_tick_ns < message.log_time_ns:
                self._wait(wall_origin, next_tick_ns - origin_ns)
                self._clock.publish(Clock(clock=stamp(next_tick_ns)))
                stats.clock_ticks += 1
                next_tick_ns += self._clock_period_ns
            self._wait(wall_origin, message.log_time_ns - origin_ns)
            if self.stop.is_set():
                break
            self._publishers[message.topic].publish(message.data)
            stats.messages += 1
        return stats

    def _wait(self, wall_origin: float, elapsed_ns: int) -> None:
        """Sleep until elapsed_ns of bag time (scaled by the rate) after wall_origin."""
        delay = wall_origin + elapsed_ns / NS / self.rate - time.monotonic()
        if delay > 0:
            self.stop.wait(delay)
