"""lugre_tire_ros.simulate: the Python entry point, equal to the simulate verb's computation."""

import numpy as np
import pytest

import lugre_tire_ros
from lugre_tire_ros import params, scenarios
from lugre_tire_ros.api.simulate import simulate
from lugre_tire_ros.api.tables import InputTable


def ramp():
    e = scenarios.braking_ramp(4.0, 0.3, duration=0.5)
    rows = slice(None, None, 4)  # 250 Hz inputs, held at 1 kHz
    return e.t[rows], e.omega[rows], e.vx[rows], e.vy[rows]


def test_arrays_give_the_verb_forces_with_yaml_dict_and_overrides(tmp_path):
    t, omega, vx, vy = ramp()
    p = params.validate({"model": "kappa_ss", "distribution": "trapezoidal"})
    steps, forces, _ = simulate(p, InputTable(t, omega, vx, vy))
    by_overrides = lugre_tire_ros.simulate(
        t, omega, vx, vy, model="kappa_ss", distribution="trapezoidal"
    )
    assert set(by_overrides) == {"t", "fx", "fy", "mz"}
    assert len(by_overrides["t"]) == 501 and np.allclose(
        by_overrides["t"], np.arange(501) / 1000.0
    )
    for column, name in enumerate(("fx", "fy", "mz")):
        assert np.array_equal(by_overrides[name], forces[:, column])
    assert by_overrides["fx"][-1] < 0.0  # braking: ROS signs
    yaml = tmp_path / "p.yaml"
    yaml.write_text(
        "lugre_tire:\n  ros__parameters:\n    model: kappa_ss\n    distribution: uniform\n"
    )
    by_file = lugre_tire_ros.simulate(
        t, omega, vx, vy, params=str(yaml), distribution="trapezoidal"
    )
    by_dict = lugre_tire_ros.simulate(
        t, omega, vx, vy, params={"model": "kappa_ss"}, distribution="trapezoidal"
    )
    for name in ("fx", "fy", "mz"):
        assert np.array_equal(by_file[name], by_overrides[name]) and np.array_equal(
            by_dict[name], by_overrides[name]
        )
    exact = lugre_tire_ros.simulate(t, omega, vx, vy)
    assert np.abs(exact["fy"] - by_overrides["fy"]).max() > 1.0  # the default model is another


@pytest.mark.parametrize(
    "call, reason",
    [
        (lambda t, o, x, y: lugre_tire_ros.simulate(t, o[:-1], x, y), "same length"),
        (lambda t, o, x, y: lugre_tire_ros.simulate(t[::-1], o, x, y), "t must increase"),
        (
            lambda t, o, x, y: lugre_tire_ros.simulate(t, np.where(t > 0.1, np.nan, o), x, y),
            "omega is nan",
        ),
        (lambda t, o, x, y: lugre_tire_ros.simulate(t, o, x, y, mu_k=-1.0), "mu_k"),
        (lambda t, o, x, y: lugre_tire_ros.simulate(t, o, x, y, no_such=1.0), "unknown parameter"),
        (
            lambda t, o, x, y: lugre_tire_ros.simulate(t, o, x, y, params="/nonexistent.yaml"),
            "no such parameter file",
        ),
        (lambda t, o, x, y: lugre_tire_ros.simulate(t, o, x, y, params=3), "params: expected"),
        (lambda t, o, x, y: lugre_tire_ros.simulate(t[:, None], o, x, y), "1-D"),
    ],
)
def test_bad_arguments_raise_value_error_with_the_reason(call, reason):
    with pytest.raises(ValueError, match=reason):
        call(*ramp())
