"""`calibrate` -> `fit` on synthetic car logs made by the distributed reference per tire
(api.car_log: front tires 30 % softer than the rear, 50 Hz CAN wheel speeds quantised to 0.05 km/h,
a 0.2 rad steering offset, an a_y-only IMU with 0.05 m/s^2 bias and noise, 0.3 deg sideslip noise),
and fit's answers on them: what the log determines, what it cannot (front against rear from a_y
alone, friction at 0.25 g), the holdout's scores and one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lugre_tire_ros import params as schema
from lugre_tire_ros.api.car_log import CAR_PARAMETERS, LogDefects, Manoeuvre, write_car_log
from third_party import RAV4_MINUTE, needs_rav4_minute


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lugre_tire_ros.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


def write_params(path: Path, **extra) -> Path:
    values = {**CAR_PARAMETERS, **extra}  # the car as its owner knows it, the default tire
    lines = [
        f"    {name}: "
        f"{list(v) if isinstance(v, tuple) else (repr(v) if isinstance(v, str) else v)}"
        for name, v in values.items()
    ]
    path.write_text("lugre_tire:\n  ros__parameters:\n" + "\n".join(lines) + "\n")
    return path


#: The logs: every defect at 0.6 g and at 0.25 g; and at 0.6 g without the sideslip and gyro noise.
LOGS = {
    "hard": (0.6, LogDefects()),
    "gentle": (0.25, LogDefects()),
    "quiet": (0.6, LogDefects(sideslip_noise=0.0, yaw_rate_noise=0.0)),
}
FOUR = "front.sigma0[1],rear.sigma0[1],mu_k,mu_s"


@pytest.fixture(scope="module")
def car(tmp_path_factory):
    """Each log and its calibrated parameter file, and calibrate's summaries."""
    folder = tmp_path_factory.mktemp("car")
    logs, summaries = {}, {}
    for name, (peak, defects) in LOGS.items():
        log = write_car_log(folder / f"{name}.mcap", Manoeuvre(peak_g=peak), defects)
        start = write_params(folder / f"{name}_start.yaml")
        calibrated = folder / f"{name}_calibrated.yaml"
        result = cli("calibrate", str(log.path), "--params", str(start), "-o", str(calibrated))
        assert result.returncode == 0, result.stderr
        logs[name] = (log, calibrated)
        summaries[name] = result.stdout
    return folder, logs, summaries


def fitted_of(path: Path) -> dict:
    return schema.load_file(path)


def rows_of(stdout: str) -> dict[str, list[str]]:
    """The fit table's rows by parameter: [start, fitted, interval..., verdict...] as words."""
    return {
        line.split()[0]: line.split()[1:]
        for line in stdout.splitlines()[1:]
        if line
        and not line.startswith(("warning", "residual", "explained", "holdout", "model", " "))
    }


def holdout_rms(stdout: str, channel: str, label: str) -> float:
    line = next(line for line in stdout.splitlines() if line.split()[:2] == [channel, label])
    return float(line.split("RMS")[1].split()[0])


def half_width(row: list[str]) -> float:
    """The relative 95 % half-width of a table row (inf when unbounded)."""
    if row[2] == "unbounded":
        return float("inf")
    return (float(row[3].rstrip("]")) - float(row[2].strip("[,"))) / 2.0 / abs(float(row[1]))


def test_calibrate_finds_the_steering_offset_and_unit_wheel_speed_scales(car):
    _, logs, _ = car
    for _, calibrated in logs.values():
        p = fitted_of(calibrated)
        assert p["steering_offset"] == pytest.approx(LogDefects().steering_offset, abs=0.005)
        assert np.allclose(p["wheel_speed_scale"], 1.0, atol=0.003)


def test_calibrate_reports_each_signals_noise_and_suggests_smoothing_where_it_matters(car):
    """The defects' sizes come back from the log alone: sideslip noise as lateral velocity (20 m/s
    tan 0.3 deg, less while braking), the gyro's, the IMU's, the wheel speeds' quantisation (0.05
    km/h / sqrt(12)); the sideslip noise is worth a remedy (fusing the lateral velocity: the car
    has an a_y accelerometer and a gyro), the quiet log's is not."""
    _, _, summaries = car
    defects = LogDefects()

    def noise(summary: str, name: str) -> float:
        line = next(line for line in summary.splitlines() if line.startswith("noise"))
        return float(line.split(f"{name} ")[1].split()[0])

    hard, quiet = summaries["hard"], summaries["quiet"]
    assert noise(hard, "body vy") == pytest.approx(20.0 * np.tan(defects.sideslip_noise), rel=0.1)
    assert noise(hard, "yaw rate") == pytest.approx(defects.yaw_rate_noise, rel=0.1)
    assert noise(hard, "acceleration y") == pytest.approx(defects.accel_noise, rel=0.1)
    assert noise(hard, "wheel speed") == pytest.approx(
        defects.wheel_speed_step / np.sqrt(12.0), rel=0.1
    )
    # an a_y accelerometer and a gyro: fuse
    assert "suggestion: fit with --fuse-sideslip 0.2" in hard
    assert noise(quiet, "body vy") < 1e-4 and "suggestion" not in quiet


def test_front_and_rear_stiffness_within_5_percent_through_quantised_biased_noisy_signals(
    car, tmp_path
):
    """Wheel speeds quantised, the steering offset calibrated away, the a_y-only IMU biased and
    noisy: the yaw balance tells the axles apart, front and rear sigma0 within 5 %; the friction
    law seen in a slalom at 0.6 g has no Stribeck peak: mu_s at mu_k, their value between the
    truth's mu_k and mu_s."""
    _, logs, _ = car
    log, calibrated = logs["quiet"]
    out = tmp_path / "FITTED.yaml"
    result = cli(
        "fit",
        str(log.path),
        "--params",
        str(calibrated),
        "--free",
        FOUR,
        "--holdout",
        "0.25",
        "-o",
        str(out),
        "--force",
    )
    print(result.stdout)
    assert result.returncode == 0, result.stderr
    rows = rows_of(result.stdout)
    assert rows["front.sigma0[1]"][-1] == rows["rear.sigma0[1]"][-1] == "determined"
    assert "at a bound: at mu_k" in " ".join(rows["mu_s"])
    p = fitted_of(out)
    assert p["front.sigma0"][1] == pytest.approx(log.truth["front.sigma0"][1], rel=0.05)
    assert p["rear.sigma0"][1] == pytest.approx(log.truth["rear.sigma0"][1], rel=0.05)
    assert log.truth["mu_k"] < p["mu_k"] == p["mu_s"] < log.truth["mu_s"]
    for channel in ("fy_body", "mz_body"):
        assert holdout_rms(result.stdout, channel, "fitted") <= 0.5 * holdout_rms(
            result.stdout, channel, "start"
        )


def test_sideslip_noise_biases_the_fit_and_the_fused_lateral_velocity_removes_it(car, tmp_path):
    """0.3 deg of sideslip noise is slip noise, answered by the bristle damping at every sample
    (errors in variables): fitted on the raw inputs the stiffness is off by more than 5 %, and
    smoothing the inputs (zero phase, 3 Hz) trades it for a bias of its own; on the lateral
    velocity fused from the accelerometer and gyro (--fuse-sideslip 0.2), as calibrate suggests,
    front and rear sigma0 are within 5 % (the acceptance) and the held-out error is below half
    the default tire's."""
    _, logs, _ = car
    log, calibrated = logs["hard"]
    truth = np.array([log.truth["front.sigma0"][1], log.truth["rear.sigma0"][1]])
    errors = {}
    for label, option in (
        ("raw", []),
        ("smoothed", ["--smooth-inputs", "3"]),
        ("fused", ["--fuse-sideslip", "0.2"]),
    ):
        out = tmp_path / f"F_{label}.yaml"
        result = cli(
            "fit",
            str(log.path),
            "--params",
            str(calibrated),
            "--free",
            FOUR,
            "--holdout",
            "0.25",
            *option,
            "-o",
            str(out),
            "--force",
        )
        print(label, result.stdout)
        assert result.returncode == 0, result.stderr
        p = fitted_of(out)
        errors[label] = np.array([p["front.sigma0"][1], p["rear.sigma0"][1]]) / truth - 1.0
        if label == "fused":
            assert holdout_rms(result.stdout, "fy_body", "fitted") <= 0.5 * holdout_rms(
                result.stdout, "fy_body", "start"
            )
            assert log.truth["mu_k"] < p["mu_k"] <= p["mu_s"] < log.truth["mu_s"]
    print(errors)
    assert np.max(np.abs(errors["raw"])) > 0.05 and np.max(np.abs(errors["smoothed"])) > 0.05
    assert np.max(np.abs(errors["fused"])) < 0.05


def test_friction_at_a_quarter_g_is_not_determined_and_nothing_is_written_without_force(
    car, tmp_path
):
    """Driven only to 0.25 g the tires stay far from their limit: mu_k and mu_s are not determined
    (exit 1, nothing written), the stiffness still is, within 10 %."""
    _, logs, _ = car
    log, calibrated = logs["gentle"]
    out = tmp_path / "FITTED.yaml"
    args = [
        "fit",
        str(log.path),
        "--params",
        str(calibrated),
        "--fuse-sideslip",
        "0.2",
        "--free",
        FOUR,
        "-o",
        str(out),
    ]
    result = cli(*args)
    print(result.stdout)
    assert result.returncode == 1 and not out.exists()
    rows = rows_of(result.stdout)
    for name in ("mu_k", "mu_s"):
        assert " ".join(rows[name][4:]).startswith(("not determined by this log", "at a bound")), (
            rows[name]
        )
    assert "not written" in result.stderr
    forced = cli(*args, "--force")
    assert forced.returncode == 0 and out.exists() and "written anyway" in forced.stderr
    for axle in ("front", "rear"):  # the stiffness: determined within 10 %
        assert rows[f"{axle}.sigma0[1]"][-1] == "determined"
        assert fitted_of(out)[f"{axle}.sigma0"][1] == pytest.approx(
            log.truth[f"{axle}.sigma0"][1], rel=0.1
        )


@pytest.mark.parametrize(
    "case",
    [
        "no_acceleration",
        "bad_free",
        "holdout_too_large",
        "holdout_too_little",
        "free_radius",
        "fuse_without_yaw",
    ],
)
def test_bad_vehicle_fits_are_one_line_exit_2_and_no_file(car, tmp_path, case):
    _, logs, _ = car
    log, calibrated = logs["gentle"]
    args = [
        "fit",
        str(log.path),
        "--params",
        str(calibrated),
        "--free",
        "sigma0[1]",
        "-o",
        str(tmp_path / "F.yaml"),
    ]
    if case == "no_acceleration":
        args[3] = str(write_params(tmp_path / "p.yaml", acceleration_source="none"))
    elif case == "bad_free":
        args[5] = "sigma0[1],grip"
    elif case == "holdout_too_large":
        args += ["--holdout", "0.9"]
    elif case == "holdout_too_little":
        args += ["--holdout", "0.1", "--duration", "3.0"]
    elif case == "free_radius":
        args[5] = "wheel_radius"
    elif case == "fuse_without_yaw":
        args[3] = str(write_params(tmp_path / "p.yaml", kinematic_yaw_rate=True))
        args += ["--fuse-sideslip", "0.2"]
    result = cli(*args)
    assert result.returncode == 2, result.stdout + result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith(
        "lugre-tire fit: error:"
    ), result.stderr
    assert not (tmp_path / "F.yaml").exists()


def test_the_fit_log_runs_on_time_from_the_log_start_over_the_window(car):
    from lugre_tire_ros.api.fit import bag_log

    _, logs, _ = car
    log, calibrated = logs["gentle"]
    p = schema.load_file(calibrated)
    whole, window = (
        bag_log(log.path, p, None),
        bag_log(log.path, p, None, start_offset=5.0, duration=4.0),
    )
    assert whole.channels == ("fy_body", "mz_body") and 0.0 <= whole.t[0] < 0.05
    assert 0.0 <= window.t[0] < 0.05 and window.t[-1] < 4.0 and len(window.t) < 0.3 * len(whole.t)


@needs_rav4_minute
def test_the_comma2k19_minute_is_read_with_remaps_and_only_its_measured_axis(tmp_path):
    """The real RAV4 log: topics remapped, the window, the phone IMU's x axis as the
    longitudinal measurement."""
    config = Path(__file__).resolve().parents[1] / "config" / "rav4_2018.yaml"
    params = tmp_path / "rav4.yaml"
    params.write_text(
        config.read_text().replace(
            "acceleration_source: none", "acceleration_source: imu\n    imu_axes: x_only"
        )
    )
    result = cli(
        "fit",
        str(RAV4_MINUTE),
        "--params",
        str(params),
        "--free",
        "friction_level",
        "-o",
        str(tmp_path / "F.yaml"),
        "--remap",
        "/vehicle/wheel_speeds:=/joint_states",
        "/vehicle/twist:=/body_twist",
        "/vehicle/steering_wheel_angle:=/steering_wheel_angle",
        "--start-offset",
        "5",
        "--duration",
        "30",
    )
    print(result.stdout, result.stderr)
    assert [
        line.split()[2] for line in result.stdout.splitlines() if line.startswith("residual RMS")
    ] == ["fx_body:"]
    # a highway cruise with a phone's IMU: the tires explain almost none of its
    # a_x, and fit says so
    assert result.returncode == 1 and "this log does not measure the tire" in result.stdout
