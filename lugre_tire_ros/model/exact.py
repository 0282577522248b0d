"""The exact lumped LuGre tire model by the method of moments (TVS 2004, secs. 3-4).

One engine for any piecewise-polynomial load: the moments of each load segment (MomentLayout)
and the point values of z at the segment ends that close their ODEs (sec. 3.1) are the state, 5
for the uniform load, 19 trapezoidal, 13 quartic. This module lays the moments out in NumPy; the
compiled kernel (model/_kernel.py) steps them (ExactLumpedModel).
Guide: doc/model.md (equations; the step and its exactness).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .friction import FrictionLaw
from .loads import PiecewisePolynomialLoad
from .lumped import KernelModel, _kernel


@dataclass(frozen=True)
class MomentLayout:
    """Which moments the state holds and the constant matrices of their ODEs."""

    ends: np.ndarray  # (E,) segment right ends xi_1..xi_S, m
    direction: np.ndarray  # (K,) 0 = x, 1 = y
    segment: np.ndarray  # (K,)
    power: np.ndarray  # (K,)
    shift: np.ndarray  # (K, K) p/l couplings M_{p-1} -> M_p, 1/m
    source: np.ndarray  # (K,) l/(p+1), m
    boundary: np.ndarray  # (K, 2E) signs of z(t, b), z(t, a) in each moment equation
    force_weights: np.ndarray  # (2, K) int z_i fn = force_weights[i] . M
    torque_weights: np.ndarray  # (K,) int z_y fn (L/2 - xi) = torque_weights . M
    torque_viscous: float  # int fn (L/2 - xi) dxi, m (the sigma2 term's weight; int fn = 1)

    @functools.cached_property
    def output_weights(self) -> np.ndarray:
        """(K, 3): int z_x fn, int z_y fn, int z_y fn (L/2 - xi) as weights of the moments."""
        return np.column_stack([self.force_weights[0], self.force_weights[1], self.torque_weights])

    @functools.cached_property
    def state_output_weights(self) -> np.ndarray:
        """(K + 2E, 6): weights of the state [M, z_ends] in int z W (first three columns) and in
        the transport part of int dz/dt W per |omega r| (the shift and the boundary inflow), for
        W = fn, fn, fn (L/2 - xi)."""
        ends = 2 * len(self.ends)
        stiffness = np.vstack([self.output_weights, np.zeros((ends, 3))])
        transport = np.vstack(
            [self.shift.T @ self.output_weights, self.boundary.T @ self.output_weights]
        )
        return np.hstack([stiffness, transport])

    @functools.cached_property
    def source_output(self) -> np.ndarray:
        """(3,): the source l/(p+1) in int dz/dt W per v_r of the column's direction, m."""
        return self.source @ self.output_weights

    @property
    def size(self) -> int:
        return len(self.direction) + 2 * len(self.ends)

    @classmethod
    def of(cls, load: PiecewisePolynomialLoad) -> "MomentLayout":
        segments = load.segments
        n_seg = len(segments)
        rows = [
            (d, j, p)
            for d in (0, 1)
            for j, (_, _, c) in enumerate(segments)
            for p in range(len(c) + d)
        ]
        size = len(rows)
        direction = np.array([r[0] for r in rows])
        segment = np.array([r[1] for r in rows])
        power = np.array([r[2] for r in rows])
        lengths = np.array([b - a for a, b, _ in segments])
        shift = np.zeros((size, size))
        boundary = np.zeros((size, 2, n_seg))
        force_weights = np.zeros((2, size))
        torque_weights = np.zeros(size)
        half = 0.5 * load.patch_length
        local = [load.local_coefficients(j) for j in range(n_seg)]
        for r, (d, j, p) in enumerate(rows):
            if p > 0:
                shift[r, r - 1] = p / lengths[j]
            boundary[r, d, j] = -1.0
            if p == 0 and j > 0:
                boundary[r, d, j - 1] = 1.0
            c = local[j]
            if p < len(c):
                force_weights[d, r] = c[p]
            if d == 1:
                a = segments[j][0]
                # (L/2 - xi) fn = (L/2 - a) sum c_k u^k - l sum c_k u^(k+1)
                torque_weights[r] = (half - a) * (c[p] if p < len(c) else 0.0) - lengths[j] * (
                    c[p - 1] if p >= 1 else 0.0
                )
        torque_viscous = half - load.integral_of_power(1)
        return cls(
            np.array(load.breakpoints[1:]),
            direction,
            segment,
            power,
            shift,
            lengths[segment] / (power + 1),
            boundary.reshape(size, 2 * n_seg),
            force_weights,
            torque_weights,
            torque_viscous,
        )


#: The exact model's integrators (params `integrator`): the closed-form step, or classical RK4.
INTEGRATORS = ("closed_form", "rk4")


class ExactLumpedModel(KernelModel):
    """Exact aggregate LuGre model for n tires, stepped at a fixed period (model/_kernel.py): in
    closed form (exactly), or by classical RK4 on the moment ODEs.

    On segment [a, b] of length l with load fn = sum_k c_k u^k in the local coordinate
    u = (xi - a) / l, the moments M_p = int_a^b z u^p dxi obey (eqs. 11-12 written in u, a linear
    change of eq. 9's basis)

        dM_p/dt = l/(p+1) v_r - C0 M_p - |omega r| (z(t, b) - [p = 0] z(t, a))
                  + |omega r| p/l M_{p-1}.

    The forces need p <= deg fn in x and y (eq. 15); the aligning moment one more in y
    (eq. 16). The point values z(t, xi) at segment ends close the system (sec. 3.1) and are
    part of the state.
    """

    def __init__(
        self,
        law: FrictionLaw,
        load: PiecewisePolynomialLoad,
        wheel_radius: float,
        period: float,
        n: int = 1,
        history_s: float = 2.0,
        integrator: str = "closed_form",
    ):
        self.layout = layout = MomentLayout.of(load)
        shift = np.concatenate([[0.0], np.diag(layout.shift, -1)]) * (layout.power > 0)
        breakpoints = np.asarray(load.breakpoints, float)
        kernel = _kernel.ExactKernel(
            n=n,
            period=float(period),
            radius=float(wheel_radius),
            length=float(load.patch_length),
            history_steps=int(round(history_s / period)),
            direction=layout.direction.astype(np.intc),
            segment=layout.segment.astype(np.intc),
            power=layout.power.astype(np.intc),
            shift=np.ascontiguousarray(shift),
            source=np.ascontiguousarray(layout.source, float),
            ends=layout.ends.astype(float),
            segment_start=breakpoints[:-1].copy(),
            segment_stop=breakpoints[1:].copy(),
            output_weights=np.ascontiguousarray(layout.state_output_weights),
            source_output=np.ascontiguousarray(layout.source_output),
            viscous=np.array([1.0, 1.0, layout.torque_viscous]),
        )
        super().__init__(law, load, wheel_radius, period, n, kernel)
        self.history = kernel.closure_history()  # records, size, anchored, fields_of(i)
        self.integrator = integrator

    @property
    def integrator(self) -> str:
        """closed_form or rk4 (INTEGRATORS); a change takes effect from the next step on, the state
        kept (both step the same moments, z at the ends and closure history)."""
        return self._integrator

    @integrator.setter
    def integrator(self, name: str) -> None:
        if name not in INTEGRATORS:
            raise ValueError(f"unknown integrator {name!r}")
        self._integrator = name
        self.kernel.set_integrator(name == "rk4")

    @property
    def n_states(self) -> int:
        return self.layout.size

    @property
    def state(self) -> np.ndarray:
        """(n, n_states): the moments, then z_x and z_y at the segment ends (a copy)."""
        return self.kernel.state_array().copy()

    @property
    def z_ends(self) -> np.ndarray:
        """(n, 2, E) copy of z_x, z_y at the segment ends, m."""
        return self.state[:, len(self.layout.direction) :].reshape(self.n, 2, -1)

    @property
    def resyncs(self) -> int:
        """Re-derivations of the moments from the closure so far (all tires)."""
        return self.kernel.resync_count()
