"""distribution: piecewise, a user's load shape: checked as one set, then every model on
it, the exact lumped model against the distributed reference (errors <= 1e-3 of the peak
in F, 2e-3 in Mz)."""

from pathlib import Path

import numpy as np
import pytest

from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.estimator import TireForceEstimator
from lugre_tire_ros.model import loads
from model_runs import peak_relative_error, run
from test_model_exact import FORCE_BAR, TORQUE_BAR, closed_form_steady

ROOT = Path(__file__).resolve().parents[1]

#: The shape of config/piecewise_load.yaml: three C1 cubic segments (Hermite through fn = 0, 0.9,
#: 0.8, 0 at xi = 0, 0.04, 0.15, 0.20 m with slopes 60, 1, -8, -40 1/m; peak 0.975 at 0.099 m).
#: Synthetic, not a measurement: see doc/loads.md.
SHAPE = {
    "distribution": "piecewise",
    "patch_length": 0.2,
    "load_breakpoints": [0.0, 0.04, 0.15, 0.2],
    "load_degree": 3,
    "load_coefficients": [0.0, 2.4, -2.14, 0.64, 0.9, 0.11, 0.36, -0.57, 0.8, -0.4, 0.4, -0.8],
}
#: Linear segments with a jump at xi = 0.15 m (1 -> 0.6): the boundary terms inside the patch.
STEP = {
    "distribution": "piecewise",
    "patch_length": 0.2,
    "load_breakpoints": [0.0, 0.05, 0.15, 0.2],
    "load_degree": 1,
    "load_continuous": False,
    "load_coefficients": [0.5, 0.5, 1.0, 0.0, 0.6, -0.6],
}


def test_local_coefficients_scaled_to_unit_integral():
    load = loads.from_params(params.validate(SHAPE))
    assert load.integral_of_power(0) == pytest.approx(1.0, rel=1e-12)
    local = np.reshape(SHAPE["load_coefficients"], (3, 4))
    raw_integral = sum(
        (b - a) * np.sum(c / np.arange(1, 5))
        for a, b, c in zip(SHAPE["load_breakpoints"], SHAPE["load_breakpoints"][1:], local)
    )
    for j in range(3):  # the engine's own segment-local coefficients are the user's, scaled
        np.testing.assert_allclose(
            load.local_coefficients(j), local[j] / raw_integral, rtol=0, atol=1e-12
        )
    xi = np.array([0.0, 0.02, 0.04, 0.15, 0.2])
    np.testing.assert_allclose(
        load(xi) * raw_integral, [0.0, 1.2 - 0.535 + 0.08, 0.9, 0.8, 0.0], atol=1e-12
    )


def test_default_piecewise_is_the_default_trapezoid():
    d = params.defaults()
    piecewise = model.build(dict(d, distribution="piecewise"))
    trapezoid = model.build(dict(d, distribution="trapezoidal"))
    assert piecewise.n_states == trapezoid.n_states == 19
    for (a, b, c), (a2, b2, c2) in zip(piecewise.load.segments, trapezoid.load.segments):
        assert (a, b) == (a2, b2)
        np.testing.assert_allclose(c, c2, rtol=1e-12, atol=1e-12)


def test_state_count_of_three_cubics():
    # x: 4 moments per segment, y: 5 (one more for Mz), and z_x, z_y at the 3 segment ends
    assert model.build(params.validate(SHAPE)).n_states == 3 * 4 + 3 * 5 + 6


@pytest.mark.parametrize(
    "shape, name",
    [
        (SHAPE, "braking_ramp_4deg"),
        (SHAPE, "lock_and_release"),
        (SHAPE, "oscillating_20hz"),
        (SHAPE, "slip_angle_steps"),
        (STEP, "braking_ramp_15deg"),
        (STEP, "oscillating_20hz"),
    ],
)
def test_exact_matches_distributed(shape, name):
    p = params.validate(shape)
    excitation = scenarios.ACCEPTANCE[name](p["wheel_radius"])
    exact, _ = run(p, excitation)
    reference, _ = run(dict(p, model="distributed"), excitation)
    error = peak_relative_error(exact, reference)
    assert error[0] <= FORCE_BAR and error[1] <= FORCE_BAR and error[2] <= TORQUE_BAR, error


@pytest.mark.parametrize("model_name", ["exact", "kappa_ss", "distributed"])
@pytest.mark.parametrize("shape", [SHAPE, STEP], ids=["cubics", "step"])
def test_steady_states_equal_the_closed_form(model_name, shape):
    """At steady state dz/dt = 0: the distributed reference's dz/dt (eq. 1 by parts) needs the
    load's jump at xi = 0.15 m in STEP to give it."""
    p = params.validate(dict(shape, model=model_name))
    expected = closed_form_steady(p, 30.0, 9.5, 0.4)
    t = np.arange(301) / 1000.0
    excitation = scenarios.Excitation(
        t, np.full_like(t, 30.0), np.full_like(t, 9.5), np.full_like(t, 0.4)
    )
    out, _ = run(p, excitation)
    scale = np.abs(expected[:2]).max()
    assert np.abs(out[:, :2] - expected[:2]).max() <= 1e-6 * scale
    assert np.abs(out[:, 2] - expected[2]).max() <= 1e-6 * scale * p["patch_length"]


def test_constant_kappa_forces_do_not_depend_on_the_shape():
    """Eq. 29 with constant kappa has no load in it; its aligning moment has (G = int fn xi)."""
    excitation = scenarios.braking_ramp(4.0, wheel_radius=0.3, duration=0.3)
    shaped, _ = run(params.validate(dict(SHAPE, model="kappa")), excitation)
    uniform, _ = run(
        params.validate({"model": "kappa", "distribution": "uniform", "patch_length": 0.2}),
        excitation,
    )
    np.testing.assert_allclose(shaped[:, :2], uniform[:, :2], rtol=1e-12, atol=1e-9)
    assert np.all(np.isfinite(shaped)) and np.abs(shaped[:, 2] - uniform[:, 2]).max() > 1.0


def with_changes(**changes):
    return {**SHAPE, **changes}


@pytest.mark.parametrize(
    "values, name, reason",
    [
        (
            with_changes(load_breakpoints=[0.01, 0.04, 0.15, 0.2]),
            "load_breakpoints",
            "must start at 0",
        ),
        (
            with_changes(load_breakpoints=[0.0, 0.04, 0.15, 0.19]),
            "load_breakpoints",
            "must end at patch_length",
        ),
        (with_changes(patch_length=0.25), "load_breakpoints", "must end at patch_length (0.25 m)"),
        (
            with_changes(load_breakpoints=[0.0, 0.15, 0.04, 0.2]),
            "load_breakpoints",
            "must increase",
        ),
        (
            with_changes(load_breakpoints=[0.0, 0.04, 0.04, 0.2]),
            "load_breakpoints",
            "must increase",
        ),
        (
            with_changes(load_breakpoints=[0.0, 0.1, 0.2]),
            "load_coefficients",
            "expected 2 segments x 4",
        ),
        (with_changes(load_degree=2), "load_coefficients", "expected 3 segments x 3"),
        (with_changes(load_degree=5), "load_degree", "must be <= 4"),
        (
            with_changes(load_breakpoints=[0.0, -0.04, 0.15, 0.2]),
            "load_breakpoints",
            "must be >= 0",
        ),
        (
            with_changes(load_coefficients=[0.0, 2.4, -2.14, 0.64] + [0.0] * 8),
            "load_coefficients",
            "jumps from 0.9 to 0",
        ),
        # >= 0 at every breakpoint, negative between: 0.9 - 4 u + 4 u^2 has its minimum -0.1
        # at u = 1/2
        (
            with_changes(
                load_coefficients=[0.0, 2.4, -2.14, 0.64, 0.9, -4.0, 4.0, 0.0, 0.9, -0.9, 0.0, 0.0]
            ),
            "load_coefficients",
            "negative on segment 2 (at xi = 0.095 m)",
        ),
        (with_changes(load_coefficients=[0.0] * 12), "load_coefficients", "integral must be > 0"),
        (
            with_changes(load_coefficients=[0.0, 2.4, -2.14, 0.64] + [1] * 8),
            "load_coefficients",
            "write 1.0",
        ),
    ],
)
def test_invalid_sets_are_refused_with_a_reason(values, name, reason):
    with pytest.raises(params.ParameterError) as info:
        params.validate(values)
    assert info.value.name == name and reason in str(info.value) and "\n" not in str(info.value)


def test_a_jump_needs_load_continuous_false():
    with pytest.raises(params.ParameterError, match=r"jumps from 1 to 0\.6 at xi = 0\.15 m"):
        params.validate(dict(STEP, load_continuous=True))
    with pytest.raises(ValueError, match="load_coefficients: the load jumps"):
        loads.piecewise(0.2, STEP["load_breakpoints"], STEP["load_coefficients"], 1)


def test_other_distributions_ignore_the_piecewise_parameters():
    assert (
        params.validate(with_changes(distribution="quartic", patch_length=0.25))["distribution"]
        == "quartic"
    )


def test_live_reconfiguration_rebuilds_on_a_valid_set_and_refuses_an_invalid_one():
    estimator = TireForceEstimator({"rate_hz": 200.0})
    estimator.hold_spin(30.0)
    estimator.hold_velocity(9.5, 0.4)
    estimator.start(0)
    estimator.tick()
    assert estimator.reconfigure({k: v for k, v in SHAPE.items()}) == params.REINITIALISES
    assert estimator.model.n_states == 33
    fresh = TireForceEstimator({"rate_hz": 200.0, **SHAPE})
    fresh.hold_spin(30.0)
    fresh.hold_velocity(9.5, 0.4)
    fresh.start(0)
    np.testing.assert_allclose(estimator.tick().forces[0], fresh.tick().forces[0], rtol=1e-12)
    before, built = dict(estimator.params), estimator.model
    with pytest.raises(params.ParameterError, match="load_coefficients"):
        # 12 values, 2 x 2 wanted
        estimator.reconfigure({"load_breakpoints": [0.0, 0.1, 0.2], "load_degree": 1})
    assert estimator.params == before and estimator.model is built
    assert (
        estimator.reconfigure(
            {
                "load_breakpoints": [0.0, 0.1, 0.2],
                "load_degree": 1,
                "load_coefficients": [0.0, 1.0, 1.0, -1.0],
            }
        )
        == params.REINITIALISES
    )
    assert estimator.model.n_states == 2 * 2 + 2 * 3 + 4


def test_config_file_is_the_shape():
    assert params.load_file(ROOT / "config" / "piecewise_load.yaml") == params.validate(SHAPE)


@pytest.mark.parametrize("model_name", ["exact", "kappa", "kappa_ss", "distributed"])
def test_simulate_cli_runs_the_config_file(tmp_path, model_name):
    from lugre_tire_ros.api.simulate import simulate
    from lugre_tire_ros.api.tables import InputTable
    from test_simulate_cli import cli, write_csv

    excitation = scenarios.braking_ramp(4.0, rate_hz=200.0, duration=0.2)
    write_csv(tmp_path / "in.csv", excitation.rows())
    result = cli(
        "simulate",
        "--params",
        str(ROOT / "config" / "piecewise_load.yaml"),
        "--model",
        model_name,
        "--input",
        str(tmp_path / "in.csv"),
        "--output",
        str(tmp_path / "out.csv"),
    )
    assert result.returncode == 0, result.stderr
    out = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    table = InputTable(excitation.t, excitation.omega, excitation.vx, excitation.vy)
    _, forces, _ = simulate(params.validate(dict(SHAPE, model=model_name)), table)
    np.testing.assert_allclose(out[:, 1:], forces, rtol=1e-12, atol=1e-9)
    assert out[-1, 1] < 0.0 and np.all(np.isfinite(out))


def test_simulate_cli_refuses_a_bad_set_in_one_line(tmp_path):
    from test_simulate_cli import cli, write_csv

    write_csv(tmp_path / "in.csv", [(0.0, 30.0, 9.0, 0.0), (0.01, 30.0, 9.0, 0.0)])
    text = (
        (ROOT / "config" / "piecewise_load.yaml")
        .read_text()
        .replace("patch_length: 0.2 ", "patch_length: 0.25")
    )
    (tmp_path / "p.yaml").write_text(text)
    result = cli(
        "simulate",
        "--params",
        str(tmp_path / "p.yaml"),
        "--input",
        str(tmp_path / "in.csv"),
        "--output",
        str(tmp_path / "out.csv"),
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert (
        result.stderr.strip().splitlines() == [result.stderr.strip()]
        and "load_breakpoints" in result.stderr
    )
    assert not (tmp_path / "out.csv").exists()
