"""Approximate lumped LuGre models the paper compares with (TVS 2004, sec. 5, eqs. 29-33): kappa
constant, or kappa_ss / kappa~_ss matched to the distributed model's steady state for the load
(eq. 31 for the uniform load). Their equations are in model/_kernel.py (ApproximateKernel),
which steps them; this module sets up the load's quadrature.
Guides: doc/model.md, doc/integrators.md.
"""

from __future__ import annotations

import numpy as np

from .friction import FrictionLaw
from .loads import PiecewisePolynomialLoad
from .lumped import KernelModel, _kernel


class ApproximateLumpedModel(KernelModel):
    """kappa (constant) or kappa_ss (steady-state matched) lumped model for n tires."""

    n_states = 3

    def __init__(
        self,
        law: FrictionLaw,
        load: PiecewisePolynomialLoad,
        wheel_radius: float,
        period: float,
        n: int = 1,
        kappa: float | None = 1.2,
    ):
        """kappa=None selects kappa_ss."""
        starts = np.array([a for a, _, _ in load.segments])
        lengths = np.array([b - a for a, b, _ in load.segments])
        terms = max(len(c) for _, _, c in load.segments) + 1  # xi fn: one degree more
        load_terms, moment_terms = np.zeros((len(starts), terms)), np.zeros((len(starts), terms))
        for j, (a, span) in enumerate(zip(starts, lengths)):
            local = load.local_coefficients(j)
            load_terms[j, : len(local)] = local
            moment_terms[j, : len(local)] += a * local  # xi fn = (a + l u) fn
            moment_terms[j, 1 : len(local) + 1] += span * local
        kernel = _kernel.ApproximateKernel(
            n,
            float(period),
            float(wheel_radius),
            float(load.patch_length),
            0.0 if kappa is None else float(kappa),
            load.integral_of_power(1),
            starts,
            lengths,
            load_terms,
            moment_terms,
        )
        self._kappa = kappa
        super().__init__(law, load, wheel_radius, period, n, kernel)

    @property
    def kappa(self) -> float | None:
        """Constant kappa, or None for kappa_ss."""
        return self._kappa

    @kappa.setter
    def kappa(self, kappa: float | None) -> None:
        self._kappa = kappa
        self.kernel.set_kappa(0.0 if kappa is None else float(kappa))

    @property
    def state(self) -> np.ndarray:
        """(n, 3): z_x, z_y, z~_y (a copy)."""
        return self.kernel.state_array().copy()
