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


def substep_counts(period: float, rate: np.ndarray) -> np.ndarray:
    """Per-entry sub-step counts so that period / count * rate <= STEP_RATE_LIMIT (1 .. MAX_SUBSTEPS)."""
    return np.clip(np.ceil(np.asarray(rate, float) * (period / STEP_RATE_LIMIT)), 1, MAX_SUBSTEPS).astype(np.int64)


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


def step_coefficients(decay: np.ndarray, transport: np.ndarray, orders: int) -> np.ndarray:
    """Coefficients (n, 4, 2, orders) of R, P0, Ph, P0 + Ph + I in powers N^j of the shift, per
    direction, for Z = h A with A = -C0_d I + |omega r| N: decay = -h C0 (n, 2), transport =
    h |omega r| (n,). Since I and N commute, p(Z) = sum_j p^(j)(-h C0) (h |omega r|)^j / j! N^j."""
    x_powers = decay[..., None] ** np.arange(5)                                  # (n, 2, 5)
    coefficients = np.zeros(decay.shape[:1] + (4, 2, orders))
    coefficients[..., :5] = (x_powers[:, None, :, None, :] * _TAYLOR[None, :, None, :, :]).sum(axis=-1)
    coefficients[..., :5] *= (transport[:, None, None, None] ** np.arange(5))
    return coefficients


def matrices_of(coefficients: np.ndarray, shift_powers: np.ndarray) -> np.ndarray:
    """sum_j coefficients[..., d, j] rows_d(N^j): (..., K, K) from (..., 2, J) and (2, J, K, K)."""
    flat = coefficients.reshape(-1, shift_powers.shape[0] * shift_powers.shape[1])
    size = shift_powers.shape[-1]
    return (flat @ shift_powers.reshape(-1, size * size)).reshape(coefficients.shape[:-2] + (size, size))


def affine_step_matrices(decay: np.ndarray, transport: np.ndarray, shift_powers: np.ndarray):
    """R, P0, Ph and P0 + Ph + I (each (n, K, K)) for Z = h A (see step_coefficients)."""
    matrices = matrices_of(step_coefficients(decay, transport, shift_powers.shape[1]), shift_powers)
    return matrices[:, 0], matrices[:, 1], matrices[:, 2], matrices[:, 3]


def shift_polynomials(decay: np.ndarray, transport: np.ndarray, orders: int) -> np.ndarray:
    """The coefficients of step_coefficients laid out (4, orders, 2, n), polynomial and power
    of the shift first (so that batches of steps are the contiguous last axis), in one matrix
    product with the Taylor table: decay = -h C0 (n, 2), transport = h |omega r| (n,)."""
    x_powers = np.empty((5,) + decay.shape)
    x_powers[0] = 1.0
    for i in range(1, 5):
        np.multiply(x_powers[i - 1], decay, out=x_powers[i])
    taylor = (_TAYLOR.reshape(20, 5) @ x_powers.reshape(5, -1)).reshape((4, 5) + decay.shape)
    y_power = np.ones_like(transport)
    for j in range(1, 5):
        y_power = y_power * transport
        taylor[:, j] *= y_power[:, None]
    coefficients = np.zeros((4, orders, 2, len(transport)))
    coefficients[:, :5] = taylor.transpose(0, 1, 3, 2)
    return coefficients
