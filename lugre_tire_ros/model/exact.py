"""The exact lumped LuGre tire model by the method of moments (TVS 2004, secs. 3-4).

One engine for any piecewise-polynomial load. On segment [a, b] of length l with load
fn = sum_k c_k u^k in the local coordinate u = (xi - a) / l, the moments
M_p = int_a^b z u^p dxi obey (eqs. 11-12 written in u, a linear change of eq. 9's basis)

    dM_p/dt = l/(p+1) v_r - C0 M_p - |omega r| (z(t, b) - [p = 0] z(t, a)) + |omega r| p/l M_{p-1}.

The forces need p <= deg fn in x and y (eq. 15); the aligning moment one more in y
(eq. 16). The point values z(t, xi) at segment ends close the system (sec. 3.1) and are
part of the state: 5 states for the uniform load, 19 trapezoidal, 13 quartic.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .base import Kinematics, TireInputs, rolling_direction
from . import distributed
from .closure import CharacteristicHistory, held_record
from .friction import FrictionLaw, relax
from .loads import PiecewisePolynomialLoad, segment_quadrature
from .rk4 import STEP_RATE_LIMIT, polynomial_coefficients, substep_counts


@dataclass(frozen=True)
class MomentLayout:
    """Which moments the state holds and the constant matrices of their ODEs."""

    ends: np.ndarray            # (E,) segment right ends xi_1..xi_S, m
    direction: np.ndarray       # (K,) 0 = x, 1 = y
    segment: np.ndarray         # (K,)
    power: np.ndarray           # (K,)
    shift: np.ndarray           # (K, K) p/l couplings M_{p-1} -> M_p, 1/m
    source: np.ndarray          # (K,) l/(p+1), m
    boundary: np.ndarray        # (K, 2E) signs of z(t, b), z(t, a) in each moment equation
    force_weights: np.ndarray   # (2, K) int z_i fn = force_weights[i] . M
    torque_weights: np.ndarray  # (K,) int z_y fn (L/2 - xi) = torque_weights . M
    torque_viscous: float       # int fn (L/2 - xi) dxi, m
    quadrature: np.ndarray      # (K, Q) weights: M = quadrature . z(xi_q) per row
    quadrature_xi: np.ndarray   # (Q,) nodes, m
    shift_powers: np.ndarray    # (2, J, K, K) rows of direction d of shift^j, j < J (shift^J = 0, J >= 5)

    @functools.cached_property
    def output_weights(self) -> np.ndarray:
        """(K, 3): int z_x fn, int z_y fn, int z_y fn (L/2 - xi) as weights of the moments."""
        return np.column_stack([self.force_weights[0], self.force_weights[1], self.torque_weights])

    @functools.cached_property
    def viscous_weights(self) -> np.ndarray:
        """(3,): int fn, int fn, int fn (L/2 - xi) for the sigma2 terms."""
        return np.array([1.0, 1.0, self.torque_viscous])

    @functools.cached_property
    def step_constants(self) -> np.ndarray:
        """(2 * 5, K K + K 2E + K): rows_d(N^j), rows_d(N^j) . boundary and rows_d(N^j) . source for
        direction d and j < 5, flattened side by side: an RK4 map's matrices are the step's
        polynomial coefficients times these (powers j >= 5 have zero coefficients)."""
        powers = self.shift_powers[:, :5]                                        # (2, 5, K, K)
        size = powers.shape[-1]
        return np.concatenate([powers.reshape(10, -1), (powers @ self.boundary).reshape(10, -1),
                               (powers @ self.source).reshape(10, size)], axis=1)

    @functools.cached_property
    def state_output_weights(self) -> np.ndarray:
        """(K + 2E, 6): weights of the state [M, z_ends] in int z W (first three columns) and in the
        transport part of int dz/dt W per |omega r| (the shift and the boundary inflow), for
        W = fn, fn, fn (L/2 - xi)."""
        ends = 2 * len(self.ends)
        stiffness = np.vstack([self.output_weights, np.zeros((ends, 3))])
        transport = np.vstack([self.shift.T @ self.output_weights, self.boundary.T @ self.output_weights])
        return np.hstack([stiffness, transport])

    @functools.cached_property
    def source_output(self) -> np.ndarray:
        """(3,): the source l/(p+1) in int dz/dt W per v_r of the column's direction, m."""
        return self.source @ self.output_weights

    @property
    def size(self) -> int:
        return len(self.direction) + 2 * len(self.ends)

    def stiffness(self, c0x: np.ndarray, c0y: np.ndarray, w: np.ndarray) -> np.ndarray:
        """max C0 + |omega r| max p/l: the rate (1/s) that sets the RK4 sub-steps of held inputs."""
        rate = np.maximum(c0x, c0y)
        rate += w * self.coupling_rate
        return rate

    @functools.cached_property
    def coupling_rate(self) -> float:
        """max p / l over the moments: the transport part of the stiffness, per m/s."""
        return float(np.max(np.diag(self.shift, -1), initial=0.0))

    @classmethod
    def of(cls, load: PiecewisePolynomialLoad) -> "MomentLayout":
        segments = load.segments
        n_seg = len(segments)
        rows = [(d, j, p) for d in (0, 1) for j, (_, _, c) in enumerate(segments) for p in range(len(c) + d)]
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
                torque_weights[r] = (half - a) * (c[p] if p < len(c) else 0.0) - lengths[j] * (c[p - 1] if p >= 1 else 0.0)
        xi, weights, seg_of, u = segment_quadrature(load)
        quadrature = np.where(seg_of[None, :] == segment[:, None], weights[None, :] * u[None, :] ** power[:, None], 0.0)
        torque_viscous = half - load.integral_of_power(1)
        nilpotency = next(j for j in range(1, size + 2) if not np.any(np.linalg.matrix_power(shift, j)))
        powers = [np.linalg.matrix_power(shift, j) for j in range(max(5, nilpotency))]
        shift_powers = np.array([[np.where((direction == d)[:, None], m, 0.0) for m in powers] for d in (0, 1)])
        return cls(np.array(load.breakpoints[1:]), direction, segment, power, shift, lengths[segment] / (power + 1),
                   boundary.reshape(size, 2 * n_seg), force_weights, torque_weights, torque_viscous, quadrature, xi,
                   shift_powers)


@dataclass(frozen=True)
class HeldStep:
    """All that a step and its output need from the held inputs alone (built once per inputs)."""

    inputs: TireInputs
    law: FrictionLaw
    wheel_radius: float
    kin: Kinematics
    record: np.ndarray           # (n, 18) the step's closure record but for its running fields
    decay: np.ndarray            # (n, 2) exp(-C0 period)
    stiffness: np.ndarray        # (n,) max C0 + |omega r| max p/l, 1/s
    counts: np.ndarray           # (n,) RK4 sub-steps the stiffness asks for
    output_factors: np.ndarray   # (3, n, 3): outputs = (state . W)[:3] a + (state . W)[3:] b + c, W the
                                 # layout's state_output_weights, (a, b, c) these
    weak: np.ndarray             # (n,) bool: moving with C0 L / |omega r| <= RESYNC_DAMPING


#: Direction (x, y) of each output column fx, fy, mz.
_COLUMNS = np.array([0, 1, 1])
#: Cap on the sub-steps asked for by a steep inflow z(t, b) alone.
MAX_INFLOW_SUBSTEPS = 64
#: Below this C0 L / |omega r| (errors not damped within a transit) the moments are re-derived
#: from the closure once per transit.
RESYNC_DAMPING = 30.0
#: Interval between re-derivations, in transit times; the first comes on entering that regime.
RESYNC_PER_TRANSIT = 0.5


def weakly_damped(c0: np.ndarray, w: np.ndarray, length: float) -> np.ndarray:
    """Moving with C0 L / |omega r| <= RESYNC_DAMPING in both directions: (...,) bool for c0
    (..., 2), w (...,), patch length L (m); the moments are then re-derived from the closure."""
    return (np.minimum(c0[..., 0], c0[..., 1]) * length <= RESYNC_DAMPING * w) & (w > 0.0)


def resync_interval(w, length: float, period: float):
    """Steps between re-derivations at patch speed w > 0 (m/s): RESYNC_PER_TRANSIT transits."""
    return RESYNC_PER_TRANSIT * length / (w * period)


class ExactLumpedModel:
    """Exact aggregate LuGre model for n tires, stepped by RK4 at a fixed period."""

    def __init__(self, law: FrictionLaw, load: PiecewisePolynomialLoad, wheel_radius: float,
                 period: float, n: int = 1, history_s: float = 2.0):
        self.law, self.load, self.wheel_radius, self.period, self.n = law, load, float(wheel_radius), float(period), n
        self.layout = MomentLayout.of(load)
        self.history = CharacteristicHistory(n, load.patch_length, period, int(round(history_s / period)))
        self._state = np.zeros((n, self.layout.size))       # the moments, then z_x and z_y at the segment ends
        self.last_substeps = 0
        self._held = None
        self._maps = None
        self._law_cache = None
        self._offsets: dict[bytes, np.ndarray] = {}
        self.resyncs = 0
        self._since_resync = np.full(n, np.inf)
        self._moment_weights = self._segment_weights()
        self._nodes, self._node_weights = np.polynomial.legendre.leggauss(8)

    def _segment_weights(self):
        """Per segment: the weight polynomial in xi of every moment row (empty for other segments)."""
        lay, out = self.layout, []
        for j, (a, b, _) in enumerate(self.load.segments):
            local = np.polynomial.polynomial.polypow
            basis = [np.zeros(0)] * len(lay.direction)
            for r in np.nonzero(lay.segment == j)[0]:
                basis[r] = local([-a / (b - a), 1.0 / (b - a)], int(lay.power[r]))
            out.append((a, b, distributed.weight_matrix(basis)))
        return out

    @property
    def n_states(self) -> int:
        return self.layout.size

    @property
    def state(self) -> np.ndarray:
        """(n, n_states): the moments, then z_x and z_y at the segment ends (a copy)."""
        return self._state.copy()

    @property
    def moments(self) -> np.ndarray:
        """(n, K) view of the moments."""
        return self._state[:, :len(self.layout.direction)]

    @moments.setter
    def moments(self, value) -> None:
        self.moments[:] = value

    @property
    def z_ends(self) -> np.ndarray:
        """(n, 2, E) view of z_x, z_y at the segment ends, m."""
        return self._state[:, len(self.layout.direction):].reshape(self.n, 2, -1)

    @z_ends.setter
    def z_ends(self, value) -> None:
        self.z_ends[:] = value

    def kinematics(self, inputs: TireInputs) -> Kinematics:
        """Kinematics of the held inputs (kept for the output and step of the same inputs)."""
        return self.held(inputs).kin

    def held(self, inputs: TireInputs) -> HeldStep:
        """What the step and output of these held inputs need (kept while the inputs, friction law
        and wheel radius are the same objects)."""
        cached = self._held
        if (cached is not None and cached.inputs is inputs and cached.law is self.law
                and cached.wheel_radius == self.wheel_radius):
            return cached
        law, lay, length = self.law, self.layout, self.load.patch_length
        kin = Kinematics.of(law, inputs, self.wheel_radius)
        stiffness = lay.stiffness(kin.c0[:, 0], kin.c0[:, 1], kin.w)
        self._held = HeldStep(inputs, law, self.wheel_radius, kin, held_record(kin.w, kin.vr, kin.c0, self.period),
                              np.exp(-self.period * kin.c0), stiffness, substep_counts(self.period, stiffness),
                              self._output_factors(kin, inputs), weakly_damped(kin.c0, kin.w, length))
        return self._held

    def initialize(self, inputs: TireInputs) -> None:
        """Steady state of the held inputs (sec. 4.4, eqs. 24-28)."""
        kin = self.kinematics(inputs)
        lay = self.layout
        with np.errstate(divide="ignore", over="ignore"):                      # standing or creeping: inf
            travel = lay.quadrature_xi[None, :] / kin.w[:, None]                # (n, Q)
            end_travel = lay.ends[None, :] / kin.w[:, None]                     # (n, E)
        profile = relax(kin.vr[:, :, None], kin.c0[:, :, None], travel[:, None, :])  # (n, 2, Q)
        self.moments = np.einsum("kq,nkq->nk", lay.quadrature, profile[:, lay.direction, :])
        self.z_ends = relax(kin.vr[:, :, None], kin.c0[:, :, None], end_travel[:, None, :])
        self.history.reset(kin.w, kin.vr, kin.c0)
        self._since_resync = np.full(self.n, np.inf)

    def output(self, inputs: TireInputs) -> np.ndarray:
        """(n, 3) fx, fy, mz of the road on the tire (N, N, N m), REP 103, with held inputs."""
        return self._apply_output(self._state, self.held(inputs).output_factors)

    def forces(self, kin: Kinematics, moments: np.ndarray, z_ends: np.ndarray, inputs: TireInputs) -> np.ndarray:
        """output() for any number of rows (tires, or tires x steps) with their own kinematics and
        inputs: moments (m, K), z_ends (m, 2, E)."""
        state = np.concatenate([moments, z_ends.reshape(len(moments), -1)], axis=1)
        return self._apply_output(state, self._output_factors(kin, inputs))

    def _output_factors(self, kin: Kinematics, inputs: TireInputs) -> np.ndarray:
        """(3, m, 3) factors (a, b, c) of the outputs Fn (sigma0 int z W + sigma1 int dz/dt W + sigma2
        v_r int W), W = fn, fn, fn (L/2 - xi), with dz/dt = v_r - C0 z - |omega r| dz/dxi (eq. 1)
        in moments (eqs. 11-12): a weighs int z W, b the transport part per |omega r|, c is constant.
        The columns' directions are x, y, y, so C0 and v_r enter per column."""
        sigma0, sigma1, negative_sigma1, source = self._law_columns()
        factors = np.empty((3, len(kin.w), 3))
        np.multiply(kin.c0.take(_COLUMNS, axis=1), negative_sigma1, out=factors[0])
        factors[0] += sigma0
        np.multiply(kin.w[:, None], sigma1, out=factors[1])
        np.multiply(kin.vr.take(_COLUMNS, axis=1), source, out=factors[2])
        factors *= inputs.normal_force[:, None]
        factors[:, :, 2] *= rolling_direction(inputs)
        return factors

    def _law_columns(self):
        """sigma0, sigma1, -sigma1 and sigma1 int source W + sigma2 int W per output column (3,)
        each, for the current friction law."""
        cached = self._law_cache
        if cached is None or cached[0] is not self.law:
            law, lay = self.law, self.layout
            sigma0, sigma1, sigma2 = (law.sigma0[_COLUMNS], law.sigma1[_COLUMNS], law.sigma2[_COLUMNS])
            cached = self._law_cache = (law, (sigma0, sigma1, -sigma1,
                                              sigma1 * lay.source_output + sigma2 * lay.viscous_weights))
        return cached[1]

    def _apply_output(self, state: np.ndarray, factors: np.ndarray) -> np.ndarray:
        products = state @ self.layout.state_output_weights                    # (m, 6)
        out = products[:, :3] * factors[0]
        out += products[:, 3:] * factors[1]
        out += factors[2]
        return out

    def moments_from_profile(self, bands) -> np.ndarray:
        """(K,) moments of a closed-form profile (bands), by graded Gauss-Legendre."""
        totals = distributed.integrate(bands, self._moment_weights, self.load.patch_length, self._nodes,
                                       self._node_weights)
        return totals[np.arange(len(self.layout.direction)), self.layout.direction]

    def run(self, inputs: TireInputs, resume: bool = False):
        """Many steps at once (offline path): inputs of shape (T, n) each, held over step k;
        returns outputs (T, n, 3) at t_k and sub-step counts (T,). Same as initialize(u_0)
        (unless resume: from the current state), then output(u_k) and step(u_k) for each k,
        to rounding (see model.offline)."""
        from . import offline

        return offline.run(self, inputs, resume)

    def _step_offsets(self, counts: np.ndarray) -> np.ndarray:
        """(n, 2 max(counts) + 1) offsets in the step of each tire's RK4 nodes, repeating its last."""
        key = counts.tobytes()
        offsets = self._offsets.get(key)
        if offsets is None:
            if len(self._offsets) > 256:
                self._offsets.clear()
            nodes = np.minimum(np.arange(2 * counts.max() + 1)[None, :], 2 * counts[:, None])
            offsets = self._offsets[key] = (0.5 * self.period / counts)[:, None] * nodes
        return offsets

    def _step_maps(self, held: HeldStep, counts: np.ndarray):
        """(R (n, K, K), F (n, K, 6E), c (n, K, 1)) of one sub-step for each tire:
        M+ = R M + F [z(t); z(t + h/2); z(t + h)] + c, the RK4 map of the module doc with
        g = source + |omega r| boundary . z (kept while the held inputs and counts are the same)."""
        cached = self._maps
        if cached is not None and cached[0] is held and np.array_equal(cached[1], counts):
            return cached[2]
        lay, kin = self.layout, held.kin
        size, ends = lay.size - 2 * len(lay.ends), 2 * len(lay.ends)
        h = self.period / counts
        coefficients = polynomial_coefficients(-h[:, None] * kin.c0, h * kin.w)   # (n, 4, 2, 5)
        inflow = (h / 6.0) * kin.w
        coefficients[:, 1:3] *= inflow[:, None, None, None]
        coefficients[:, 3] *= (h / 6.0)[:, None, None] * kin.vr[:, :, None]
        blocks = coefficients.reshape(-1, 10) @ lay.step_constants                # (n * 4, ...)
        blocks = blocks.reshape(self.n, 4, -1)
        square, boundary = size * size, size * ends
        forcing = np.concatenate([blocks[:, 1, square:square + boundary].reshape(self.n, size, ends),
                                  blocks[:, 2, square:square + boundary].reshape(self.n, size, ends),
                                  inflow[:, None, None] * lay.boundary], axis=2)
        maps = (blocks[:, 0, :square].reshape(self.n, size, size), forcing,
                blocks[:, 3, square + boundary:, None])
        self._maps = (held, counts, maps)
        return maps

    def step(self, inputs: TireInputs) -> int:
        """Advance one period with the inputs held; returns the largest number of RK4 sub-steps.

        Every tire takes its own sub-steps (as if stepped alone): a batch equals single runs.
        """
        held = self.held(inputs)
        lay = self.layout
        counts = held.counts
        while True:
            offsets = self._step_offsets(counts)
            z, inflow = self.history.values_in_step(lay.ends, offsets, held.record)   # (n, 2, E, Q)
            inflow = np.minimum(inflow, MAX_INFLOW_SUBSTEPS * STEP_RATE_LIMIT / self.period)
            if (inflow * (self.period / STEP_RATE_LIMIT) <= counts).all():
                break
            counts = np.maximum(counts, substep_counts(self.period, inflow))
        rate, forcing, constant = self._step_maps(held, counts)
        nodes = z.reshape(self.n, -1, offsets.shape[1])                          # (n, 2E, Q)
        varying = forcing @ np.concatenate([nodes[:, :, 0:-1:2], nodes[:, :, 1::2], nodes[:, :, 2::2]], axis=1)
        varying += constant
        moments = self.moments[:, :, None]
        top = int(counts.max())
        uniform = top == counts.min()
        for i in range(top):
            stepped = rate @ moments
            stepped += varying[:, :, i:i + 1]
            moments = stepped if uniform else np.where((i < counts)[:, None, None], stepped, moments)
        self.moments = moments[:, :, 0]
        self.z_ends = z[..., -1]
        self.history.append(held.record, held.decay)
        self.last_substeps = top
        self._since_resync += 1
        self._maybe_resync(held)
        return top

    def _maybe_resync(self, held: HeldStep) -> None:
        """Re-derive the moments from the closure's closed-form profile every half transit, per
        tire, while the patch is weakly damped.

        With C0 L / |omega r| small (near free rolling) the moment ODEs are a Jordan chain
        M_(p-1) -> M_p with almost no damping: integration and round-off errors, which the
        exact z(t, b) inflow never removes, grow like (|omega r| t / l)^p. The moments are
        linear functionals of the profile that the closure holds exactly, so integrating it
        (Gauss-Legendre on the history's bands, converged to rounding) resets that error.
        """
        since = self._since_resync
        if not held.weak.any():
            since.fill(np.inf)
            return
        since[~held.weak] = np.inf
        for i in np.nonzero(held.weak)[0]:
            if since[i] < resync_interval(held.kin.w[i], self.load.patch_length, self.period):
                continue
            bands = self.history.bands(i)
            if bands is None:
                continue
            self.moments[i] = self.moments_from_profile(bands)
            self._since_resync[i] = 0
            self.resyncs += 1
