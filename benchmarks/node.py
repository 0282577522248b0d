"""Benchmark of the lugre_tire node in real time: CPU per step, delivery, latency.

`run()` starts, each in its own process and on a private ROS domain (localhost only),
(a) a bare rclpy node whose timer at rate_hz does nothing, spun by rclpy.spin (the default
SingleThreadedExecutor): what an rclpy timer at rate_hz costs;
(b) the same on the EventsExecutor the node spins on (where rclpy has it): the floor of the
node's own executor;
(c) the tire force node (`lugre-tire node`) at rate_hz, one wheel or (mode vehicle) four;
(d) two probes (`probe`), subscribers of tire_force (vehicle: tire_force/fl) as a user's would
be: one with qos_profile_sensor_data (best effort, keep last 5), one with the default QoS
(reliable, keep last 10); each records every message's stamp and time of receipt.
This process feeds (c) constant joint_states + wheel_velocity (vehicle: body_twist) at feed_hz
(default 100 Hz, a ros2_control joint_state_broadcaster's usual rate), each stamped with the
wall time at publication, and reads its /diagnostics. Two windows of duration_s each:
  1. CPU, beside the bare timers: CPU time of each process (utime + stime from /proc/PID/stat)
     per tick / step, the node's over each bare timer's; the node's split per step: its main
     thread in the estimator (/diagnostics "estimator CPU (s)"), the rest of its main thread
     (executor, messages, publishing, bookkeeping) and its other threads (DDS);
  2. delivery and latency, the bare timers stopped (they are the benchmark's, not a user's
     load): per probe, the steps stamped in the window that it received, of those the node's step
     grid holds there, and stamp-to-receipt latency p50 / p99 / max; the node's step rate,
     overrun (late step) and restart counters from /diagnostics; input-to-output latency (an
     input's publication to the sensor_data probe's receipt of the first step stamped at or
     after it). The sensor_data probe's p99 and delivery in window 1 are reported too.
The load average (the machine is shared) is reported with each window.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import math
import os
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from lugre_tire_ros.params import SPECS

FEED_HZ = 100.0  # Hz, each input
WARM_UP_S = 2.0
#: Deadline of each start-up condition, s (a loaded 2-core machine took over
#: 30 s to start the node).
STARTUP_TIMEOUT_S = 120.0
NS = 1_000_000_000
PR_SET_PDEATHSIG = 1
_prctl = ctypes.CDLL(None, use_errno=True).prctl  # resolved here: only called in the forked child
OMEGA, VX, VY = 30.0, 8.5, 0.3  # rad/s, m/s, m/s
STAMP = struct.Struct("<iI")  # builtin_interfaces/Time in little-endian CDR


def private_domain_id() -> int:
    """A ROS domain for this process's session, from its pid: 1..101, the IDs whose DDS ports stay
    below Linux's ephemeral range (ROS 2 docs, "The ROS_DOMAIN_ID")."""
    return 1 + os.getpid() % 101


def start_process(command: list[str], **popen_kwargs) -> subprocess.Popen:
    """Popen whose child gets SIGTERM if this process dies first (Linux prctl PR_SET_PDEATHSIG)."""
    return subprocess.Popen(
        command, preexec_fn=lambda: _prctl(PR_SET_PDEATHSIG, signal.SIGTERM), **popen_kwargs
    )


def ros_environment(domain_id: int) -> dict[str, str]:
    """This process's environment for children on ROS domain domain_id, localhost only."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from . import ROOT

    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain_id),
        PYTHONUNBUFFERED="1",
        PYTHONPATH=path,
        AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix,
    )


def stop_processes(processes) -> None:
    """SIGINT each process, then wait for each (killed after 10 s)."""
    for process in processes:
        process.send_signal(signal.SIGINT)
    for process in processes:
        try:
            process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            process.kill()


def memory_status(pid: int | str = "self") -> dict[str, float]:
    """VmRSS and VmHWM (peak RSS) of a process, MB."""
    fields = dict(
        line.split(":", 1)
        for line in Path(f"/proc/{pid}/status").read_text().splitlines()
        if ":" in line
    )
    return {key: int(fields[key].split()[0]) / 1024.0 for key in ("VmRSS", "VmHWM")}


def cpu_seconds(pid: int, thread: int | None = None) -> float:
    """User + system CPU time of a process (or of one of its threads) so far, s."""
    stat = Path(f"/proc/{pid}/stat" if thread is None else f"/proc/{pid}/task/{thread}/stat")
    fields = stat.read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # proc(5) fields 14, 15


def bare_timer(rate_hz: float, executor: str) -> None:
    """A node with one timer at rate_hz doing nothing, until SIGINT: spun by rclpy.spin
    (executor "default") or as the node spins ("node": ros.node.make_executor)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from lugre_tire_ros.ros.node import make_executor, spin_until, stop_on_signals

    default = executor == "default"
    rclpy.init(
        signal_handler_options=SignalHandlerOptions.ALL if default else SignalHandlerOptions.NO
    )
    node = rclpy.create_node("bare_timer")
    node.create_timer(1.0 / rate_hz, lambda: None)
    try:
        if default:
            rclpy.spin(node)
        else:
            stop = stop_on_signals()
            spinner = make_executor()
            spinner.add_node(node)
            spin_until(spinner, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


#: Subscriber QoS of the probes (issue 12's delivery target: sensor_data and default QoS).
PROBE_QOS = ("sensor_data", "default")


def probe_qos(name: str):
    """qos_profile_sensor_data (best effort, keep last 5) or rclpy's default (reliable, keep last
    10)."""
    from rclpy.qos import QoSProfile, qos_profile_sensor_data

    return qos_profile_sensor_data if name == "sensor_data" else QoSProfile(depth=10)


def probe(qos: str, topic: str, out: str) -> None:
    """A subscriber process: WrenchStamped on topic with QoS qos (PROBE_QOS), raw; each message's
    stamp (read from the CDR) and wall time of receipt, written to out (.npz) at SIGINT; out.ready
    is created at the first message. It spins as the node does (EventsExecutor, start-up heap
    frozen), so that its own receive path adds as little as rclpy allows."""
    from array import array

    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.signals import SignalHandlerOptions

    from lugre_tire_ros.ros.node import (
        freeze_start_up_objects,
        make_executor,
        spin_until,
        stop_on_signals,
    )

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = stop_on_signals()
    node = rclpy.create_node(f"lugre_tire_bench_probe_{qos}")
    stamps, receipts = array("q"), array("q")
    ready = Path(out + ".ready")

    def on_force(data: bytes) -> None:
        receipts.append(time.time_ns())
        sec, nanosec = STAMP.unpack_from(data, 4)  # after the CDR encapsulation header
        stamps.append(sec * NS + nanosec)
        if len(stamps) == 1:
            ready.touch()

    node.create_subscription(WrenchStamped, topic, on_force, probe_qos(qos), raw=True)
    executor = make_executor()
    executor.add_node(node)
    freeze_start_up_objects()
    try:
        spin_until(executor, stop)
    finally:
        np.savez(
            out, stamps=np.frombuffer(stamps, np.int64), receipts=np.frombuffer(receipts, np.int64)
        )
        node.destroy_node()
        rclpy.try_shutdown()


class _Feed:
    """This process's side: the node's inputs at feed_hz (None: none), each stamped with the wall
    time of publication, and its /diagnostics. mode "vehicle": joint_states of the four wheels
    and body_twist; torque: also wheel_torque (N m)."""

    def __init__(
        self,
        domain_id: int,
        feed_hz: float | None,
        torque: float | None = None,
        mode: str = "wheel",
    ):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistStamped
        from rclpy.qos import qos_profile_sensor_data
        from rclpy.task import Future
        from sensor_msgs.msg import JointState

        from lugre_tire_ros.ros.node import STATUS_NAME, make_executor, spin_until

        self._rclpy, self._status_name = rclpy, STATUS_NAME
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("lugre_tire_bench", context=self.context)
        joints = (
            list(SPECS["wheel_joints"].default)
            if mode == "vehicle"
            else [SPECS["wheel_joint"].default]
        )
        self.joint_state = JointState(name=joints, velocity=[OMEGA] * len(joints))
        self.twist = TwistStamped()
        self.twist.twist.linear.x, self.twist.twist.linear.y = VX, VY
        self.published: list[int] = []  # input stamps, wall ns
        self.diagnostics: dict[str, str] = {}
        self._torque = None
        if feed_hz:
            self._joint_pub = self.node.create_publisher(
                JointState, "joint_states", qos_profile_sensor_data
            )
            self._twist_pub = self.node.create_publisher(
                TwistStamped,
                "body_twist" if mode == "vehicle" else "wheel_velocity",
                qos_profile_sensor_data,
            )
            if torque is not None:  # wheel_torque, for estimate_friction
                from std_msgs.msg import Float64

                self._torque = (
                    Float64(data=float(torque)),
                    self.node.create_publisher(Float64, "wheel_torque", qos_profile_sensor_data),
                )
            self.node.create_timer(1.0 / feed_hz, self._feed)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self._stop = Future()
        self._thread = threading.Thread(
            target=spin_until, args=(self.executor, self._stop, 0.1), daemon=True
        )
        self._thread.start()

    def _feed(self) -> None:
        now = time.time_ns()
        sec, nanosec = divmod(now, NS)
        for msg, publisher in ((self.joint_state, self._joint_pub), (self.twist, self._twist_pub)):
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            publisher.publish(msg)
        if self._torque is not None:
            self._torque[1].publish(self._torque[0])
        self.published.append(now)

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name == self._status_name:
                self.diagnostics = {kv.key: kv.value for kv in status.values}
                self.diagnostics["state"] = status.message
                self.diagnostics["stamp_ns"] = msg.header.stamp.sec * NS + msg.header.stamp.nanosec

    def close(self) -> None:
        self._stop.set_result(True)
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def wait_until(
    predicate,
    what: str,
    processes: dict[str, subprocess.Popen],
    timeout_s: float = STARTUP_TIMEOUT_S,
):
    """Poll predicate until true; RuntimeError naming `what` when timeout_s (s, wall) passes first,
    or naming the process when one of processes exits meanwhile."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        for name, process in processes.items():
            if process.poll() is not None:
                raise RuntimeError(
                    f"{what}: the {name} process exited with status {process.returncode}"
                )
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(0.05)


def percentiles_ms(values_ns) -> tuple[float, float, float]:
    """(p50, p99, max) in ms; nan when empty."""
    if len(values_ns) == 0:
        return math.nan, math.nan, math.nan
    p50, p99, top = np.percentile(np.asarray(values_ns, float), [50, 99, 100])
    return p50 / 1e6, p99 / 1e6, top / 1e6


def missed_steps(stamps_ns: np.ndarray, rate_hz: float) -> int:
    """Steps absent from the received ones between the first and the last (by stamp): never
    published or lost, however late the others arrived."""
    if len(stamps_ns) == 0:
        return 0
    unique = np.unique(stamps_ns)
    return max(0, int(round((unique[-1] - unique[0]) * rate_hz / NS)) + 1 - len(unique))


def steps_in(window: tuple[int, int], grid_ns: int, rate_hz: float) -> int:
    """Number of steps of the grid grid_ns + k / rate_hz (k integer) in [window[0], window[1])
    (ns)."""
    period = NS / rate_hz
    first = math.ceil((window[0] - grid_ns) / period)
    last = math.ceil((window[1] - grid_ns) / period) - 1
    return max(0, last - first + 1)


def delivery(record, window: tuple[int, int], rate_hz: float) -> dict:
    """Steps stamped in window (ns, wall) that a probe's record (stamps, receipts) holds, of those
    the node's step grid has there; stamp-to-receipt latency of them (ms)."""
    if window[1] <= window[0]:
        return dict.fromkeys(
            ("steps", "received", "delivered", "missed", "p50_ms", "p99_ms", "max_ms"), math.nan
        )
    stamps, receipts = record
    inside = (stamps >= window[0]) & (stamps < window[1])
    received = len(np.unique(stamps[inside]))
    expected = steps_in(window, int(stamps[inside][0]), rate_hz) if received else 0
    p50, p99, top = percentiles_ms(receipts[inside] - stamps[inside])
    return {
        "steps": expected,
        "received": received,
        "delivered": received / expected if expected else math.nan,
        "missed": missed_steps(stamps[inside], rate_hz),
        "p50_ms": p50,
        "p99_ms": p99,
        "max_ms": top,
    }


def run(
    duration_s: float = 30.0,
    rate_hz: float = 1000.0,
    step_batch: int | None = None,
    feed_hz: float = FEED_HZ,
    extra_params: str = "",
    torque: float | None = None,
    mode: str = "wheel",
    delivery_s: float | None = None,
) -> dict:
    """Benchmark the node at rate_hz (step_batch: the node's default if None; mode wheel, or
    vehicle: four tires), its inputs fed at feed_hz: CPU over duration_s beside the bare timers,
    then delivery and latency over delivery_s (default duration_s; 0: no such window, its figures
    nan) without them; prints and returns the figures. extra_params: more lines of the node's
    parameter file; torque: also feed wheel_torque (N m)."""
    step_batch = SPECS["step_batch"].default if step_batch is None else int(step_batch)
    domain_id = private_domain_id()
    env = ros_environment(domain_id)
    topic = "tire_force/fl" if mode == "vehicle" else "tire_force"
    with tempfile.TemporaryDirectory(prefix="lugre_tire_bench_") as tmp:
        params_file = Path(tmp, "params.yaml")
        params_file.write_text(
            f"lugre_tire:\n  ros__parameters:\n    rate_hz: {float(rate_hz)!r}\n"
            f"    step_batch: {step_batch}\n    mode: {mode}\n{extra_params}"
        )
        this = [sys.executable, "-m", f"{__package__}.node"]
        bare = [*this, "--bare-timer", str(rate_hz), "--executor"]
        commands = {
            "bare_timer": [*bare, "default"],
            "bare_events_timer": [*bare, "node"],
            "node": [
                sys.executable,
                "-m",
                "lugre_tire_ros.cli",
                "node",
                "--ros-args",
                "--params-file",
                str(params_file),
            ],
            **{
                f"probe_{qos}": [
                    *this,
                    "--probe",
                    qos,
                    "--topic",
                    topic,
                    "--out",
                    str(Path(tmp, qos)),
                ]
                for qos in PROBE_QOS
            },
        }
        stderr = Path(tmp, "node.stderr").open("w+")
        processes = {
            name: start_process(
                command,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=stderr if name == "node" else subprocess.DEVNULL,
            )
            for name, command in commands.items()
        }
        feed = _Feed(domain_id, feed_hz, torque=torque, mode=mode)
        with _stopped_after(feed, processes, stderr):
            wait_until(lambda: feed.diagnostics, "the node's /diagnostics", processes)
            wait_until(
                lambda: all(Path(tmp, f"{qos}.ready").exists() for qos in PROBE_QOS),
                f"both probes' first {topic}",
                processes,
            )
            time.sleep(WARM_UP_S)
            result = _measure(
                feed,
                processes,
                duration_s,
                duration_s if delivery_s is None else delivery_s,
                rate_hz,
            )
        records = {}
        for qos in PROBE_QOS:
            with np.load(Path(tmp, f"{qos}.npz")) as data:
                records[qos] = (data["stamps"], data["receipts"])
    result = {"mode": mode, "step_batch": step_batch, "feed_hz": feed_hz, **result}
    result.update(_received(records, result.pop("windows"), rate_hz))
    print(format_result(result))
    return result


def _measure(
    feed: _Feed,
    processes: dict[str, subprocess.Popen],
    duration_s: float,
    delivery_s: float,
    rate_hz: float,
) -> dict:
    """CPU of every process over a window of duration_s with the bare timers running; then,
    those stopped, a window of delivery_s for delivery and latency (the probes' records are
    read afterwards)."""
    pids = {"feed": os.getpid(), **{name: process.pid for name, process in processes.items()}}
    node_pid = pids["node"]

    def snapshot():
        cpu = {name: cpu_seconds(pid) for name, pid in pids.items()}
        cpu["node_main_thread"] = cpu_seconds(node_pid, thread=node_pid)
        return time.time_ns(), cpu, dict(feed.diagnostics)

    t0, cpu0, diag0 = snapshot()
    time.sleep(duration_s)
    t1, cpu1, diag1 = snapshot()
    cpu_load = os.getloadavg()[0]
    stop_processes([processes.pop("bare_timer"), processes.pop("bare_events_timer")])
    time.sleep(WARM_UP_S / 2 if delivery_s else 0.0)
    d0, inputs0, diag2 = time.time_ns(), len(feed.published), dict(feed.diagnostics)
    time.sleep(delivery_s)
    d1, inputs1, diag3 = time.time_ns(), len(feed.published), dict(feed.diagnostics)
    if any(process.poll() is not None for process in processes.values()):
        raise RuntimeError("the node or a probe exited during the run")
    elapsed = (t1 - t0) / NS
    ticks = rate_hz * elapsed
    cpu = {name: cpu1[name] - cpu0[name] for name in cpu0}
    counter = lambda key, a, b: float(b.get(key, 0)) - float(a.get(key, 0))  # noqa: E731
    steps = counter("steps", diag0, diag1) or ticks
    per_step_ms = lambda seconds: 1e3 * seconds / steps  # noqa: E731
    estimator_per_step_ms = 1e3 * counter("estimator CPU (s)", diag0, diag1) / steps
    ratio = lambda bare: cpu["node"] / cpu[bare] if cpu[bare] > 0 else math.inf  # noqa: E731
    delivery_s = counter("stamp_ns", diag2, diag3) / NS
    return {
        "duration_s": elapsed,
        "rate_hz": rate_hz,
        "load_average": f"{cpu_load:.1f} (CPU window), {os.getloadavg()[0]:.1f} (delivery window)",
        "bare_timer_cpu_per_tick_ms": 1e3 * cpu["bare_timer"] / ticks,
        "bare_events_timer_cpu_per_tick_ms": 1e3 * cpu["bare_events_timer"] / ticks,
        "node_cpu_s": cpu["node"],
        "node_cpu_fraction": cpu["node"] / elapsed,
        "node_cpu_per_step_ms": per_step_ms(cpu["node"]),
        "node_cpu_over_bare_timer": ratio("bare_timer"),
        "node_cpu_over_bare_events_timer": ratio("bare_events_timer"),
        "node_estimator_cpu_per_step_ms": estimator_per_step_ms,
        "node_main_thread_rest_cpu_per_step_ms": per_step_ms(cpu["node_main_thread"])
        - estimator_per_step_ms,
        "node_other_threads_cpu_per_step_ms": per_step_ms(cpu["node"] - cpu["node_main_thread"]),
        "feed_cpu_fraction": cpu["feed"] / elapsed,
        **{f"probe_{qos}_cpu_fraction": cpu[f"probe_{qos}"] / elapsed for qos in PROBE_QOS},
        "node_step_rate_hz": counter("steps", diag2, diag3) / delivery_s
        if delivery_s > 0
        else math.nan,
        "node_overruns": int(counter("overruns", diag2, diag3)),
        "node_restarts": int(counter("restarts", diag0, diag3)),
        "windows": {
            "cpu": (t0, t1),
            "delivery": (d0, d1),
            "inputs": feed.published[inputs0:inputs1],
        },
    }


def _received(records: dict, windows: dict, rate_hz: float) -> dict:
    """Delivery and latency per probe in the delivery window (and the sensor_data probe's in the
    CPU window, beside the bare timers); input-to-output latency: wall time from an input's
    publication to the sensor_data probe's receipt of the first step stamped at or after it."""
    figures = {}
    for qos, record in records.items():
        for key, value in delivery(record, windows["delivery"], rate_hz).items():
            figures[f"{qos}_{key}"] = value
    stamps = records["sensor_data"][0]
    figures["missed_steps"] = missed_steps(
        stamps[(stamps >= windows["cpu"][0]) & (stamps < windows["delivery"][1])], rate_hz
    )  # both windows
    beside = delivery(records["sensor_data"], windows["cpu"], rate_hz)
    figures["sensor_data_p99_ms_beside_bare_timers"] = beside["p99_ms"]
    figures["sensor_data_delivered_beside_bare_timers"] = beside["delivered"]
    stamps, receipts = records["sensor_data"]
    order = np.argsort(stamps, kind="stable")
    stamps, receipts = stamps[order], receipts[order]
    inputs = np.array(windows["inputs"], np.int64)
    first = np.searchsorted(stamps, inputs)
    matched = first < len(stamps)
    p50, p99, top = percentiles_ms(receipts[first[matched]] - inputs[matched])
    figures.update(
        {
            "inputs_published": len(inputs),
            "input_to_output_p50_ms": p50,
            "input_to_output_p99_ms": p99,
            "input_to_output_max_ms": top,
        }
    )
    return figures


@contextlib.contextmanager
def _stopped_after(feed, processes: dict, stderr):
    """Close the feed, stop the processes and close the node's stderr file when the block ends; a
    RuntimeError in it gets the tail of that stderr."""
    try:
        yield
    except RuntimeError as exc:
        stderr.seek(0)
        raise RuntimeError(f"{exc}\n{stderr.read()[-2000:]}") from None
    finally:
        feed.close()
        stop_processes(processes.values())
        stderr.close()


def memory_run(bag: str, warm_up_s: float, duration_s: float) -> dict:
    """The node (`lugre-tire node`, default parameters) in real time on the inputs of bag played
    again and again (`lugre-tire play --loop`), each a process on a private ROS domain: the node's
    memory (memory_status) after warm_up_s of input and duration_s later, and its steps,
    restarts and overruns (from /diagnostics) in between."""
    domain_id = private_domain_id()
    env = ros_environment(domain_id)
    cli = [sys.executable, "-m", "lugre_tire_ros.cli"]
    with tempfile.TemporaryDirectory(prefix="lugre_tire_bench_") as tmp:
        stderr = Path(tmp, "node.stderr").open("w+")
        processes = {
            "node": start_process(
                [*cli, "node"], env=env, stdout=subprocess.DEVNULL, stderr=stderr
            )
        }
        node = processes["node"]
        feed = _Feed(domain_id, None)
        with _stopped_after(feed, processes, stderr):
            wait_until(lambda: feed.diagnostics, "the node's /diagnostics", processes)
            # The player waits (up to the same deadline) for the node's
            # subscriptions before playing.
            processes["player"] = start_process(
                [*cli, "play", bag, "--loop", "--wait-for-subscribers", f"{STARTUP_TIMEOUT_S:g}"],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            wait_until(
                lambda: feed.diagnostics.get("state") == "running",
                "the node running on the played bag",
                processes,
            )
            time.sleep(warm_up_s)
            start, diagnostics0, began = (
                memory_status(node.pid),
                dict(feed.diagnostics),
                time.perf_counter(),
            )
            time.sleep(duration_s)
            end, diagnostics1 = memory_status(node.pid), dict(feed.diagnostics)
            if any(process.poll() is not None for process in processes.values()):
                raise RuntimeError("the node or the player exited during the run")
    counts = {
        key: int(float(diagnostics1.get(key, 0)) - float(diagnostics0.get(key, 0)))
        for key in ("steps", "restarts", "overruns")
    }
    return {
        "start": start,
        "end": end,
        "seconds": time.perf_counter() - began,
        "runs": f"{counts['steps']} steps, {counts['restarts']} restarts, {counts['overruns']} "
        f"overruns (node state {diagnostics1.get('state')})",
        "records": "-",
    }


def format_result(result: dict) -> str:
    """The figures as aligned "name  value" lines."""
    width = max(map(len, result))
    return "\n".join(
        f"{key:<{width}}  {value:.4g}" if isinstance(value, float) else f"{key:<{width}}  {value}"
        for key, value in result.items()
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.node", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--duration", type=float, default=30.0, help="measured window, s")
    parser.add_argument(
        "--rate", type=float, default=1000.0, help="rate_hz of the node and the bare timers, Hz"
    )
    parser.add_argument(
        "--step-batch", type=int, help="the node's step_batch (default: the node's default)"
    )
    parser.add_argument(
        "--feed-hz", type=float, default=FEED_HZ, help=f"input rate, Hz (default {FEED_HZ:g})"
    )
    parser.add_argument(
        "--mode", choices=("wheel", "vehicle"), default="wheel", help="the node's mode"
    )
    parser.add_argument("--bare-timer", type=float, metavar="RATE_HZ", help=argparse.SUPPRESS)
    parser.add_argument(
        "--executor", choices=("default", "node"), default="default", help=argparse.SUPPRESS
    )
    parser.add_argument("--probe", choices=PROBE_QOS, help=argparse.SUPPRESS)
    parser.add_argument("--topic", default="tire_force", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.bare_timer:
        bare_timer(args.bare_timer, args.executor)
    elif args.probe:
        probe(args.probe, args.topic, args.out)
    else:
        run(args.duration, args.rate, args.step_batch, args.feed_hz, mode=args.mode)
    return 0


if __name__ == "__main__":
    sys.exit(main())
