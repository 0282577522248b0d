"""Distributed (PDE) LuGre tire model, eqs. 1-4, solved by characteristics: the reference.

Independent of the moments: with inputs held over each step, eq. 1 is solved in closed form along
characteristics on the band of material that entered the patch during each step, and the forces
are Gauss-Legendre quadratures of these closed forms (DistributedModel says how), converged to
rounding at the default `resolution`.
Guides: doc/integrators.md, doc/performance.md (accuracy against the reference).
"""

from __future__ import annotations

import numpy as np

from .base import Kinematics, TireInputs, TireModel, road_on_tire, rolling_direction
from .friction import FrictionLaw, relax
from .loads import PiecewisePolynomialLoad

P = np.polynomial.polynomial
MAX_PANELS = 14


class Bands:
    """Bands of one tire: entry-distance range, held inputs and affine maps (see module doc)."""

    def __init__(self, s, start, end, w, vr, c0, a, b):
        self.s = float(s)  # travelled distance now, m
        self.start = start  # (B,) S when the band began entering (-inf: initial profile)
        self.end = end  # (B,) S when it stopped entering
        self.w, self.vr, self.c0 = w, vr, c0  # (B,), (B, 2), (B, 2) held inputs
        self.a, self.b = a, b  # (B, 2) affine maps to now

    @classmethod
    def steady(cls, w, vr, c0) -> "Bands":
        """The steady profile of held inputs: one band that entered over (-inf, now]."""
        return cls(
            0.0,
            np.array([-np.inf]),
            np.array([0.0]),
            np.array([w]),
            vr[None, :].copy(),
            c0[None, :].copy(),
            np.ones((1, 2)),
            np.zeros((1, 2)),
        )

    def advance(self, w, vr, c0, period, length):
        decay = np.exp(-c0 * period)
        self.a = self.a * decay
        self.b = self.b * decay + relax(vr, c0, period)
        if w > 0.0:
            self.start = np.append(self.start, self.s)
            self.end = np.append(self.end, self.s + w * period)
            self.w = np.append(self.w, w)
            self.vr, self.c0 = np.vstack([self.vr, vr]), np.vstack([self.c0, c0])
            self.a, self.b = np.vstack([self.a, np.ones(2)]), np.vstack([self.b, np.zeros(2)])
            self.s += w * period
        keep = self.s - self.end < length
        keep[-1] = True
        for name in ("start", "end", "w", "vr", "c0", "a", "b"):
            setattr(self, name, getattr(self, name)[keep])

    def values(self, band, xi):
        """z at positions xi (..., ) of the given bands (...,); shape (..., 2)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = (xi - (self.s - self.end[band])) / self.w[band]
        tau = np.where(np.isnan(tau), np.inf, tau)
        return self.a[band] * relax(self.vr[band], self.c0[band], tau[..., None]) + self.b[band]


class DistributedModel(TireModel):
    """Reference solution of the distributed model for n tires at a fixed period.

    With inputs held over each step, the material that entered the patch during step k forms a
    band (Bands) on which eq. 1 is solved in closed form along characteristics,

        z(t, xi) = A_k(t) relax(v_r,k, C0_k, tau(xi)) + B_k(t),
        tau = time from entry to the end of step k,

    where (A_k, B_k) is the exact affine map of eq. 19 over the later steps. The initial steady
    profile (eq. 28) is one more band that entered over (-inf, t0]. Forces are Gauss-Legendre
    quadratures of these closed forms on panels graded geometrically from each band's young end
    (its boundary layer of width |omega r| / C0), split at the load's breakpoints: converged to
    rounding at the default `resolution` (nodes per panel). dz/dt at fixed xi comes from eq. 1,
    integrated by parts over each load segment:

        int dz/dt W = v_r int W - C0 int z W - |omega r| (sum_j [W]_j z(t, xi_j) - int z W'),

    with W = fn for the forces and W = fn (L/2 - xi) for the aligning moment, [W]_j its drop at
    the segment end xi_j (W(L) at xi = L; nonzero inside only where the load jumps).
    """

    def __init__(
        self,
        law: FrictionLaw,
        load: PiecewisePolynomialLoad,
        wheel_radius: float,
        period: float,
        n: int = 1,
        resolution: int = 8,
    ):
        self.law, self.load, self.wheel_radius, self.period, self.n = (
            law,
            load,
            float(wheel_radius),
            float(period),
            n,
        )
        self.nodes, self.node_weights = np.polynomial.legendre.leggauss(int(resolution))
        half = 0.5 * load.patch_length
        self._weights = []
        for a, b, c in load.segments:
            torque = P.polymul(c, [half, -1.0])
            self._weights.append(
                (a, b, weight_matrix([c, P.polyder(c), torque, P.polyder(torque)]))
            )
        self._drops = load.end_drops()
        self._bands: list[Bands] = []

    @property
    def n_states(self) -> int:
        return int(sum(len(b.end) for b in self._bands)) * 2

    def kinematics(self, inputs: TireInputs) -> Kinematics:
        return Kinematics.of(self.law, inputs, self.wheel_radius)

    def initialize(self, inputs: TireInputs) -> None:
        kin = self.kinematics(inputs)
        self._bands = [Bands.steady(kin.w[i], kin.vr[i], kin.c0[i]) for i in range(self.n)]

    def step(self, inputs: TireInputs) -> int:
        kin = self.kinematics(inputs)
        for i, bands in enumerate(self._bands):
            bands.advance(kin.w[i], kin.vr[i], kin.c0[i], self.period, self.load.patch_length)
        return 1

    def profile(self, i: int, xi) -> np.ndarray:
        """z(t, xi) of tire i, shape (len(xi), 2)."""
        bands, xi = self._bands[i], np.atleast_1d(np.asarray(xi, float))
        entered_at = bands.s - xi
        band = np.clip(np.searchsorted(bands.end, entered_at, side="right"), 0, len(bands.end) - 1)
        return np.where((xi > 0.0)[:, None], bands.values(band, xi), 0.0)

    def _integrals(self, i: int):
        """int z (fn, fn', W, W') dxi per direction (4, 2)."""
        return integrate(
            self._bands[i], self._weights, self.load.patch_length, self.nodes, self.node_weights
        )

    def output(self, inputs: TireInputs) -> np.ndarray:
        kin = self.kinematics(inputs)
        ends = self.load.breakpoints[1:]
        out = np.array(
            [
                profile_forces(
                    self.law,
                    self.load,
                    kin,
                    i,
                    self._integrals(i),
                    self.profile(i, ends),
                    self._drops,
                )
                for i in range(self.n)
            ]
        )
        out[:, 2] *= rolling_direction(inputs)
        return inputs.normal_force[:, None] * out


def profile_forces(
    law: FrictionLaw,
    load: PiecewisePolynomialLoad,
    kin: Kinematics,
    i: int,
    integrals,
    z_ends,
    drops,
) -> np.ndarray:
    """Fn-normalised [fx, fy, mz] of tire i from its profile's integrals int z (fn, fn', W, W')
    (4, 2), z(t, xi_j) at the segment ends (S, 2) and the drops of fn, W there (S, 2)
    (load.end_drops), with dz/dt from eq. 1 integrated by parts."""
    z_fn, z_dfn, z_w, z_dw = integrals
    torque_viscous = 0.5 * load.patch_length - load.integral_of_power(1)
    vr, c0, w = kin.vr[i], kin.c0[i], kin.w[i]
    zdot_fn = vr - c0 * z_fn - w * (drops[:, 0] @ z_ends - z_dfn)
    zdot_w = vr[1] * torque_viscous - c0[1] * z_w[1] - w * (drops[:, 1] @ z_ends[:, 1] - z_dw[1])
    forces = road_on_tire(law.sigma0, law.sigma1, law.sigma2, z_fn, zdot_fn, vr)
    torque = road_on_tire(
        law.sigma0[1], law.sigma1[1], law.sigma2[1], z_w[1], zdot_w, vr[1], torque_viscous
    )
    return np.array([forces[0], forces[1], torque])


def _panels(bands: Bands, length: float):
    """Quadrature panels (band, lo, hi) graded geometrically from each band's young end: edges 0,
    scale 4^j (capped at the band's span) with scale = |omega r| / max C0 the width of its boundary
    layer, then the span (evenly by the same grades without relaxation in space); one count for
    the profile, from its largest span / scale ratio, at most MAX_PANELS edges."""
    young = np.clip(bands.s - bands.end, 0.0, length)
    span = np.clip(bands.s - bands.start, 0.0, length) - young
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(bands.w > 0.0, bands.w / np.max(bands.c0, axis=-1), np.inf)
    ratio = np.where(
        np.isfinite(scale) & (scale > 0.0), span / np.where(scale > 0, scale, 1.0), 1.0
    )
    count = int(min(MAX_PANELS, np.ceil(np.log(max(np.max(ratio), 1.0)) / np.log(4.0)) + 2))
    grade = np.concatenate([[0.0], 4.0 ** np.arange(count - 1)])
    with np.errstate(invalid="ignore"):
        width = np.where(
            np.isfinite(scale)[:, None],
            np.minimum(scale[:, None] * grade[None, :], span[:, None]),
            span[:, None] * grade[None, :] / grade[-1],
        )
    width[:, -1] = span
    edges = young[:, None] + width  # (B, count)
    lo, hi = edges[:, :-1], edges[:, 1:]
    band = np.broadcast_to(np.arange(len(young))[:, None], lo.shape)
    return band.ravel(), lo.ravel(), hi.ravel()


def weight_matrix(polynomials) -> np.ndarray:
    """(D, rows) coefficients (low order first) of a list of weight polynomials in xi."""
    degree = max((len(p) for p in polynomials), default=1)
    matrix = np.zeros((max(degree, 1), len(polynomials)))
    for row, p in enumerate(polynomials):
        matrix[: len(p), row] = p
    return matrix


def integrate(bands: Bands, segment_weights, length: float, nodes, node_weights) -> np.ndarray:
    """int_a^b z(t, xi) w_r(xi) dxi summed over the (a, b, weight_matrix (D, rows)) segments:
    returns (rows, 2). Gauss-Legendre on graded panels."""
    band, lo, hi = _panels(bands, length)
    totals = np.zeros((segment_weights[0][2].shape[1], 2))
    for a, b, weights in segment_weights:
        x0, x1 = np.clip(lo, a, b), np.clip(hi, a, b)
        used = x1 > x0
        x0, x1, k = x0[used], x1[used], band[used]
        half = 0.5 * (x1 - x0)
        xi = 0.5 * (x0 + x1)[:, None] + half[:, None] * nodes[None, :]
        z = bands.values(np.broadcast_to(k[:, None], xi.shape), xi)  # (p, G, 2)
        z *= (half[:, None] * node_weights[None, :])[..., None]
        totals += ((xi[..., None] ** np.arange(len(weights))) @ weights).reshape(
            -1, weights.shape[1]
        ).T @ z.reshape(-1, 2)
    return totals
