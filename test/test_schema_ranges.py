"""Every model across the schema's ranges (benchmarks.ranges: fixed seed, the draws the worst-step
row of `lugre-tire bench --only targets` times): finite outputs, within the friction bound (the
lumped models, which apply it), and a bounded count of sub-steps or pieces per step."""
import math

import numpy as np
import pytest

from lugre_tire_ros.benchmarks.ranges import LUMPED, friction_bound, run_draw, schema_draws

#: The exact model's pieces per step: at most 11 over these draws; a bound with margin.
MAX_PIECES = 32
#: The RK4 models' sub-step rule (model._kernel.substeps): h |omega r| / L <= 0.5 per sub-step.
STEP_RATE_LIMIT = 0.5


@pytest.mark.parametrize("model", LUMPED)
def test_lumped_models_are_finite_bounded_and_sub_stepped_within_their_rule(model):
    for draw in schema_draws(model, 40, 200):
        run = run_draw(draw)
        p, inputs = draw.params, draw.inputs
        assert np.all(np.isfinite(run.forces)), p
        assert np.all(np.hypot(run.forces[:, 0], run.forces[:, 1]) <= friction_bound(draw) * (1 + 1e-9)), p
        if model == "exact":
            assert run.substeps.max() <= MAX_PIECES, p
        else:
            rule = [math.ceil(abs(w) * p["wheel_radius"] / p["patch_length"] / p["rate_hz"] / STEP_RATE_LIMIT)
                    for w in inputs.omega]
            assert np.all(run.substeps <= np.maximum(rule, 1)), p


def test_the_distributed_reference_is_finite_across_the_ranges():
    for draw in schema_draws("distributed", 5, 40):
        assert np.all(np.isfinite(run_draw(draw).forces)), draw.params
