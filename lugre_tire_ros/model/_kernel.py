"""The compiled step of every lumped LuGre tire model (TVS 2004), batched over tires.

Cython in pure-Python mode: setup.py compiles this file; the same source also runs as plain Python
(Cython's shadow module), which a test holds equal to the compiled module. NumPy sets a model up
once per parameter set (model/exact.py, model/approximate.py); the kernel owns the per-step state
and every loop: held inputs and kinematics, the exact model's closure and its history, the moment
ODEs and their steps (ExactKernel), the kappa / kappa_ss models (LumpedKernel._rk4). Signs
(model/friction.py): v_r = [omega r - vx, -vy]; outputs are the road's force and moment on the
tire, REP 103 (-F, -M_z of the paper).
Guides: doc/model.md (the step and its exactness), doc/integrators.md.
"""

import math

import cython
import numpy as np
from cython.cimports.libc.math import ceil, exp, expm1, hypot

COMPILED = cython.compiled

#: Largest h * (rate) per sub-step of the rates an RK4 samples rather than takes exactly (the
#: coupling |omega r| / L of the approximate models; the decay C0 and the transport |omega r| / l
#: of the exact model's classical RK4, l its shortest load segment): 0.5 keeps a sub-step's
#: transient error below 3e-4 (RK4's 1 - x + x^2/2 - x^3/6 + x^4/24 against exp(-x): 2.4e-4
#: at x = 0.5, well inside its stability interval [-2.785, 0]); and the most sub-steps of a step.
STEP_RATE_LIMIT = cython.declare(cython.double, 0.5)
MAX_SUBSTEPS = cython.declare(cython.int, 100000)
#: Where the moment ODEs could amplify round-off more than RESYNC_GROWTH times
#: (ExactKernel.resync_damping) the moments are re-derived from the closure, every
#: RESYNC_PER_TRANSIT transit times.
RESYNC_GROWTH = 1e3
RESYNC_PER_TRANSIT = cython.declare(cython.double, 2.0)
#: A duration standing for "since ever" (the steady state), s; c0 dt below TINY: limit vr dt.
FOREVER = cython.declare(cython.double, 1e30)
TINY = cython.declare(cython.double, 1e-300)
INF = cython.declare(cython.double, float("inf"))
#: Particles of the history's anchor when it is first made, and the most it may hold.
ANCHOR_POINTS = cython.declare(cython.int, 256)
ANCHOR_CAPACITY = cython.declare(cython.int, 8192)
#: Most anchor particles a step's pieces are aligned with, per segment end (beyond, the anchor's
#: profile is taken linear across them). Every record's end met is aligned with
#: (ExactKernel.kinks).
PARTICLE_KINKS = cython.declare(cython.int, 64)

#: Read-only inputs (n,) and series (T, n).
#: Rows of ExactKernel.boundary: z_d(t, b_e) over a piece as held + exp(C0 u) (decaying - ramp
#: u / span + exp(-beta u) inflow) (_boundary_terms).
HELD = cython.declare(cython.int, 0)
DECAYING = cython.declare(cython.int, 1)
RAMP = cython.declare(cython.int, 2)
INFLOW = cython.declare(cython.int, 3)
#: Rows of ExactKernel.nodes: z_d(t, b_e) at an RK4 sub-step's start, middle
#: and end (_node_values).
NODE_START = cython.declare(cython.int, 0)
NODE_MIDDLE = cython.declare(cython.int, 1)
NODE_END = cython.declare(cython.int, 2)
#: Rows of LumpedKernel.stage (_rk4): the rates N_u, N_a, N_b, N_c at the sub-step's start, middle
#: (twice) and end, the trial state a stage is evaluated at, the state u, and stage a.
RATE_START = cython.declare(cython.int, 0)
RATE_MIDDLE_A = cython.declare(cython.int, 1)
RATE_MIDDLE_B = cython.declare(cython.int, 2)
RATE_END = cython.declare(cython.int, 3)
TRIAL = cython.declare(cython.int, 4)
STATE = cython.declare(cython.int, 5)
STAGE_A = cython.declare(cython.int, 6)
Inputs = cython.typedef(cython.const[cython.double][:])
Series = cython.typedef(cython.const[cython.double][:, :])

#: The sub-step rule, for the NumPy reference solvers (benchmarks/eulerian.py).
SUBSTEP_RULE = {"rate_limit": STEP_RATE_LIMIT, "max_substeps": MAX_SUBSTEPS}
#: Named fields of a closure record, in History.records(): (name, components).
RECORD_FIELDS = (
    ("s", 1),
    ("w", 1),
    ("lam", 2),
    ("y", 2),
    ("vr", 2),
    ("c0", 2),
    ("alpha", 2),
    ("q", 2),
)


@cython.cfunc
@cython.inline
@cython.exceptval(check=False)
def relax(vr: cython.double, c0: cython.double, dt: cython.double) -> cython.double:
    """Solution at time dt of dz/dt = vr - c0 z, z(0) = 0, with held vr, c0 (eq. 19):
    vr (1 - exp(-c0 dt)) / c0, its limit vr dt as c0 dt -> 0; dt may be +inf (vr / c0)."""
    x: cython.double
    if dt > FOREVER:
        dt = FOREVER
    x = c0 * dt
    if x > TINY:
        return -vr * (expm1(-x) / x * dt)
    return vr * dt


#: Terms of the phi-function series of LumpedKernel._set_weights: coefficients
#: 1 / (n + k)!, n < PHI_TERMS.
PHI_TERMS = cython.declare(cython.int, 17)
PHI_SERIES = np.array([[1.0 / math.factorial(n + k) for n in range(PHI_TERMS)] for k in (1, 2, 3)])
#: 1 / k (0 at k = 0) for the series of LumpedKernel._exponential_moments: to x = 2 they end by
#: n = 30, and n + k + 2 < 64 for loads of degree up to 4 and beyond.
RECIPROCALS = np.array([0.0] + [1.0 / k for k in range(1, 64)])


@cython.cfunc
@cython.inline
@cython.exceptval(check=False)
def substeps(period: cython.double, rate: cython.double) -> cython.int:
    """Equal RK4 sub-steps so that period / count * rate <= STEP_RATE_LIMIT (1 .. MAX_SUBSTEPS)."""
    count: cython.double = ceil(rate * (period / STEP_RATE_LIMIT))
    if not count >= 1.0:
        return 1
    if count > MAX_SUBSTEPS:
        return MAX_SUBSTEPS
    return cython.cast(cython.int, count)


@cython.cclass
class LumpedKernel:
    """Held inputs, friction law and kinematics of n tires sharing a clock of `period` s; the
    state, step and output of a model kind are the subclass's (per tire, as if alone).

    _rk4 is the exponential RK4 (ETDRK4, Cox & Matthews 2002) of the approximate models, whose
    z~_y is driven by z_y: each state's decay taken exactly, sub-stepped for the coupling
    |omega r| / L; at a decay rate of 0 it is the classical RK4, one stage code for both. A step
    from Python is one method call; `run` holds the whole time loop of a series."""

    n: cython.Py_ssize_t
    period: cython.double
    radius: cython.double
    length: cython.double
    sigma0: cython.double[::1]
    sigma1: cython.double[::1]
    sigma2: cython.double[::1]
    mu_k: cython.double
    mu_s: cython.double
    stribeck_velocity: cython.double
    stribeck_exponent: cython.double
    # v_0, m/s: low-speed regularisation of v_r and C0 (_hold_tire); 0: off
    standstill_speed: cython.double
    bound: cython.bint  # limit the bristle force to theta mu_s Fn (_bound_tire)
    theta: cython.double[::1]  # (n,) friction level: g_theta = theta g
    omega: cython.double[::1]  # (n,) held inputs, rad/s, m/s, m/s, N
    vx: cython.double[::1]
    vy: cython.double[::1]
    fn: cython.double[::1]
    vr: cython.double[:, ::1]  # (n, 2) relative velocity, m/s (eqs. 7-8)
    c0: cython.double[:, ::1]  # (n, 2) C0 = sigma0 |v_r| / g (eq. 5), 1/s
    decay: cython.double[:, ::1]  # (n, 2) exp(-C0 period)
    w: cython.double[::1]  # (n,) |omega r|, m/s
    roll: cython.double[::1]  # (n,) +1 rolling forward, -1 backward
    counts: cython.int[::1]  # (n,) sub-steps of each tire's last step (exact closed form: pieces)
    # (n, states): exact, the moments then z at the ends; else z_x, z_y, z~_y
    state: cython.double[:, ::1]
    # (n, 3) the outputs of _output_tire, and forces_array, a NumPy view of them
    forces: cython.double[:, ::1]
    forces_array: object
    entry_moments: cython.double[:, ::1]  # (rows, terms) E_k of _exponential_moments, scratch
    relax_moments: cython.double[::1]  # (terms,) F_k
    reciprocals: cython.double[::1]  # RECIPROCALS
    stage: cython.double[:, ::1]  # (7, S) _rk4's rows RATE_START .. STAGE_A of S states
    # (n, S) each one's decay the exponential RK4 takes exactly, 1/s (0: classical)
    linear: cython.double[:, ::1]
    weights: cython.double[:, ::1]  # (S, 6) _set_weights of each for a sub-step
    weights_of: cython.double[:, ::1]  # (S, 2) the rate and sub-step the weights are of
    series: cython.double[:, ::1]  # PHI_SERIES

    def __init__(
        self,
        n: cython.Py_ssize_t,
        period: cython.double,
        radius: cython.double,
        length: cython.double,
    ):
        self.n, self.period, self.radius, self.length = n, period, radius, length
        self.sigma0, self.sigma1, self.sigma2 = np.zeros(2), np.zeros(2), np.zeros(2)
        self.theta = np.ones(n)
        self.bound = False
        self.omega, self.vx, self.vy, self.fn = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
        self.vr, self.c0, self.decay = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
        self.w, self.roll = np.zeros(n), np.ones(n)
        self.counts = np.ones(n, dtype=np.intc)
        self.forces_array = np.zeros((n, 3))
        self.forces = self.forces_array
        self.entry_moments, self.relax_moments = np.zeros((1, 0)), np.zeros(0)
        self.reciprocals = RECIPROCALS
        self._set_rk4_states(0)

    # --- held inputs and friction law (Python API)
    def set_law(
        self,
        sigma0,
        sigma1,
        sigma2,
        mu_k: cython.double,
        mu_s: cython.double,
        stribeck_velocity: cython.double,
        stribeck_exponent: cython.double,
        standstill_speed: cython.double = 0.0,
    ):
        """The LuGre law (eqs. 5-6; sigma* per direction [x, y]) and the standstill speed v_0
        of the low-speed regularisation (_hold_tire); takes effect on the next output or
        step, the state kept."""
        d: cython.Py_ssize_t
        for d in range(2):
            self.sigma0[d], self.sigma1[d], self.sigma2[d] = sigma0[d], sigma1[d], sigma2[d]
        self.mu_k, self.mu_s = mu_k, mu_s
        self.stribeck_velocity, self.stribeck_exponent = stribeck_velocity, stribeck_exponent
        self.standstill_speed = standstill_speed
        self._hold_all()

    def set_friction_level(self, theta: Inputs):
        """Friction level theta per tire (n,), g_theta = theta g; no reset."""
        for i in range(self.n):
            self.theta[i] = theta[i]
        self._hold_all()

    def set_bound(self, bound: cython.bint):
        """Whether outputs have the bristle force limited to the friction bound (_bound_tire)."""
        self.bound = bound

    def set_wheel_radius(self, radius: cython.double):
        self.radius = radius
        self._hold_all()

    def hold(self, omega: Inputs, vx: Inputs, vy: Inputs, fn: Inputs):
        """Hold inputs (n,) each: spin rad/s, wheel-centre velocity in the wheel frame m/s, Fn
        N."""
        for i in range(self.n):
            self.omega[i], self.vx[i], self.vy[i], self.fn[i] = omega[i], vx[i], vy[i], fn[i]
        self._hold_all()

    def state_array(self):
        """The state (n, states) (a view)."""
        return np.asarray(self.state)

    def friction_level(self):
        return np.asarray(self.theta).copy()

    # --- stepping (Python API)
    def initialize(self):
        """Every tire at the steady state of its held inputs (sec. 4.4)."""
        for i in range(self.n):
            self._initialize_tire(i)

    def output(self, out: cython.double[:, ::1]):
        """Forces of the road on the tires into out (n, 3): fx, fy (N), mz (N m), held inputs."""
        self._output_all()
        for i in range(self.n):
            for c in range(3):
                out[i, c] = self.forces[i, c]

    def step(self) -> cython.int:
        """Advance one period with the inputs held; returns the largest sub-step count."""
        return self._step_all()

    def advance(self):
        """output(), then step(): the live step in one call. Returns (a new (n, 3) array of the
        forces at the step's start, the largest sub-step count)."""
        self._output_all()
        count: cython.int = self._step_all()
        return self.forces_array.copy(), count

    def run(
        self,
        omega: Series,
        vx: Series,
        vy: Series,
        fn: Series,
        out: cython.double[:, :, ::1],
        counts: cython.longlong[::1],
        theta: Series = None,
    ):
        """A series from the current state: at each k hold row k of the inputs (T, n) and of
        theta (T, n; None: unchanged), write the outputs into out[k] (T, n, 3), step, and put
        the largest sub-step count into counts[k] (T,)."""
        changed: cython.bint
        for k in range(omega.shape[0]):
            for i in range(self.n):
                changed = (
                    omega[k, i] != self.omega[i]
                    or vx[k, i] != self.vx[i]
                    or vy[k, i] != self.vy[i]
                    or fn[k, i] != self.fn[i]
                )
                if theta is not None and theta[k, i] != self.theta[i]:
                    self.theta[i] = theta[k, i]
                    changed = True
                if changed:
                    self.omega[i], self.vx[i], self.vy[i], self.fn[i] = (
                        omega[k, i],
                        vx[k, i],
                        vy[k, i],
                        fn[k, i],
                    )
                    self._hold_tire(i)
                self._output_tire(i)
                if self.bound:
                    self._bound_tire(i)
                for c in range(3):
                    out[k, i, c] = self.forces[i, c]
            counts[k] = self._step_all()

    # --- per tire
    @cython.cfunc
    def _output_all(self):
        for i in range(self.n):
            self._output_tire(i)
            if self.bound:
                self._bound_tire(i)

    @cython.cfunc
    def _hold_all(self):
        for i in range(self.n):
            self._hold_tire(i)

    @cython.cfunc
    def _hold_tire(self, i: cython.Py_ssize_t):
        """Kinematics of tire i's held inputs (eqs. 5-8), then the model's own held quantities.

        Low-speed regularisation (standstill_speed v_0 > 0): with epsilon = exp(-(V / v_0)^2) of
        the travel speed V = max(|omega r|, |v|), v_r is scaled by 1 - epsilon and |v_r| in C0's
        numerator is sqrt(|v_r|^2 + (v_0 epsilon)^2) (g keeps |v_r|). At rest, where no transport
        flushes the bristles, the steady state of eqs. 1, 5 is then g v_r
        (V / v_0)^2 / (sigma0 v_0) instead of the friction limit for any v_r however small:
        velocity noise gives a force of its own order (the regularised Coulomb law g
        v / sqrt(v^2 + v_0^2)). Both vanish to rounding from V = 6 v_0."""
        spin: cython.double = self.omega[i] * self.radius
        speed: cython.double
        numerator: cython.double
        travel: cython.double
        weight: cython.double
        g: cython.double
        d: cython.Py_ssize_t
        self.vr[i, 0] = spin - self.vx[i]
        self.vr[i, 1] = -self.vy[i]
        speed = hypot(self.vr[i, 0], self.vr[i, 1])
        numerator = speed
        if self.standstill_speed > 0.0:
            travel = max(abs(spin), hypot(self.vx[i], self.vy[i])) / self.standstill_speed
            weight = exp(-travel * travel)
            if weight > 0.0:
                self.vr[i, 0] *= 1.0 - weight
                self.vr[i, 1] *= 1.0 - weight
                speed *= 1.0 - weight
                numerator = hypot(speed, self.standstill_speed * weight)
        g = self.theta[i] * (
            self.mu_k
            + (self.mu_s - self.mu_k)
            * exp(-((speed / self.stribeck_velocity) ** self.stribeck_exponent))
        )
        for d in range(2):
            self.c0[i, d] = self.sigma0[d] * (numerator / g)
            self.decay[i, d] = exp(-self.period * self.c0[i, d])
        self.w[i] = spin if spin >= 0.0 else -spin
        reference: cython.double = self.omega[i] if self.omega[i] != 0.0 else self.vx[i]
        self.roll[i] = -1.0 if reference < 0.0 else 1.0
        self._held(i)

    @cython.cfunc
    def _bound_tire(self, i: cython.Py_ssize_t):
        """Tire i's forces [fx, fy, mz] (in forces[i]) with the bristle force limited
        to the friction bound.

        The bristle force is F - sigma2 v_r Fn = Fn (sigma0 z + sigma1 dz/dt) (eq. 2). Its sigma0
        z part never exceeds theta mu_s Fn (|sigma0i z_i| <= theta g is invariant under eqs. 1,
        5), but the damping sigma1 dz/dt is unbounded: when v_r reverses, dz/dt ~ 2 v_r and the
        force reaches Fn (2 sigma1 |v_r| - g), and a jump of a held input gives sigma1 |dv_r| Fn
        for a step (weight-sized forces at rest, the spikes of 25 Hz logs). Where the bristle
        force exceeds theta mu_s Fn it and the aligning moment are scaled back onto the bound;
        elsewhere unchanged."""
        viscous0: cython.double = self.sigma2[0] * self.vr[i, 0] * self.fn[i]
        viscous1: cython.double = self.sigma2[1] * self.vr[i, 1] * self.fn[i]
        limit: cython.double = self.theta[i] * self.mu_s * self.fn[i]
        magnitude: cython.double = hypot(
            self.forces[i, 0] - viscous0, self.forces[i, 1] - viscous1
        )
        scale: cython.double
        if magnitude > limit and magnitude > 0.0:
            scale = limit / magnitude
            self.forces[i, 0] = (self.forces[i, 0] - viscous0) * scale + viscous0
            self.forces[i, 1] = (self.forces[i, 1] - viscous1) * scale + viscous1
            self.forces[i, 2] *= scale

    @cython.cfunc
    def _step_all(self) -> cython.int:
        top: cython.int = 0
        for i in range(self.n):
            self.counts[i] = self._step_tire(i)
            if self.counts[i] > top:
                top = self.counts[i]
        return top

    @cython.cfunc
    @cython.exceptval(check=False)
    def _exponential_moments(
        self, x: cython.double, row: cython.Py_ssize_t, with_f: cython.bint
    ) -> cython.double:
        """E_k(x) = int_0^1 u^k exp(-x u) du into entry_moments[row, k] and (with_f)
        F_k(x) = int_0^1 u^k (1 - exp(-x u)) / x du = (1 / (k + 1) - E_k) / x into
        relax_moments[k], x >= 0. To x = 2: E_top by its series sum_n (-x)^n / n! / (n + top + 1)
        (terms at most 2, sums at least 0.02: rounding of a few ulp), then E_(k-1) = (x
        E_k + exp(-x)) / k, which damps errors by x / k, and F_k by its series sum_n
        (-x)^n / (n + 1)! / (n + k + 2) (its closed form cancels); beyond, E_0 = -expm1(-x) / x and
        E_k = (k E_(k-1) - exp(-x)) / x (errors grow by k / x < 2.5 a term). Divisions by
        RECIPROCALS. Returns exp(-x)."""
        count: cython.Py_ssize_t = self.entry_moments.shape[1]
        top: cython.Py_ssize_t = count - 1
        term: cython.double = 1.0  # (-x)^n / n!
        n: cython.int = 0
        tail: cython.double = exp(-x)
        total: cython.double = 0.0
        inverse: cython.double
        k: cython.Py_ssize_t
        if x <= 2.0:
            while term > 1e-18 or term < -1e-18:
                total += term * self.reciprocals[n + top + 1]
                n += 1
                term *= -x * self.reciprocals[n]
            self.entry_moments[row, top] = total
            for k in range(top, 0, -1):
                self.entry_moments[row, k - 1] = (
                    x * self.entry_moments[row, k] + tail
                ) * self.reciprocals[k]
            if not with_f:
                return tail
            for k in range(count):
                self.relax_moments[k] = 0.0
            term, n = 1.0, 0
            while term > 1e-18 or term < -1e-18:
                for k in range(count):
                    self.relax_moments[k] += term * (
                        self.reciprocals[n + 1] * self.reciprocals[n + k + 2]
                    )
                n += 1
                term *= -x * self.reciprocals[n]
            return tail
        inverse = 1.0 / x
        self.entry_moments[row, 0] = -expm1(-x) * inverse
        for k in range(1, count):
            self.entry_moments[row, k] = (k * self.entry_moments[row, k - 1] - tail) * inverse
        if with_f:
            for k in range(count):
                self.relax_moments[k] = (
                    self.reciprocals[k + 1] - self.entry_moments[row, k]
                ) * inverse
        return tail

    @cython.cfunc
    def _set_rk4_states(self, count: cython.Py_ssize_t):
        """Room for the count states _rk4 steps: their stage rows, decay rates (linear, 0 until
        set) and weights."""
        self.stage = np.zeros((7, count))
        self.linear = np.zeros((self.n, count))
        self.weights, self.weights_of = np.zeros((count, 6)), np.full((count, 2), -1.0)
        self.series = PHI_SERIES

    @cython.final
    @cython.cfunc
    @cython.exceptval(check=False)
    def _set_weights(
        self, c: cython.Py_ssize_t, rate: cython.double, hs: cython.double
    ) -> cython.void:
        """Weights of one exponential RK4 sub-step (ETDRK4, Cox & Matthews, J. Comput. Phys. 176,
        2002) of dx/dt = -rate x + N(x, t) over hs, x = rate hs >= 0, into weights[c]: exp(-x/2),
        (hs/2) phi1(-x/2), exp(-x), hs (phi1 - 3 phi2 + 4 phi3), hs (phi2 - 2 phi3), hs (4
        phi3 - phi2) at -x, with phi_k(z) = sum_n z^n / (n + k)!: phi1 by expm1; phi2, phi3 by
        their series (PHI_SERIES, Horner) below x = 1 (the last term < 1e-17), else by
        phi_(k+1) = (phi_k - 1 / k!) / z. At x = 0 the step is classical RK4."""
        x: cython.double = rate * hs
        half: cython.double
        phi1: cython.double
        phi2: cython.double
        phi3: cython.double
        n: cython.int
        if x == 0.0:  # classical RK4
            self.weights[c, 0] = self.weights[c, 2] = 1.0
            self.weights[c, 1] = 0.5 * hs
            self.weights[c, 3] = self.weights[c, 4] = self.weights[c, 5] = hs / 6.0
            return
        half = expm1(-0.5 * x)  # exp(-x/2) - 1; exp(-x) - 1 = half (half + 2)
        self.weights[c, 0] = half + 1.0
        self.weights[c, 1] = 0.5 * hs * (-half / (0.5 * x) if x > TINY else 1.0)
        self.weights[c, 2] = self.weights[c, 0] * self.weights[c, 0]
        if x < 1.0:
            phi1 = self.series[0, PHI_TERMS - 1]
            phi2 = self.series[1, PHI_TERMS - 1]
            phi3 = self.series[2, PHI_TERMS - 1]
            for n in range(PHI_TERMS - 2, -1, -1):
                phi1 = phi1 * -x + self.series[0, n]
                phi2 = phi2 * -x + self.series[1, n]
                phi3 = phi3 * -x + self.series[2, n]
        else:
            phi1 = -(half * (half + 2.0)) / x
            phi2 = (1.0 - phi1) / x
            phi3 = (0.5 - phi2) / x
        self.weights[c, 3] = hs * (phi1 - 3.0 * phi2 + 4.0 * phi3)
        self.weights[c, 4] = hs * (phi2 - 2.0 * phi3)
        self.weights[c, 5] = hs * (4.0 * phi3 - phi2)

    @cython.final
    @cython.cfunc
    def _rk4(self, i: cython.Py_ssize_t, hs: cython.double):
        """One exponential RK4 sub-step (_set_weights) of length hs of tire i's states stage[5]:
        state c decays at linear[i, c], taken exactly, and the rest N of its rate (_rate) is
        sampled at the sub-step's start (N_u), middle (N_a, N_b) and end (N_c), as in classical
        RK4, which it is where linear is 0."""
        self._prepare_weights(i, hs)
        self._rate(i, STATE, RATE_START)
        self._stage(STAGE_A, STATE, RATE_START)  # a = E2 u + P N_u
        self._rate(i, STAGE_A, RATE_MIDDLE_A)
        self._stage(TRIAL, STATE, RATE_MIDDLE_A)  # b = E2 u + P N_a
        self._rate(i, TRIAL, RATE_MIDDLE_B)
        for c in range(self.stage.shape[1]):
            self.stage[TRIAL, c] = 2.0 * self.stage[RATE_MIDDLE_B, c] - self.stage[RATE_START, c]
        self._stage(TRIAL, STAGE_A, TRIAL)  # c = E2 a + P (2 N_b - N_u)
        self._rate(i, TRIAL, RATE_END)
        self._stage(STATE, STATE, -1)  # u+ = E u + f1 N_u + 2 f2 (N_a + N_b) + f3 N_c

    @cython.final
    @cython.cfunc
    def _prepare_weights(self, i: cython.Py_ssize_t, hs: cython.double):
        """weights[c] for tire i's linear rates and a sub-step hs (kept while both are
        unchanged)."""
        for c in range(self.weights.shape[0]):
            if self.linear[i, c] == self.weights_of[c, 0] and hs == self.weights_of[c, 1]:
                continue
            # alike (x and y of isotropic sigma0)
            if c > 0 and self.linear[i, c] == self.linear[i, c - 1]:
                for m in range(6):
                    self.weights[c, m] = self.weights[c - 1, m]
            else:
                self._set_weights(c, self.linear[i, c], hs)
            self.weights_of[c, 0], self.weights_of[c, 1] = self.linear[i, c], hs

    @cython.final
    @cython.cfunc
    def _stage(self, out: cython.Py_ssize_t, base: cython.Py_ssize_t, rate: cython.Py_ssize_t):
        """stage[out] = E2 stage[base] + P stage[rate] state by state (weights[c]), or (rate < 0)
        the sub-step's end E u + f1 N_u + 2 f2 (N_a + N_b) + f3 N_c."""
        for c in range(self.stage.shape[1]):
            if rate < 0:
                self.stage[out, c] = (
                    self.weights[c, 2] * self.stage[base, c]
                    + self.weights[c, 3] * self.stage[RATE_START, c]
                    + 2.0
                    * self.weights[c, 4]
                    * (self.stage[RATE_MIDDLE_A, c] + self.stage[RATE_MIDDLE_B, c])
                    + self.weights[c, 5] * self.stage[RATE_END, c]
                )
            else:
                self.stage[out, c] = (
                    self.weights[c, 0] * self.stage[base, c]
                    + self.weights[c, 1] * self.stage[rate, c]
                )

    @cython.cfunc
    def _rate(self, i: cython.Py_ssize_t, at: cython.Py_ssize_t, out: cython.Py_ssize_t):
        """The rate of the states at stage[at] but for the decays linear takes exactly, into
        stage[out]."""
        pass

    @cython.cfunc
    def _held(self, i: cython.Py_ssize_t):
        pass

    @cython.cfunc
    def _initialize_tire(self, i: cython.Py_ssize_t):
        pass

    @cython.cfunc
    def _output_tire(self, i: cython.Py_ssize_t):
        pass

    @cython.cfunc
    @cython.exceptval(-1)
    def _step_tire(self, i: cython.Py_ssize_t) -> cython.int:
        return 1


@cython.final
@cython.cclass
class History:
    """Bounded per-step input history of n tires for the closure (sec. 3.1, eqs. 17-19).

    Per tire, records lo .. hi - 1 (the first virtual: the initial inputs held since t = -inf)
    hold, at each step's end, the travelled distance s = int |omega r| dt (m), lam = int C0 dt,
    and the running solution y of dy/dt = v_r - C0 y (m), with the step's held w = |omega r|,
    vr, c0, alpha = C0 / |omega r| (1/m; inf if w = 0 < C0) and q = v_r / C0 (0 if C0 = 0). A
    characteristic that entered in record j, with value zeta_j at its end, has at a later time

        zeta(t) = y(t) + exp(-(lam(t) - lam_j)) (zeta_j - y_j),
        zeta_j = q_j - q_j exp(-alpha_j d),

    d the distance from its entry to the record's end. Records whose material has left the
    patch are dropped; beyond `capacity` records (a slow or stopped wheel) the oldest is folded
    into an anchor: the profile at its end carried by particles that move with the patch and
    relax exactly; reading it between particles interpolates linearly (spacing <= L / 256).
    """

    n: cython.Py_ssize_t
    capacity = cython.declare(cython.Py_ssize_t, visibility="readonly")  # records a tire may hold
    slots: cython.Py_ssize_t
    length: cython.double
    period: cython.double
    lo: cython.int[::1]
    hi: cython.int[::1]
    s: cython.double[:, ::1]
    w: cython.double[:, ::1]
    lam: cython.double[:, :, ::1]
    y: cython.double[:, :, ::1]
    vr: cython.double[:, :, ::1]
    c0: cython.double[:, :, ::1]
    alpha: cython.double[:, :, ::1]
    q: cython.double[:, :, ::1]
    anchor_count: cython.int[::1]
    anchor_pos: cython.double[:, ::1]
    anchor_val: cython.double[:, :, ::1]
    anchor_s: cython.double[::1]
    anchor_lam: cython.double[:, ::1]
    anchor_y: cython.double[:, ::1]
    parts: cython.double[:, ::1]  # (2, 2) closed_form's result per direction: held, inflow

    def __init__(
        self,
        n: cython.Py_ssize_t,
        length: cython.double,
        period: cython.double,
        capacity: cython.Py_ssize_t,
    ):
        self.n, self.length, self.period = n, length, period
        self.capacity = max(capacity, 2)
        self.slots = 2 * self.capacity + 2
        self.lo, self.hi = np.zeros(n, dtype=np.intc), np.zeros(n, dtype=np.intc)
        self.s, self.w = np.zeros((n, self.slots)), np.zeros((n, self.slots))
        self.lam, self.y = np.zeros((n, self.slots, 2)), np.zeros((n, self.slots, 2))
        self.vr, self.c0 = np.zeros((n, self.slots, 2)), np.zeros((n, self.slots, 2))
        self.alpha, self.q = np.zeros((n, self.slots, 2)), np.zeros((n, self.slots, 2))
        self.anchor_count = np.zeros(n, dtype=np.intc)
        self.anchor_pos, self.anchor_val = (
            np.zeros((n, ANCHOR_CAPACITY)),
            np.zeros((n, ANCHOR_CAPACITY, 2)),
        )
        self.anchor_s, self.anchor_lam, self.anchor_y = (
            np.zeros(n),
            np.zeros((n, 2)),
            np.zeros((n, 2)),
        )
        self.parts = np.zeros((2, 2))

    # --- Python API
    @property
    def records(self) -> cython.int:
        """Most records a tire holds, the virtual one included."""
        return max([self.hi[i] - self.lo[i] for i in range(self.n)])

    @property
    def anchored(self) -> cython.bint:
        """Some tire's profile is partly held by particles (its transit exceeds the history)."""
        return max([self.anchor_count[i] for i in range(self.n)]) > 0

    def fields_of(self, i: cython.Py_ssize_t):
        """Tire i's records, oldest first, by field name: {field: array (R,) or (R, 2)}
        (RECORD_FIELDS)."""
        lo, hi = self.lo[i], self.hi[i]
        return {
            name: field[i, lo:hi].copy() for (name, _), field in zip(RECORD_FIELDS, self.fields())
        }

    def fields(self) -> list:
        """The record fields as NumPy arrays (views), in RECORD_FIELDS order."""
        return [
            np.asarray(self.s),
            np.asarray(self.w),
            np.asarray(self.lam),
            np.asarray(self.y),
            np.asarray(self.vr),
            np.asarray(self.c0),
            np.asarray(self.alpha),
            np.asarray(self.q),
        ]

    # --- records
    @cython.cfunc
    def reset(
        self,
        i: cython.Py_ssize_t,
        w: cython.double,
        vr: cython.double[:, ::1],
        c0: cython.double[:, ::1],
    ):
        """Tire i from the steady state of held inputs (row i of vr, c0): one virtual
        record ending now."""
        self.lo[i], self.hi[i] = 0, 1
        self.s[i, 0] = 0.0
        self.lam[i, 0, 0] = self.lam[i, 0, 1] = 0.0
        self._set_inputs(i, 0, w, vr, c0)
        self.y[i, 0, 0], self.y[i, 0, 1] = self.q[i, 0, 0], self.q[i, 0, 1]
        self.anchor_count[i] = 0

    @cython.cfunc
    def _set_inputs(
        self,
        i: cython.Py_ssize_t,
        k: cython.Py_ssize_t,
        w: cython.double,
        vr: cython.double[:, ::1],
        c0: cython.double[:, ::1],
    ):
        self.w[i, k] = w
        for d in range(2):
            self.vr[i, k, d], self.c0[i, k, d] = vr[i, d], c0[i, d]
            self.q[i, k, d] = vr[i, d] / c0[i, d] if c0[i, d] > 0.0 else 0.0
            if w > 0.0:
                self.alpha[i, k, d] = c0[i, d] / w
            else:
                self.alpha[i, k, d] = INF if c0[i, d] > 0.0 else 0.0

    @cython.cfunc
    def append(
        self,
        i: cython.Py_ssize_t,
        w: cython.double,
        vr: cython.double[:, ::1],
        c0: cython.double[:, ::1],
        decay: cython.double[:, ::1],
    ):
        """Record one completed step of tire i with held inputs (row i of vr, c0 and
        decay = exp(-C0 period))."""
        if self.hi[i] == self.slots:
            self._compact(i)
        last: cython.Py_ssize_t = self.hi[i] - 1
        new: cython.Py_ssize_t = self.hi[i]
        self._set_inputs(i, new, w, vr, c0)
        self.s[i, new] = w * self.period + self.s[i, last]
        for d in range(2):
            self.lam[i, new, d] = c0[i, d] * self.period + self.lam[i, last, d]
            self.y[i, new, d] = (self.y[i, last, d] - self.q[i, new, d]) * decay[i, d] + self.q[
                i, new, d
            ]
        self.hi[i] += 1
        now: cython.double = self.s[i, new]
        # A record (but the newest two) whose end has travelled past L is never reached again.
        while self.hi[i] - self.lo[i] > 2 and now - self.s[i, self.lo[i]] >= self.length:
            self.lo[i] += 1
            self.anchor_count[i] = 0
        while self.hi[i] - self.lo[i] > self.capacity:
            self._fold_oldest(i)

    @cython.cfunc
    def _compact(self, i: cython.Py_ssize_t):
        """Move tire i's records to the buffer's start, s and lam rebased on the oldest (once per
        `capacity` steps or more: NumPy)."""
        lo: cython.Py_ssize_t = self.lo[i]
        count: cython.Py_ssize_t = self.hi[i] - lo
        base_s = self.s[i, lo]
        base_lam = np.asarray(self.lam)[i, lo].copy()
        for array in self.fields():
            array[i, :count] = array[i, lo : lo + count]
        np.asarray(self.s)[i, :count] -= base_s
        np.asarray(self.lam)[i, :count] -= base_lam
        self.anchor_s[i] -= base_s
        np.asarray(self.anchor_lam)[i] -= base_lam
        self.lo[i], self.hi[i] = 0, count

    # --- queries
    @cython.cfunc
    @cython.exceptval(check=False)
    def entry(
        self, i: cython.Py_ssize_t, s_query: cython.double, stop: cython.Py_ssize_t
    ) -> cython.Py_ssize_t:
        """The record in which the characteristic at entry distance s_query entered: the first of
        lo .. stop - 1 whose end is past s_query, at most the last."""
        first: cython.Py_ssize_t = self.lo[i]
        last: cython.Py_ssize_t = stop
        while first < last:
            middle = (first + last) >> 1
            if self.s[i, middle] <= s_query:
                first = middle + 1
            else:
                last = middle
        return first if first < stop else stop - 1

    @cython.cfunc
    def closed_form(
        self,
        i: cython.Py_ssize_t,
        j: cython.Py_ssize_t,
        now: cython.Py_ssize_t,
        s_query: cython.double,
    ):
        """zeta_j - y_j of the characteristic at s_query (entered in record j), carried to the end
        of record now, in two parts into parts[d]: exp(lam_j - lam_now) (q_j - y_j), and the inflow
        -exp(lam_j - lam_now) q_j exp(alpha_j reach), reach = min(s_query - s_j, 0)."""
        reach: cython.double = min(s_query - self.s[i, j], 0.0)
        inflow: cython.double = 1.0
        carry: cython.double = 1.0
        for d in range(2):
            if (
                d == 0
                or self.c0[i, j, 1] != self.c0[i, j, 0]
                or self.lam[i, j, 1] != self.lam[i, j, 0]
                or self.lam[i, now, 1] != self.lam[i, now, 0]
            ):
                inflow = exp(self.alpha[i, j, d] * reach) if reach < 0.0 else 1.0
                carry = exp(self.lam[i, j, d] - self.lam[i, now, d])
            self.parts[d, 0] = (self.q[i, j, d] - self.y[i, j, d]) * carry
            self.parts[d, 1] = -self.q[i, j, d] * inflow * carry

    @cython.cfunc
    @cython.exceptval(check=False)
    def particle_at(self, i: cython.Py_ssize_t, position: cython.double) -> cython.Py_ssize_t:
        """The first of tire i's anchor particles at or past a position (m from the entry);
        the count if none."""
        first: cython.Py_ssize_t = 0
        last: cython.Py_ssize_t = self.anchor_count[i]
        while first < last:
            middle = (first + last) >> 1
            if self.anchor_pos[i, middle] < position:
                first = middle + 1
            else:
                last = middle
        return first

    @cython.cfunc
    @cython.exceptval(check=False)
    def anchor_value(
        self, i: cython.Py_ssize_t, position: cython.double, d: cython.Py_ssize_t
    ) -> cython.double:
        """The anchor's profile of tire i at a position (m from the entry), linear between its
        particles, z(0) = 0, constant past the last."""
        count: cython.Py_ssize_t = self.anchor_count[i]
        first: cython.Py_ssize_t = self.particle_at(i, position)
        if first == count:
            return self.anchor_val[i, count - 1, d]
        x1: cython.double = self.anchor_pos[i, first]
        v1: cython.double = self.anchor_val[i, first, d]
        if first == 0:
            x0, v0 = 0.0, 0.0
        else:
            x0, v0 = self.anchor_pos[i, first - 1], self.anchor_val[i, first - 1, d]
        if x1 == x0:
            return v1
        return v0 + (position - x0) * ((v1 - v0) / (x1 - x0))

    # --- anchor
    @cython.cfunc
    def _fold_oldest(self, i: cython.Py_ssize_t):
        """Move tire i's oldest record into the particle anchor."""
        k: cython.Py_ssize_t = self.lo[i]
        if self.anchor_count[i] == 0:
            self._anchor_from_record(i, k)
        else:
            self._advance_anchor(i, k)
        self.anchor_s[i] = self.s[i, k]
        self.anchor_lam[i, 0], self.anchor_lam[i, 1] = self.lam[i, k, 0], self.lam[i, k, 1]
        self.anchor_y[i, 0], self.anchor_y[i, 1] = self.y[i, k, 0], self.y[i, k, 1]
        self.lo[i] += 1

    @cython.cfunc
    def _anchor_from_record(self, i: cython.Py_ssize_t, k: cython.Py_ssize_t):
        """Particles sampling z(t_k, .) of tire i at the end of record k, clustered toward
        xi = 0."""
        for p in range(ANCHOR_POINTS):
            u = (p + 1.0) / ANCHOR_POINTS
            position = self.length * (u * u * u)
            j = self.entry(i, self.s[i, k] - position, k + 1)
            self.anchor_pos[i, p] = position
            self.closed_form(i, j, k, self.s[i, k] - position)
            for d in range(2):
                self.anchor_val[i, p, d] = self.parts[d, 0] + self.parts[d, 1] + self.y[i, k, d]
        self.anchor_count[i] = ANCHOR_POINTS

    @cython.cfunc
    def _advance_anchor(self, i: cython.Py_ssize_t, k: cython.Py_ssize_t):
        """Carry tire i's anchor particles through record k exactly (eq. 19). New particles go
        into the entered band [0, w h], clustered toward the entry, once the newest is L / 1024
        or more from it; beyond L only the first particle is kept (so z(t, L) interpolates)."""
        w: cython.double = self.w[i, k]
        spacing: cython.double = self.length / ANCHOR_POINTS
        entered: cython.double = w * self.period
        count: cython.Py_ssize_t = self.anchor_count[i]
        fresh: cython.Py_ssize_t = 0
        decay0: cython.double = exp(-self.c0[i, k, 0] * self.period)
        decay1: cython.double = exp(-self.c0[i, k, 1] * self.period)
        gain0: cython.double = relax(self.vr[i, k, 0], self.c0[i, k, 0], self.period)
        gain1: cython.double = relax(self.vr[i, k, 1], self.c0[i, k, 1], self.period)
        for p in range(count):
            self.anchor_pos[i, p] += entered
            self.anchor_val[i, p, 0] = decay0 * self.anchor_val[i, p, 0] + gain0
            self.anchor_val[i, p, 1] = decay1 * self.anchor_val[i, p, 1] + gain1
        if entered > 0.0 and (count == 0 or self.anchor_pos[i, 0] >= 0.25 * spacing):
            fresh = cython.cast(cython.Py_ssize_t, ceil(entered / spacing)) + 4
            if count + fresh > ANCHOR_CAPACITY:
                raise OverflowError("closure anchor full")
            for p in range(count - 1, -1, -1):
                self.anchor_pos[i, p + fresh] = self.anchor_pos[i, p]
                self.anchor_val[i, p + fresh, 0] = self.anchor_val[i, p, 0]
                self.anchor_val[i, p + fresh, 1] = self.anchor_val[i, p, 1]
            for p in range(fresh):
                u = (p + 1.0) / fresh
                self.anchor_pos[i, p] = entered * (u * u)
                for d in range(2):
                    self.anchor_val[i, p, d] = relax(
                        self.vr[i, k, d], self.c0[i, k, d], self.anchor_pos[i, p] / w
                    )
            count += fresh
        p = 0
        while p < count and self.anchor_pos[i, p] < self.length:
            p += 1
        self.anchor_count[i] = p + 1 if p < count else count


@cython.final
@cython.cclass
class ExactKernel(LumpedKernel):
    """The exact lumped model by the method of moments (secs. 3-4) for any piecewise-
    polynomial load, laid out by model/exact.py's MomentLayout.

    State per tire: K moments M_r (direction d_r, segment, power p_r), then z_x and z_y at the
    E segment ends. dM_r/dt = source_r v_r,d - C0_d M_r + |omega r| shift_r M_(r-1)
    - |omega r| z_d(t, b) [+ |omega r| z_d(t, a) for p = 0 past the first segment] (eqs. 11-12):
    linear, with C0 and |omega r| held over a step and the z(t, .) of the closure (sec. 3.1) in
    closed form, so a step is integrated exactly, piece by piece between the kinks of z(t, .),
    by the variation of constants (_integrate, _propagate); or (integrator rk4, set_integrator) by
    classical RK4 on the same pieces, z(t, b) from the same closure at each stage's time,
    sub-stepped where C0 h or |omega r| h / l exceed STEP_RATE_LIMIT (_rk4_substeps). Near free
    rolling the moments are re-derived from the closure's profile (RESYNC_GROWTH).
    """

    size: cython.Py_ssize_t
    moments: cython.Py_ssize_t
    ends_count: cython.Py_ssize_t
    direction: cython.int[::1]
    shift: cython.double[::1]  # (K,) p / l, 1/m
    source: cython.double[::1]  # (K,) l / (p + 1), m
    # (E,) segment right ends, m (segment sg flows out at end sg, in at sg - 1)
    ends: cython.double[::1]
    segment_start: cython.double[::1]  # (S,)
    segment_stop: cython.double[::1]
    # (2, S) the first moment row of each direction and segment (powers 0, 1, .. follow)
    row_first: cython.int[:, ::1]
    row_count: cython.int[:, ::1]  # (2, S) its number of powers
    output_weights: cython.double[:, ::1]  # (K + 2E, 6) see MomentLayout.state_output_weights
    source_output: cython.double[::1]  # (3,)
    viscous: cython.double[::1]  # (3,)
    since: cython.double[::1]  # (n,) steps since the last re-derivation
    resync_damping: cython.double  # C0 L / |omega r| at and below which the moments are re-derived
    resyncs: cython.long
    history: History
    # (4, 2, E) z_d(t, b_e) over a piece (_boundary_terms): rows HELD .. INFLOW
    boundary: cython.double[:, :, ::1]
    inflow_decay: cython.double[:, ::1]  # (2, E) the inflow part's rate times the piece's span
    inverse_factorial: cython.double[::1]  # (P + 1,) 1 / m!, P the largest power
    horner: cython.double[::1]  # (K,) _propagate's sum; _moments_from_profile's terms
    binomial: cython.double[:, ::1]  # (P + 1, P + 1) C(p, k)
    # (E (records + 2 + PARTICLE_KINKS) + 2,) a step's kinks of z(t, b), s from its start
    kinks: cython.double[::1]
    scratch: cython.double[::1]  # (K,) moments of a re-derivation
    steady: cython.double[:, ::1]  # (n, 2) v_r / C0 (0 where C0 = 0), m
    rk4: cython.bint  # integrator rk4: classical RK4 (_rk4) instead of _propagate
    # 1 / the shortest load segment, 1/m: |omega r| times it is the RK4's transport rate
    transport_scale: cython.double
    # (3, 2, E) z_d(t, b_e) at an RK4 sub-step's NODE_START, _MIDDLE, _END
    nodes: cython.double[:, :, ::1]

    def __init__(
        self,
        n,
        period,
        radius,
        length,
        history_steps,
        direction,
        segment,
        power,
        shift,
        source,
        ends,
        segment_start,
        segment_stop,
        output_weights,
        source_output,
        viscous,
    ):
        LumpedKernel.__init__(self, n, period, radius, length)
        self.direction = direction
        self.shift, self.source, self.ends = shift, source, ends
        self.segment_start, self.segment_stop = segment_start, segment_stop
        self.output_weights, self.source_output, self.viscous = (
            output_weights,
            source_output,
            viscous,
        )
        self.moments, self.ends_count = len(direction), len(ends)
        self.row_first = np.zeros((2, len(segment_start)), dtype=np.intc)
        self.row_count = np.zeros((2, len(segment_start)), dtype=np.intc)
        for r in range(self.moments - 1, -1, -1):
            self.row_first[direction[r], segment[r]] = r
            self.row_count[direction[r], segment[r]] += 1
        self.size = self.moments + 2 * self.ends_count
        self.state = np.zeros((n, self.size))
        self.since = np.full(n, INF)
        self.resyncs = 0
        # a round-off delta in M_0 reaches M_P as delta (n L / l)^P / P! exp(-D n) after n
        # transits, D = C0 L / |omega r|: at most (P (L / l) / (e D))^P / P!, which stays below
        # RESYNC_GROWTH for D above this
        top = max(int(np.max(power)), 1)
        self.resync_damping = (
            top
            * length
            / float(np.min(np.asarray(segment_stop) - np.asarray(segment_start)))
            / (math.e * (RESYNC_GROWTH * math.factorial(top)) ** (1.0 / top))
        )
        self.history = History(n, length, period, history_steps)
        self.boundary, self.inflow_decay = (
            np.zeros((4, 2, self.ends_count)),
            np.zeros((2, self.ends_count)),
        )
        top = int(np.max(power)) + 1
        self.inverse_factorial = np.array([1.0 / math.factorial(m) for m in range(top)])
        self.entry_moments, self.relax_moments = (
            np.zeros((2 + 2 * self.ends_count, top)),
            np.zeros(top),
        )
        self.horner = np.zeros(self.moments)
        self.binomial = np.array(
            [[math.comb(p, k) for k in range(top)] for p in range(top)], dtype=float
        )
        self.kinks = np.zeros(self.ends_count * (self.history.capacity + 2 + PARTICLE_KINKS) + 2)
        self.scratch = np.zeros(self.moments)
        self.steady = np.zeros((n, 2))
        self.rk4 = False
        self.transport_scale = 1.0 / float(
            np.min(np.asarray(segment_stop) - np.asarray(segment_start))
        )
        self.nodes = np.zeros((3, 2, self.ends_count))
        self._set_rk4_states(self.moments)  # the moments, no decay taken exactly: classical RK4

    def set_integrator(self, rk4: cython.bint):
        """Closed form (False) or classical RK4 (True) from the next step on, the state kept."""
        self.rk4 = rk4

    def resync_count(self) -> cython.long:
        """Re-derivations of the moments so far, all tires."""
        return self.resyncs

    def closure_history(self) -> History:
        return self.history

    @cython.cfunc
    def _held(self, i: cython.Py_ssize_t):
        for d in range(2):
            self.steady[i, d] = self.vr[i, d] / self.c0[i, d] if self.c0[i, d] > 0.0 else 0.0

    @cython.cfunc
    def _initialize_tire(self, i: cython.Py_ssize_t):
        """Steady profile z_ss of the held inputs (eq. 28): one virtual record since ever, its
        moments in closed form (_moments_from_profile)."""
        w: cython.double = self.w[i]
        self.history.reset(i, w, self.vr, self.c0)
        self._moments_from_profile(i)
        for r in range(self.moments):
            self.state[i, r] = self.scratch[r]
        for d in range(2):
            for e in range(self.ends_count):
                self.state[i, self.moments + d * self.ends_count + e] = relax(
                    self.vr[i, d], self.c0[i, d], self._transit(self.ends[e], w)
                )
        self.since[i] = INF

    @cython.cfunc
    @cython.inline
    @cython.exceptval(check=False)
    def _transit(self, distance: cython.double, w: cython.double) -> cython.double:
        return distance / w if w > 0.0 else INF

    @cython.cfunc
    def _output_tire(self, i: cython.Py_ssize_t):
        """Fn (sigma0 int z W + sigma1 int dz/dt W + sigma2 v_r int W), W = fn, fn, fn (L/2 - xi)
        (eqs. 15-16), dz/dt = v_r - C0 z - |omega r| dz/dxi (eq. 1) in moments."""
        stiff: cython.double
        transport: cython.double
        for c in range(3):
            d = 0 if c == 0 else 1
            stiff = 0.0
            transport = 0.0
            for j in range(self.size):
                stiff += self.output_weights[j, c] * self.state[i, j]
                transport += self.output_weights[j, 3 + c] * self.state[i, j]
            self.forces[i, c] = self.fn[i] * (
                stiff * (self.sigma0[d] - self.sigma1[d] * self.c0[i, d])
                + transport * (self.w[i] * self.sigma1[d])
                + self.vr[i, d]
                * (self.sigma1[d] * self.source_output[c] + self.sigma2[d] * self.viscous[c])
            )
        self.forces[i, 2] *= self.roll[i]

    @cython.cfunc
    @cython.exceptval(-1)
    def _step_tire(self, i: cython.Py_ssize_t) -> cython.int:
        """Advance tire i one period (_integrate), record the step, and re-derive the moments when
        due. Returns the pieces the step was integrated in."""
        pieces: cython.int = self._integrate(i)
        self.history.append(i, self.w[i], self.vr, self.c0, self.decay)
        self.since[i] += 1.0
        self._maybe_resync(i)
        return pieces

    @cython.cfunc
    @cython.exceptval(-1)
    def _integrate(self, i: cython.Py_ssize_t) -> cython.int:
        """Tire i's moments and z at the ends over one step. Per direction eqs. 11-12 are M' = A
        M + f(t), A = -C0 + |omega r| S held over the step (S the p / l couplings), and the forcing
        f holds the boundary values z(t, b), which the closure gives in closed form between the
        step's kinks (_kinks). Closed form: each piece is propagated exactly (to rounding) by the
        variation of constants (_propagate); without transport (a locked wheel) the state relaxes
        in place. rk4: each piece in equal sub-steps (_rk4_substeps), each by classical RK4 (_rk4)
        with z(t, b) from the closure at its stages' times (_node_values). z at the ends is the
        closure's either way. Returns the pieces, or the RK4 sub-steps."""
        K: cython.Py_ssize_t = self.moments
        E: cython.Py_ssize_t = self.ends_count
        pieces: cython.Py_ssize_t
        parts: cython.int
        total: cython.int = 0
        start: cython.double
        span: cython.double
        if self.w[i] == 0.0 and not self.rk4:
            self._relax_in_place(i)
            return 1
        pieces = self._kinks(i)
        if self.rk4:
            for r in range(K):
                self.stage[STATE, r] = self.state[i, r]
        for piece in range(pieces):
            start = self.kinks[piece]
            parts = self._rk4_substeps(i, self.kinks[piece + 1] - start) if self.rk4 else 1
            span = (self.kinks[piece + 1] - start) / parts
            for m in range(parts):
                self._boundary_terms(i, start + m * span, span)
                if self.rk4:
                    self._node_values(i, span)
                    self._rk4(i, span)
                else:
                    self._propagate(i, span)
            total += parts
        if self.rk4:
            for r in range(K):
                self.state[i, r] = self.stage[STATE, r]
        for d in range(2):  # z(t + h, b): the last piece's terms at its end
            for e in range(E):
                self.state[i, K + d * E + e] = (
                    self.boundary[HELD, d, e]
                    + self.boundary[DECAYING, d, e]
                    + self.boundary[INFLOW, d, e]
                )
        return total

    @cython.cfunc
    @cython.exceptval(check=False)
    def _rk4_substeps(self, i: cython.Py_ssize_t, span: cython.double) -> cython.int:
        """Equal RK4 sub-steps of a piece of span s: hs rate <= STEP_RATE_LIMIT,
        hs = span / count, for the rates RK4 samples, the decay C0 and the transport |omega r| / l
        (l the shortest load segment)."""
        return substeps(span, max(self.c0[i, 0], self.c0[i, 1], self.w[i] * self.transport_scale))

    @cython.cfunc
    def _node_values(self, i: cython.Py_ssize_t, hs: cython.double):
        """z_d(t, b_e) at an RK4 sub-step's start, middle and end into nodes[NODE_START ..
        NODE_END, d, e], from the closure's terms of the sub-step as a piece (_boundary_terms:
        u = hs, hs / 2, 0 before its end)."""
        half: cython.double
        fading: cython.double
        for d in range(2):
            half = exp(0.5 * self.c0[i, d] * hs)  # exp(C0 hs / 2)
            for e in range(self.ends_count):
                fading = (
                    exp(-0.5 * self.inflow_decay[d, e])
                    if self.boundary[INFLOW, d, e] != 0.0
                    else 0.0
                )
                self.nodes[NODE_END, d, e] = (
                    self.boundary[HELD, d, e]
                    + self.boundary[DECAYING, d, e]
                    + self.boundary[INFLOW, d, e]
                )
                self.nodes[NODE_MIDDLE, d, e] = self.boundary[HELD, d, e] + half * (
                    self.boundary[DECAYING, d, e]
                    - 0.5 * self.boundary[RAMP, d, e]
                    + fading * self.boundary[INFLOW, d, e]
                )
                self.nodes[NODE_START, d, e] = self.boundary[HELD, d, e] + half * half * (
                    self.boundary[DECAYING, d, e]
                    - self.boundary[RAMP, d, e]
                    + fading * fading * self.boundary[INFLOW, d, e]
                )

    @cython.cfunc
    def _rate(self, i: cython.Py_ssize_t, at: cython.Py_ssize_t, out: cython.Py_ssize_t):
        """dM/dt of eqs. 11-12 at the moments stage[at], into stage[out], with z(t, b) at the
        time of that stage row's node (N_u at the sub-step's start, N_a and N_b at its middle,
        N_c at its end; _rk4)."""
        node: cython.Py_ssize_t = (
            NODE_START if out == RATE_START else (NODE_END if out == RATE_END else NODE_MIDDLE)
        )
        w: cython.double = self.w[i]
        c0: cython.double
        vr: cython.double
        outflow: cython.double
        first: cython.Py_ssize_t
        for d in range(2):
            c0, vr = self.c0[i, d], self.vr[i, d]
            for sg in range(self.segment_start.shape[0]):
                first = self.row_first[d, sg]
                outflow = w * self.nodes[node, d, sg]
                self.stage[out, first] = (
                    self.source[first] * vr - c0 * self.stage[at, first] - outflow
                )
                if sg > 0:
                    self.stage[out, first] += w * self.nodes[node, d, sg - 1]
                for r in range(first + 1, first + self.row_count[d, sg]):
                    self.stage[out, r] = (
                        self.source[r] * vr
                        - c0 * self.stage[at, r]
                        + w * self.shift[r] * self.stage[at, r - 1]
                        - outflow
                    )

    @cython.cfunc
    def _boundary_terms(self, i: cython.Py_ssize_t, start: cython.double, span: cython.double):
        """z_d(t_n + start + sigma, b_e), 0 <= sigma <= span, t_n the step's start, on a piece
        within which each characteristic reaching b_e keeps its origin, as

            held + exp(C0 u) (decaying - ramp u / span + exp(-beta u) inflow),   u = span - sigma,

        into boundary[HELD .. INFLOW, d, e] (values at the piece's end) and beta span into
        inflow_decay[d, e] (sec. 3.1, eq. 19; y(t) = steady + exp(-C0 t) (y_n - steady) in the
        step):
        - entered in this step: held = relax(v_r, C0, b / |omega r|);
        - entered in record j: z = y + exp(lam_j - lam) (q_j - y_j - q_j exp(alpha_j reach))
          (History.closed_form), reach = |omega r| sigma + const: held = steady,
          beta = alpha_j |omega r|;
        - held by the anchor: z = y + exp(anchor_lam - lam) (anchor profile - anchor_y), the
          profile linear between its particles (kinks): the ramp."""
        hist: History = self.history
        stop: cython.Py_ssize_t = hist.hi[i]
        last: cython.Py_ssize_t = stop - 1
        now: cython.double = hist.s[i, last]
        w: cython.double = self.w[i]
        end: cython.double = start + span
        decay_x: cython.double = exp(-self.c0[i, 0] * end)  # exp(-C0 (start + span)), x and y
        decay_y: cython.double = (
            decay_x if self.c0[i, 1] == self.c0[i, 0] else exp(-self.c0[i, 1] * end)
        )
        decay_end: cython.double
        profile_end: cython.double
        rest: cython.double
        s_query: cython.double
        carry: cython.double
        anchored: cython.bint
        j: cython.Py_ssize_t = 0
        for e in range(self.ends_count):
            for d in range(2):
                for k in range(4):
                    self.boundary[k, d, e] = 0.0
                self.inflow_decay[d, e] = 0.0
            if w * (start + 0.5 * span) >= self.ends[e]:
                for d in range(2):
                    self.boundary[HELD, d, e] = relax(
                        self.vr[i, d], self.c0[i, d], self.ends[e] / w
                    )
                continue
            # the characteristic at b_e at the piece's end
            s_query = (now + w * end) - self.ends[e]
            anchored = hist.anchor_count[i] > 0 and s_query - 0.5 * w * span < hist.anchor_s[i]
            if not anchored:
                j = hist.entry(i, s_query - 0.5 * w * span, stop)
                hist.closed_form(i, j, last, s_query)
            for d in range(2):
                decay_end = decay_x if d == 0 else decay_y
                rest = hist.y[i, last, d] - self.steady[i, d]
                self.boundary[HELD, d, e] = self.steady[i, d]
                if anchored:
                    carry = exp(hist.anchor_lam[i, d] - hist.lam[i, last, d])
                    profile_end = hist.anchor_value(i, hist.anchor_s[i] - s_query, d)
                    rest += carry * (profile_end - hist.anchor_y[i, d])
                    self.boundary[RAMP, d, e] = (
                        decay_end
                        * carry
                        * (
                            profile_end
                            - hist.anchor_value(i, hist.anchor_s[i] - s_query + w * span, d)
                        )
                    )
                else:
                    rest += hist.parts[d, 0]
                    self.boundary[INFLOW, d, e] = decay_end * hist.parts[d, 1]
                    self.inflow_decay[d, e] = hist.alpha[i, j, d] * (w * span)
                self.boundary[DECAYING, d, e] = decay_end * rest

    @cython.cfunc
    def _propagate(self, i: cython.Py_ssize_t, span: cython.double):
        """The moments over a piece of length span, exactly, with the boundary values of
        _boundary_terms:

            M(span) = exp(span A) M + int_0^span exp(u A) f(span - u) du,
            exp(u A) = exp(-C0 u) sum_m (u |omega r| S)^m / m!

        and, with N = span |omega r| S (nilpotent) and x = C0 span, the integral is span sum_m
        N^m / m! times E_m(x) f_held + f_decaying / (m + 1) - f_ramp / (m + 2) + E_m(beta span)
        f_inflow (E_m of _exponential_moments, f_k the forcing of term k), summed by Horner in N; a
        row of power p needs the terms m <= P - p only."""
        E: cython.Py_ssize_t = self.ends_count
        w: cython.double = self.w[i]
        coupling: cython.double = span * w
        decay: cython.double
        decay_row: cython.Py_ssize_t
        outflow_row: cython.Py_ssize_t
        inflow_row: cython.Py_ssize_t = 0
        first: cython.Py_ssize_t
        count: cython.Py_ssize_t
        forced: cython.double
        common: cython.double
        entering: cython.double
        kept: cython.double
        gain: cython.double
        for d in range(2):
            decay_row = 0 if d == 1 and self.c0[i, 1] == self.c0[i, 0] else d
            if decay_row == d:  # else y decays as x: decay and E_m as x's
                decay = self._exponential_moments(self.c0[i, d] * span, d, False)
            for e in range(E):
                if self.boundary[INFLOW, d, e] != 0.0 and self._inflow_row(d, e) == 2 + d * E + e:
                    self._exponential_moments(self.inflow_decay[d, e], 2 + d * E + e, False)
            for sg in range(self.segment_start.shape[0]):
                first, count = self.row_first[d, sg], self.row_count[d, sg]
                outflow_row = self._inflow_row(d, sg)
                if sg > 0:
                    inflow_row = self._inflow_row(d, sg - 1)
                for m in range(count - 1, -1, -1):
                    # the forcing: -|omega r| z(t, b) into every power, + |omega r| z(t, a) into
                    # power 0 past the first segment
                    forced = self.entry_moments[decay_row, m] * self.vr[i, d]
                    common = -w * (
                        self.entry_moments[decay_row, m] * self.boundary[HELD, d, sg]
                        + self.reciprocals[m + 1] * self.boundary[DECAYING, d, sg]
                        - self.reciprocals[m + 2] * self.boundary[RAMP, d, sg]
                        + self.entry_moments[outflow_row, m] * self.boundary[INFLOW, d, sg]
                    )
                    entering = 0.0
                    if sg > 0:
                        entering = w * (
                            self.entry_moments[decay_row, m] * self.boundary[HELD, d, sg - 1]
                            + self.reciprocals[m + 1] * self.boundary[DECAYING, d, sg - 1]
                            - self.reciprocals[m + 2] * self.boundary[RAMP, d, sg - 1]
                            + self.entry_moments[inflow_row, m] * self.boundary[INFLOW, d, sg - 1]
                        )
                    kept, gain = (
                        self.inverse_factorial[m] * decay,
                        self.inverse_factorial[m] * span,
                    )
                    # descending: N reads row r - 1 first
                    for r in range(first + count - 1 - m, first, -1):
                        self.horner[r] = (
                            kept * self.state[i, r]
                            + gain * (forced * self.source[r] + common)
                            + coupling * self.shift[r] * self.horner[r - 1]
                        )
                    self.horner[first] = kept * self.state[i, first] + gain * (
                        forced * self.source[first] + common + entering
                    )
                for r in range(first, first + count):
                    self.state[i, r] = self.horner[r]

    @cython.cfunc
    @cython.inline
    @cython.exceptval(check=False)
    def _inflow_row(self, d: cython.Py_ssize_t, e: cython.Py_ssize_t) -> cython.Py_ssize_t:
        """The entry_moments row of E_m(beta span) of direction d's inflow at end e
        (_propagate; y shares x's)."""
        if (
            d == 1
            and self.inflow_decay[1, e] == self.inflow_decay[0, e]
            and self.boundary[INFLOW, 0, e] != 0.0
        ):
            return 2 + e
        return 2 + d * self.ends_count + e

    @cython.cfunc
    def _relax_in_place(self, i: cython.Py_ssize_t):
        """One step of tire i without transport (|omega r| = 0), exactly: each moment and each z at
        the ends relaxes as dz/dt = v_r - C0 z, M_r <- exp(-C0 h) M_r + l / (p + 1)
        relax(v_r, C0, h)."""
        K: cython.Py_ssize_t = self.moments
        gain0: cython.double = relax(self.vr[i, 0], self.c0[i, 0], self.period)
        gain1: cython.double = relax(self.vr[i, 1], self.c0[i, 1], self.period)
        for r in range(K):
            if self.direction[r] == 0:
                self.state[i, r] = self.decay[i, 0] * self.state[i, r] + self.source[r] * gain0
            else:
                self.state[i, r] = self.decay[i, 1] * self.state[i, r] + self.source[r] * gain1
        for e in range(self.ends_count):
            self.state[i, K + e] = self.decay[i, 0] * self.state[i, K + e] + gain0
            self.state[i, K + self.ends_count + e] = (
                self.decay[i, 1] * self.state[i, K + self.ends_count + e] + gain1
            )

    @cython.cfunc
    def _kinks(self, i: cython.Py_ssize_t) -> cython.Py_ssize_t:
        """The step's pieces: kinks[0] = 0 < ... < kinks[count] = period, the times (s from the
        step's start) at which a characteristic reaching a segment end b changes record (the input
        history's steps, the anchor's end, up to PARTICLE_KINKS of its particles) or starts
        entering in this step; returns count."""
        hist: History = self.history
        stop: cython.Py_ssize_t = hist.hi[i]
        now: cython.double = hist.s[i, stop - 1]
        w: cython.double = self.w[i]
        h: cython.double = self.period
        found: cython.Py_ssize_t = 1
        lowest: cython.double
        offset: cython.double
        reach: cython.double
        j: cython.Py_ssize_t
        p: cython.Py_ssize_t
        last: cython.Py_ssize_t
        self.kinks[0] = 0.0
        if w > 0.0:
            for e in range(self.ends_count):
                lowest = now - self.ends[e]  # s of the characteristic at b now
                if self.ends[e] < w * h:
                    self.kinks[found] = self.ends[e] / w
                    found += 1
                if hist.anchor_count[i] > 0 and lowest < hist.anchor_s[i] < lowest + w * h:
                    self.kinks[found] = (hist.anchor_s[i] - lowest) / w
                    found += 1
                # the anchor's particles met
                if hist.anchor_count[i] > 0 and lowest < hist.anchor_s[i]:
                    reach = hist.anchor_s[i] - lowest  # their position at the step's start
                    p = hist.particle_at(i, reach - w * h)
                    last = min(hist.anchor_count[i], p + PARTICLE_KINKS)
                    while p < last and hist.anchor_pos[i, p] < reach:
                        if hist.anchor_pos[i, p] > reach - w * h:
                            self.kinks[found] = (reach - hist.anchor_pos[i, p]) / w
                            found += 1
                        p += 1
                j = hist.entry(i, lowest, stop)
                while j < stop - 1 and hist.s[i, j] < lowest + w * h:
                    if hist.s[i, j] > lowest:
                        self.kinks[found] = (hist.s[i, j] - lowest) / w
                        found += 1
                    j += 1
        for p in range(1, found):  # insertion sort, then drop the ends' near-duplicates
            offset = self.kinks[p]
            j = p - 1
            while j >= 0 and self.kinks[j] > offset:
                self.kinks[j + 1] = self.kinks[j]
                j -= 1
            self.kinks[j + 1] = offset
        j = 0
        for p in range(1, found):
            if self.kinks[p] > self.kinks[j] + 1e-9 * h and self.kinks[p] < h * (1.0 - 1e-9):
                j += 1
                self.kinks[j] = self.kinks[p]
        self.kinks[j + 1] = h
        return j + 1

    @cython.cfunc
    def _maybe_resync(self, i: cython.Py_ssize_t):
        """Re-derive tire i's moments from the closure's closed-form profile every
        RESYNC_PER_TRANSIT transits while the patch is weakly damped (C0 L / |omega
        r| <= resync_damping).

        Near free rolling the moment ODEs are a Jordan chain M_(p-1) -> M_p with almost no
        damping: round-off errors, which the exact z(t, b) inflow never removes, grow like
        (|omega r| t / l)^p. The moments are linear functionals of the profile that
        the closure holds exactly, so integrating it (in closed form on the history's bands,
        _moments_from_profile) resets that error. Not while an anchor holds part of the profile.
        """
        w: cython.double = self.w[i]
        c0: cython.double = self.c0[i, 0] if self.c0[i, 0] < self.c0[i, 1] else self.c0[i, 1]
        if not (c0 * self.length <= self.resync_damping * w and w > 0.0):
            self.since[i] = INF
            return
        if self.since[i] < RESYNC_PER_TRANSIT * self.length / (w * self.period):
            return
        if self.history.anchor_count[i] > 0:
            return
        self._moments_from_profile(i)
        for r in range(self.moments):
            self.state[i, r] = self.scratch[r]
        self.since[i] = 0.0
        self.resyncs += 1

    @cython.cfunc
    def _moments_from_profile(self, i: cython.Py_ssize_t):
        """Tire i's moments (into scratch) of the closed-form profile of its records, exactly.
        Record j's band on the patch (the material that entered during it: from the young end
        now - s_j to the old end now - s_(j-1), clipped to [0, L]; L for the first record) holds
            z_d = y_now + exp(lam_j - lam_now) (q_j - y_j - q_j exp(-alpha_j (xi - young)))
        (History.closed_form), P + Q exp(-alpha_j xi'), so on [x0, x1] of a segment
        (u = u0 + delta v, v in [0, 1])
            int z u^p dxi = (x1 - x0) sum_k C(p, k) u0^(p-k) delta^k
                            (P / (k + 1) + Q' E_k(alpha_j (x1 - x0)))."""
        hist: History = self.history
        last: cython.Py_ssize_t = hist.hi[i] - 1
        now: cython.double = hist.s[i, last]
        held: cython.double
        fading: cython.double
        young: cython.double
        old: cython.double
        x0: cython.double
        x1: cython.double
        start: cython.double
        span: cython.double
        total: cython.double
        power: cython.double
        for r in range(self.moments):
            self.scratch[r] = 0.0
        for j in range(hist.lo[i], last + 1):
            young = min(max(now - hist.s[i, j], 0.0), self.length)
            old = (
                min(max(now - hist.s[i, j - 1], 0.0), self.length)
                if j > hist.lo[i]
                else self.length
            )
            if not old > young:
                continue
            hist.closed_form(i, j, last, hist.s[i, j])
            for sg in range(self.segment_start.shape[0]):
                start, span = (
                    self.segment_start[sg],
                    self.segment_stop[sg] - self.segment_start[sg],
                )
                x0, x1 = max(young, start), min(old, self.segment_stop[sg])
                if not x1 > x0:
                    continue
                for d in range(2):
                    held = hist.y[i, last, d] + hist.parts[d, 0]
                    fading = 0.0
                    # (alpha inf: a band of width 0)
                    if hist.parts[d, 1] != 0.0 and hist.alpha[i, j, d] < INF:
                        fading = hist.parts[d, 1] * exp(-hist.alpha[i, j, d] * (x0 - young))
                        self._exponential_moments(hist.alpha[i, j, d] * (x1 - x0), 0, False)
                    power = 1.0  # delta^k
                    # G_k delta^k into the rows' scratch of horner
                    for k in range(self.row_count[d, sg]):
                        self.horner[self.row_first[d, sg] + k] = (
                            held * self.reciprocals[k + 1] + fading * self.entry_moments[0, k]
                        ) * power
                        power *= (x1 - x0) / span
                    for p in range(self.row_count[d, sg]):
                        total, power = 0.0, 1.0  # power: u0^(p-k), k from p down
                        for k in range(p, -1, -1):
                            total += (
                                self.binomial[p, k]
                                * power
                                * self.horner[self.row_first[d, sg] + k]
                            )
                            power *= (x0 - start) / span
                        self.scratch[self.row_first[d, sg] + p] += (x1 - x0) * total


@cython.final
@cython.cclass
class ApproximateKernel(LumpedKernel):
    """The approximate lumped models of sec. 5 (eqs. 29-33): per tire the load-weighted mean
    deflections z_x, z_y and the load-and-xi-weighted z~_y (normalised by Fn L),

        dz_i/dt  = v_ri - (C0i + kappa_i |omega r| / L) z_i                                  (29)
        dz~_y/dt = (G/L) v_ry - C0y z~_y - (kappa~ |omega r| / L) z~_y + (|omega r| / L) z_y  (32)

    with G = int fn xi dxi (unit load), kappa constant (kappa > 0), or (kappa <= 0) kappa_ss and
    kappa~_ss matched to the distributed model's steady state for the load: with
    rho(xi) = (1 - exp(-C0 xi / |omega r|)) / C0,

        kappa_ss |omega r| / L = int fn exp(-C0 xi/|omega r|) / int fn rho,
        kappa~_ss |omega r| / L = (|omega r| int fn rho + int fn xi exp(-C0 xi/|omega r|))
                                  / int fn xi rho,

    in closed form on each segment [a, a + l] of the load, fn = sum_k c_k u^k with
    u = (xi - a) / l: int fn exp(-beta xi) = exp(-beta a) l sum c_k E_k(beta l) and int
    fn (1 - exp(-beta xi)) / C0 = l sum c_k (rho(a) / (k + 1) + exp(-beta a)
    (l / |omega r|) F_k(beta l)), beta = C0 / |omega r|
    (LumpedKernel._exponential_moments), and likewise for xi fn.
    """

    kappa: cython.double
    first_moment: cython.double  # G, m
    segment_start: cython.double[::1]  # (S,) a of each load segment, m
    segment_length: cython.double[::1]  # (S,) l, m
    load_terms: cython.double[:, ::1]  # (S, TERMS) c_k of fn (unit load, 1/m) in u, zero-padded
    moment_terms: cython.double[:, ::1]  # (S, TERMS) the same of xi fn (dimensionless)
    force_rate: cython.double[:, ::1]  # (n, 2) kappa_i |omega r| / L, 1/s
    torque_rate: cython.double[::1]  # (n,) kappa~ |omega r| / L

    def __init__(
        self,
        n,
        period,
        radius,
        length,
        kappa,
        first_moment,
        segment_start,
        segment_length,
        load_terms,
        moment_terms,
    ):
        LumpedKernel.__init__(self, n, period, radius, length)
        self.kappa, self.first_moment = kappa, first_moment
        self.segment_start, self.segment_length = segment_start, segment_length
        self.load_terms, self.moment_terms = load_terms, moment_terms
        self.entry_moments, self.relax_moments = (
            np.zeros((1, load_terms.shape[1])),
            np.zeros(load_terms.shape[1]),
        )
        self.state, self.force_rate, self.torque_rate = (
            np.zeros((n, 3)),
            np.zeros((n, 2)),
            np.zeros(n),
        )
        self._set_rk4_states(3)  # z_x, z_y, z~_y, their decays in linear (_held)

    def set_kappa(self, kappa: cython.double):
        """Constant kappa (> 0), or <= 0 for kappa_ss."""
        self.kappa = kappa
        for i in range(self.n):
            self._hold_tire(i)

    @cython.cfunc
    def _held(self, i: cython.Py_ssize_t):
        """kappa or kappa_ss of the held inputs, then the decay rates of eqs. 29 and 32
        (linear)."""
        self._transport_rates(i)
        self.linear[i, 0] = self.c0[i, 0] + self.force_rate[i, 0]
        self.linear[i, 1] = self.c0[i, 1] + self.force_rate[i, 1]
        self.linear[i, 2] = self.c0[i, 1] + self.torque_rate[i]

    @cython.cfunc
    def _transport_rates(self, i: cython.Py_ssize_t):
        w: cython.double = self.w[i]
        c0: cython.double
        a: cython.double
        span: cython.double
        shift: cython.double
        start_rho: cython.double
        entry: cython.double
        rho: cython.double
        mean_rho: cython.double
        mean_entry: cython.double
        moment_rho: cython.double
        moment_entry: cython.double
        if self.kappa > 0.0:
            self.force_rate[i, 0] = self.force_rate[i, 1] = self.torque_rate[i] = (
                self.kappa * w / self.length
            )
            return
        if not w > 0.0:  # no transport: no extra relaxation
            self.force_rate[i, 0] = self.force_rate[i, 1] = self.torque_rate[i] = 0.0
            return
        for d in range(2):
            c0 = self.c0[i, d]
            mean_rho = mean_entry = moment_rho = moment_entry = 0.0
            for sg in range(self.segment_start.shape[0]):
                a = self.segment_start[sg]
                span = self.segment_length[sg]
                self._exponential_moments(c0 * (span / w), 0, True)
                shift = exp(-c0 * (a / w))
                start_rho = relax(1.0, c0, a / w)
                for k in range(self.entry_moments.shape[1]):
                    entry = shift * span * self.entry_moments[0, k]
                    rho = span * (start_rho / (k + 1) + shift * (span / w) * self.relax_moments[k])
                    mean_entry += self.load_terms[sg, k] * entry
                    mean_rho += self.load_terms[sg, k] * rho
                    moment_entry += self.moment_terms[sg, k] * entry
                    moment_rho += self.moment_terms[sg, k] * rho
            self.force_rate[i, d] = mean_entry / mean_rho if mean_rho > 0.0 else 0.0
            if d == 1:
                self.torque_rate[i] = (
                    (w * mean_rho + moment_entry) / moment_rho if moment_rho > 0.0 else 0.0
                )

    @cython.cfunc
    def _rate(self, i: cython.Py_ssize_t, at: cython.Py_ssize_t, out: cython.Py_ssize_t):
        """dz/dt of eqs. 29 and 32 but for the decay (linear) at stage[at] into stage[out]."""
        L: cython.double = self.length
        self.stage[out, 0] = self.vr[i, 0]
        self.stage[out, 1] = self.vr[i, 1]
        self.stage[out, 2] = (self.first_moment / L) * self.vr[i, 1] + self.w[i] / L * self.stage[
            at, 1
        ]

    @cython.cfunc
    def _initialize_tire(self, i: cython.Py_ssize_t):
        """The model's own steady state of the held inputs."""
        L: cython.double = self.length
        for d in range(2):
            self.state[i, d] = (
                self.vr[i, d] / self.linear[i, d] if self.linear[i, d] > 0.0 else 0.0
            )
        total = (self.first_moment / L) * self.vr[i, 1] + self.w[i] / L * self.state[i, 1]
        self.state[i, 2] = total / self.linear[i, 2] if self.linear[i, 2] > 0.0 else 0.0

    @cython.cfunc
    @cython.exceptval(-1)
    def _step_tire(self, i: cython.Py_ssize_t) -> cython.int:
        """Exponential RK4, sub-steps for the coupling |omega r| / L of z_y into z~_y."""
        count: cython.int = substeps(self.period, self.w[i] / self.length)
        for c in range(3):
            self.stage[STATE, c] = self.state[i, c]
        for m in range(count):
            self._rk4(i, self.period / count)
        for c in range(3):
            self.state[i, c] = self.stage[STATE, c]
        return count

    @cython.cfunc
    def _output_tire(self, i: cython.Py_ssize_t):
        """Fn (sigma0 z + sigma1 dz/dt + sigma2 v_r) and the aligning moment of eq. 33."""
        L: cython.double = self.length
        for d in range(3):
            self.stage[TRIAL, d] = self.state[i, d]
        self._rate(i, TRIAL, RATE_START)  # dz/dt: the rate, with the decays linear takes
        for c in range(3):
            self.stage[RATE_START, c] -= self.linear[i, c] * self.state[i, c]
        for d in range(2):
            self.forces[i, d] = self.fn[i] * (
                self.sigma0[d] * self.state[i, d]
                + self.sigma1[d] * self.stage[RATE_START, d]
                + self.sigma2[d] * self.vr[i, d]
            )
        self.forces[i, 2] = (
            self.fn[i]
            * L
            * (
                self.sigma0[1] * (0.5 * self.state[i, 1] - self.state[i, 2])
                + self.sigma1[1] * (0.5 * self.stage[RATE_START, 1] - self.stage[RATE_START, 2])
                + self.sigma2[1] * self.vr[i, 1] * (0.5 - self.first_moment / L)
            )
            * self.roll[i]
        )
