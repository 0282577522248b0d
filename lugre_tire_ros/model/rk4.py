"""Classical RK4 for the linear moment ODEs with held inputs: one step is an affine map.

For dM/dt = A M + g(t) with A constant over the step, RK4 with nodes t, t + h/2, t + h gives

    M+ = R(Z) M + h/6 [P0(Z) g(t) + Ph(Z) g(t + h/2) + g(t + h)],     Z = h A,
    R  = I + Z + Z^2/2 + Z^3/6 + Z^4/24,
    P0 = I + Z + Z^2/2 + Z^3/4,     Ph = 4 I + 2 Z + Z^2/2,

which is what the four stages compute, written once as matrices so that sub-steps and
batches of tires cost a few matrix products.
"""
from __future__ import annotations

import math

import numpy as np

#: Largest h * (stiffness rate) per RK4 sub-step (stability limit ~2.785; 0.5 keeps the
#: transient error of a sub-step below 3e-4).
STEP_RATE_LIMIT = 0.5
MAX_SUBSTEPS = 100_000


def substep_count(period: float, rate: np.ndarray) -> int:
    """Number of equal RK4 sub-steps so that period / count * max(rate) <= STEP_RATE_LIMIT."""
    return int(substep_counts(period, np.max(rate)))


def substep_counts(period: float, rate: np.ndarray, limit: float = STEP_RATE_LIMIT) -> np.ndarray:
    """Per-entry sub-step counts so that period / count * rate <= limit (1 .. MAX_SUBSTEPS)."""
    counts = np.ceil(np.asarray(rate, float) * (period / limit))
    return np.minimum(np.maximum(counts, 1.0), MAX_SUBSTEPS).astype(np.int64)


# Coefficients of R, P0, Ph and P0 + Ph + I as polynomials in Z, low order first.
_POLYNOMIALS = np.array([[1.0, 1.0, 1 / 2, 1 / 6, 1 / 24],
                         [1.0, 1.0, 1 / 2, 1 / 4, 0.0],
                         [4.0, 2.0, 1 / 2, 0.0, 0.0],
                         [6.0, 3.0, 1.0, 1 / 4, 0.0]])
# _TAYLOR[m, j, i]: coefficient of x^i in p_m^(j)(x) / j!
_TAYLOR = np.zeros((4, 5, 5))
for _j in range(5):
    for _i in range(5 - _j):
        _TAYLOR[:, _j, _i] = _POLYNOMIALS[:, _i + _j] * math.comb(_i + _j, _j)
_TAYLOR_BY_POWER = _TAYLOR.transpose(2, 0, 1).reshape(5, 20)                     # [i, (m, j)]


def _powers(x: np.ndarray) -> np.ndarray:
    """x^0 .. x^4 along a new last axis, by products (a float ** is ~100 times slower)."""
    out = np.empty(x.shape + (5,))
    out[..., 0] = 1.0
    out[..., 1] = x
    np.multiply(x, x, out=out[..., 2])
    np.multiply(out[..., 2], x, out=out[..., 3])
    np.multiply(out[..., 2], out[..., 2], out=out[..., 4])
    return out


def polynomial_coefficients(decay: np.ndarray, transport: np.ndarray) -> np.ndarray:
    """Coefficients (n, 4, 2, 5) of R, P0, Ph, P0 + Ph + I in powers N^j, j < 5, of the shift, per
    direction, for Z = h A with A = -C0_d I + |omega r| N: decay = -h C0 (n, 2), transport =
    h |omega r| (n,). Since I and N commute, p(Z) = sum_j p^(j)(-h C0) (h |omega r|)^j / j! N^j."""
    by_power = _powers(decay) @ _TAYLOR_BY_POWER                                 # (n, 2, 4 * 5)
    by_power = by_power.reshape(decay.shape + (4, 5)) * _powers(transport)[:, None, None, :]
    return by_power.transpose(0, 2, 1, 3)
