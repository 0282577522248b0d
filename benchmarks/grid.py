"""Distributed (PDE) LuGre tire model, eqs. 1-4, discretised on a Lagrangian grid.

The finite-resolution way to solve the PDE, for comparing cost and accuracy with the exact
lumped model: z(t, xi) is carried by `resolution` material points (``particles``) per
patch length that move with the patch and obey eq. 19 exactly with held inputs; the forces
are trapezoidal quadratures over them, O(spacing^2). The force
needs dz/dt at fixed xi, taken from eq. 1 and integrated by parts over each load segment:

    int dz/dt W = v_r int W - C0 int z W - |omega r| (sum_j [W]_j z(t, xi_j) - int z W'),

with W = fn for the forces and W = fn (L/2 - xi) for the aligning moment, [W]_j its drop at
the segment end xi_j (loads.PiecewisePolynomialLoad.end_drops).
"""

from __future__ import annotations

import numpy as np

from lugre_tire_ros.model.base import Kinematics, TireInputs, TireModel, rolling_direction
from lugre_tire_ros.model.distributed import profile_forces
from lugre_tire_ros.model.friction import FrictionLaw
from lugre_tire_ros.model.loads import PiecewisePolynomialLoad

from . import particles

P = np.polynomial.polynomial


class GridModel(TireModel):
    """Lagrangian-grid solution of the distributed model for n tires at a fixed period."""

    def __init__(
        self,
        law: FrictionLaw,
        load: PiecewisePolynomialLoad,
        wheel_radius: float,
        period: float,
        n: int = 1,
        resolution: int = 2000,
    ):
        self.law, self.load, self.wheel_radius, self.period, self.n = (
            law,
            load,
            float(wheel_radius),
            float(period),
            n,
        )
        self.resolution = int(resolution)
        half = 0.5 * load.patch_length
        # Per segment: (a, b, fn, fn', W, W') as coefficient arrays in xi.
        self._weights = []
        for a, b, c in load.segments:
            torque = P.polymul(c, [half, -1.0])
            self._weights.append((a, b, c, P.polyder(c), torque, P.polyder(torque)))
        self._drops = load.end_drops()
        self._profiles: list = []

    @property
    def n_states(self) -> int:
        return int(sum(len(pos) for pos, _ in self._profiles)) * 2

    def kinematics(self, inputs: TireInputs) -> Kinematics:
        return Kinematics.of(self.law, inputs, self.wheel_radius)

    def initialize(self, inputs: TireInputs) -> None:
        kin = self.kinematics(inputs)
        self._profiles = [
            particles.steady(
                self.load.patch_length, self.resolution, kin.w[i], kin.vr[i], kin.c0[i]
            )
            for i in range(self.n)
        ]

    def step(self, inputs: TireInputs) -> int:
        kin = self.kinematics(inputs)
        spacing = self.load.patch_length / self.resolution
        self._profiles = [
            particles.advance(
                pos,
                val,
                kin.w[i],
                kin.vr[i],
                kin.c0[i],
                self.period,
                spacing,
                self.load.patch_length,
            )
            for i, (pos, val) in enumerate(self._profiles)
        ]
        return 1

    def profile(self, i: int, xi) -> np.ndarray:
        """z(t, xi) of tire i, shape (len(xi), 2)."""
        positions, values = self._profiles[i]
        return particles.interpolate(positions, values, np.asarray(xi, float))

    def _integrals(self, i: int):
        """int z (fn, fn', W, W') dxi per direction (4, 2)."""
        positions, values = self._profiles[i]
        totals = np.zeros((4, 2))
        for a, b, *weights in self._weights:
            inside = positions[(positions > a) & (positions < b)]
            xi = np.concatenate([[a], inside, [b]])
            z = self.profile(i, xi)
            for row, weight in enumerate(weights):
                totals[row] += np.trapezoid(z * P.polyval(xi, weight)[:, None], xi, axis=0)
        return totals

    def output(self, inputs: TireInputs) -> np.ndarray:
        kin = self.kinematics(inputs)
        ends = self.load.breakpoints[1:]
        out = np.empty((self.n, 3))
        for i in range(self.n):
            out[i] = profile_forces(
                self.law, self.load, kin, i, self._integrals(i), self.profile(i, ends), self._drops
            )
        out[:, 2] *= rolling_direction(inputs)
        return inputs.normal_force[:, None] * out
