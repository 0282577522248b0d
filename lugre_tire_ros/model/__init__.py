"""LuGre tire models (no rclpy below this package): the lumped models on one compiled kernel
(model/_kernel.py), the distributed reference solver in NumPy (the test-only Eulerian and grid
solvers are in the repository's benchmarks/, not in the package).

`build(params, n)` makes the model the parameters name; every model has
initialize(inputs), step(inputs) -> sub-steps, output(inputs) -> (n, 3) [fx, fy, mz];
run_series(model, inputs) runs held inputs (T, n) from the current state.
Guides: doc/model.md, doc/integrators.md.
"""

from __future__ import annotations

import numpy as np

from . import loads
from .approximate import ApproximateLumpedModel
from .base import Kinematics, TireInputs, run_series, run_stepwise
from .exact import ExactLumpedModel
from .friction import FrictionLaw

#: The reference solver, imported on first use (a replay or simulate of a lumped model needs none).
_REFERENCES = {"DistributedModel": "distributed"}

__all__ = [
    "ApproximateLumpedModel",
    "DistributedModel",
    "ExactLumpedModel",
    "FrictionLaw",
    "Kinematics",
    "TireInputs",
    "build",
    "loads",
    "run_series",
    "run_stepwise",
]


def build(params: dict, n: int = 1):
    """The model named by params['model'] for n tires, not yet initialised."""
    law = FrictionLaw.from_params(params)
    load = loads.from_params(params)
    common = (law, load, float(np.mean(params["wheel_radius"])), 1.0 / params["rate_hz"], n)
    kind = params["model"]
    if kind == "exact":
        return ExactLumpedModel(
            *common, history_s=params["closure_history"], integrator=params["integrator"]
        )
    if kind == "kappa":
        return ApproximateLumpedModel(*common, kappa=params["kappa"])
    if kind == "kappa_ss":
        return ApproximateLumpedModel(*common, kappa=None)
    if kind == "distributed":
        from .distributed import DistributedModel

        return DistributedModel(*common)
    raise ValueError(f"unknown model {kind!r}")


def __getattr__(name: str):
    if name in _REFERENCES:
        import importlib

        return getattr(importlib.import_module(f".{_REFERENCES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
