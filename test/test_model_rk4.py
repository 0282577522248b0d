"""The exact model's RK4 integrator (integrator: rk4): its order against the closed-form step, its
accuracy against the distributed reference, its sub-steps where the model is stiff, a switch at run
time, and the entry points that take it."""

import subprocess
import sys

import numpy as np
import pytest

import lugre_tire_ros
from benchmarks.targets import drive
from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.api.replay import replay
from lugre_tire_ros.estimator import TireForceEstimator
from lugre_tire_ros.model import FrictionLaw, Kinematics, TireInputs, _kernel, exact
from model_runs import NORMAL_FORCE, acceptance_pair, peak_relative_error, run
from test_model_exact import CASES
from test_replay import BAG, held_inputs

RK4 = {"integrator": "rk4"}
RATES_HZ = (1000.0, 2000.0, 4000.0, 8000.0)


def series(p: dict, excitation) -> tuple[np.ndarray, np.ndarray]:
    """Outputs (T, 3) and sub-step counts (T,) of one tire over an excitation held at each sample,
    from the steady state of the first (the time loop in the kernel)."""
    inputs = TireInputs(
        *(
            np.asarray(a, float)[:, None].copy()
            for a in (excitation.omega, excitation.vx, excitation.vy)
        ),
        np.full((len(excitation.t), 1), NORMAL_FORCE),
    )
    out, counts = model.build(p).run(inputs)
    return out[:, 0], counts


def benchmark_drive(rate_hz: float, duration: float = 1.5) -> scenarios.Excitation:
    """The benchmarks' drive (targets.drive): 20 m/s, slip ratio +-3 % at 0.5 Hz, slip angle
    +-2 deg at 0.3 Hz."""
    return scenarios.Excitation(*drive(duration, rate_hz))


def kink_aligned_drive(p: dict, rate_hz: float, duration: float = 1.5) -> scenarios.Excitation:
    """The drive's slip ratio and slip angle with the wheel's speed |omega r| held at L / 12 ms
    (20.8 m/s) and the vehicle's speed moving instead (20.2-21.5 m/s): the characteristic at
    the patch's end then changes record at the steps' ends at every rate from 1 to 8 kHz, so no
    kink splits a step."""
    t = np.arange(int(round(duration * rate_hz))) / rate_hz
    spin = p["patch_length"] / 0.012
    vx = spin / (1.0 + 0.03 * np.sin(np.pi * t))
    return scenarios.Excitation(
        t,
        np.full_like(t, spin / p["wheel_radius"]),
        vx,
        vx * np.tan(np.radians(2.0 * np.sin(0.6 * np.pi * t))),
    )


@pytest.mark.parametrize("distribution", ["uniform", "quartic"])
def test_rk4_is_fourth_order(distribution):
    """Inputs new every step: RK4's error against the closed-form step falls 17-25-fold per halving
    of the step from 1 to 8 kHz (measured; 16 for fourth order). The drive keeps the kinks of
    z(t, L) at the steps' ends: on the benchmarks' drive a kink splits each step where the wheel's
    speed puts it, a piece's error goes as its length^5, and so the error at a rate depends on
    where the kinks fall by up to 16x (measured ratios 3.7-42 there)."""
    errors = []
    for rate in RATES_HZ:
        p = params.validate({"distribution": distribution, "rate_hz": rate})
        excitation = kink_aligned_drive(p, rate)
        closed, _ = series(p, excitation)
        rk4, counts = series({**p, **RK4}, excitation)
        errors.append(peak_relative_error(rk4, closed))
        if rate == RATES_HZ[0]:
            assert counts.max() <= 2  # at most a second sub-step where C0 h > 0.5
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    assert ratios.min() >= 12.0, ratios


@pytest.mark.parametrize(
    "distribution, torque_bar", [("uniform", 1e-4), ("trapezoidal", 1e-4), ("quartic", 3e-4)]
)
def test_rk4_on_the_drive_at_1khz_is_near_the_reference(distribution, torque_bar):
    """The benchmarks' drive at 1 kHz, one RK4 sub-step per piece: measured 4.3e-6 of peak F at
    most (all loads) and of peak Mz 2.2e-5 (uniform), 6.3e-6 (trapezoidal), 2.5e-4 (quartic: its
    torque needs the moments up to xi^5, whose transport RK4 truncates; 1e-4 would take
    sub-steps of 0.7 ms)."""
    p = params.validate({"distribution": distribution})
    excitation = benchmark_drive(p["rate_hz"])
    rk4, counts = series({**p, **RK4}, excitation)
    reference, _ = run(dict(p, model="distributed"), excitation)
    error = peak_relative_error(rk4, reference)
    assert error[0] <= 1e-5 and error[1] <= 1e-5 and error[2] <= torque_bar, error
    pieces = series(p, excitation)[1]
    assert np.array_equal(counts, pieces)  # C0 h <= 0.57 here: no sub-step but the pieces


LOCK_CASES = [
    case
    for case in CASES
    if case[0] in ("braking_ramp_4deg", "braking_ramp_15deg", "lock_and_release")
]


@pytest.mark.parametrize("name, distribution, sigma0", LOCK_CASES)
def test_rk4_to_lock_and_back_is_near_the_reference(name, distribution, sigma0):
    """Braking ramps to lock and lock-and-release at 1 kHz (the exact model's cases): measured
    worst 2.0e-4 of peak F; of peak Mz 4.4e-4 at sigma0 = 500 (quartic), 8.4e-4 at 150 and 1000
    but 1.2e-3 at lock-and-release, quartic, sigma0 = 1000 (the bristles relaxing at C0 h ~ 0.45
    after the release)."""
    _, reference = acceptance_pair(name, distribution, sigma0)
    p = params.validate({"distribution": distribution, "sigma0": [sigma0, sigma0], **RK4})
    rk4, _ = series(p, scenarios.ACCEPTANCE[name](p["wheel_radius"]))
    assert np.all(np.isfinite(rk4))
    error = peak_relative_error(rk4, reference)
    assert error[0] <= 1e-3 and error[1] <= 1e-3, error
    assert error[2] <= (1e-3 if sigma0 <= 500.0 else 1.5e-3), error


def test_rk4_at_lock_is_sub_stepped_bounded_and_near_the_closed_form():
    """Locked (C0 1.6e4 1/s, C0 h = 16, outside RK4's stability interval [-2.785, 0]): ceil(C0
    h / 0.5) = 33 sub-steps per step, counted as the step's sub-steps; the outputs stay within 1e-3
    of peak of the closed form's over the whole lock-and-release (measured 4.4e-4)."""
    p = params.validate({})
    excitation = scenarios.lock_and_release(wheel_radius=p["wheel_radius"])
    kinematics = Kinematics.of(
        FrictionLaw.from_params(p),
        TireInputs.of(excitation.omega, excitation.vx, excitation.vy, NORMAL_FORCE),
        p["wheel_radius"],
    )
    locked = excitation.omega == 0.0
    c0 = kinematics.c0.max(axis=1)
    assert c0[locked].min() > 1e4
    closed, closed_counts = series(p, excitation)
    rk4, counts = series({**p, **RK4}, excitation)
    period = 1.0 / p["rate_hz"]
    assert np.array_equal(
        counts[locked], np.ceil(c0[locked] * (period / _kernel.SUBSTEP_RULE["rate_limit"]))
    )
    assert counts[locked].min() == 33 and np.all(closed_counts[locked] == 1)
    assert np.all(np.abs(rk4).max(axis=0) <= np.abs(closed).max(axis=0) * (1.0 + 1e-3))
    assert peak_relative_error(rk4, closed).max() <= 1e-3


def test_a_switch_at_run_time_keeps_the_state():
    """closed_form to rk4 while locked, back after the release: the step of each switch emits
    exactly the closed form's forces (the same state), the sub-step counts follow the integrator,
    and the run stays within 1e-3 of peak of the closed form's."""
    p = params.validate({})
    excitation = scenarios.lock_and_release(wheel_radius=p["wheel_radius"])
    closed, switched = TireForceEstimator(p), TireForceEstimator(p)
    outcomes, forces, counts = [], [], []
    for k in range(len(excitation.t)):
        for estimator in (closed, switched):
            estimator.hold_spin(excitation.omega[k])
            estimator.hold_velocity(excitation.vx[k], excitation.vy[k])
            if k == 0:
                estimator.start(0)
        if k in (600, 1300):
            outcomes.append(
                switched.reconfigure({"integrator": "rk4" if k == 600 else "closed_form"})
            )
        samples = closed.tick(), switched.tick()
        forces.append([sample.forces[0] for sample in samples])
        counts.append([sample.substeps for sample in samples])
    forces, counts = np.array(forces), np.array(counts)
    assert outcomes == ["next step", "next step"]
    assert np.array_equal(forces[:601, 0], forces[:601, 1])
    assert np.array_equal(counts[:600, 0], counts[:600, 1]) and np.array_equal(
        counts[1300:, 0], counts[1300:, 1]
    )
    assert counts[600, 0] == 1 and counts[600, 1] == 33
    assert 0.0 < peak_relative_error(forces[:, 1], forces[:, 0]).max() <= 1e-3


def test_simulate_replay_and_the_verb_take_the_integrator(tmp_path):
    """lugre_tire_ros.simulate(..., integrator="rk4"), replay and the simulate verb with
    integrator: rk4 in the parameter file give the same forces (the bundled lock-and-release bag at
    500 Hz), other than the closed form's (measured 1.3e-3 of peak Mz at this rate); a name that is
    no integrator is refused by name."""
    rate = {"rate_hz": 500.0}
    replayed = replay(BAG, params.validate({**rate, **RK4}))
    _, rows = held_inputs(BAG)
    by_api = lugre_tire_ros.simulate(*rows.T, **rate, **RK4)
    closed = lugre_tire_ros.simulate(*rows.T, **rate)
    columns = [
        np.column_stack([result[name] for name in ("fx", "fy", "mz")])
        for result in (by_api, closed)
    ]
    np.savetxt(
        tmp_path / "in.csv", rows, delimiter=",", fmt="%.17g", header="t,omega,vx,vy", comments=""
    )
    (tmp_path / "p.yaml").write_text(
        "lugre_tire:\n  ros__parameters:\n    rate_hz: 500.0\n    integrator: rk4\n"
    )
    verb = subprocess.run(
        [
            sys.executable,
            "-m",
            "lugre_tire_ros.cli",
            "simulate",
            "--params",
            str(tmp_path / "p.yaml"),
            "--input",
            str(tmp_path / "in.csv"),
            "--output",
            str(tmp_path / "out.csv"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert verb.returncode == 0, verb.stderr
    by_verb = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)[:, 1:]
    scale = np.abs(columns[0]).max(axis=0)
    assert np.all(np.abs(replayed.forces - columns[0]).max(axis=0) <= 1e-9 * scale)
    assert np.all(np.abs(by_verb - columns[0]).max(axis=0) <= 1e-9 * scale)
    assert 1e-4 < peak_relative_error(columns[0], columns[1]).max() <= 2e-3
    with pytest.raises(ValueError, match="integrator"):
        lugre_tire_ros.simulate(*rows.T, integrator="euler")
    assert params.SPECS["integrator"].choices == exact.INTEGRATORS
