"""Friction law and kinematics of the LuGre tire model (TVS 2004, eqs. 5-8).

Sign conventions: the wheel-centre velocity (vx, vy) is over ground in the wheel frame
(REP 103: x forward, y left). The paper's relative velocity is then
v_rx = omega r - vx and v_ry = -vy (eqs. 7-8 with v cos(alpha) = vx, v sin(alpha) = vy).
Guide: doc/model.md (the road's friction level; frames, signs and units).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FrictionLaw:
    """LuGre friction parameters; per-direction arrays are [x, y]."""

    sigma0: np.ndarray  # (2,) bristle stiffness, 1/m
    sigma1: np.ndarray  # (2,) bristle damping, s/m
    sigma2: np.ndarray  # (2,) viscous damping, s/m
    mu_k: float  # kinetic friction coefficient
    mu_s: float  # static friction coefficient
    stribeck_velocity: float  # v_s, m/s
    stribeck_exponent: float  # gamma
    friction_level: float = 1.0  # theta: g_theta = theta g (road friction level)
    # v_0, m/s: low-speed regularisation (the kernel's _hold_tire, Kinematics.of); 0: off
    standstill_speed: float = 0.0

    @classmethod
    def from_params(cls, p: dict) -> "FrictionLaw":
        return cls(
            np.asarray(p["sigma0"], float),
            np.asarray(p["sigma1"], float),
            np.asarray(p["sigma2"], float),
            float(p["mu_k"]),
            float(p["mu_s"]),
            float(p["stribeck_velocity"]),
            float(p["stribeck_exponent"]),
            float(p["friction_level"]),
            float(p["standstill_speed"]),
        )

    def g(self, speed: np.ndarray) -> np.ndarray:
        """Stribeck curve theta g(|v_r|), g = mu_k + (mu_s - mu_k) exp(-(|v_r|/v_s)^gamma) (eq. 6),
        scaled by the road's friction level theta."""
        ratio = np.abs(speed) / self.stribeck_velocity
        return self.friction_level * (
            self.mu_k + (self.mu_s - self.mu_k) * np.exp(-(ratio**self.stribeck_exponent))
        )

    def standstill_weight(self, travel_speed: np.ndarray) -> np.ndarray:
        """epsilon = exp(-(V / v_0)^2) of the wheel's travel speed V = max(|omega r|, |v|)
        (m/s): 1 at standstill, 0 to rounding from V = 6 v_0 (0 everywhere for v_0 = 0).
        See Kinematics.of."""
        if self.standstill_speed == 0.0:
            return np.zeros_like(travel_speed)
        return np.exp(-np.square(travel_speed / self.standstill_speed))

    def c0(self, vr: np.ndarray, floor=0.0) -> np.ndarray:
        """C0i = sigma0i |v_r| / g(|v_r|) (eq. 5), 1/s; vr has shape (..., 2). With a slip-velocity
        noise floor f (m/s, shape (...,)), |v_r| in the numerator is sqrt(|v_r|^2 + f^2)."""
        speed = np.hypot(vr[..., 0], vr[..., 1])
        floored = speed if np.all(floor == 0.0) else np.hypot(speed, floor)
        return self.sigma0 * (floored / self.g(speed))[..., None]


#: A duration standing for "since ever" (the steady state), s.
FOREVER = 1e30
#: c0 dt below which relax() takes its limit vr dt (expm1(-x) / x is exact to rounding above).
TINY_RATE_TIME = 1e-300


def relax(vr: np.ndarray, c0: np.ndarray, dt) -> np.ndarray:
    """Solution at time dt of dz/dt = vr - c0 z, z(0) = 0, for held vr and c0 (eq. 19).

    Exact: vr (1 - exp(-c0 dt)) / c0, with the limit vr dt for c0 dt -> 0. dt may be
    +inf (the steady state vr / c0, or 0 where vr = c0 = 0).
    """
    dt = np.minimum(dt, FOREVER)
    x = np.asarray(c0 * dt, dtype=float)
    ratio = np.expm1(-x)  # -(1 - exp(-x)) / x -> -1 as x -> 0, exact to rounding
    ratio /= np.maximum(x, TINY_RATE_TIME, out=x)
    ratio *= dt
    return ratio * -vr
