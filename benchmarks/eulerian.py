"""Distributed (PDE) LuGre tire model, eqs. 1-4, by the method of lines on a fixed grid in xi.

The conventional way to solve the PDE, for comparing cost and accuracy with the exact
lumped model: z_j(t) = z(t, xi_j) at the nodes xi_j = j dxi, dxi = L / N (z_0 = 0, the
boundary condition), obey eq. 1 with an upwind difference for dz/dxi,

    dz_j/dt = v_r - C0 z_j - (|omega r| / dxi) sum_k s_k z_{j-k},

first order (s = [1, -1]) or the second-order upwind, limiter-free s = [3/2, -2, 1/2],
which falls back to first order at xi_1. With the inputs held over the model period this
is dz/dt = A z + b with A, b constant, stepped by classical RK4 in m equal sub-steps dt,
written for the linear system as z+ = z + dt (I + dt A/2 + dt^2 A^2/6 + dt^3 A^3/24)(A z + b)
(the same polynomial as the four stages). Sub-steps: dt (C0 + rho |omega r| / dxi) <=
STABLE_RATE, rho = max |symbol| of the difference (2 or 4), puts the spectrum in a
half-disc inside RK4's stability region (its boundary is no closer than 2.61 to 0 in the
left half-plane): the CFL limit |omega r| dt / dxi and the stiffness limit C0 dt at once;
and C0 dt <= RELAXATION_LIMIT for accuracy while the wheel is near lock (stable but
larger C0 dt leaves RK4's relaxation visibly slow there). Forces: the trapezoidal rule over
the nodes against fn and fn (L/2 - xi) (eqs. 3-4), with dz/dt at the nodes from the
semi-discrete right-hand side; the sigma2 terms use the load's exact integrals.
"""

from __future__ import annotations

import numpy as np

from lugre_tire_ros.model.base import (
    Kinematics,
    TireInputs,
    TireModel,
    road_on_tire,
    rolling_direction,
)
from lugre_tire_ros.model.friction import FrictionLaw
from lugre_tire_ros.model.loads import PiecewisePolynomialLoad
from lugre_tire_ros.model.lumped import _kernel

#: Weights s_k on z_{j-k} of dxi dz/dxi at xi_j, per scheme.
SCHEMES = {"upwind1": (1.0, -1.0), "upwind2": (1.5, -2.0, 0.5)}
FIRST_ORDER = SCHEMES["upwind1"]
#: Largest dt (C0 + rho |omega r| / dxi) per RK4 sub-step: stability (see module doc).
STABLE_RATE = 2.5
#: Largest C0 dt per RK4 sub-step: accuracy of the relaxation near lock.
RELAXATION_LIMIT = 1.0


class EulerianModel(TireModel):
    """Method-of-lines (upwind finite differences + RK4) solution of the distributed model
    for n tires at a fixed period, on `resolution` grid intervals over the patch."""

    def __init__(
        self,
        law: FrictionLaw,
        load: PiecewisePolynomialLoad,
        wheel_radius: float,
        period: float,
        n: int = 1,
        resolution: int = 500,
        scheme: str = "upwind2",
    ):
        if scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r} (one of {', '.join(SCHEMES)})")
        self.law, self.load, self.wheel_radius, self.period, self.n = (
            law,
            load,
            float(wheel_radius),
            float(period),
            n,
        )
        self.resolution, self.scheme = int(resolution), scheme
        self.weights = np.asarray(SCHEMES[scheme], float)
        self.spacing = load.patch_length / self.resolution  # dxi, m
        self.symbol_radius = float(np.sum(np.abs(self.weights)))  # max |symbol|: 2 or 4
        self.xi = np.linspace(0.0, load.patch_length, self.resolution + 1)
        trapezoid = np.full(self.resolution + 1, self.spacing)
        trapezoid[[0, -1]] *= 0.5
        fn = load(self.xi) * trapezoid
        # (N + 1, 2): int z fn and int z fn (L/2 - xi) as weights of the nodes.
        self.output_weights = np.column_stack([fn, fn * (0.5 * load.patch_length - self.xi)])
        self.torque_viscous = 0.5 * load.patch_length - load.integral_of_power(1)
        self.z = np.zeros((n, 2, self.resolution + 1))  # z_0 = 0 stays
        shape = (n, 2, self.resolution)
        self._rate, self._stage, self._next, self._product = (np.empty(shape) for _ in range(4))

    @property
    def n_states(self) -> int:
        return self.n * 2 * self.resolution

    def kinematics(self, inputs: TireInputs) -> Kinematics:
        return Kinematics.of(self.law, inputs, self.wheel_radius)

    def initialize(self, inputs: TireInputs) -> None:
        """Steady state of the held inputs for this discretisation (A z + b = 0 at every
        node, solved node by node from xi = 0): RK4 then holds it to rounding."""
        kin = self.kinematics(inputs)
        vr, c0, transport = kin.vr, kin.c0, (kin.w / self.spacing)[:, None]
        self.z[...] = 0.0
        for j in range(1, self.resolution + 1):
            s = self.weights if j >= len(self.weights) - 1 else FIRST_ORDER
            upstream = sum(s[k] * self.z[..., j - k] for k in range(1, len(s)))
            denominator = c0 + transport * s[0]
            np.divide(
                vr - transport * upstream, denominator, out=self.z[..., j], where=denominator > 0.0
            )

    def operator(self, kin: Kinematics):
        """A of the interior nodes xi_1..xi_N: its diagonal (n, 2, N) and the
        coefficients (n, 1, 1) of z_{j-k}, k >= 1 (uniform: the first-order node xi_1 has
        no z_{1-k} inside), 1/s."""
        transport = (kin.w / self.spacing)[:, None, None]
        c0 = kin.c0[..., None]
        diagonal = np.broadcast_to(
            -(c0 + transport * self.weights[0]), (self.n, 2, self.resolution)
        ).copy()
        first = len(self.weights) - 2  # nodes xi_1 .. xi_first: first order
        diagonal[..., :first] = -(c0 + transport * FIRST_ORDER[0])
        return diagonal, [-transport * s for s in self.weights[1:]]

    def _apply(self, diagonal, lower, g, out):
        """out = A g on the interior nodes, with (diagonal, lower) from operator()."""
        np.multiply(diagonal, g, out=out)
        for k, coefficient in enumerate(lower, start=1):
            product = np.multiply(coefficient, g[..., :-k], out=self._product[..., k:])
            out[..., k:] += product
        return out

    def rate(self, kin: Kinematics, operator=None) -> np.ndarray:
        """dz/dt = A z + b at the interior nodes (n, 2, N), 1/s (in a buffer of the model)."""
        diagonal, lower = self.operator(kin) if operator is None else operator
        out = self._apply(diagonal, lower, self.z[..., 1:], self._rate)
        out += kin.vr[..., None]
        return out

    def substeps(self, kin: Kinematics) -> np.ndarray:
        """RK4 sub-steps per tire (n,) from the stability and relaxation limits (module doc)."""
        relaxation = np.max(kin.c0, axis=1)
        rate = np.maximum(
            (relaxation + self.symbol_radius * kin.w / self.spacing) / STABLE_RATE,
            relaxation / RELAXATION_LIMIT,
        )
        counts = np.ceil(rate * self.period)  # rate: already per limit
        return np.clip(counts, 1.0, _kernel.SUBSTEP_RULE["max_substeps"]).astype(np.int64)

    def step(self, inputs: TireInputs) -> int:
        """Advance one period with held inputs; returns the largest sub-step count. Tires
        needing fewer sub-steps take dt = 0 for the rest (z + 0 g = z exactly)."""
        kin = self.kinematics(inputs)
        diagonal, lower = operator = self.operator(kin)
        counts = self.substeps(kin)
        interior = self.z[..., 1:]
        done = 0
        for count in np.unique(counts):
            dt = np.where(counts >= count, self.period / counts, 0.0)[:, None, None]
            horner = [
                (diagonal * (dt / k), [c * (dt / k) for c in lower]) for k in (4.0, 3.0, 2.0)
            ]
            for _ in range(count - done):
                rate = self.rate(kin, operator)
                stage = rate
                for scaled_diagonal, scaled_lower in horner:
                    stage = self._apply(
                        scaled_diagonal,
                        scaled_lower,
                        stage,
                        self._next if stage is not self._next else self._stage,
                    )
                    stage += rate
                stage *= dt
                interior += stage
            done = count
        return int(counts.max())

    def output(self, inputs: TireInputs) -> np.ndarray:
        """[fx, fy, mz] (n, 3), N and N m, of the current profile under the inputs (eqs. 2-4)."""
        kin = self.kinematics(inputs)
        weights = self.output_weights
        z_integrals = self.z @ weights  # (n, 2, 2)
        zdot_integrals = self.rate(kin) @ weights[1:]  # dz_0/dt = 0
        law, out = self.law, np.empty((self.n, 3))
        out[:, :2] = road_on_tire(
            law.sigma0, law.sigma1, law.sigma2, z_integrals[..., 0], zdot_integrals[..., 0], kin.vr
        )
        out[:, 2] = road_on_tire(
            law.sigma0[1],
            law.sigma1[1],
            law.sigma2[1],
            z_integrals[:, 1, 1],
            zdot_integrals[:, 1, 1],
            kin.vr[:, 1],
            self.torque_viscous,
        )
        out[:, 2] *= rolling_direction(inputs)
        return inputs.normal_force[:, None] * out
