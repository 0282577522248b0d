"""Road friction level theta: in every model, and estimated online (the distributed
solver as the plant)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import friction_plant as plant
from lugre_tire_ros import params as schema
from lugre_tire_ros.api.simulate import simulate_friction_level
from lugre_tire_ros.estimator import NS, InputSamples, TireForceEstimator
from lugre_tire_ros.model import TireInputs
from third_party import RAV4_MINUTE, needs_rav4_minute


@pytest.mark.parametrize("model", ["exact", "kappa", "kappa_ss", "distributed"])
def test_friction_level_scales_the_sliding_force_of_every_model_at_run_time(model):
    """At high slip the force is theta g Fn + sigma2 v_r Fn (saturated bristles); a
    change of friction_level takes effect at the next step, without a reset (a transient,
    then the new level)."""
    p = schema.validate({"model": model})
    estimator = TireForceEstimator(p)
    estimator.hold_spin(10.0 / p["wheel_radius"])
    estimator.hold_velocity(20.0, 0.0)
    estimator.start(0)
    before = [estimator.tick().forces[0, 0] for _ in range(300)][-1]
    assert estimator.reconfigure({"friction_level": 0.6}) == "next step"
    after = [estimator.tick().forces[0, 0] for _ in range(300)]
    viscous = -p["normal_force"] * p["sigma2"][0] * 10.0
    assert (after[-1] - viscous) / (before - viscous) == pytest.approx(0.6, rel=0.01)
    assert after[0] != pytest.approx(after[-1], rel=0.01)  # no reset: the state carries over


def tracking_log():
    p = schema.validate({"estimate_friction": True})
    t, omega, vx = plant.braking(duration=2.0, slip=0.08)
    table, forces = plant.wheel_log(p, t, omega, vx, theta_changes=[(1.0, 0.6)], seed=1)
    return p, table, forces


def test_a_dry_to_wet_step_while_braking_is_tracked_within_5_percent_in_0_3_s():
    p, table, _ = tracking_log()
    t, forces, level = simulate_friction_level(p, table)
    theta, std = level["friction_level"], level["friction_level_std"]
    dry, wet = (t >= 0.5) & (t < 1.0), t >= 1.0
    assert np.max(np.abs(theta[dry] - 1.0)) < 0.02
    outside = np.flatnonzero(wet & (np.abs(theta - 0.6) > 0.05 * 0.6))
    settled = t[outside[-1] + 1] - 1.0
    print(f"tracked within 5 % {settled:.3f} s after the step; std {std[-1]:.4f}")
    assert settled == pytest.approx(0.080, abs=5e-4)  # doc/friction.md's figure (target 0.3 s)
    assert np.all(std > 0.0)


def test_free_rolling_holds_the_estimate_and_its_standard_deviation_grows():
    p = schema.validate({"estimate_friction": True})
    t, omega, vx = plant.brake_then_roll(braking_s=0.6, rolling_s=1.5)
    table, _ = plant.wheel_log(dict(p, friction_level=0.8), t, omega, vx, seed=2)
    t, _, level = simulate_friction_level(p, table)
    theta, std = level["friction_level"], level["friction_level_std"]
    rolling = t >= 0.8
    assert abs(theta[np.flatnonzero(rolling)[0]] - 0.8) < 0.04  # learnt while braking
    drift = np.abs(theta[rolling] - theta[rolling][0]).max() / (t[rolling][-1] - t[rolling][0])
    print(
        f"drift while free rolling {drift / theta[rolling][0] * 100:.3f} %/s; std "
        f"{std[rolling][0]:.4f} -> {std[rolling][-1]:.4f}"
    )
    # doc/friction.md's figures: drift 0.000 %/s (target 2 %), the std from 0.080 to 0.242
    assert drift <= 5e-6 * theta[rolling][0]
    assert np.all(np.diff(std[rolling]) >= 0.0)
    assert (std[rolling][0], std[rolling][-1]) == pytest.approx((0.080, 0.242), abs=5e-4)


def node_feed_estimates(p: dict, t: np.ndarray, omega, vx, torque, seed: int):
    """The estimates (stamps, LevelEstimate) of the node's FrictionLevelFeed over held samples at
    the steps t (s), the steps handed over in groups of 1 to 7 as late timer ticks and input
    callbacks make them, the main estimator stepped with them and given each new estimate."""
    from lugre_tire_ros.identification.level import FrictionLevelFeed, apply_estimate

    estimator = TireForceEstimator(p)
    feed = FrictionLevelFeed(estimator)
    estimator.hold_spin(omega[0])
    estimator.hold_velocity(vx[0], 0.0)
    estimator.start(0)
    feed.start(estimator.inputs())
    rng, first, out = np.random.default_rng(seed), 0, []
    while first < len(t):
        group = range(first, min(len(t), first + int(rng.integers(1, 8))))
        for k in group:
            estimator.hold_spin(omega[k])
            estimator.hold_velocity(vx[k], 0.0)
            feed.hold_torque(torque[k])
            samples = estimator.advance_to(int(round(t[k] * NS)), inclusive=True)
            feed.hold_steps([sample.stamp_ns for sample in samples], estimator.inputs(), None)
        out += feed.update()
        apply_estimate(estimator, feed.tracker)
        first = group.stop
    return out


@pytest.mark.parametrize("lowpass_hz", [0.0, 50.0])
def test_the_node_feed_gives_the_offline_estimate_however_the_steps_are_grouped(lowpass_hz):
    """The estimate depends on the held inputs and signals of the steps only, not on when the
    node computes them: the feed, given the dry->wet log's steps in groups, gives
    run_tracked's estimates (with input_lowpass_hz to rounding: the node low-passes step by
    step, replay per series)."""
    from lugre_tire_ros.identification.level import (
        FrictionLevelTracker,
        run_tracked,
        wheel_measurement,
        wheel_signals,
    )

    p, table, _ = tracking_log()
    p = dict(p, input_lowpass_hz=lowpass_hz)
    estimator = TireForceEstimator(p)
    stamps = np.round(table.t * NS).astype(np.int64)
    _, rows, series = estimator.held_series(InputSamples(stamps, table.omega, table.vx, table.vy))
    applied, momentum = wheel_signals(p, table.extra["torque"][rows], table.omega[rows])
    *_, offline = run_tracked(
        estimator, FrictionLevelTracker(p, 1, wheel_measurement), series, applied, momentum
    )
    for seed in (0, 1):
        online = node_feed_estimates(
            p, table.t, table.omega, table.vx, table.extra["torque"], seed
        )
        assert [stamp for stamp, _ in online] == [int(stamps[e.step]) for e in offline]
        if lowpass_hz == 0.0:
            assert [estimate for _, estimate in online] == offline
        for field in ("theta", "std", "excitation"):
            np.testing.assert_allclose(
                [getattr(e, field) for _, e in online],
                [getattr(e, field) for e in offline],
                rtol=1e-9,
            )
    assert len(offline) == 200 and offline[-1].theta == pytest.approx(0.6, rel=0.02)


def test_at_200_hz_the_estimate_settles_at_the_road_level_instead_of_cycling():
    """Braking at 10 % slip at 200 Hz (the node test's conditions: 2-step blocks): with the
    model's own theta steps in the linearisation, the estimate cycled between 0.865 and
    0.933 here (road 0.7)."""
    p = schema.validate({"rate_hz": 200.0, "estimate_friction": True})
    road = TireForceEstimator(dict(p, friction_level=0.7))
    road.hold_spin(60.0)
    road.hold_velocity(20.0, 0.0)
    road.start(0)
    torque = p["wheel_radius"] * road.tick().forces[0, 0]  # holds omega constant on the road
    t = np.arange(400) / p["rate_hz"]
    estimates = [
        e
        for _, e in node_feed_estimates(
            p, t, np.full_like(t, 60.0), np.full_like(t, 20.0), np.full_like(t, torque), seed=2
        )
    ]
    late = np.array([e.theta for e in estimates[len(estimates) // 2 :]])
    assert (
        np.abs(late - 0.7).max() < 0.001 * 0.7
        and estimates[-1].excitation > p["friction_min_excitation"]
    )


def write_wheel_bag(path, table) -> None:
    """A wheel-mode bag of the table: joint_states, wheel_velocity and wheel_torque at every
    row."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    import cdr_messages as cdr
    from lugre_tire_ros.bag import BagWriter

    t0 = 1_700_000_000 * NS
    with BagWriter(path) as writer:
        for t, omega, vx, torque in zip(table.t, table.omega, table.vx, table.extra["torque"]):
            stamp = t0 + int(round(t * NS))
            writer.write(
                "/joint_states",
                "sensor_msgs/msg/JointState",
                cdr.joint_state(stamp, ["wheel"], velocity=[omega]),
                stamp,
            )
            writer.write(
                "/wheel_velocity",
                "geometry_msgs/msg/TwistStamped",
                cdr.stamped_vectors(stamp, "wheel", (vx, 0.0, 0.0, 0.0, 0.0, 0.0)),
                stamp,
            )
            writer.write(
                "/wheel_torque",
                "std_msgs/msg/Float64",
                serialize_message(Float64(data=torque)),
                stamp,
            )


@pytest.mark.parametrize("lowpass_hz", [0.0, 50.0])
def test_replay_and_simulate_give_the_same_estimate_and_replay_writes_friction_level(
    tmp_path, lowpass_hz
):
    """Also with input_lowpass_hz: the model's inputs are low-passed, the wheel's momentum J
    omega / r is the measured spin's in both (as in the node's feed)."""
    from lugre_tire_ros import cli
    from lugre_tire_ros.bag import open_bag

    p = schema.validate({"estimate_friction": True, "input_lowpass_hz": lowpass_hz})
    t, omega, vx = plant.braking(duration=0.6, slip=0.08)
    table, _ = plant.wheel_log(dict(p, friction_level=0.8), t, omega, vx, seed=3)
    write_wheel_bag(tmp_path / "in.mcap", table)
    (tmp_path / "p.yaml").write_text(
        "lugre_tire:\n  ros__parameters:\n    estimate_friction: true\n"
        f"    input_lowpass_hz: {lowpass_hz!r}\n"
    )
    assert (
        cli.main(
            [
                "replay",
                str(tmp_path / "in.mcap"),
                "-o",
                str(tmp_path / "out.mcap"),
                "--params",
                str(tmp_path / "p.yaml"),
                "--csv",
                str(tmp_path / "out.csv"),
            ]
        )
        == 0
    )
    replayed = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True)
    assert replayed.dtype.names == ("t", "fx", "fy", "mz", "friction_level", "friction_level_std")
    _, forces, level = simulate_friction_level(p, table)
    np.testing.assert_allclose(replayed["friction_level"], level["friction_level"], rtol=1e-12)
    np.testing.assert_allclose(replayed["fx"], forces[:, 0], rtol=1e-9, atol=1e-9)
    assert replayed["friction_level"][-1] == pytest.approx(0.8, rel=0.03)
    reader = open_bag(tmp_path / "out.mcap")
    messages = [reader.deserialize(m) for m in reader.messages(["/friction_level"])]
    assert len(messages) == int(round(0.6 / p["friction_update_period"]))  # one per update block
    last = messages[-1]
    assert (
        last.vector.x == pytest.approx(replayed["friction_level"][-1], rel=0.05)
        and last.vector.y > 0.0
    )
    assert last.header.frame_id == "wheel" and last.vector.z > p["friction_min_excitation"]


WHEEL_JOINTS = ["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"]


def braking_deceleration(
    p: dict, theta: float = 0.8, slip: float = 0.08, speed: float = 20.0
) -> float:
    """a_x (m/s^2) of a car braked at `slip` on all four wheels on a road at theta: the summed tire
    forces over the mass, with the load transfer that deceleration gives (to a fixed point)."""
    from lugre_tire_ros.inputs import make_estimator, output_values

    ax = 0.0
    for _ in range(5):
        estimator, _, vehicle = make_estimator(dict(p, friction_level=theta))
        vehicle.hold_wheel_speeds([speed * (1.0 - slip) / p["wheel_radius"]] * 4)
        vehicle.hold_body_twist(speed, 0.0, 0.0)
        vehicle.hold_acceleration(ax, 0.0)
        estimator.start(0)
        ax = output_values(estimator.tick().forces, vehicle)[4, 0] / p["mass"]
    return ax


def braking_car_messages(
    p: dict, ax: float, slip: float = 0.08, duration: float = 1.0, rate_hz: float = 500.0
):
    """[(log ns, topic, message)] of a car braked at `slip`, its acceleration ax on the topic of
    p's acceleration_source: imu (sensor_msgs/Imu) or topics (acceleration_x, Float64) at a
    constant 20 m/s, or twist: the body twist itself decelerating at ax."""
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState

    source, out = p["acceleration_source"], []
    for k in range(int(round(duration * rate_hz))):
        stamp = 1_700_000_000 * NS + int(round(k * NS / rate_hz))
        speed = 20.0 + (ax * k / rate_hz if source == "twist" else 0.0)
        out.append(
            (
                stamp,
                "/joint_states",
                JointState(
                    name=WHEEL_JOINTS, velocity=[speed * (1.0 - slip) / p["wheel_radius"]] * 4
                ),
            )
        )
        twist = TwistStamped()
        twist.header.frame_id, twist.twist.linear.x = "base_link", speed
        out.append((stamp, "/body_twist", twist))
        if source == "imu":
            imu = Imu()
            imu.linear_acceleration.x = ax
            out.append((stamp, "/imu", imu))
        if source == "topics":
            from std_msgs.msg import Float64

            out.append((stamp, "/acceleration_x", Float64(data=ax)))
    return out


def node_routes_estimate(p: dict, messages):
    """theta (the last estimate) of the node's wiring over the messages: each read and held by its
    route after the steps due before its receipt (as TireForceNode._accept), the steps handed to
    the FrictionLevelFeed, which reads the vehicle adapter's held acceleration."""
    from lugre_tire_ros.identification.level import FrictionLevelFeed, apply_estimate
    from lugre_tire_ros.inputs import friction_routes, make_estimator

    estimator, routes, vehicle = make_estimator(p)
    feed = FrictionLevelFeed(estimator, vehicle)
    routes = {"/" + route.topic: route for route in friction_routes(routes, feed)}

    def emit(samples):
        if samples:
            feed.hold_steps(
                [sample.stamp_ns for sample in samples], estimator.inputs(), vehicle.steer.copy()
            )
        feed.update()
        apply_estimate(estimator, feed.tracker)

    for stamp, topic, message in messages:
        emit(estimator.advance_to(stamp))
        value, problem = routes[topic].read(message)
        assert problem is None
        routes[topic].hold(value, stamp)
        if not estimator.running and estimator.ready:
            estimator.start(stamp)
            feed.start(estimator.inputs())
    emit(estimator.advance_to(messages[-1][0], inclusive=True))
    return feed.tracker.last


@pytest.mark.parametrize("source, tolerance", [("imu", 0.01), ("topics", 0.01), ("twist", 0.03)])
def test_vehicle_mode_estimates_theta_from_every_acceleration_source_in_replay_and_in_the_node(
    tmp_path, source, tolerance
):
    """Four wheels braked at 8 % slip on a road at theta 0.8, the body acceleration the summed tire
    forces / mass (with the load transfer it gives) from the IMU, from a Float64 topic, or as the
    twist's own deceleration: replay's estimate and the node's wiring (routes, feed) both find 0.8.
    (twist: the speed falls 20 -> 13 m/s while the acceleration stays that of 20 m/s, and the
    derivative is low-passed: 3 %.)"""
    from rclpy.serialization import serialize_message

    from lugre_tire_ros.api.replay import replay
    from lugre_tire_ros.bag import BagWriter, open_bag
    from lugre_tire_ros.bag.typesupport import type_name_of

    p = schema.validate(
        {
            "mode": "vehicle",
            "acceleration_source": source,
            "estimate_friction": True,
            "steering_source": "none",
            "accel_filter_hz": 50.0,
        }
    )
    ax = braking_deceleration(p)
    messages = braking_car_messages(p, ax)
    with BagWriter(tmp_path / "in.mcap") as writer:
        for stamp, topic, message in messages:
            writer.write(topic, type_name_of(message), serialize_message(message), stamp)
    result = replay(open_bag(tmp_path / "in.mcap"), p, tmp_path / "out.mcap")
    theta = result.friction_level["friction_level"]
    node = node_routes_estimate(p, messages)
    print(f"{source}: replay theta {theta[-1]:.4f}, node {node.theta:.4f} (road 0.8)")
    assert ax < -5.0 and theta[-1] == pytest.approx(0.8, rel=tolerance)
    assert (
        node.theta == pytest.approx(theta[-1], rel=1e-6)
        and node.excitation > p["friction_min_excitation"]
    )
    if source != "twist":
        # the model runs at the estimate
        assert result.forces[-1, 4, 0] == pytest.approx(p["mass"] * ax, rel=0.01)
    reader = open_bag(tmp_path / "out.mcap")
    last = reader.deserialize(list(reader.messages(["/friction_level"]))[-1])
    assert last.header.frame_id == "base_link" and last.vector.z > p["friction_min_excitation"]


def test_a_series_tracked_in_parts_gives_what_the_whole_gives():
    """run_tracked continues across calls (a streaming replay's blocks): pieces end at
    the update blocks."""
    from lugre_tire_ros.identification.level import (
        FrictionLevelTracker,
        run_tracked,
        wheel_measurement,
        wheel_signals,
    )

    p = schema.validate({"estimate_friction": True})
    t, omega, vx = plant.braking(duration=0.5, slip=0.08)
    forces = TireForceEstimator(dict(p, friction_level=0.8)).run_series(
        np.round(t * NS).astype(np.int64), omega, vx, np.zeros_like(t)
    )[1][:, 0]
    torque = plant.wheel_torque(p, t, omega, forces[:, 0])
    runs = []
    for cuts in ([], [137, 512 - 1, 512]):
        estimator = TireForceEstimator(p)
        _, rows, series = estimator.held_series(
            InputSamples(np.round(t * NS).astype(np.int64), omega, vx, np.zeros_like(t))
        )
        applied, momentum = wheel_signals(p, torque[rows], omega[rows])
        tracker = FrictionLevelTracker(p, 1, wheel_measurement)
        parts = []
        for start, end in zip([0, *cuts], [*cuts, len(t)]):
            piece = TireInputs(
                *(
                    getattr(series, name)[start:end]
                    for name in ("omega", "vx", "vy", "normal_force")
                )
            )
            parts.append(
                run_tracked(estimator, tracker, piece, applied[start:end], momentum[start:end])
            )
        runs.append([np.concatenate([part[k] for part in parts]) for k in range(3)])
    for whole, pieces in zip(*runs):
        # the model runs: equal to rounding
        np.testing.assert_allclose(whole, pieces, rtol=1e-9, atol=1e-9)
    assert runs[0][1][-1] == pytest.approx(0.8, rel=0.01)


@needs_rav4_minute
def test_the_rav4_minute_runs_through_vehicle_mode_with_the_estimate_on(tmp_path):
    from lugre_tire_ros.api.params_file import load_params
    from lugre_tire_ros.api.replay import replay
    from lugre_tire_ros.bag import open_bag

    root = Path(__file__).resolve().parents[1]
    p = load_params(
        str(root / "config" / "rav4_2018.yaml"),
        {"acceleration_source": "imu", "estimate_friction": True},
    )
    remaps = {
        "/vehicle/wheel_speeds": "/joint_states",
        "/vehicle/twist": "/body_twist",
        "/vehicle/steering_wheel_angle": "/steering_wheel_angle",
    }
    result = replay(open_bag(RAV4_MINUTE), p, tmp_path / "out.mcap", remaps, duration=2.0)
    theta = result.friction_level["friction_level"]
    assert len(theta) == result.steps > 1900
    assert np.all(np.isfinite(theta)) and np.all((theta > 0.0) & (theta <= 2.0))
    assert np.all(result.friction_level["friction_level_std"] > 0.0)


def test_simulate_writes_the_estimate_columns_and_needs_a_torque_column(tmp_path):
    import subprocess
    import sys

    p = schema.validate({"estimate_friction": True})
    t, omega, vx = plant.braking(duration=0.3, slip=0.08)
    forces = TireForceEstimator(dict(p, friction_level=0.8)).run_series(
        np.round(t * NS).astype(np.int64), omega, vx, np.zeros_like(t)
    )[1][:, 0]
    torque = plant.wheel_torque(p, t, omega, forces[:, 0])
    np.savetxt(
        tmp_path / "in.csv",
        np.column_stack([t, omega, vx, np.zeros_like(t), torque]),
        delimiter=",",
        header="t,omega,vx,vy,torque",
        comments="",
        fmt="%.17g",
    )
    (tmp_path / "p.yaml").write_text(
        "lugre_tire:\n  ros__parameters:\n    estimate_friction: true\n"
    )

    def simulate(source):
        return subprocess.run(
            [
                sys.executable,
                "-m",
                "lugre_tire_ros.cli",
                "simulate",
                "--params",
                str(tmp_path / "p.yaml"),
                "--input",
                str(source),
                "--output",
                str(tmp_path / "out.csv"),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )

    assert simulate(tmp_path / "in.csv").returncode == 0
    out = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True)
    assert out.dtype.names == ("t", "fx", "fy", "mz", "friction_level", "friction_level_std")
    assert out["friction_level"][0] == 1.0 and out["friction_level"][-1] == pytest.approx(
        0.8, rel=0.02
    )
    (tmp_path / "out.csv").unlink()
    np.savetxt(
        tmp_path / "no_torque.csv",
        np.column_stack([t, omega, vx, np.zeros_like(t)]),
        delimiter=",",
        header="t,omega,vx,vy",
        comments="",
        fmt="%.17g",
    )
    failed = simulate(tmp_path / "no_torque.csv")
    assert (
        failed.returncode == 2
        and "'torque' column" in failed.stderr
        and len(failed.stderr.splitlines()) == 1
    )
    assert not (tmp_path / "out.csv").exists()
