"""Per-axle tire parameters (front.NAME, rear.NAME): validated as sets, loaded from nested
parameter files, stepped as one model per axle that equals a model of that axle's parameters,
changed at run time."""

from __future__ import annotations

import numpy as np
import pytest

from lugre_tire_ros import params as schema
from lugre_tire_ros.estimator import TireForceEstimator

VEHICLE = {"mode": "vehicle"}
OMEGA, VX, VY, FN = (
    [60.0, 60.0, 61.0, 61.0],
    [19.0] * 4,
    [0.5, 0.5, 0.3, 0.3],
    [3500.0, 3600.0, 3000.0, 3100.0],
)


def run(p: dict, steps: int = 50) -> np.ndarray:
    """(steps, 4, 3) of a drive whose spin and side slip change every step."""
    k = np.arange(steps)[:, None]
    stamps = (np.arange(steps) * 1e6).astype(np.int64)
    _, forces, _ = TireForceEstimator(p, n=4).run_series(
        stamps,
        np.array(OMEGA) + 0.02 * k,
        np.broadcast_to(VX, (steps, 4)),
        np.array(VY) * (1 + 0.01 * k),
        np.broadcast_to(FN, (steps, 4)),
    )
    return forces


def test_unset_overrides_fall_back_and_mean_one_model():
    p = schema.validate(VEHICLE)
    assert all(
        p[f"{axle}.{name}"] is None for axle in schema.AXLES for name in schema.AXLE_PARAMETERS
    )
    assert len(schema.tire_groups(p, 4)) == 1 and schema.axle_params(p, "front") is p


@pytest.mark.parametrize("axle", schema.AXLES)
def test_each_axle_steps_as_a_model_of_its_own_parameters(axle):
    own = {
        "sigma0": (250.0, 320.0),
        "mu_k": 0.45,
        "distribution": "trapezoidal",
        "patch_length": 0.2,
        "trapezoid_a": 0.04,
        "trapezoid_b": 0.14,
    }
    p = schema.validate({**VEHICLE, **{f"{axle}.{name}": value for name, value in own.items()}})
    together = run(p)
    alone = run(schema.validate({**VEHICLE, **own}))
    shared = run(schema.validate(VEHICLE))
    tires = slice(0, 2) if axle == "front" else slice(2, 4)
    others = slice(2, 4) if axle == "front" else slice(0, 2)
    # bit for bit: the same kernel calls
    assert np.array_equal(together[:, tires], alone[:, tires])
    assert np.array_equal(together[:, others], shared[:, others])
    assert not np.allclose(together[:, tires], shared[:, tires], rtol=1e-3)


def test_combinations_are_checked_per_axle_and_named():
    with pytest.raises(schema.ParameterError, match="'rear.mu_s'.*>= mu_k"):
        schema.validate({**VEHICLE, "rear.mu_s": 0.3})
    with pytest.raises(schema.ParameterError, match="front tires"):
        schema.validate({**VEHICLE, "front.mu_k": 0.95})  # above the shared mu_s
    with pytest.raises(schema.ParameterError, match="'front.sigma0'.*need mode: vehicle"):
        schema.validate({"front.sigma0": [300.0, 300.0]})
    with pytest.raises(schema.ParameterError, match="'front.trapezoid_b'"):
        schema.validate({**VEHICLE, "front.distribution": "trapezoidal", "front.trapezoid_b": 0.5})
    with pytest.raises(schema.ParameterError, match="'rear.sigma0'"):
        schema.validate({**VEHICLE, "rear.sigma0": [-1.0, 300.0]})


def test_a_nested_parameter_file_sets_the_dotted_names(tmp_path):
    path = tmp_path / "car.yaml"
    path.write_text(
        "lugre_tire:\n"
        "  ros__parameters:\n"
        "    mode: vehicle\n"
        "    front:\n"
        "      sigma0: [210.0, 210.0]\n"
        "    rear:\n"
        "      sigma0: [300.0, 300.0]\n"
        "      mu_s: 1.0\n"
        "    rear.mu_k: 0.7\n"
    )
    p = schema.load_file(path)
    assert p["front.sigma0"] == (210.0, 210.0) and p["rear.sigma0"] == (300.0, 300.0)
    assert p["rear.mu_s"] == 1.0 and p["rear.mu_k"] == 0.7 and p["front.mu_s"] is None


def test_a_run_time_change_of_one_axle_takes_effect_next_step_without_reset():
    p = schema.validate({**VEHICLE, "front.sigma0": (250.0, 250.0)})
    estimator = TireForceEstimator(p, n=4)
    estimator.hold_spin(OMEGA)
    estimator.hold_velocity(VX, VY)
    estimator.hold_normal_force(FN)
    estimator.start(0)
    for _ in range(20):
        before = estimator.tick().forces
    model = estimator.model
    assert estimator.reconfigure({"rear.mu_k": 0.3, "rear.mu_s": 0.35}) == "next step"
    after = estimator.tick().forces
    assert estimator.model is model  # no rebuild
    np.testing.assert_allclose(after[:2], before[:2], rtol=1e-9)  # the front tires held steady
    # the rear ones slide at less friction
    assert np.all(np.abs(after[2:, 1]) < np.abs(before[2:, 1]))
    assert estimator.reconfigure({"front.patch_length": 0.2}) == "re-initialise"
    # the rear overrides keep two groups
    assert estimator.reconfigure({"front.sigma0": None}) == "next step"
    assert schema.tire_groups(estimator.params, 4)[0].params["sigma0"] == (500.0, 500.0)
    shared = TireForceEstimator(schema.validate(VEHICLE), n=4)
    assert shared.reconfigure({"rear.mu_k": 0.4}) == "re-initialise"  # one model becomes two


def test_the_generated_config_lists_the_overrides_commented_out():
    text = schema.parameter_file_text()
    for axle in schema.AXLES:
        assert f"    # {axle}.sigma0: [500.0, 500.0]\n" in text


def test_calibrate_keeps_a_files_axle_sections(tmp_path):
    """calibrate writes its estimates into the user's file: the front and rear sections
    stay as they were."""
    from lugre_tire_ros.api.calibrate import calibrated_file_text

    path = tmp_path / "car.yaml"
    path.write_text(
        "lugre_tire:\n"
        "  ros__parameters:\n"
        "    mode: vehicle\n"
        "    front:\n"
        "      sigma0: [210.0, 210.0]\n"
    )
    out = tmp_path / "calibrated.yaml"
    out.write_text(calibrated_file_text(str(path), {"steering_offset": 0.2}, schema.NODE_NAME))
    p = schema.load_file(out)
    assert (
        p["front.sigma0"] == (210.0, 210.0)
        and p["steering_offset"] == 0.2
        and p["rear.sigma0"] is None
    )
