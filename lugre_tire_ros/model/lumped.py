"""The Python face of the compiled lumped models (exact, kappa, kappa_ss).

NumPy sets a model up once per parameter set; every call here is one call into the
compiled kernel (model/_kernel.py), which owns the state and the loops.
Guide: doc/model.md.
"""

from __future__ import annotations

import numpy as np

from .base import TireInputs, TireModel
from .friction import FrictionLaw

try:
    from . import _kernel
except ImportError:  # the source without Cython installed
    _kernel = None
if _kernel is None or not _kernel.COMPILED:
    raise ImportError(
        "lugre_tire_ros.model._kernel is not compiled: reinstall the package with a C compiler "
        "(e.g. apt install gcc python3-dev, then pip install -e . or colcon build)"
    )


class KernelModel(TireModel):
    """A lumped model of n tires on a compiled kernel: held inputs, friction law, stepping."""

    def __init__(self, law: FrictionLaw, load, wheel_radius: float, period: float, n: int, kernel):
        self.load, self.period, self.n = load, float(period), n
        self.kernel = kernel
        self._held: TireInputs | None = None
        self.last_substeps = 0
        self.law = law
        self.wheel_radius = wheel_radius
        self.bounded = False

    @property
    def law(self) -> FrictionLaw:
        return self._law

    @law.setter
    def law(self, law: FrictionLaw) -> None:
        """The friction law (and its friction level for every tire), from the next
        output or step on."""
        self._law = law
        self.kernel.set_law(
            law.sigma0,
            law.sigma1,
            law.sigma2,
            law.mu_k,
            law.mu_s,
            law.stribeck_velocity,
            law.stribeck_exponent,
            law.standstill_speed,
        )
        self.kernel.set_friction_level(np.full(self.n, law.friction_level))

    @property
    def friction_level(self) -> np.ndarray:
        """(n,) theta per tire (g_theta = theta g)."""
        return self.kernel.friction_level()

    @friction_level.setter
    def friction_level(self, theta) -> None:
        """theta, one value or (n,), from the next output or step on, state kept."""
        self.kernel.set_friction_level(np.broadcast_to(np.asarray(theta, float), (self.n,)).copy())

    @property
    def bounded(self) -> bool:
        """Whether outputs have the bristle force F - sigma2 v_r Fn limited to theta mu_s Fn (the
        kernel's _bound_tire; off: the paper's model, as the reference models)."""
        return self._bounded

    @bounded.setter
    def bounded(self, on: bool) -> None:
        self._bounded = bool(on)
        self.kernel.set_bound(self._bounded)

    @property
    def wheel_radius(self) -> float:
        return self._wheel_radius

    @wheel_radius.setter
    def wheel_radius(self, radius: float) -> None:
        self._wheel_radius = float(radius)
        self.kernel.set_wheel_radius(self._wheel_radius)

    def _hold(self, inputs: TireInputs) -> None:
        """Hold the inputs in the kernel (once per TireInputs object)."""
        if inputs is not self._held:
            self.kernel.hold(inputs.omega, inputs.vx, inputs.vy, inputs.normal_force)
            self._held = inputs

    def initialize(self, inputs: TireInputs) -> None:
        """Steady state of the held inputs (sec. 4.4)."""
        self._hold(inputs)
        self.kernel.initialize()

    def output(self, inputs: TireInputs) -> np.ndarray:
        """(n, 3) fx, fy (N), mz (N m) of the road on the tires, REP 103, with held inputs."""
        self._hold(inputs)
        out = np.empty((self.n, 3))
        self.kernel.output(out)
        return out

    def step(self, inputs: TireInputs) -> int:
        """Advance one period with the inputs held; returns the largest sub-step count (the exact
        model's pieces between the kinks of its inflow, or its RK4 sub-steps; the approximate
        models' RK4 sub-steps)."""
        self._hold(inputs)
        self.last_substeps = self.kernel.step()
        return self.last_substeps

    def advance(self, inputs: TireInputs) -> tuple[np.ndarray, int]:
        """output(inputs), then step(inputs), in one kernel call: (forces (n, 3), sub-steps)."""
        self._hold(inputs)
        forces, self.last_substeps = self.kernel.advance()
        return forces, self.last_substeps

    def run(self, inputs: TireInputs, resume: bool = False, friction_level=None):
        """Outputs (T, n, 3) at t_k and sub-step counts (T,) of held inputs of shape (T, n) each:
        initialize(u_0) (unless resume: from the current state), then output(u_k), step(u_k) for
        each k, the time loop in the kernel. friction_level: theta per step (T,) or (T, n)."""
        T = inputs.omega.shape[0]
        if not T:
            return np.zeros((0, self.n, 3)), np.zeros(0, dtype=np.int64)

        def per_tire(values):
            values = np.asarray(values, float)
            return np.broadcast_to(values[:, None] if values.ndim == 1 else values, (T, self.n))

        columns = [per_tire(a) for a in (inputs.omega, inputs.vx, inputs.vy, inputs.normal_force)]
        theta = None if friction_level is None else per_tire(friction_level)
        if not resume:
            self.kernel.hold(*(c[0] for c in columns))
            self.kernel.initialize()
        out, counts = np.empty((T, self.n, 3)), np.empty(T, dtype=np.int64)
        self.kernel.run(*columns, out, counts, theta)
        self._held = None  # the kernel holds the last row now
        self.last_substeps = int(counts[-1])
        return out, counts
