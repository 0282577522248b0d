"""Every model across the schema's ranges (benchmarks.ranges: fixed seed, the draws the worst-step
row of `python -m benchmarks --only targets` times): finite outputs, within the friction bound (the
lumped models, which apply it), and a bounded count of sub-steps or pieces per step."""

import math

import numpy as np
import pytest

from benchmarks.ranges import LUMPED, friction_bound, run_draw, schema_draws

#: The exact model's pieces per step: at most 11 over these draws; a bound with margin.
MAX_PIECES = 32
#: The RK4 models' sub-step rule (model._kernel.substeps): h |omega r| / L <= 0.5 per sub-step.
STEP_RATE_LIMIT = 0.5
#: Hence their most sub-steps a step: |omega r| <= core.MAX_SPEED over the shortest patch
#: at the default rate.
MAX_SUBSTEPS = math.ceil(1.0e3 / 0.01 / 1000.0 / STEP_RATE_LIMIT)


@pytest.mark.parametrize("model", LUMPED)
def test_lumped_models_are_finite_bounded_and_sub_stepped_within_their_rule(model):
    for draw in schema_draws(model, 40, 200):
        run = run_draw(draw)
        p, inputs = draw.params, draw.inputs
        assert np.all(np.isfinite(run.forces)), p
        assert np.all(
            np.hypot(run.forces[:, 0], run.forces[:, 1]) <= friction_bound(draw) * (1 + 1e-9)
        ), p
        if model == "exact":
            assert run.substeps.max() <= MAX_PIECES, p
        else:
            rule = [
                math.ceil(
                    abs(w) * p["wheel_radius"] / p["patch_length"] / p["rate_hz"] / STEP_RATE_LIMIT
                )
                for w in inputs.omega
            ]
            assert np.all(run.substeps <= np.maximum(rule, 1)), p
            assert run.substeps.max() <= MAX_SUBSTEPS, p


def test_a_surface_speed_over_the_speed_limit_is_refused_everywhere():
    """|omega r| above core.MAX_SPEED is no wheel (and would cost the approximate models thousands
    of sub-steps a step): simulate refuses it with the reason, the node's and replay's checks drop
    it."""
    from lugre_tire_ros import simulate
    from lugre_tire_ros.core import MAX_SPEED, spin_limit, wheel_spin

    t = np.linspace(0.0, 0.01, 11)
    one = np.ones_like(t)
    with pytest.raises(ValueError, match="surface speed"):
        simulate(t, 1.01 * MAX_SPEED / 3.0 * one, 20.0 * one, 0.0 * one, wheel_radius=3.0)
    assert simulate(t, 0.99 * MAX_SPEED / 3.0 * one, 20.0 * one, 0.0 * one, wheel_radius=3.0)[
        "fx"
    ].shape == (11,)
    limit = spin_limit(3.0)
    assert limit == pytest.approx(MAX_SPEED / 3.0)
    assert wheel_spin(["wheel"], [1.01 * limit], "wheel", limit)[0] is None
    assert wheel_spin(["wheel"], [0.99 * limit], "wheel", limit)[1] is None


def test_the_distributed_reference_is_finite_across_the_ranges():
    for draw in schema_draws("distributed", 5, 40):
        assert np.all(np.isfinite(run_draw(draw).forces)), draw.params
