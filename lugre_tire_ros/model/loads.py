"""Normal-load distributions fn(xi) along the patch as piecewise polynomials (TVS 2004, sec. 4).

xi in [0, L] is measured from the leading edge. Every load here is a *shape*: scaled to
unit integral, so that fn = normal_force * shape (eq. 14). The lumped state of the exact
model does not depend on the load's amplitude, only on its shape.
Guide: doc/loads.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np


@dataclass(frozen=True)
class PiecewisePolynomialLoad:
    """fn(xi) = sum_k coefficients[j][k] xi^k on [breakpoints[j], breakpoints[j+1]], unit
    integral."""

    breakpoints: tuple[float, ...]
    coefficients: tuple[tuple[float, ...], ...]  # global-xi coefficients, low order first

    @property
    def patch_length(self) -> float:
        return self.breakpoints[-1]

    @property
    def segments(self):
        """(a, b, global coefficients) for each segment."""
        return [
            (self.breakpoints[j], self.breakpoints[j + 1], np.asarray(c, float))
            for j, c in enumerate(self.coefficients)
        ]

    def __call__(self, xi) -> np.ndarray:
        """fn(xi) per unit normal force, 1/m."""
        xi = np.asarray(xi, float)
        out = np.zeros_like(xi)
        for j, (a, b, c) in enumerate(self.segments):
            inside = (xi >= a) & ((xi < b) | (j == len(self.coefficients) - 1) & (xi <= b))
            out = np.where(inside, np.polynomial.polynomial.polyval(xi, c), out)
        return out

    def integral_of_power(self, power: int) -> float:
        """int_0^L fn(xi) xi^power dxi."""
        total = 0.0
        for a, b, c in self.segments:
            antiderivative = np.polynomial.polynomial.polyint(np.concatenate([np.zeros(power), c]))
            total += np.polynomial.polynomial.polyval(
                b, antiderivative
            ) - np.polynomial.polynomial.polyval(a, antiderivative)
        return float(total)

    def pneumatic_trail(self) -> float:
        """Small-slip trail t = int xi (xi - L/2) fn / int xi fn, m (positive: behind the
        centre)."""
        first = self.integral_of_power(1)
        return (self.integral_of_power(2) - 0.5 * self.patch_length * first) / first

    def end_drops(self) -> np.ndarray:
        """(S, 2): the drops W(xi_j-) - W(xi_j+) of W = fn and W = fn (L/2 - xi) at each segment's
        right end xi_1..xi_S (W = 0 past L): the boundary terms sum_j drop_j z(xi_j) of int W
        dz/dxi integrated by parts segment by segment (0 inside a continuous load)."""
        ends = np.array([np.polynomial.polynomial.polyval(b, c) for _, b, c in self.segments])
        starts = np.array(
            [np.polynomial.polynomial.polyval(a, c) for a, _, c in self.segments[1:]] + [0.0]
        )
        drops = ends - starts
        return np.column_stack(
            [drops, drops * (0.5 * self.patch_length - np.asarray(self.breakpoints[1:]))]
        )

    def local_coefficients(self, j: int) -> np.ndarray:
        """Coefficients of segment j in u = (xi - a) / (b - a) in [0, 1], low order first."""
        a, b, c = self.segments[j]
        length = b - a
        local = np.zeros(len(c))
        for k, ck in enumerate(c):
            for i in range(k + 1):
                local[i] += ck * comb(k, i) * a ** (k - i) * length**i
        return local


def _normalised(breakpoints, coefficients) -> PiecewisePolynomialLoad:
    keep = [j for j in range(len(coefficients)) if breakpoints[j + 1] > breakpoints[j]]
    points = tuple(float(breakpoints[j]) for j in keep) + (float(breakpoints[-1]),)
    raw = PiecewisePolynomialLoad(
        points, tuple(tuple(float(x) for x in coefficients[j]) for j in keep)
    )
    total = raw.integral_of_power(0)
    if not total > 0.0:
        raise ValueError("the load distribution must have a positive integral")
    return PiecewisePolynomialLoad(
        points, tuple(tuple(x / total for x in c) for c in raw.coefficients)
    )


def uniform(patch_length: float) -> PiecewisePolynomialLoad:
    """fn = Fn / L on [0, L] (sec. 4.1)."""
    return _normalised((0.0, patch_length), ((1.0,),))


def trapezoidal(patch_length: float, a: float, b: float) -> PiecewisePolynomialLoad:
    """0 at xi = 0 rising to fmax at a, flat to b, falling to 0 at L (eq. 20)."""
    rise = (0.0, 1.0 / a) if a > 0.0 else (1.0,)
    fall_slope = 1.0 / (patch_length - b) if patch_length > b else 0.0
    fall = (patch_length * fall_slope, -fall_slope) if patch_length > b else (1.0,)
    return _normalised((0.0, a, b, patch_length), (rise, (1.0,), fall))


def _extrema(coefficients, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions and values of sum c_k x^k at the ends of [lo, hi] and at its stationary points
    inside: its minimum and maximum there are among them."""
    c = np.asarray(coefficients, float)
    roots = (
        np.polynomial.polynomial.polyroots(np.polynomial.polynomial.polyder(c))
        if len(c) > 2
        else np.array([])
    )
    real = roots[np.abs(roots.imag) <= 1e-9 * (1.0 + np.abs(roots))].real
    x = np.concatenate([[lo, hi], real[(real > lo) & (real < hi)]])
    return x, np.polynomial.polynomial.polyval(x, c)


def quartic_shape_error(coefficients, patch_length: float) -> str:
    """Why c0..c4 is not a valid load shape on [0, L], or '' if it is."""
    xi, values = _extrema(coefficients, 0.0, patch_length)
    scale = np.max(np.abs(values))
    if not scale > 0.0:
        return "the quartic is zero on the patch"
    if np.min(values) < -1e-9 * scale:
        return f"the quartic load is negative on the patch (at xi = {xi[np.argmin(values)]:.4g} m)"
    return ""


def piecewise_shape_error(
    breakpoints, coefficients, degree: int, continuous: bool, patch_length: float
) -> tuple[str, str]:
    """(parameter, reason) why the load_* parameters are not a valid load shape, or ('', '').

    Checks, in this order: breakpoints from 0 to L (within 1e-9 L), increasing; S (degree + 1)
    coefficients for S segments; fn >= 0 on every segment (its minimum, at an end or a stationary
    point, >= -1e-9 of the peak |fn|); with continuous, equal values either side of each interior
    breakpoint (within 1e-6 of the peak); a positive integral.
    """
    points = np.asarray(breakpoints, float)
    if len(points) < 2 or points[0] != 0.0:
        return (
            "load_breakpoints",
            f"must start at 0 and end at patch_length, got {list(breakpoints)}",
        )
    if abs(points[-1] - patch_length) > 1e-9 * patch_length:
        return (
            "load_breakpoints",
            f"must end at patch_length ({patch_length:g} m), got {points[-1]:g}",
        )
    if np.any(np.diff(points) <= 0.0):
        j = int(np.argmax(np.diff(points) <= 0.0))
        return "load_breakpoints", f"must increase, got {points[j]:g} then {points[j + 1]:g}"
    segments = len(points) - 1
    if len(coefficients) != segments * (degree + 1):
        return "load_coefficients", (
            f"expected {segments} segments x {degree + 1} (load_degree + 1) = "
            f"{segments * (degree + 1)} values, got {len(coefficients)}"
        )
    local = np.reshape(np.asarray(coefficients, float), (segments, degree + 1))
    extrema = [_extrema(c, 0.0, 1.0) for c in local]
    scale = max(np.max(np.abs(values)) for _, values in extrema)
    for j, (u, values) in enumerate(extrema):
        if np.min(values) < -1e-9 * scale:
            where = points[j] + u[np.argmin(values)] * (points[j + 1] - points[j])
            return (
                "load_coefficients",
                f"the load is negative on segment {j + 1} (at xi = {where:.4g} m)",
            )
    if continuous:
        for j in range(segments - 1):
            left, right = np.sum(local[j]), local[j + 1][0]
            if abs(left - right) > 1e-6 * scale:
                return "load_coefficients", (
                    f"the load jumps from {left:.6g} to {right:.6g} at xi = "
                    f"{points[j + 1]:g} m (set load_continuous: false to allow it)"
                )
    integral = np.sum(np.diff(points) * (local @ (1.0 / np.arange(1, degree + 2))))
    if not integral > 0.0:
        return "load_coefficients", f"the load's integral must be > 0, got {integral:g}"
    return "", ""


def quartic(patch_length: float, coefficients) -> PiecewisePolynomialLoad:
    """fn = c0 + c1 xi + ... + c4 xi^4 on [0, L] (eq. 23), which must be >= 0 there."""
    problem = quartic_shape_error(coefficients, patch_length)
    if problem:
        raise ValueError(problem)
    return _normalised((0.0, patch_length), (tuple(coefficients),))


def piecewise(
    patch_length: float, breakpoints, coefficients, degree: int, continuous: bool = True
) -> PiecewisePolynomialLoad:
    """fn = sum_k c_jk u^k on segment j, u = (xi - xi_j) / (xi_(j+1) - xi_j) in [0, 1]
    its local coordinate, c flattened segment after segment (the load_* parameters;
    checks as piecewise_shape_error). A measured shape: TVS 2004's moments hold for any
    piecewise polynomial."""
    name, problem = piecewise_shape_error(
        breakpoints, coefficients, degree, continuous, patch_length
    )
    if problem:
        raise ValueError(f"{name}: {problem}")
    points = tuple(float(x) for x in breakpoints[:-1]) + (float(patch_length),)
    local = np.reshape(np.asarray(coefficients, float), (len(points) - 1, degree + 1))
    in_xi = [
        np.polynomial.Polynomial(c, domain=[a, b], window=[0.0, 1.0]).convert().coef
        for a, b, c in zip(points[:-1], points[1:], local)
    ]
    return _normalised(points, in_xi)


def from_params(p: dict) -> PiecewisePolynomialLoad:
    """The load shape named by the 'distribution' parameter."""
    kind, length = p["distribution"], p["patch_length"]
    if kind == "uniform":
        return uniform(length)
    if kind == "trapezoidal":
        return trapezoidal(length, p["trapezoid_a"], p["trapezoid_b"])
    if kind == "quartic":
        return quartic(length, p["quartic_coefficients"])
    if kind == "piecewise":
        return piecewise(
            length,
            p["load_breakpoints"],
            p["load_coefficients"],
            p["load_degree"],
            p["load_continuous"],
        )
    raise ValueError(f"unknown distribution {kind!r}")
