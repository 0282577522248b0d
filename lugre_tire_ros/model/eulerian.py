"""Distributed (PDE) LuGre tire model, eqs. 1-4, by the method of lines on a fixed grid in xi.

The conventional way to solve the PDE, for comparing cost and accuracy with the exact
lumped model: z(t, xi_j) at the nodes xi_j = j L / N (z_0 = 0, the boundary condition) obey

    dz_j/dt = v_r - C0 z_j - (|omega r| / dxi) sum_k e_k (z_{j-k} - z_{j-k-1}),

an upwind difference: first order (e = [1]) or the second-order upwind, limiter-free
e = [3/2, -1/2], which falls back to first order at xi_1. Time: classical RK4 with the
inputs held over the model period, in equal sub-steps dt with dt (C0 + rho |omega r| / dxi)
<= STABLE_RATE, rho = max |symbol| of the difference (2 or 4): the spectrum of the
semi-discrete operator then lies in a half-disc inside RK4's stability region (whose
boundary comes no closer than 2.61 to 0 in the left half-plane), so both the CFL limit
(|omega r| dt / dxi) and the stiffness limit (C0 dt) are honoured at once. Forces: the
trapezoidal rule over the nodes against fn and fn (L/2 - xi), with dz/dt at the nodes from
the semi-discrete right-hand side; the sigma2 terms use the load's exact integrals.
"""
from __future__ import annotations

import numpy as np

from .base import Kinematics, TireInputs, road_on_tire, rolling_direction
from .friction import FrictionLaw
from .loads import PiecewisePolynomialLoad

#: Difference weights e_k on the backward differences z_{j-k} - z_{j-k-1}, per scheme.
SCHEMES = {"upwind1": (1.0,), "upwind2": (1.5, -0.5)}
#: Largest dt (C0 + rho |omega r| / dxi) per RK4 sub-step (a radius inside RK4's region).
STABLE_RATE = 2.5
RELAXATION_LIMIT = 1.0
MAX_SUBSTEPS = 100_000


def stencil(differences) -> np.ndarray:
    """Weights s_k on z_{j-k} (k = 0 .. K) of sum_k e_k (z_{j-k} - z_{j-k-1})."""
    e = np.concatenate([differences, [0.0]])
    return e - np.concatenate([[0.0], e[:-1]])


class EulerianModel:
    """Method-of-lines (upwind finite differences + RK4) solution of the distributed model
    for n tires at a fixed period, `resolution` grid intervals per patch length."""

    def __init__(self, law: FrictionLaw, load: PiecewisePolynomialLoad, wheel_radius: float,
                 period: float, n: int = 1, resolution: int = 500, scheme: str = "upwind2"):
        if scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r} (one of {', '.join(SCHEMES)})")
        self.law, self.load, self.wheel_radius, self.period, self.n = law, load, float(wheel_radius), float(period), n
        self.resolution, self.scheme = int(resolution), scheme
        self.differences = np.asarray(SCHEMES[scheme], float)
        self.spacing = load.patch_length / self.resolution                      # dxi, m
        self.symbol_radius = float(np.sum(np.abs(stencil(self.differences))))  # max |symbol|: 2 or 4
        self.xi = np.linspace(0.0, load.patch_length, self.resolution + 1)
        trapezoid = np.full(self.resolution + 1, self.spacing)
        trapezoid[[0, -1]] *= 0.5
        fn = load(self.xi) * trapezoid
        # (N + 1, 2): int z fn and int z fn (L/2 - xi) as weights of the nodes.
        self.output_weights = np.column_stack([fn, fn * (0.5 * load.patch_length - self.xi)])
        self.torque_viscous = 0.5 * load.patch_length - load.integral_of_power(1)
        self.z = np.zeros((n, 2, self.resolution + 1))
        self._difference = np.empty((n, 2, self.resolution))

    @property
    def n_states(self) -> int:
        return self.n * 2 * self.resolution

    def kinematics(self, inputs: TireInputs) -> Kinematics:
        return Kinematics.of(self.law, inputs, self.wheel_radius)

    def initialize(self, inputs: TireInputs) -> None:
        """Steady state of the held inputs for this discretisation (its right-hand side is 0
        at every node), solved node by node from xi = 0; RK4 then holds it exactly."""
        kin = self.kinematics(inputs)
        vr, c0, transport = kin.vr, kin.c0, (kin.w / self.spacing)[:, None]
        self.z[...] = 0.0
        first_order, full = stencil([1.0]), stencil(self.differences)
        for j in range(1, self.resolution + 1):
            weights = full if j >= len(self.differences) else first_order
            upstream = sum(weights[k] * self.z[..., j - k] for k in range(1, len(weights)))
            np.divide(vr - transport * upstream, c0 + transport * weights[0], out=self.z[..., j],
                      where=(c0 + transport * weights[0]) > 0.0)

    def rate(self, z: np.ndarray, vr: np.ndarray, c0: np.ndarray, transport: np.ndarray) -> np.ndarray:
        """dz/dt at the nodes (n, 2, N + 1) of the semi-discrete eq. 1 (0 at xi = 0);
        vr, c0 (n, 2, 1), transport = |omega r| / dxi (n, 1, 1), 1/s."""
        difference = np.subtract(z[..., 1:], z[..., :-1], out=self._difference)
        first = len(self.differences) - 1              # nodes xi_1 .. xi_first: first order
        upwind = np.empty_like(difference)
        upwind[..., :first] = difference[..., :first]
        np.multiply(difference[..., first:], self.differences[0], out=upwind[..., first:])
        for k, weight in enumerate(self.differences[1:], start=1):
            upwind[..., first:] += weight * difference[..., first - k:self.resolution - k]
        out = np.empty_like(z)
        out[..., 0] = 0.0
        np.multiply(upwind, transport, out=out[..., 1:])
        out[..., 1:] += c0 * z[..., 1:]
        np.subtract(vr, out[..., 1:], out=out[..., 1:])
        return out

    def substeps(self, kin: Kinematics) -> np.ndarray:
        """RK4 sub-steps per tire (n,) from the stiffness and CFL limits (see module doc)."""
        relaxation = np.max(kin.c0, axis=1)
        rate = np.maximum((relaxation + self.symbol_radius * kin.w / self.spacing) / STABLE_RATE,
                          relaxation / RELAXATION_LIMIT)
        return np.clip(np.ceil(rate * self.period), 1, MAX_SUBSTEPS).astype(np.int64)

    def step(self, inputs: TireInputs) -> int:
        """Advance one period with held inputs; returns the largest sub-step count. Tires
        needing fewer sub-steps take dt = 0 for the rest (z + 0 k = z exactly)."""
        kin = self.kinematics(inputs)
        vr, c0, transport = kin.vr[..., None], kin.c0[..., None], (kin.w / self.spacing)[:, None, None]
        counts = self.substeps(kin)
        dt_each = (self.period / counts)[:, None, None]
        z = self.z
        for k in range(int(counts.max())):
            dt = np.where(counts[:, None, None] > k, dt_each, 0.0)
            k1 = self.rate(z, vr, c0, transport)
            k2 = self.rate(z + 0.5 * dt * k1, vr, c0, transport)
            k3 = self.rate(z + 0.5 * dt * k2, vr, c0, transport)
            k4 = self.rate(z + dt * k3, vr, c0, transport)
            k2 += k3
            k2 *= 2.0
            k2 += k1
            k2 += k4
            k2 *= dt / 6.0
            z += k2
        return int(counts.max())

    def profile(self, i: int, xi) -> np.ndarray:
        """z(t, xi) of tire i, linear between nodes, shape (len(xi), 2)."""
        xi = np.atleast_1d(np.asarray(xi, float))
        return np.stack([np.interp(xi, self.xi, self.z[i, d]) for d in range(2)], axis=-1)

    def output(self, inputs: TireInputs) -> np.ndarray:
        kin = self.kinematics(inputs)
        zdot = self.rate(self.z, kin.vr[..., None], kin.c0[..., None], (kin.w / self.spacing)[:, None, None])
        z_integrals, zdot_integrals = self.z @ self.output_weights, zdot @ self.output_weights   # (n, 2, 2)
        law, out = self.law, np.empty((self.n, 3))
        out[:, :2] = road_on_tire(law.sigma0, law.sigma1, law.sigma2, z_integrals[..., 0], zdot_integrals[..., 0],
                                  kin.vr)
        out[:, 2] = road_on_tire(law.sigma0[1], law.sigma1[1], law.sigma2[1], z_integrals[:, 1, 1],
                                 zdot_integrals[:, 1, 1], kin.vr[:, 1], self.torque_viscous)
        out[:, 2] *= rolling_direction(inputs)
        return inputs.normal_force[:, None] * out
