"""Approximate models as the paper reports them; property tests over the input and
parameter ranges."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.model import TireInputs
from model_runs import peak_relative_error, run


def test_constant_kappa_is_visibly_off_in_transients_at_low_stiffness():
    p = params.validate({"distribution": "uniform", "sigma0": [150.0, 150.0]})
    excitation = scenarios.braking_ramp(4.0, p["wheel_radius"])
    reference, _ = run(dict(p, model="distributed"), excitation)
    kappa, _ = run(dict(p, model="kappa"), excitation)
    kappa_ss, _ = run(dict(p, model="kappa_ss"), excitation)
    exact, _ = run(p, excitation)
    assert peak_relative_error(kappa, reference)[1] > 0.01  # > 1 % of peak Fy
    assert peak_relative_error(kappa_ss, reference)[1] < peak_relative_error(kappa, reference)[1]
    assert peak_relative_error(exact, reference).max() < 1e-4


def test_approximations_closer_at_high_stiffness():
    def kappa_error(s0):
        p = params.validate({"distribution": "uniform", "sigma0": [s0, s0]})
        excitation = scenarios.braking_ramp(4.0, p["wheel_radius"])
        reference, _ = run(dict(p, model="distributed"), excitation)
        approx, _ = run(dict(p, model="kappa_ss"), excitation)
        return peak_relative_error(approx, reference)[:2].max()

    assert kappa_error(500.0) < kappa_error(150.0)


law_values = st.floats(150.0, 1000.0)


@settings(max_examples=25, deadline=None)
@given(
    sigma0=st.tuples(law_values, law_values),
    mu_k=st.floats(0.2, 1.0),
    extra=st.floats(0.0, 0.8),
    distribution=st.sampled_from(["uniform", "trapezoidal", "quartic"]),
    inputs=st.lists(
        st.tuples(st.floats(-300.0, 300.0), st.floats(-70.0, 70.0), st.floats(-70.0, 70.0)),
        min_size=2,
        max_size=4,
    ),
)
def test_outputs_finite_and_bristles_bounded(sigma0, mu_k, extra, distribution, inputs):
    p = params.validate(
        {"sigma0": list(sigma0), "mu_k": mu_k, "mu_s": mu_k + extra, "distribution": distribution}
    )
    m = model.build(p)
    for k, (omega, vx, vy) in enumerate(inputs):
        u = TireInputs.of(omega, vx, vy, 4000.0)
        if k == 0:
            m.initialize(u)
        for _ in range(5):
            assert np.all(np.isfinite(m.output(u)))
            m.step(u)
        z = m.z_ends[0]  # (2, E)
        assert np.all(np.abs(np.asarray(sigma0)[:, None] * z) <= p["mu_s"] * (1 + 1e-9))
        assert np.all(np.isfinite(m.state))


def test_four_tire_batch_equals_four_single_runs():
    p = params.validate({})
    excitations = [
        scenarios.lock_and_release(wheel_radius=0.3),
        scenarios.braking_ramp(4.0, 0.3, duration=1.05),
        scenarios.traction_spin_up(wheel_radius=0.3),
        scenarios.slip_angle_steps(wheel_radius=0.3),
    ]
    steps = min(len(e.t) for e in excitations)
    batch = model.build(p, n=4)
    singles = [
        run(p, scenarios.Excitation(e.t[:steps], e.omega[:steps], e.vx[:steps], e.vy[:steps]))[0]
        for e in excitations
    ]
    out = np.empty((steps, 4, 3))
    for k in range(steps):
        u = TireInputs.of(
            [e.omega[k] for e in excitations],
            [e.vx[k] for e in excitations],
            [e.vy[k] for e in excitations],
            4000.0,
        )
        if k == 0:
            batch.initialize(u)
        out[k] = batch.output(u)
        batch.step(u)
    for i in range(4):
        scale = np.abs(singles[i]).max()
        assert np.abs(out[:, i] - singles[i]).max() <= 1e-12 * max(scale, 1.0)


def stacked(excitations, steps, normal_force=4000.0) -> TireInputs:
    """Held inputs (steps, n) of n excitations side by side (steps None: all of the first)."""
    columns = [
        np.stack([getattr(e, name)[:steps] for e in excitations], axis=1)
        for name in ("omega", "vx", "vy")
    ]
    return TireInputs(*columns, np.full(columns[0].shape, normal_force))


def step_by_step(m, inputs: TireInputs, resume: bool = False):
    """output() and step() per row (the node's path), from initialize(row 0) or the state."""
    return model.run_stepwise(m, inputs, resume)


@pytest.mark.parametrize("distribution", ["uniform", "trapezoidal", "quartic"])
def test_series_run_equals_stepping(distribution):
    """model.run (the time loop in the kernel: simulate, replay) and output/step per step
    (the node) are one computation: bit-equal, pieces (the release after the lock crosses many
    records a step) and re-derivations (0.3 s of free rolling at slip 1e-7 after it) included."""
    p = params.validate({"distribution": distribution})
    lock = scenarios.lock_and_release(wheel_radius=0.3)
    rolling = np.full(300, lock.vx[-1])
    inputs = stacked(
        [
            scenarios.Excitation(
                np.arange(len(lock.t) + 300) / 1000.0,
                np.concatenate([lock.omega, rolling * (1.0 + 1e-7) / 0.3]),
                np.concatenate([lock.vx, rolling]),
                np.concatenate([lock.vy, 0.0 * rolling]),
            )
        ],
        None,
    )
    live = model.build(p)
    expected, expected_counts = step_by_step(live, inputs)
    m = model.build(p)
    out, counts = m.run(inputs)
    assert np.array_equal(out, expected) and np.array_equal(counts, expected_counts)
    assert counts.max() > 1 and m.resyncs == live.resyncs > 0
    assert np.array_equal(m.state, live.state)


def test_run_resumes_from_a_live_state():
    """Live steps, then a resumed series, then live steps again: equal to stepping throughout."""
    p = params.validate({"distribution": "trapezoidal"})
    inputs = stacked([scenarios.lock_and_release(wheel_radius=0.3)], None)
    expected, _ = step_by_step(model.build(p), inputs)
    m = model.build(p)
    out = []
    for start, stop, path in [
        (0, 300, "live"),
        (300, 700, "run"),
        (700, 900, "live"),
        (900, None, "run"),
    ]:
        part = TireInputs(
            *(getattr(inputs, name)[start:stop] for name in ("omega", "vx", "vy", "normal_force"))
        )
        out.append(
            step_by_step(m, part, resume=start > 0)[0]
            if path == "live"
            else m.run(part, resume=True)[0]
        )
    assert np.array_equal(np.concatenate(out), expected)


def test_four_tire_series_equals_stepping():
    """Four tires with different sub-step counts and re-derivation times in one series."""
    p = params.validate({})
    excitations = [
        scenarios.lock_and_release(wheel_radius=0.3),
        scenarios.braking_ramp(4.0, 0.3, duration=1.05),
        scenarios.traction_spin_up(wheel_radius=0.3),
        scenarios.slip_angle_steps(wheel_radius=0.3),
    ]
    inputs = stacked(excitations, min(len(e.t) for e in excitations))
    batch, live = model.build(p, n=4), model.build(p, n=4)
    out, counts = batch.run(inputs)
    expected, live_counts = step_by_step(live, inputs)
    assert np.array_equal(counts, live_counts) and counts.max() > 1
    assert batch.resyncs == live.resyncs > 0
    assert np.array_equal(out, expected)


@pytest.mark.parametrize("model_name", ["exact", "kappa", "kappa_ss"])
def test_friction_level_per_step_in_a_series(model_name):
    """theta changed per step inside run() equals setting model.friction_level before
    each step, and scales the friction: theta = 0.5 halves the sliding force of a locked
    wheel at steady state."""
    p = params.validate({"model": model_name})
    inputs = stacked([scenarios.lock_and_release(wheel_radius=0.3)], None)
    T = inputs.omega.shape[0]
    theta = np.linspace(1.0, 0.4, T)
    m = model.build(p)
    out, _ = m.run(inputs, friction_level=theta)
    live = model.build(p)
    expected = np.empty_like(out)
    for k in range(T):
        u = TireInputs(inputs.omega[k], inputs.vx[k], inputs.vy[k], inputs.normal_force[k])
        live.friction_level = theta[k]
        if k == 0:
            live.initialize(u)
        expected[k] = live.output(u)
        live.step(u)
    assert np.array_equal(out, expected)
    assert np.allclose(m.friction_level, theta[-1])
    locked = TireInputs.of(0.0, 10.0, 0.0, 4000.0)
    forces = []
    for level in (1.0, 0.5):
        m.friction_level = level
        m.initialize(locked)
        forces.append(m.output(locked)[0, 0])
    sliding = 4000.0 * (
        p["mu_k"]
        + (p["mu_s"] - p["mu_k"])
        * np.exp(-((10.0 / p["stribeck_velocity"]) ** p["stribeck_exponent"]))
    )
    viscous = 4000.0 * p["sigma2"][0] * -10.0
    assert abs(forces[0] - viscous + sliding) <= 1e-6 * sliding
    assert abs((forces[1] - viscous) / (forces[0] - viscous) - 0.5) <= 1e-9
