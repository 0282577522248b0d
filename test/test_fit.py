"""`lugre-tire fit`: parameters recovered from logs of the distributed reference solver (known
parameters, white noise of 1 % of peak); unexcited parameters reported as not identifiable; bad
input -> one line, exit 2, no output file."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import friction_plant as plant
from lugre_tire_ros import params as schema

FREE = "sigma0,mu_k,mu_s,stribeck_velocity"


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lugre_tire_ros.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """CSV logs: ramp to lock + slip-angle sweep at the TRUE_FIT parameters; a braking ramp at
    theta 0.7; free rolling at constant speed."""
    folder = tmp_path_factory.mktemp("fit")
    truth = schema.validate(plant.TRUE_FIT)
    plant.write_force_log(
        folder / "ramp_sweep.csv",
        truth,
        *plant.ramp_and_sweep(speed=30.0, ramp_s=2.0, max_slip=1.0),
        seed=0,
    )
    plant.write_force_log(
        folder / "theta.csv",
        dict(truth, friction_level=0.7),
        *plant.ramp_and_sweep(speed=20.0, ramp_s=1.0, sweep_s=0.3, max_slip=0.5),
        seed=1,
    )
    t = np.arange(1001) / plant.RATE_HZ
    speed = np.full_like(t, 20.0)
    plant.write_force_log(
        folder / "rolling.csv",
        truth,
        t,
        speed / truth["wheel_radius"],
        speed,
        np.zeros_like(t),
        seed=2,
    )
    return folder


def fitted(path):
    return schema.load_file(path)


def test_ramp_and_sweep_recover_sigma0_mu_k_mu_s_v_s_within_3_percent(logs, tmp_path):
    out = tmp_path / "FITTED.yaml"
    start = tmp_path / "p.yaml"  # the plant is the distributed model, which has no friction bound
    start.write_text("lugre_tire:\n  ros__parameters:\n    friction_bound: false\n")
    result = cli(
        "fit",
        str(logs / "ramp_sweep.csv"),
        "--params",
        str(start),
        "--free",
        FREE,
        "-o",
        str(out),
        "--plot",
        str(tmp_path / "f.png"),
    )
    assert result.returncode == 0, result.stderr
    print(result.stdout)
    p = fitted(out)  # loadable as a node parameter file
    for name, truth in plant.TRUE_FIT.items():  # the target is 3 %; doc/friction.md states 0.15 %
        for value, expected in zip(np.atleast_1d(p[name]), np.atleast_1d(truth)):
            assert value == pytest.approx(expected, rel=0.0015), name
    assert "not determined" not in result.stdout
    rms = [
        line.split(":")[1].split("->")
        for line in result.stdout.splitlines()
        if line.startswith("residual RMS")
    ]
    assert len(rms) == 3 and all(float(after) < 0.5 * float(before) for before, after in rms)
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_friction_level_recovered_within_2_percent(logs, tmp_path):
    start = tmp_path / "p.yaml"
    start.write_text(
        "lugre_tire:\n  ros__parameters:\n"
        + "".join(f"    {name}: {value}\n" for name, value in plant.TRUE_FIT.items())
    )
    out = tmp_path / "FITTED.yaml"
    result = cli(
        "fit",
        str(logs / "theta.csv"),
        "--params",
        str(start),
        "--free",
        "friction_level",
        "-o",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    print(result.stdout)
    # the target is 2 %; doc/friction.md states 0.69995
    assert fitted(out)["friction_level"] == pytest.approx(0.69995, abs=5e-6)


def test_a_start_fitted_on_windows_of_the_log_gives_the_fit_of_the_whole_log(logs):
    """The long-log path (api.fit.COARSE_MIN_DURATION), here on the short ramp-and-sweep log:
    fitted first on windows of it (one model run, a tire per window), then one step on the whole
    log: the whole log's fit, to a fraction of its standard errors, and the truth within 3 %."""
    from lugre_tire_ros.api.fit import CHANNELS, csv_log, windows_problem
    from lugre_tire_ros.api.tables import read_inputs
    from lugre_tire_ros.identification.fit import fit, free_parameters

    path = logs / "ramp_sweep.csv"
    log, table = csv_log(path), read_inputs(path, extra=CHANNELS)
    assert log.coarse is None  # 3.5 s: too short for it by itself
    p, free = schema.validate({"friction_bound": False}), free_parameters(FREE)
    whole = fit(p, free, log.model_forces, log.measured)
    coarse = windows_problem(table, log.measured, [0, 1, 2], p, windows=6, window_s=0.4)
    assert len(coarse.measured) == 6 * 300  # 0.4 s windows, their first 0.1 s not compared
    started = fit(p, free, log.model_forces, log.measured, coarse=coarse)
    assert np.all(np.abs(started.values - whole.values) <= 0.5 * whole.std)
    assert np.allclose(started.std, whole.std, rtol=0.1)
    truth = np.array(
        [
            *plant.TRUE_FIT["sigma0"],
            plant.TRUE_FIT["mu_k"],
            plant.TRUE_FIT["mu_s"],
            plant.TRUE_FIT["stribeck_velocity"],
        ]
    )
    assert np.all(np.abs(started.values / truth - 1.0) < 0.03)


def test_free_rolling_reports_the_parameters_not_determined_exits_1_and_writes_nothing(
    logs, tmp_path
):
    out = tmp_path / "FITTED.yaml"
    result = cli(
        "fit", str(logs / "rolling.csv"), "--free", FREE + ",friction_level", "-o", str(out)
    )
    assert result.returncode == 1, result.stderr
    print(result.stdout)
    rows = {line.split()[0]: line for line in result.stdout.splitlines()[1:7]}
    for name in ("sigma0[0]", "mu_k", "mu_s", "stribeck_velocity", "friction_level"):
        assert "not determined by this log" in rows[name] or "at a bound" in rows[name], rows[name]
    assert "not written" in result.stderr and not out.exists()
    forced = cli(
        "fit",
        str(logs / "rolling.csv"),
        "--free",
        FREE + ",friction_level",
        "-o",
        str(out),
        "--force",
    )
    assert forced.returncode == 0 and "written anyway" in forced.stderr
    assert "not determined" in out.read_text().split("lugre_tire:")[0]  # the header says which


def test_theta_and_the_friction_coefficients_together_are_flagged_as_correlated(logs, tmp_path):
    result = cli(
        "fit",
        str(logs / "theta.csv"),
        "--free",
        "mu_k,mu_s,friction_level",
        "-o",
        str(tmp_path / "FITTED.yaml"),
    )
    assert result.returncode in (0, 1), result.stderr
    assert (
        "warning: mu_k and friction_level are correlated" in result.stdout
        or "warning: mu_s and friction_level are correlated" in result.stdout
    )


@pytest.mark.parametrize("case", ["no_measured", "nan", "bad_free", "short", "not_array"])
def test_bad_input_is_one_line_exit_2_and_no_output(tmp_path, case):
    rows = [(k * 1e-3, 60.0, 20.0, 0.0, -100.0) for k in range(200)]
    header, free = "t,omega,vx,vy,fx", "mu_k"
    if case == "no_measured":
        header = "t,omega,vx,vy,other"
    elif case == "nan":
        rows[50] = (0.05, 60.0, 20.0, 0.0, float("nan"))
    elif case == "bad_free":
        free = "mu_k,grip"
    elif case == "short":
        rows = rows[:5]
    elif case == "not_array":
        free = "mu_k[1]"
    (tmp_path / "in.csv").write_text(
        header + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n"
    )
    out = tmp_path / "FITTED.yaml"
    result = cli(
        "fit",
        str(tmp_path / "in.csv"),
        "--free",
        free,
        "-o",
        str(out),
        "--plot",
        str(tmp_path / "f.png"),
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith(
        "lugre-tire fit: error:"
    ), result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.csv"]


def test_a_wheel_bag_with_a_measured_wrench_topic_is_fitted(logs, tmp_path):
    import cdr_messages as cdr
    from lugre_tire_ros.bag import BagWriter

    rows = np.loadtxt(logs / "theta.csv", delimiter=",", skiprows=1)
    t0 = 1_700_000_000 * 10**9
    with BagWriter(tmp_path / "rig.mcap") as writer:
        for t, omega, vx, vy, fx, fy, mz in rows:
            stamp = t0 + int(round(t * 1e9))
            writer.write(
                "/joint_states",
                "sensor_msgs/msg/JointState",
                cdr.joint_state(stamp, ["wheel"], velocity=[omega]),
                stamp,
            )
            writer.write(
                "/wheel_velocity",
                "geometry_msgs/msg/TwistStamped",
                cdr.stamped_vectors(stamp, "wheel", (vx, vy, 0.0, 0.0, 0.0, 0.0)),
                stamp,
            )
            writer.write(
                "/rig/force",
                "geometry_msgs/msg/WrenchStamped",
                cdr.stamped_vectors(stamp, "wheel", (fx, fy, 0.0, 0.0, 0.0, mz)),
                stamp,
            )
    start = tmp_path / "p.yaml"
    start.write_text(
        "lugre_tire:\n  ros__parameters:\n"
        + "".join(f"    {name}: {value}\n" for name, value in plant.TRUE_FIT.items())
    )
    out = tmp_path / "FITTED.yaml"
    result = cli(
        "fit",
        str(tmp_path / "rig.mcap"),
        "--params",
        str(start),
        "--free",
        "friction_level",
        "--measured",
        "/rig/force",
        "-o",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    assert fitted(out)["friction_level"] == pytest.approx(0.7, rel=0.02)
    missing = cli(
        "fit",
        str(tmp_path / "rig.mcap"),
        "--free",
        "friction_level",
        "-o",
        str(tmp_path / "x.yaml"),
    )
    assert (
        missing.returncode == 2
        and "--measured" in missing.stderr
        and not (tmp_path / "x.yaml").exists()
    )


def test_vehicle_mode_fits_the_summed_forces_to_mass_times_the_imu(tmp_path):
    """Four wheels braking at a slip that ramps 0 -> 10 %, the IMU reading the summed forces / mass
    of a road at theta 0.8 (the exact model in vehicle mode as the plant): fit finds theta."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    import cdr_messages as cdr
    from lugre_tire_ros.api.replay import replay
    from lugre_tire_ros.bag import BagWriter, open_bag

    p = schema.validate(
        {"mode": "vehicle", "acceleration_source": "imu", "steering_source": "none"}
    )
    t0, names = 1_700_000_000 * 10**9, ["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"]
    stamps = t0 + np.arange(400) * 2_500_000  # 400 Hz, 1 s
    speeds = [
        [20.0 * (1.0 - 0.1 * min(1.0, k / 200)) / p["wheel_radius"]] * 4
        for k in range(len(stamps))
    ]

    def write(path, accelerations):
        with BagWriter(path) as writer:
            for stamp, speed, ax in zip(stamps.tolist(), speeds, accelerations):
                writer.write(
                    "/joint_states",
                    "sensor_msgs/msg/JointState",
                    cdr.joint_state(stamp, names, velocity=speed),
                    stamp,
                )
                writer.write(
                    "/body_twist",
                    "geometry_msgs/msg/TwistStamped",
                    cdr.stamped_vectors(stamp, "base_link", (20.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
                    stamp,
                )
                imu = Imu()
                imu.linear_acceleration.x = ax
                writer.write("/imu", "sensor_msgs/msg/Imu", serialize_message(imu), stamp)

    write(tmp_path / "plant.mcap", np.zeros(len(stamps)))
    # the plant's IMU: its summed force / mass (loads without transfer: the
    # plant log's IMU reads 0)
    plant_run = replay(open_bag(tmp_path / "plant.mcap"), dict(p, friction_level=0.8))
    at = np.searchsorted(plant_run.stamps_ns, stamps)
    write(
        tmp_path / "car.mcap",
        plant_run.forces[np.minimum(at, plant_run.steps - 1), 4, 0] / p["mass"],
    )
    start = tmp_path / "p.yaml"
    start.write_text(
        "lugre_tire:\n  ros__parameters:\n    mode: vehicle\n    acceleration_source: imu\n"
        "    steering_source: none\n"
    )
    out = tmp_path / "FITTED.yaml"
    result = cli(
        "fit",
        str(tmp_path / "car.mcap"),
        "--params",
        str(start),
        "--free",
        "friction_level",
        "-o",
        str(out),
    )
    print(result.stdout)
    assert result.returncode == 0, result.stderr
    assert "residual RMS fx_body" in result.stdout
    assert fitted(out)["friction_level"] == pytest.approx(0.8, rel=0.05)
