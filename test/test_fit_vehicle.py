"""`calibrate` -> `fit` on synthetic car logs made by the distributed reference per tire (api.car_log: front
tires 30 % softer than the rear, 50 Hz CAN wheel speeds quantised to 0.05 km/h, a 0.2 rad steering offset,
an a_y-only IMU with 0.05 m/s^2 bias and noise, 0.3 deg sideslip noise), and fit's answers on them:
what the log determines, what it cannot (front against rear from a_y alone, friction at 0.25 g), the
holdout's scores and one-line errors."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lugre_tire_ros import params as schema
from lugre_tire_ros.api.car_log import CAR_PARAMETERS, LogDefects, Manoeuvre, write_car_log

RAV4 = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "comma2k19" / "comma2k19_rav4_2018-08-02_seg40"


def cli(*args):
    return subprocess.run([sys.executable, "-m", "lugre_tire_ros.cli", *args], capture_output=True, text=True,
                          timeout=600)


def write_params(path: Path, **extra) -> Path:
    values = {**CAR_PARAMETERS, **extra}
    lines = [f"    {name}: {list(v) if isinstance(v, tuple) else (repr(v) if isinstance(v, str) else v)}"
             for name, v in values.items()]
    path.write_text("lugre_tire:\n  ros__parameters:\n" + "\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def car(tmp_path_factory):
    """The two logs (0.6 g and 0.25 g slaloms) and the calibrated parameter file of each."""
    folder = tmp_path_factory.mktemp("car")
    logs = {}
    for name, peak in (("hard", 0.6), ("gentle", 0.25)):
        log = write_car_log(folder / f"{name}.mcap", Manoeuvre(peak_g=peak))
        start = write_params(folder / f"{name}_start.yaml")
        calibrated = folder / f"{name}_calibrated.yaml"
        result = cli("calibrate", str(log.path), "--params", str(start), "-o", str(calibrated))
        assert result.returncode == 0, result.stderr
        logs[name] = (log, calibrated, result.stdout)
    return folder, logs


def fitted_of(path: Path) -> dict:
    return schema.load_file(path)


def with_lowpass(path: Path, cutoff: float) -> Path:
    out = path.with_name(f"{path.stem}_lp{cutoff:g}.yaml")
    out.write_text(path.read_text().replace("    input_hold: linear\n",
                                            f"    input_hold: linear\n    input_lowpass_hz: {cutoff!r}\n"))
    return out


def holdout_rms(stdout: str, label: str) -> float:
    line = next(line for line in stdout.splitlines() if line.split()[:2] == ["fy_body", label])
    return float(line.split("RMS")[1].split()[0])


def test_calibrate_finds_the_steering_offset_and_unit_wheel_speed_scales(car):
    _, logs = car
    for _, calibrated, _ in logs.values():
        p = fitted_of(calibrated)
        assert p["steering_offset"] == pytest.approx(LogDefects().steering_offset, abs=0.005)
        assert np.allclose(p["wheel_speed_scale"], 1.0, atol=0.003)


def test_a_y_alone_fits_the_lateral_stiffness_and_halves_the_held_out_error(car, tmp_path):
    """One lateral stiffness for the car, on the low-passed inputs: determined, and on the held-out blocks
    at most half the default tire's RMS error."""
    _, logs = car
    log, calibrated, _ = logs["hard"]
    out = tmp_path / "FITTED.yaml"
    result = cli("fit", str(log.path), "--params", str(with_lowpass(calibrated, 2.0)), "--free", "sigma0[1]",
                 "--holdout", "0.25", "-o", str(out))
    print(result.stdout)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "sigma0[1]" in lines[1] and lines[1].rstrip().endswith("determined")
    assert [line.split()[2] for line in lines if line.startswith("residual RMS")] == ["fy_body:"]   # imu_axes y
    truth = [log.truth["front.sigma0"][1], log.truth["rear.sigma0"][1]]
    assert min(truth) * 0.9 <= fitted_of(out)["sigma0"][1] <= max(truth) * 1.1
    assert holdout_rms(result.stdout, "fitted") <= 0.5 * holdout_rms(result.stdout, "start")
    assert holdout_rms(result.stdout, "fitted") <= 0.5 * holdout_rms(result.stdout, "zero")


def test_the_input_lowpass_is_the_remedy_for_noisy_sideslip(car, tmp_path):
    """Sideslip noise reaches the forces through the bristle damping at every sample: without the low-pass
    the fitted car explains less of the held-out signal than with it."""
    _, logs = car
    log, calibrated, _ = logs["hard"]
    errors = {}
    for cutoff in (0.0, 2.0):
        params = calibrated if cutoff == 0.0 else with_lowpass(calibrated, cutoff)
        result = cli("fit", str(log.path), "--params", str(params), "--free", "sigma0[1]", "--holdout", "0.25",
                     "-o", str(tmp_path / f"F{cutoff:g}.yaml"), "--force")
        assert result.returncode == 0, result.stderr
        errors[cutoff] = holdout_rms(result.stdout, "fitted")
    print(errors)
    assert errors[2.0] < 0.5 * errors[0.0]


def test_front_against_rear_from_a_y_alone_is_reported_not_determined(car, tmp_path):
    _, logs = car
    log, calibrated, _ = logs["hard"]
    out = tmp_path / "FITTED.yaml"
    result = cli("fit", str(log.path), "--params", str(with_lowpass(calibrated, 2.0)), "--free",
                 "front.sigma0[1],rear.sigma0[1]", "-o", str(out))
    print(result.stdout)
    assert result.returncode == 1 and not out.exists()
    assert "warning: front.sigma0[1] and rear.sigma0[1] are correlated" in result.stdout
    assert "front.sigma0[1], rear.sigma0[1] not determined by this log" in result.stderr


def test_friction_at_a_quarter_g_is_not_determined_and_nothing_is_written_without_force(car, tmp_path):
    _, logs = car
    log, calibrated, _ = logs["gentle"]
    out = tmp_path / "FITTED.yaml"
    args = ["fit", str(log.path), "--params", str(with_lowpass(calibrated, 2.0)), "--free", "sigma0[1],mu_k,mu_s",
            "-o", str(out)]
    result = cli(*args)
    print(result.stdout)
    assert result.returncode == 1 and not out.exists()
    rows = {line.split()[0]: line for line in result.stdout.splitlines()[1:4]}
    for name in ("mu_k", "mu_s"):
        assert "not determined by this log" in rows[name] or "at a bound" in rows[name], rows[name]
    forced = cli(*args, "--force")
    assert forced.returncode == 0 and out.exists() and "written anyway" in forced.stderr
    lone = cli("fit", str(log.path), "--params", str(with_lowpass(calibrated, 2.0)), "--free", "sigma0[1]",
               "-o", str(tmp_path / "S.yaml"))
    assert lone.returncode == 0, lone.stdout                        # the stiffness alone: determined at 0.25 g


@pytest.mark.parametrize("case", ["no_acceleration", "bad_free", "holdout_too_large", "holdout_too_little",
                                  "free_radius"])
def test_bad_vehicle_fits_are_one_line_exit_2_and_no_file(car, tmp_path, case):
    _, logs = car
    log, calibrated, _ = logs["gentle"]
    args = ["fit", str(log.path), "--params", str(calibrated), "--free", "sigma0[1]", "-o", str(tmp_path / "F.yaml")]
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
    result = cli(*args)
    assert result.returncode == 2, result.stdout + result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith("lugre-tire fit: error:"), \
        result.stderr
    assert not (tmp_path / "F.yaml").exists()


def test_the_fit_log_runs_on_time_from_the_log_start_over_the_window(car):
    from lugre_tire_ros.api.fit import bag_log

    _, logs = car
    log, calibrated, _ = logs["gentle"]
    p = schema.load_file(calibrated)
    whole, window = bag_log(log.path, p, None), bag_log(log.path, p, None, start_offset=5.0, duration=4.0)
    assert whole.channels == ("fy_body",) and 0.0 <= whole.t[0] < 0.05
    assert 0.0 <= window.t[0] < 0.05 and window.t[-1] < 4.0 and len(window.t) < 0.3 * len(whole.t)


@pytest.mark.skipif(not RAV4.exists(), reason="../shared/data/comma2k19 is absent")
def test_the_comma2k19_minute_is_read_with_remaps_and_only_its_measured_axis(tmp_path):
    """The real RAV4 log: topics remapped, the phone IMU's x axis as the longitudinal measurement."""
    config = Path(__file__).resolve().parents[1] / "config" / "rav4_2018.yaml"
    params = tmp_path / "rav4.yaml"
    params.write_text(config.read_text().replace("acceleration_source: none",
                                                 "acceleration_source: imu\n    imu_axes: 'x'"))
    result = cli("fit", str(RAV4), "--params", str(params), "--free", "friction_level", "-o", str(tmp_path / "F.yaml"),
                 "--remap", "/vehicle/wheel_speeds:=/joint_states", "/vehicle/twist:=/body_twist",
                 "/vehicle/steering_wheel_angle:=/steering_wheel_angle", "--start-offset", "5", "--duration", "30")
    print(result.stdout, result.stderr)
    assert result.returncode in (0, 1), result.stderr
    assert [line.split()[2] for line in result.stdout.splitlines() if line.startswith("residual RMS")] == ["fx_body:"]
