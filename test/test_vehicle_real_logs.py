"""Vehicle mode on synthetic logs with the defects of real ones: 25 Hz held jumps, wheel-speed
offsets, standstill noise, Float64 steering and accelerations, a steering zero offset, a
partial accelerometer and per-axle radii (issues: real logs, steering offset)."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from lugre_tire_ros import cli, model, params
from lugre_tire_ros.api.replay import replay
from lugre_tire_ros.bag import BagWriter, open_bag
from lugre_tire_ros.estimator import (
    NS,
    InputSamples,
    LinearHold,
    TireForceEstimator,
    low_passed,
)
from lugre_tire_ros.inputs import make_estimator
from lugre_tire_ros.vehicle.adapter import geometry_from_params
from lugre_tire_ros.vehicle.kinematics import steering_from_road_wheel_angle
from lugre_tire_ros.vehicle.loads import G, normal_loads

RATE = 25.0  # Hz, the logs' sampling
T0 = 1_000_000_000  # ns, log start


def bristle_excess(p: dict, stamps, omega, vx, vy, normal_force, forces) -> float:
    """max over steps and tires of |F - sigma2 v_r Fn| / (theta mu_s Fn)
    (1 = on the friction bound)."""
    law = model.FrictionLaw.from_params(p)
    inputs = model.TireInputs(*(np.ravel(a) for a in (omega, vx, vy, normal_force)))
    kin = model.Kinematics.of(law, inputs, float(np.mean(p["wheel_radius"])))
    bristle = forces.reshape(-1, 3)[:, :2] - law.sigma2 * kin.vr * inputs.normal_force[:, None]
    return float(
        np.max(np.hypot(*bristle.T) / (law.friction_level * law.mu_s * inputs.normal_force))
    )


def held_jump(hold: str):
    """One tire at vx = 15.8 m/s, 25 Hz wheel-speed samples; one sample jumps to 20.95 m/s."""
    p = params.validate({"input_hold": hold})
    t = np.arange(0.0, 0.6, 1.0 / RATE)
    speed = np.full(len(t), 15.8)
    speed[8] = 20.95
    stamps = T0 + np.round(t * NS).astype(np.int64)
    estimator = TireForceEstimator(p)
    steps, forces, _ = estimator.run_series(
        stamps, speed / p["wheel_radius"], np.full(len(t), 15.8), np.zeros(len(t))
    )
    if hold == "linear":
        hold = LinearHold(stamps[0], speed[0])
        hold.add(stamps, speed[:, None])
        return p, steps, forces, hold.at(steps)[:, 0] / p["wheel_radius"]
    rows = np.searchsorted(stamps, steps, side="right") - 1
    return p, steps, forces, speed[rows] / p["wheel_radius"]


def test_the_cause_of_weight_sized_forces_is_the_damping_term():
    """The model's own output (no bound) after a held 25 Hz jump: sigma1 dz/dt ~ sigma1 dv_r, ~5x
    the friction bound for a 5 m/s step (the 26.8 kN of the racing log); the kernel's bound (on in
    the estimator) puts the bristle force exactly on mu_s Fn."""
    p = params.validate({})
    tire = model.build(p)
    before = model.TireInputs.of(15.8 / 0.3, 15.8, 0.0, 4000.0)
    after = model.TireInputs.of(20.95 / 0.3, 15.8, 0.0, 4000.0)
    tire.initialize(before)
    tire.step(before)
    raw = tire.output(after)[0, 0]
    assert raw > 4.0 * p["mu_s"] * 4000.0
    assert raw == pytest.approx(4000.0 * p["sigma1"][0] * 5.15, rel=0.05)
    tire.bounded = True
    bounded = tire.output(after)
    assert abs(bounded[0, 0] - p["sigma2"][0] * 5.15 * 4000.0) == pytest.approx(
        p["mu_s"] * 4000.0, rel=1e-12
    )


@pytest.mark.parametrize("hold", ["zoh", "linear"])
def test_a_held_jump_at_25_hz_stays_within_the_friction_bound(hold):
    p, steps, forces, omega = held_jump(hold)
    assert bristle_excess(p, steps, omega, 15.8, 0.0, 4000.0, forces) <= 1.0 + 1e-12
    assert np.max(np.abs(forces[..., 0])) <= (p["mu_s"] + p["sigma2"][0] * 5.15) * 4000.0 + 1e-9


def test_linear_input_hold_interpolates_between_samples_and_softens_the_jump():
    _, steps_zoh, zoh, _ = held_jump("zoh")
    p, steps, linear, _ = held_jump("linear")
    np.testing.assert_array_equal(steps, steps_zoh)
    estimator = TireForceEstimator(dict(p, rate_hz=1000.0))
    stamps = T0 + np.array([0, 40, 80]) * 1_000_000
    _, _, series = estimator.held_series(
        InputSamples(stamps, [10.0, 20.0, 20.0], [1.0, 1.0, 3.0], [0.0, 0.0, 0.0])
    )
    np.testing.assert_allclose(
        series.omega[[0, 10, 20, 40, 60]], [[10.0], [12.5], [15.0], [20.0], [20.0]]
    )
    np.testing.assert_allclose(series.vx[[0, 40, 60, 80]], [[1.0], [1.0], [2.0], [3.0]])
    # the jump ramps over 40 ms each way: the force peak is below the zoh step's
    assert np.max(np.abs(linear[..., 0])) < np.max(np.abs(zoh[..., 0]))


def test_any_input_gives_no_force_beyond_the_friction_bound_plus_viscous():
    rng = np.random.default_rng(7)
    p = params.validate({"rate_hz": 500.0})
    t = np.arange(0.0, 1.0, 0.01)
    omega = rng.uniform(-5.0, 80.0, len(t)) * rng.integers(0, 2, len(t))
    vx, vy = rng.uniform(-2.0, 25.0, len(t)), rng.uniform(-3.0, 3.0, len(t))
    load = rng.uniform(500.0, 8000.0, len(t))
    stamps = T0 + np.round(t * NS).astype(np.int64)
    steps, forces, _ = TireForceEstimator(p).run_series(stamps, omega, vx, vy, load)
    rows = np.searchsorted(stamps, steps, side="right") - 1
    assert (
        bristle_excess(p, steps, omega[rows], vx[rows], vy[rows], load[rows], forces)
        <= 1.0 + 1e-12
    )


def write_log(path, t, speeds, twist, topics: dict | None = None):
    """A vehicle log: wheel_speeds (m/s) and twist at 25 Hz,
    plus Float64 / Imu topics {name: (T,) or (T, 2)}."""
    with BagWriter(path) as writer:
        for k, time_s in enumerate(t):
            stamp = T0 + int(round(time_s * NS))
            writer.write_message(
                "/joint_states",
                JointState(
                    name=["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"],
                    velocity=[float(v) for v in speeds[k]],
                ),
                stamp,
            )
            message = TwistStamped()
            message.twist.linear.x, message.twist.linear.y, message.twist.angular.z = (
                float(v) for v in twist[k]
            )
            writer.write_message("/body_twist", message, stamp + 1_000_000)
            for j, (name, values) in enumerate((topics or {}).items()):
                if name == "/imu":
                    imu = Imu()
                    imu.linear_acceleration.x, imu.linear_acceleration.y = (
                        float(v) for v in values[k]
                    )
                    writer.write_message(name, imu, stamp + 2_000_000 + j)
                else:
                    writer.write_message(
                        name, Float64(data=float(values[k])), stamp + 2_000_000 + j
                    )
    return path


def vehicle_params(**overrides):
    return params.validate(
        dict(
            {
                "mode": "vehicle",
                "wheel_speed_unit": "m/s",
                "rate_hz": 250.0,
                "steering_source": "none",
            },
            **overrides,
        )
    )


def test_standstill_with_mm_per_s_noise_stays_within_5_percent_of_the_load():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 10.0, 1.0 / RATE)
    twist = np.column_stack(
        [
            0.005 * rng.standard_normal(len(t)),
            0.005 * rng.standard_normal(len(t)),
            0.001 * rng.standard_normal(len(t)),
        ]
    )
    estimator, routes, vehicle = make_estimator(vehicle_params())
    stamps = T0 + np.round(t * NS).astype(np.int64)
    records = []
    for k, stamp in enumerate(stamps):
        vehicle.hold_wheel_speeds(np.zeros(4))
        vehicle.hold_body_twist(*twist[k], int(stamp))
        u = estimator.inputs()
        records.append((u.omega, u.vx, u.vy, u.normal_force))
    omega, vx, vy, load = (np.array(column) for column in zip(*records))
    steps, forces, _ = estimator.run_series(stamps, omega, vx, vy, load)
    magnitude = np.hypot(forces[..., 0], forces[..., 1])
    assert steps[-1] - steps[0] >= 9.9 * NS
    assert np.max(magnitude / load[0]) <= 0.05
    # the paper's model (standstill_speed 0) winds up to the friction limit on the
    # same noise (first 2 s)
    paper = TireForceEstimator(dict(estimator.params, standstill_speed=0.0), n=4)
    _, forces, _ = paper.run_series(stamps[:50], omega[:50], vx[:50], vy[:50], load[:50])
    assert np.max(np.hypot(forces[..., 0], forces[..., 1]) / load[0]) > 0.5


def straight_log(tmp_path, seconds=20.0, offset=1.015, name="log.mcap"):
    """Straight driving at 20 m/s, with a 2 m/s^2 acceleration for 3 s;
    wheel speeds read +1.5 %."""
    t = np.arange(0.0, seconds, 1.0 / RATE)
    vx = 20.0 + np.clip(t - 5.0, 0.0, 3.0) * 2.0
    return write_log(
        tmp_path / name,
        t,
        np.outer(vx * offset, np.ones(4)),
        np.column_stack([vx, np.zeros(len(t)), np.zeros(len(t))]),
    )


def write_params(path, values: dict):
    import yaml

    path.write_text(yaml.safe_dump({"lugre_tire": {"ros__parameters": values}}))
    return path


def test_calibrate_finds_a_wheel_speed_offset_and_removes_its_force_bias(tmp_path, capsys):
    log = straight_log(tmp_path)
    base = {
        "mode": "vehicle",
        "wheel_speed_unit": "m/s",
        "rate_hz": 250.0,
        "steering_source": "none",
    }
    source = write_params(tmp_path / "p.yaml", base)
    target = tmp_path / "p_calibrated.yaml"
    assert cli.main(["calibrate", str(log), "--params", str(source), "-o", str(target)]) == 0
    printed = capsys.readouterr().out
    assert "wheel_speed_scale" in printed and "±" in printed
    calibrated = params.load_file(target)
    np.testing.assert_allclose(calibrated["wheel_speed_scale"], 1.0 / 1.015, atol=2e-6)
    biased = replay(open_bag(log), vehicle_params(), duration=4.0)
    fixed = replay(open_bag(log), calibrated, duration=4.0)
    assert np.mean(biased.forces[:, 4, 0]) > 1000.0  # +1.5 % reads as traction: over 1 kN
    assert np.max(np.abs(fixed.forces[:, 4, 0])) < 1.0


def test_calibrate_says_when_the_log_has_too_little_free_rolling(tmp_path, capsys):
    log = straight_log(tmp_path, seconds=1.0)
    source = write_params(tmp_path / "p.yaml", {"mode": "vehicle", "wheel_speed_unit": "m/s"})
    assert (
        cli.main(
            ["calibrate", str(log), "--params", str(source), "-o", str(tmp_path / "out.yaml")]
        )
        == 2
    )
    captured = capsys.readouterr()
    assert "too little free rolling" in captured.out and "nothing written" in captured.err
    assert not (tmp_path / "out.yaml").exists()


def steering_log(tmp_path, name, steering_topic, steering, topics=None):
    t = np.arange(0.0, 1.0, 1.0 / RATE)
    twist = np.column_stack([np.full(len(t), 20.0), np.zeros(len(t)), np.full(len(t), 0.1)])
    return write_log(
        tmp_path / name,
        t,
        np.full((len(t), 4), 20.0),
        twist,
        dict({steering_topic: np.broadcast_to(steering, t.shape)}, **(topics or {})),
    )


def test_a_steering_zero_offset_is_removed_exactly(tmp_path):
    clean = steering_log(tmp_path, "clean.mcap", "/steering_wheel_angle", 0.3)
    shifted = steering_log(tmp_path, "shifted.mcap", "/steering_wheel_angle", 0.3 + 0.19)
    p = vehicle_params(steering_source="steering_wheel")
    expected = replay(open_bag(clean), p).forces
    got = replay(open_bag(shifted), dict(p, steering_offset=0.19)).forces
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    assert np.max(np.abs(replay(open_bag(shifted), p).forces - expected)) > 100.0


def test_steering_offset_changes_at_run_time_without_a_reset():
    estimator, _, vehicle = make_estimator(vehicle_params(steering_source="steering_wheel"))
    vehicle.hold_wheel_speeds(np.full(4, 20.0))
    vehicle.hold_body_twist(20.0, 0.0, 0.0)
    vehicle.hold_steering_wheel_angle(0.2)
    estimator.start(0)
    estimator.advance_to(int(0.1 * NS))
    k = estimator.next_step_ns
    assert estimator.reconfigure({"steering_offset": 0.2}) == "next step"
    vehicle.reconfigure()
    np.testing.assert_allclose(vehicle.steer, 0.0, atol=1e-15)
    assert estimator.running and estimator.next_step_ns == k


def test_road_wheel_angle_is_split_by_ackermann_about_its_mean(tmp_path):
    geometry = geometry_from_params(vehicle_params())
    for angle in (-0.9, -0.2, 0.05, 0.5, 1.0):
        split = steering_from_road_wheel_angle(angle, geometry)
        assert 0.5 * (split[0] + split[1]) == pytest.approx(angle, abs=1e-12)
        assert abs(split[0]) > abs(split[1]) if angle > 0 else abs(split[1]) > abs(split[0])
    log = steering_log(tmp_path, "road.mcap", "/road_wheel_angle", 0.02)
    result = replay(open_bag(log), vehicle_params(steering_source="road_wheel"))
    assert result.inputs == 3 * 25 and np.all(result.forces[-1, :2, 1] > 0.0)


def test_float64_accelerations_equal_the_same_imu_and_an_unmeasured_axis_is_zero(tmp_path):
    t = np.arange(0.0, 1.0, 1.0 / RATE)
    accel = np.column_stack([-3.0 + 0 * t, 2.0 + 0 * t])
    topics = {"/acceleration_x": accel[:, 0], "/acceleration_y": accel[:, 1]}
    floats = steering_log(tmp_path, "floats.mcap", "/steering_wheel_angle", 0.1, topics)
    imu = steering_log(tmp_path, "imu.mcap", "/steering_wheel_angle", 0.1, {"/imu": accel})
    p = vehicle_params(steering_source="steering_wheel")
    by_floats = replay(open_bag(floats), dict(p, acceleration_source="topics")).forces
    by_imu = replay(open_bag(imu), dict(p, acceleration_source="imu")).forces
    np.testing.assert_allclose(by_floats, by_imu, rtol=0, atol=1e-9)
    static = replay(open_bag(imu), p).forces
    assert np.max(np.abs(by_imu - static)) > 10.0
    # a_y only: the x the IMU carries is ignored (taken as 0 for load transfer)
    estimator, routes, vehicle = make_estimator(
        dict(p, acceleration_source="imu", imu_axes="y_only")
    )
    vehicle.hold_wheel_speeds(np.full(4, 20.0))
    vehicle.hold_body_twist(20.0, 0.0, 0.0)
    route = next(r for r in routes if r.topic == "imu")
    message = Imu()
    message.linear_acceleration.x, message.linear_acceleration.y = 5.0, 2.0
    route.hold(route.read(message)[0], 0)
    np.testing.assert_allclose(
        estimator.inputs().normal_force, normal_loads(vehicle.geometry, 0.0, 2.0), rtol=1e-15
    )


def test_accelerations_derived_from_the_twist():
    p = vehicle_params(
        acceleration_source="twist", accel_filter_hz=5.0, reference_point=(-1.5, 0.0)
    )
    estimator, _, vehicle = make_estimator(p)
    for k in range(200):  # 8 s on a circle: vx 20 m/s, r 0.2 rad/s (at the rear axle)
        vehicle.hold_body_twist(20.0, -1.5 * 0.2, 0.2, T0 + k * 40_000_000)
    ax, ay = vehicle.acceleration  # the CG's (the rear axle's own has a_x = -r vy = 0.06)
    assert ax == pytest.approx(0.0, abs=1e-9) and ay == pytest.approx(0.2 * 20.0, abs=1e-9)
    vehicle.hold_wheel_speeds(np.full(4, 20.0))
    np.testing.assert_allclose(
        estimator.inputs().normal_force, normal_loads(vehicle.geometry, ax, ay), rtol=1e-12
    )
    straight = make_estimator(p)[2]
    for k in range(200):  # straight, speeding up at 1 m/s^2
        straight.hold_body_twist(20.0 + 0.04 * k, 0.0, 0.0, T0 + k * 40_000_000)
    assert straight.acceleration == pytest.approx((1.0, 0.0), abs=1e-9)


def test_front_and_rear_radii_in_rad_per_s():
    radii = (0.30, 0.30, 0.33, 0.33)
    estimator, _, vehicle = make_estimator(
        vehicle_params(wheel_speed_unit="rad/s", wheel_radius=radii)
    )
    vehicle.hold_wheel_speeds(20.0 / np.array(radii))  # free rolling at 20 m/s
    vehicle.hold_body_twist(20.0, 0.0, 0.0)
    estimator.start(0)
    np.testing.assert_allclose(estimator.advance_to(int(0.05 * NS))[-1].forces, 0.0, atol=1e-9)
    single, _, car = make_estimator(vehicle_params(wheel_speed_unit="rad/s", wheel_radius=0.30))
    car.hold_wheel_speeds(20.0 / np.array(radii))
    car.hold_body_twist(20.0, 0.0, 0.0)
    single.start(0)
    # rear read as braking
    assert np.all(single.advance_to(int(0.05 * NS))[-1].forces[2:, 0] < -100.0)
    with pytest.raises(params.ParameterError, match="mode: vehicle"):
        params.validate({"wheel_radius": radii})


def test_aerodynamic_downforce_and_drag():
    p = vehicle_params(
        aero_downforce_coefficient=3.0,
        aero_drag_coefficient=0.8,
        aero_balance=0.4,
        air_density=1.2,
    )
    estimator, _, vehicle = make_estimator(p)
    vehicle.hold_wheel_speeds(np.full(4, 50.0))
    vehicle.hold_body_twist(50.0, 0.0, 0.0)
    loads = estimator.inputs().normal_force
    downforce = 0.5 * 1.2 * 3.0 * 50.0**2
    assert loads.sum() == pytest.approx(p["mass"] * G + downforce, rel=1e-12)
    static = normal_loads(vehicle.geometry)
    assert (loads - static)[:2].sum() == pytest.approx(0.4 * downforce, rel=1e-12)
    wrench = vehicle.body_wrench(np.zeros((4, 3)))
    assert wrench[0] == pytest.approx(-0.5 * 1.2 * 0.8 * 50.0**2, rel=1e-12)


def test_the_input_low_pass_is_the_same_live_and_offline_and_keeps_a_held_jump_within_the_bound():
    p = params.validate({"input_lowpass_hz": 20.0})
    t = np.arange(0.0, 0.6, 1.0 / RATE)
    speed = np.full(len(t), 15.8)
    speed[8] = 20.95
    stamps = T0 + np.round(t * NS).astype(np.int64)
    omega, vx, vy = speed / p["wheel_radius"], np.full(len(t), 15.8), np.zeros(len(t))
    steps, offline, _ = TireForceEstimator(p).run_series(stamps, omega, vx, vy)
    live = TireForceEstimator(p)
    samples = []
    for k, stamp in enumerate(stamps):
        samples += live.advance_to(int(stamp))
        live.hold_spin(omega[k])
        live.hold_velocity(vx[k], vy[k])
        if k == 0:
            live.start(int(stamp))
    samples += live.advance_to(int(stamps[-1]), inclusive=True)
    assert [s.stamp_ns for s in samples] == steps.tolist()
    np.testing.assert_allclose(
        np.array([s.forces for s in samples]), offline, rtol=1e-9, atol=1e-6
    )
    smoothed = low_passed(
        (speed / p["wheel_radius"])[np.searchsorted(stamps, steps, side="right") - 1, None],
        np.exp(-2.0 * np.pi * 20.0 / p["rate_hz"]),
    )[:, 0]
    # the jump is smoothed
    assert np.all(np.diff(smoothed[319:330]) > 0.0) and smoothed[330] < omega[8]
    assert bristle_excess(p, steps, smoothed, 15.8, 0.0, 4000.0, offline) <= 1.0 + 1e-12


def test_replay_interpolates_each_signal_between_its_own_samples(tmp_path):
    t = np.arange(0.0, 1.0, 1.0 / RATE)
    speeds = np.full((len(t), 4), 20.0)
    speeds[10:] = 20.4  # a held 2 % step of the wheel speeds
    twist = np.column_stack([np.full(len(t), 20.0), np.zeros(len(t)), np.zeros(len(t))])
    log = write_log(
        tmp_path / "step.mcap", t, speeds, twist, {"/steering_wheel_angle": np.full(len(t), 0.1)}
    )
    p = vehicle_params(steering_source="steering_wheel")
    zoh = replay(open_bag(log), p)
    linear = replay(open_bag(log), dict(p, input_hold="linear"))
    np.testing.assert_array_equal(linear.stamps_ns, zoh.stamps_ns)
    fx = linear.forces[:, 0, 0]
    ramp = (linear.stamps_ns > T0 + 360_000_000) & (linear.stamps_ns < T0 + 400_000_000)
    assert np.all(np.diff(fx[ramp]) > 0.0)  # the ramp between samples 9 and 10
    assert np.max(np.abs(np.diff(fx))) < 0.3 * np.max(np.abs(np.diff(zoh.forces[:, 0, 0])))
    # the twist and steering, which do not change, are not interpolated against the wheel samples
    np.testing.assert_allclose(linear.forces[-1], zoh.forces[-1], rtol=1e-9, atol=1e-6)


def test_calibrate_finds_the_steering_zero_offset_from_straight_driving(tmp_path, capsys):
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 20.0, 1.0 / RATE)
    turning = (t > 8.0) & (t < 12.0)  # a 4 s left turn is not straight driving
    yaw = np.where(turning, 0.15, 0.0)
    steering = (
        0.19
        + 0.002 * rng.standard_normal(len(t))
        + np.where(turning, 15.0 * 0.15 * 2.7 / 20.0, 0.0)
    )
    log = write_log(
        tmp_path / "offset.mcap",
        t,
        np.full((len(t), 4), 20.0),
        np.column_stack([np.full(len(t), 20.0), np.zeros(len(t)), yaw]),
        {"/steering_wheel_angle": steering},
    )
    source = write_params(
        tmp_path / "p.yaml",
        {"mode": "vehicle", "wheel_speed_unit": "m/s", "steering_source": "steering_wheel"},
    )
    assert (
        cli.main(
            ["calibrate", str(log), "--params", str(source), "-o", str(tmp_path / "out.yaml")]
        )
        == 0
    )
    assert "steering_offset" in capsys.readouterr().out
    offset = params.load_file(tmp_path / "out.yaml")["steering_offset"]
    assert offset == pytest.approx(0.19, abs=5e-4)
