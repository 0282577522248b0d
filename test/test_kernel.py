"""The kernel's one source: compiled (the package's) and run as plain Python, equal to 1e-12."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.model import TireInputs, _kernel, approximate, exact

SOURCE = Path(_kernel.__file__).with_name("_kernel.py")


@pytest.fixture(scope="module")
def pure_kernel():
    """model/_kernel.py imported as plain Python (Cython's shadow module), not the extension."""
    spec = importlib.util.spec_from_file_location("lugre_tire_kernel_uncompiled", SOURCE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert not module.COMPILED
    return module


def short_series(steps: int, creep: bool) -> TireInputs:
    """Two tires: the lock-and-release excitation, and a slow wheel (transit > history: anchor)."""
    e = scenarios.lock_and_release(wheel_radius=0.3)
    first = [e.omega[300 : 300 + steps], e.vx[300 : 300 + steps], e.vy[300 : 300 + steps]]
    slow = (
        [np.full(steps, 0.15 / 0.3), np.full(steps, 0.16), np.full(steps, 0.01)]
        if creep
        else first
    )
    return TireInputs(
        *(np.stack([a, b], axis=1) for a, b in zip(first, slow)), np.full((steps, 2), 4000.0)
    )


@pytest.mark.parametrize(
    "model_name, distribution, integrator",
    [
        ("exact", "quartic", "closed_form"),
        ("exact", "trapezoidal", "closed_form"),
        ("exact", "trapezoidal", "rk4"),
        ("kappa_ss", "quartic", "closed_form"),
        ("kappa", "uniform", "closed_form"),
    ],
)
def test_uncompiled_source_equals_the_extension(
    model_name, distribution, integrator, pure_kernel, monkeypatch
):
    p = params.validate(
        {
            "model": model_name,
            "distribution": distribution,
            "closure_history": 0.01,
            "integrator": integrator,
        }
    )
    inputs = short_series(30, creep=model_name == "exact")
    compiled = model.build(p, n=2)
    expected, expected_counts = compiled.run(inputs)
    for module in (exact, approximate):
        monkeypatch.setattr(module, "_kernel", pure_kernel)
    uncompiled = model.build(p, n=2)
    assert not isinstance(uncompiled.kernel, (_kernel.ExactKernel, _kernel.ApproximateKernel))
    out, counts = uncompiled.run(inputs)
    assert np.array_equal(counts, expected_counts)
    assert np.abs(out - expected).max() <= 1e-12 * np.abs(expected).max()
    if model_name == "exact":
        assert compiled.history.anchored and uncompiled.history.anchored
        assert counts.max() > 1


def test_the_package_runs_the_extension():
    assert _kernel.COMPILED and Path(_kernel.__file__).suffix != ".py"


@pytest.mark.parametrize("distribution", ["uniform", "trapezoidal", "quartic"])
def test_kappa_ss_rates_in_closed_form_equal_adaptive_quadrature(
    distribution, pure_kernel, monkeypatch
):
    """kappa_ss |omega r| / L and kappa~_ss |omega r| / L (eqs. 31-33 for the load) of the kernel's
    closed form against scipy's adaptive quadrature, from free rolling (C0 L / |omega r| ~ 0.02)
    to a nearly locked wheel (~1e5): the series and the recurrence sides of x = 2 both."""
    from scipy import integrate

    monkeypatch.setattr(approximate, "_kernel", pure_kernel)
    p = params.validate({"model": "kappa_ss", "distribution": distribution})
    tire = model.build(p)
    load, kernel = tire.load, tire.kernel
    pieces = list(zip(load.breakpoints[:-1], load.breakpoints[1:]))

    def integral(f, layer):
        """int_0^L f by pieces,
        each split where the boundary layer (width layer, m) of its start ends."""
        cuts = [
            (a, b, [a + layer * m for m in (1.0, 40.0) if a + layer * m < b]) for a, b in pieces
        ]
        return sum(
            integrate.quad(f, a, b, points=inner or None, epsabs=0.0, epsrel=1e-13, limit=2000)[0]
            for a, b, inner in cuts
        )

    damping = []
    for omega, vy in (
        (66.7, 0.002),
        (67.0, 0.05),
        (66.0, 0.4),
        (60.0, 0.4),
        (40.0, 0.4),
        (5.0, 0.4),
        (0.5, 0.4),
        (1e-3, 0.4),
    ):
        kernel.hold(np.array([omega]), np.array([20.0]), np.array([vy]), np.array([4000.0]))
        c0, w = np.asarray(kernel.c0)[0], omega * p["wheel_radius"]
        for d in range(2):
            beta = c0[d] / w
            entry = integral(lambda x: load(x) * np.exp(-beta * x), 1.0 / beta)
            rho = integral(lambda x: load(x) * -np.expm1(-beta * x) / c0[d], 1.0 / beta)
            assert kernel.force_rate[0, d] == pytest.approx(entry / rho, rel=1e-11)
        moment_entry = integral(lambda x: x * load(x) * np.exp(-beta * x), 1.0 / beta)
        moment_rho = integral(lambda x: x * load(x) * -np.expm1(-beta * x) / c0[1], 1.0 / beta)
        assert kernel.torque_rate[0] == pytest.approx(
            (w * rho + moment_entry) / moment_rho, rel=1e-11
        )
        damping.append(beta * load.patch_length)
    assert min(damping) < 0.1 and max(damping) > 1e4
