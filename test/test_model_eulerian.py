"""The Eulerian method-of-lines solver of the distributed model against the reference solution."""

import functools

import numpy as np
import pytest

from benchmarks.eulerian import EulerianModel
from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.model import TireInputs
from lugre_tire_ros.model.friction import relax
from model_runs import NORMAL_FORCE, peak_relative_error, run

SCENARIOS = {
    "braking_ramp": lambda radius: scenarios.braking_ramp(4.0, radius),
    "lock_and_release": lambda radius: scenarios.lock_and_release(wheel_radius=radius),
}


def eulerian(p: dict, resolution: int, scheme: str, n: int = 1) -> EulerianModel:
    return EulerianModel(
        model.FrictionLaw.from_params(p),
        model.loads.from_params(p),
        p["wheel_radius"],
        1.0 / p["rate_hz"],
        n,
        resolution,
        scheme,
    )


@functools.lru_cache(maxsize=None)
def reference(distribution: str, scenario: str):
    """(parameters, excitation, distributed reference forces (T, 3)) of a scenario by name."""
    p = params.validate({"distribution": distribution})
    excitation = SCENARIOS[scenario](p["wheel_radius"])
    return p, excitation, run(dict(p, model="distributed"), excitation)[0]


def run_eulerian(m: EulerianModel, excitation):
    """Forces of tire 0 (T, 3) at every sample and the largest |sigma0 z| / mu_s seen."""
    out, bristle = np.empty((len(excitation.t), 3)), 0.0
    for k in range(len(excitation.t)):
        u = TireInputs.of(
            excitation.omega[k], excitation.vx[k], excitation.vy[k], NORMAL_FORCE, n=m.n
        )
        if k == 0:
            m.initialize(u)
        out[k] = m.output(u)[0]
        m.step(u)
        bristle = max(bristle, float(np.max(np.abs(m.law.sigma0[:, None] * m.z))) / m.law.mu_s)
    return out, bristle


@pytest.mark.parametrize(
    "scheme, coarse_error, fine_error, order",
    [("upwind1", 0.06, 0.03, 1.0), ("upwind2", 3e-3, 7e-4, 2.0)],
)
def test_converges_to_the_distributed_reference_at_the_scheme_order(
    scheme, coarse_error, fine_error, order
):
    p, excitation, reference_forces = reference("quartic", "braking_ramp")
    errors = [
        peak_relative_error(
            run_eulerian(eulerian(p, resolution, scheme), excitation)[0], reference_forces
        ).max()
        for resolution in (100, 200)
    ]
    assert errors[0] < coarse_error and errors[1] < fine_error, errors
    assert abs(np.log2(errors[0] / errors[1]) - order) < 0.1, errors


@pytest.mark.parametrize("scheme", ["upwind1", "upwind2"])
def test_stiff_lock_finite_bounded_and_close(scheme):
    """Wheel lock at 20 m/s (C0 h ~ 16): sub-steps keep RK4 stable;
    bristles stay below mu_s / sigma0."""
    p, excitation, reference_forces = reference("trapezoidal", "lock_and_release")
    m = eulerian(p, 200, scheme)
    forces, bristle = run_eulerian(m, excitation)
    assert np.all(np.isfinite(forces)) and np.all(np.isfinite(m.z))
    assert 0.8 < bristle <= 1.0
    error = peak_relative_error(forces, reference_forces).max()
    assert error < (0.02 if scheme == "upwind1" else 5e-4), error
    locked = TireInputs.of(0.0, 20.0, 0.0, NORMAL_FORCE)
    kin = m.kinematics(locked)
    # the relaxation limit C0 dt <= 1 binds
    assert m.step(locked) == int(np.ceil(kin.c0.max() * m.period))


@pytest.mark.parametrize("scheme, order", [("upwind1", 1.0), ("upwind2", 2.0)])
def test_steady_state_close_to_closed_form_and_held_by_rk4(scheme, order):
    p = params.validate({"distribution": "quartic"})
    excitation = scenarios.braking_ramp(4.0, p["wheel_radius"])
    u = TireInputs.of(excitation.omega[0], excitation.vx[0], excitation.vy[0], NORMAL_FORCE)
    exact = model.DistributedModel(
        model.FrictionLaw.from_params(p),
        model.loads.from_params(p),
        p["wheel_radius"],
        1.0 / p["rate_hz"],
    )
    exact.initialize(u)
    profile_errors, force_errors = [], []
    for resolution in (200, 400):
        m = eulerian(p, resolution, scheme)
        m.initialize(u)
        kin = m.kinematics(u)
        # eq. 28
        closed_form = relax(kin.vr[0][:, None], kin.c0[0][:, None], m.xi[None, :] / kin.w[0])
        profile_errors.append(np.abs(m.z[0] - closed_form).max() / np.abs(closed_form).max())
        force_errors.append(
            np.abs(m.output(u) - exact.output(u)).max() / np.abs(exact.output(u)).max()
        )
        held = m.z.copy()
        assert m.step(u) > 1
        assert np.abs(m.z - held).max() <= 1e-12 * np.abs(held).max()
    assert profile_errors[1] < (6e-3 if scheme == "upwind1" else 6e-4), profile_errors
    assert force_errors[1] < (1.5e-3 if scheme == "upwind1" else 1.5e-5), force_errors
    for errors in (profile_errors, force_errors):
        assert abs(np.log2(errors[0] / errors[1]) - order) < 0.2, errors


def test_batch_equals_single_runs():
    """Tires with different sub-step counts in one batch: each as if alone (dt = 0 once done)."""
    p = params.validate({"distribution": "quartic"})
    excitations = [
        scenarios.braking_ramp(4.0, p["wheel_radius"], duration=0.3),
        scenarios.lock_and_release(wheel_radius=p["wheel_radius"]),
    ]
    steps = len(excitations[0].t)
    singles = [
        run_eulerian(
            eulerian(p, 100, "upwind2"),
            scenarios.Excitation(e.t[:steps], e.omega[:steps], e.vx[:steps], e.vy[:steps]),
        )[0]
        for e in excitations
    ]
    batch, out, counts = eulerian(p, 100, "upwind2", n=2), np.empty((steps, 2, 3)), set()
    for k in range(steps):
        u = TireInputs.of(
            *(
                [e.omega[k] for e in excitations],
                [e.vx[k] for e in excitations],
                [e.vy[k] for e in excitations],
            ),
            NORMAL_FORCE,
        )
        if k == 0:
            batch.initialize(u)
        out[k] = batch.output(u)
        counts.add(tuple(batch.substeps(batch.kinematics(u))))
        batch.step(u)
    assert any(a != b for a, b in counts)
    for i in range(2):
        assert np.abs(out[:, i] - singles[i]).max() <= 1e-12 * np.abs(singles[i]).max()


def test_unknown_scheme_is_refused():
    p = params.validate({})
    with pytest.raises(ValueError, match="unknown scheme 'centred'"):
        eulerian(p, 100, "centred")


def test_bench_builds_each_series_at_its_resolution():
    from benchmarks.suite import SERIES, make_model, series_of

    assert set(SERIES) == {"grid", "upwind1", "upwind2"}
    upwind = make_model("upwind1_300", "trapezoidal", n=2)
    assert isinstance(upwind, EulerianModel) and (upwind.scheme, upwind.resolution, upwind.n) == (
        "upwind1",
        300,
        2,
    )
    assert upwind.n_states == 2 * 2 * 300
    from benchmarks.grid import GridModel

    assert isinstance(make_model("grid_250", "quartic"), GridModel)
    assert isinstance(make_model("exact", "quartic"), model.ExactLumpedModel)
    assert [series_of(name) for name in ("upwind2_50", "grid_8000", "exact", "kappa_ss")] == [
        "upwind2",
        "grid",
        None,
        None,
    ]
