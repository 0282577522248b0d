"""What every tire model shares: held inputs, their kinematics and the model interface.

TireInputs are the inputs of n tires held over a step (omega, vx, vy, Fn); Kinematics what a
model derives from them; TireModel the interface of every model (initialize, step, output).
Guide: doc/model.md (frames, signs and units).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .friction import FrictionLaw


class TireInputs(NamedTuple):
    """Inputs held over a step, each of shape (n,) for n tires (a tuple: cheap to make per sample).

    omega: wheel spin, rad/s; vx, vy: wheel-centre velocity over ground in the wheel
    frame, m/s; normal_force: Fn, N (scales the load shape).
    """

    omega: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    normal_force: np.ndarray

    @classmethod
    def of(cls, omega, vx, vy, normal_force, n: int | None = None) -> "TireInputs":
        arrays = np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(a, float)) for a in (omega, vx, vy, normal_force))
        )
        if n is not None and arrays[0].shape != (n,):
            arrays = [np.broadcast_to(a, (n,)) for a in arrays]
        return cls(*(np.ascontiguousarray(a) for a in arrays))


class TireModel:
    """What the estimator steps: initialize(inputs), output(inputs) -> (n, 3)
    [fx, fy, mz], step(inputs) -> sub-steps, and advance(inputs), the live step (the
    lumped models' in one call)."""

    def advance(self, inputs: TireInputs) -> tuple[np.ndarray, int]:
        """output(inputs), then step(inputs): (forces (n, 3), sub-steps)."""
        forces = self.output(inputs)
        return forces, self.step(inputs)


@dataclass(frozen=True)
class Kinematics:
    """Relative velocity v_r = [omega r - vx, -vy] (n, 2) (eqs. 7-8), C0 (n, 2) (eq. 5) and patch
    speed w = |omega r| (n,)."""

    vr: np.ndarray
    c0: np.ndarray
    w: np.ndarray

    @classmethod
    def of(cls, law: FrictionLaw, inputs: TireInputs, wheel_radius: float) -> "Kinematics":
        """Low-speed regularisation (law.standstill_speed v_0 > 0): with
        epsilon = exp(-(V / v_0)^2) of the travel speed V = max(|omega r|, |v|), v_r is scaled by
        1 - epsilon and C0 takes the noise floor v_0 epsilon (FrictionLaw.c0). At rest, where no
        transport flushes the bristles, the steady state of eqs. 1, 5 is then g v_r
        (V / v_0)^2 / (sigma0 v_0), not the friction limit for any v_r however small: velocity
        noise gives a force of its own order, viscous-like (the regularised Coulomb law g
        v / sqrt(v^2 + v_0^2)). Both vanish to rounding from V = 6 v_0."""
        spin = inputs.omega * wheel_radius
        vr = np.empty((len(spin), 2))
        np.subtract(spin, inputs.vx, out=vr[:, 0])
        np.negative(inputs.vy, out=vr[:, 1])
        if law.standstill_speed == 0.0:
            return cls(vr, law.c0(vr), np.abs(spin))
        weight = law.standstill_weight(np.maximum(np.abs(spin), np.hypot(inputs.vx, inputs.vy)))
        vr *= (1.0 - weight)[:, None]
        return cls(vr, law.c0(vr, law.standstill_speed * weight), np.abs(spin))


def run_series(model, inputs: TireInputs):
    """Outputs (T, n, 3) and sub-step counts (T,) of any model over held inputs (T, n),
    from its current state: the lumped models' time loop in their kernel, the reference
    solvers' step by step."""
    if hasattr(model, "run"):
        return model.run(inputs, resume=True)
    return run_stepwise(model, inputs, resume=True)


def run_stepwise(model, inputs: TireInputs, resume: bool = False):
    """Outputs (T, n, 3) and sub-step counts (T,) of any model over held inputs of shape (T, n):
    initialize(u_0) (unless resume: from the current state), then output(u_k), step(u_k) per k."""
    T = inputs.omega.shape[0]
    out, counts = np.empty(inputs.omega.shape + (3,)), np.empty(T, dtype=np.int64)
    for k in range(T):
        u = TireInputs(inputs.omega[k], inputs.vx[k], inputs.vy[k], inputs.normal_force[k])
        if k == 0 and not resume:
            model.initialize(u)
        out[k] = model.output(u)
        counts[k] = model.step(u)
    return out, counts


def rolling_direction(inputs: TireInputs) -> np.ndarray:
    """+1 rolling forward, -1 backward (by omega, else vx): xi runs from the leading edge, so
    the aligning moment's lever arm L/2 - xi flips with the direction of rolling."""
    reference = np.where(inputs.omega != 0.0, inputs.omega, inputs.vx)
    return np.where(reference < 0.0, -1.0, 1.0)


def road_on_tire(sigma0, sigma1, sigma2, mean_z, mean_zdot, vr, weight=1.0):
    """Fn-normalised force of the road on the tire: sigma0 z + sigma1 dz/dt + sigma2 v_r weight,
    i.e. -mu of eq. 2 integrated against the load (REP 103 signs: -F of the paper)."""
    return sigma0 * mean_z + sigma1 * mean_zdot + sigma2 * vr * weight
