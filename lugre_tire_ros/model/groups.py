"""Tires in groups of their own model: a car whose front and rear tires differ
(per-axle parameters).

A TireGroups model steps n tires as the models of its groups, each over a slice of the tires
with its own friction law and load shape; every call is its groups' calls on their slices, and
the outputs are put back in tire order. With one group a caller uses that group's model itself.
Guide: doc/vehicle.md (front and rear tires may differ).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .base import TireInputs, TireModel, run_series


def _of(inputs: TireInputs, tires: slice) -> TireInputs:
    """The inputs (..., n) of the tires in the slice, contiguous."""
    return TireInputs(*(np.ascontiguousarray(values[..., tires]) for values in inputs))


class TireGroups(TireModel):
    """n tires as groups [(tires slice, model of those tires)], the slices tiling 0..n in order."""

    def __init__(self, groups: Sequence[tuple[slice, TireModel]]):
        self.groups = list(groups)
        self.n = self.groups[-1][0].stop
        self.last_substeps = 0

    @property
    def models(self) -> list[TireModel]:
        return [model for _, model in self.groups]

    def initialize(self, inputs: TireInputs) -> None:
        """Steady state of the held inputs (sec. 4.4), group by group."""
        for tires, model in self.groups:
            model.initialize(_of(inputs, tires))

    def output(self, inputs: TireInputs) -> np.ndarray:
        """(n, 3) fx, fy (N), mz (N m) with held inputs."""
        return np.concatenate([model.output(_of(inputs, tires)) for tires, model in self.groups])

    def step(self, inputs: TireInputs) -> int:
        """Advance one period; the largest sub-step count of the groups."""
        self.last_substeps = max(model.step(_of(inputs, tires)) for tires, model in self.groups)
        return self.last_substeps

    def advance(self, inputs: TireInputs) -> tuple[np.ndarray, int]:
        parts = [model.advance(_of(inputs, tires)) for tires, model in self.groups]
        self.last_substeps = max(substeps for _, substeps in parts)
        return np.concatenate([forces for forces, _ in parts]), self.last_substeps

    def run(self, inputs: TireInputs, resume: bool = False):
        """Outputs (T, n, 3) and sub-step counts (T,) of held inputs (T, n): initialize(u_0) unless
        resume, then each group's time loop over its tires."""
        out, counts = (
            np.empty(inputs.omega.shape + (3,)),
            np.zeros(inputs.omega.shape[0], dtype=np.int64),
        )
        for tires, model in self.groups:
            part = _of(inputs, tires)
            if not resume and len(part.omega):
                model.initialize(TireInputs(*(values[0] for values in part)))
            out[:, tires], group_counts = run_series(model, part)
            np.maximum(counts, group_counts, out=counts)
        if len(counts):
            self.last_substeps = int(counts[-1])
        return out, counts

    @property
    def friction_level(self) -> np.ndarray:
        """(n,) theta per tire."""
        return np.concatenate([np.asarray(model.friction_level) for model in self.models])

    @friction_level.setter
    def friction_level(self, theta) -> None:
        theta = np.broadcast_to(np.asarray(theta, float), (self.n,))
        for tires, model in self.groups:
            model.friction_level = theta[tires].copy()
