"""Diagnostics of the tire force node: input monitors and status messages (its inputs are checked
by lugre_tire_ros.core, on the messages' plain values)."""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

NS = 1_000_000_000

#: The most names of ignored messages' joints an InputMonitor keeps, for its warning.
JOINTS_KEPT = 16
#: DiagnosticStatus level of each node state.
LEVELS = {
    "running": DiagnosticStatus.OK,
    "waiting": DiagnosticStatus.WARN,
    "stale": DiagnosticStatus.ERROR,
}


class InputMonitor:
    """Receipt times of one input topic (node clock, ns): age, rate, dropped (bad) messages and
    ignored ones (meant for others, e.g. another JointState publisher's joints); with
    input_time header also the latency of its samples (receipt less stamp) and those held late
    (beyond input_delay)."""

    def __init__(self, topic: str):
        self.topic = topic
        self.last_ns: int | None = None
        self.dropped = 0
        self.ignored = 0
        self.ignored_joints: list[
            str
        ] = []  # the joints the ignored JointStates named (JOINTS_KEPT at most)
        self.warned_ignored = False
        self.late = (
            0  # input_time header: samples received more than input_delay after their stamp
        )
        self._latency_max_ns: int | None = None
        self._count = 0
        self._window_ns: int | None = None

    def ignore(self, msg) -> None:
        """Count a message meant for others, and keep the joints it names (a JointState's)."""
        self.ignored += 1
        for name in getattr(msg, "name", ()):
            if len(self.ignored_joints) < JOINTS_KEPT and name not in self.ignored_joints:
                self.ignored_joints.append(name)

    def received(self, now_ns: int, latency_ns: int | None = None) -> None:
        """A good message at now_ns; latency_ns: its receipt less its stamp (input_time header)."""
        self.last_ns = now_ns
        if latency_ns is not None and (
            self._latency_max_ns is None or latency_ns > self._latency_max_ns
        ):
            self._latency_max_ns = latency_ns
        self._count += 1
        if self._window_ns is None:
            self._window_ns = now_ns

    def age(self, now_ns: int) -> float:
        """Seconds since the last good message (inf if none yet)."""
        return math.inf if self.last_ns is None else (now_ns - self.last_ns) / NS

    def take_latency_max(self) -> float | None:
        """The largest latency (s) since the previous call (None: no stamped sample);
        starts a new window."""
        latency, self._latency_max_ns = self._latency_max_ns, None
        return None if latency is None else latency / NS

    def take_rate(self, now_ns: int) -> float:
        """Good messages per second since the previous call; starts a new window."""
        elapsed = 0 if self._window_ns is None else now_ns - self._window_ns
        rate = self._count * NS / elapsed if elapsed > 0 else 0.0
        self._count, self._window_ns = 0, now_ns
        return rate


def diagnostic_status(
    name: str, state: str, hardware_id: str, values: dict[str, object]
) -> DiagnosticStatus:
    """One DiagnosticStatus: level from the state (running OK, waiting WARN, stale ERROR)."""
    return DiagnosticStatus(
        level=LEVELS[state],
        name=name,
        message=state,
        hardware_id=hardware_id,
        values=[
            KeyValue(key=key, value=f"{value:.6g}" if isinstance(value, float) else str(value))
            for key, value in values.items()
        ],
    )
