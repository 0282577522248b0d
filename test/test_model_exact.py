"""The exact lumped model against the distributed reference, state counts and steady states."""

import numpy as np
import pytest

from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.model import TireInputs, loads
from lugre_tire_ros.model.friction import FrictionLaw, relax
from model_runs import acceptance_pair, peak_relative_error, run

FORCE_BAR, TORQUE_BAR = 1e-3, 2e-3


@pytest.mark.parametrize(
    "distribution, count", [("uniform", 5), ("trapezoidal", 19), ("quartic", 13)]
)
def test_state_counts_of_the_paper(distribution, count):
    m = model.build(params.validate({"distribution": distribution}))
    assert m.n_states == count
    m.initialize(TireInputs.of(30.0, 9.0, 0.5, 4000.0))
    assert m.state.shape == (1, count)


CASES = [(name, "quartic", 500.0) for name in scenarios.ACCEPTANCE] + [
    (name, dist, s0)
    for name in ("braking_ramp_4deg", "braking_ramp_15deg", "lock_and_release", "slip_angle_steps")
    for dist in ("uniform", "trapezoidal", "quartic")
    for s0 in (150.0, 1000.0)
]


@pytest.mark.parametrize("name, distribution, sigma0", CASES)
def test_exact_matches_distributed(name, distribution, sigma0):
    exact, reference = acceptance_pair(name, distribution, sigma0)
    assert np.all(np.isfinite(exact))
    error = peak_relative_error(exact, reference)
    assert error[0] <= FORCE_BAR and error[1] <= FORCE_BAR, error
    assert error[2] <= TORQUE_BAR, error


@pytest.mark.parametrize("distribution", ["uniform", "quartic"])
def test_inputs_new_every_step_stay_exact(distribution):
    """A drive whose inputs change every step (20 m/s, slip ratio +-3 %, slip angle +-2 deg):
    the inflow z(t, L) has a kink once per step, where its characteristic changes record.
    Integrated exactly piece by piece, the model is the reference to rounding (measured 3e-14 of
    peak F, 4e-12 Mz; RK4 sub-steps aligned with the kinks were 8e-5 of peak Mz from it,
    straddling them 6e-3)."""
    p = params.validate({"distribution": distribution})
    t = np.arange(1500) / 1000.0
    vx = np.full_like(t, 20.0)
    excitation = scenarios.Excitation(
        t,
        (1.0 + 0.03 * np.sin(np.pi * t)) * vx / p["wheel_radius"],
        vx,
        vx * np.tan(np.radians(2.0 * np.sin(0.6 * np.pi * t))),
    )
    exact, _ = run(p, excitation)
    reference, _ = run(dict(p, model="distributed"), excitation)
    error = peak_relative_error(exact, reference)
    assert error[0] <= 1e-10 and error[1] <= 1e-10 and error[2] <= 1e-9, error


@pytest.mark.parametrize("distribution", ["trapezoidal", "quartic"])
def test_a_jump_from_nearly_locked_to_free_rolling_stays_exact(distribution):
    """0.4 s nearly locked (|omega r| = 0.02 m/s at 10 m/s: records a few um long), then free
    rolling at 20 m/s: each step's characteristic at a segment end crosses tens of records, every
    one a piece (a cap of 32 pieces left 7.6e-4 of peak F)."""
    p = params.validate({"distribution": distribution})
    t = np.arange(500) / 1000.0
    locked = t < 0.4
    vx = np.where(locked, 10.0, 20.0)
    excitation = scenarios.Excitation(
        t, np.where(locked, 0.02, 20.0) / p["wheel_radius"], vx, vx * np.tan(np.radians(1.0))
    )
    inputs = TireInputs(
        *(np.asarray(a)[:, None] for a in (excitation.omega, excitation.vx, excitation.vy)),
        np.full((len(t), 1), 4000.0),
    )
    exact, counts = model.build(p).run(inputs)
    reference, _ = run(dict(p, model="distributed"), excitation)
    assert counts.max() > 32
    error = peak_relative_error(exact[:, 0], reference)
    assert error.max() <= 1e-9, error


def fine_reference(p, excitation):
    """The distributed reference's outputs with 16-point Gauss-Legendre panels instead of 8."""
    m = model.build(dict(p, model="distributed"))
    out = []
    for k in range(len(excitation.t)):
        u = TireInputs.of(excitation.omega[k], excitation.vx[k], excitation.vy[k], 4000.0)
        if k == 0:
            m.initialize(u)
            m.nodes, m.node_weights = np.polynomial.legendre.leggauss(16)
        out.append(m.output(u)[0])
        m.step(u)
    return np.array(out)


def test_reference_is_converged():
    p = params.validate({"model": "distributed"})
    excitation = scenarios.lock_and_release(wheel_radius=0.3)
    coarse, _ = run(p, excitation)
    assert peak_relative_error(coarse, fine_reference(p, excitation)).max() < 1e-9


@pytest.mark.parametrize(
    "name, distribution, sigma0",
    [("oscillating_5hz", "quartic", 500.0), ("braking_ramp_15deg", "uniform", 1000.0)],
)
def test_exact_equals_a_finer_reference_to_rounding(name, distribution, sigma0):
    """The two acceptance cases farthest from the reference (1e-7 of peak Mz) are the reference's
    own error: against 16-point panels the exact model is within 1e-12 (measured 8e-13)."""
    p = params.validate({"distribution": distribution, "sigma0": [sigma0, sigma0]})
    excitation = scenarios.ACCEPTANCE[name](p["wheel_radius"])
    exact, _ = run(p, excitation)
    assert peak_relative_error(exact, fine_reference(p, excitation)).max() <= 1e-11


def closed_form_steady(p, omega, vx, vy):
    """fx, fy, mz at steady state: Fn (sigma0 int z_ss fn + sigma2 v_r), by dense Simpson."""
    law, load = FrictionLaw.from_params(p), loads.from_params(p)
    vr = np.array([omega * p["wheel_radius"] - vx, -vy])
    c0 = law.c0(vr)
    w = abs(omega) * p["wheel_radius"]
    total = np.zeros(3)
    for a, b, c in load.segments:
        xi = np.linspace(a, b, 200001)
        z = relax(vr[None, :], c0[None, :], xi[:, None] / w)
        fn = np.polynomial.polynomial.polyval(xi, c)
        weights = np.full(len(xi), 2.0)
        weights[1::2], weights[0], weights[-1] = 4.0, 1.0, 1.0
        weights *= (xi[1] - xi[0]) / 3.0
        total[:2] += law.sigma0 * ((weights * fn) @ z)
        total[2] += law.sigma0[1] * ((weights * fn * (0.5 * load.patch_length - xi)) @ z[:, 1])
    total[:2] += law.sigma2 * vr
    total[2] += law.sigma2[1] * vr[1] * (0.5 * load.patch_length - load.integral_of_power(1))
    return 4000.0 * total


@pytest.mark.parametrize("model_name", ["exact", "kappa_ss", "distributed"])
@pytest.mark.parametrize("distribution", ["uniform", "trapezoidal", "quartic"])
@pytest.mark.parametrize("omega, vx, vy", [(30.0, 9.5, 0.4), (10.0, 9.0, 1.5), (33.0, 9.5, -0.2)])
def test_steady_states_equal_the_closed_form(model_name, distribution, omega, vx, vy):
    p = params.validate({"distribution": distribution, "model": model_name})
    expected = closed_form_steady(p, omega, vx, vy)
    t = np.arange(301) / 1000.0
    excitation = scenarios.Excitation(
        t, np.full_like(t, omega), np.full_like(t, vx), np.full_like(t, vy)
    )
    out, _ = run(p, excitation)
    scale = np.abs(expected[:2]).max()
    assert np.abs(out - expected).max(axis=0)[:2].max() <= 1e-6 * scale
    assert np.abs(out[:, 2] - expected[2]).max() <= 1e-6 * scale * p["patch_length"]


def test_signs_braking_and_sliding_left():
    p = params.validate({"distribution": "trapezoidal"})
    t = np.arange(101) / 1000.0
    braking = scenarios.Excitation(
        t, np.full_like(t, 30.0), np.full_like(t, 10.0), np.zeros_like(t)
    )
    out, _ = run(p, braking)
    assert out[-1, 0] < 0.0  # braking: the road pushes the tire backward
    rolling_left = scenarios.Excitation(
        t, np.full_like(t, 10.0 / 0.3), np.full_like(t, 10.0), np.full_like(t, 0.05)
    )
    out, _ = run(p, rolling_left)
    assert out[-1, 1] < 0.0  # sliding to its left: pushed to the right
    assert out[-1, 2] > 0.0  # small slip: aligning moment toward the travel


def test_reverse_rolling_is_the_half_turn_mirror():
    p = params.validate({"distribution": "trapezoidal"})
    forward = scenarios.braking_ramp(4.0, wheel_radius=0.3, duration=0.5)
    backward = scenarios.Excitation(forward.t, -forward.omega, -forward.vx, -forward.vy)
    out_f, _ = run(p, forward)
    out_b, _ = run(p, backward)
    np.testing.assert_allclose(out_b[:, :2], -out_f[:, :2], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(out_b[:, 2], out_f[:, 2], rtol=1e-12, atol=1e-9)


def test_normal_force_scales_forces_exactly():
    p = params.validate({})
    excitation = scenarios.lock_and_release(wheel_radius=0.3)
    a, _ = run(p, excitation, normal_force=4000.0)
    b, _ = run(p, excitation, normal_force=2500.0)
    np.testing.assert_allclose(b, a * 2500.0 / 4000.0, rtol=1e-12, atol=1e-9)


def test_history_stays_bounded_at_standstill_and_creep():
    p = params.validate({"closure_history": 0.05})
    t = np.arange(1501) / 1000.0
    omega = np.where(t < 0.5, 0.0, 0.15 / 0.3)  # stopped, then creeping at 0.15 m/s
    excitation = scenarios.Excitation(
        t, omega, np.where(t < 0.5, 0.02, 0.16), np.full_like(t, 0.01)
    )
    out, m = run(p, excitation)
    assert m.history.records <= 50
    assert m.history.anchored  # transit 1.7 s > 0.05 s of history
    reference, _ = run(dict(p, model="distributed"), excitation)
    error = peak_relative_error(out, reference)
    assert error[0] <= FORCE_BAR and error[1] <= FORCE_BAR and error[2] <= TORQUE_BAR, error
