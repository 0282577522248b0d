"""The estimator: sample-and-hold inputs and fixed-rate stepping of one tire model.

Shared by the node, the offline replay and `simulate`, so there is one stepping logic.
Step k is at t_k = t_0 + k / rate_hz. At t_k the estimator emits the forces of the state
at t_k evaluated with the inputs held at t_k (the latest sample at or before t_k), then
advances the state to t_(k+1) with those inputs held. The first emission is at the
steady state of the first complete inputs (sec. 4.4).
Guides: doc/api.md (the estimator), doc/node.md.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any, NamedTuple

import numpy as np

from . import model as models
from .model.groups import TireGroups
from .params import REINITIALISES, SPECS, model_wheel_radius, tire_groups, validate

NS = 1_000_000_000


class ForceSample(NamedTuple):
    """Forces of the road on the n tires at one step: fx, fy (N), mz (N m), REP 103 signs."""

    stamp_ns: int
    step: int
    forces: np.ndarray  # (n, 3)
    # sub-steps from this step to the next (model.step: exact pieces or RK4 sub-steps)
    substeps: int


class InputSamples(NamedTuple):
    """Time-ordered input samples: stamps_ns (R,) increasing; omega (rad/s), vx, vy (m/s) and
    normal_force (N; None: the one held), each (R,) or (R, n). With input_hold linear, sampled
    (R, 4) bool says which rows are samples of omega, vx, vy, normal_force (None: every row of
    every input; see sample_rows)."""

    stamps_ns: np.ndarray
    omega: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    normal_force: np.ndarray | None = None
    sampled: np.ndarray | None = None


class HeldSeries(NamedTuple):
    """The steps a series of samples settles, not yet run: their stamps_ns (T,), the sample row
    held at each step (T,; -1: the inputs held before the series) and the step inputs (T, n)."""

    stamps_ns: np.ndarray
    rows: np.ndarray
    inputs: models.TireInputs


class SeriesRun(NamedTuple):
    """Steps run over a series: their stamps_ns (T,), the forces (T, n, 3) of the road on the
    tires (fx, fy in N, mz in N m) and the sub-step counts (T,)."""

    stamps_ns: np.ndarray
    forces: np.ndarray
    substeps: np.ndarray


class FedSteps(NamedTuple):
    """Steps run over the next part of a series (feed): as SeriesRun, and the sample row held at
    each step (T,; -1: the inputs held before the part)."""

    stamps_ns: np.ndarray
    rows: np.ndarray
    forces: np.ndarray
    substeps: np.ndarray


class TireForceEstimator:
    """One model for n tires, inputs held between samples, stepped at params['rate_hz']."""

    def __init__(self, params: dict[str, Any] | None = None, n: int = 1):
        self.n = n
        self.params = validate(params or {})  # the property: also the step length and low-pass
        self.model = self._build(self.params)
        self._omega = self._velocity = None
        self._normal_force = np.full(n, self.params["normal_force"])
        self._held: models.TireInputs | None = None
        self._smoothed: models.TireInputs | None = None  # input_lowpass_hz: the last step's inputs
        # sample_and_hold, input_hold linear: omega, vx, vy, Fn
        self._linear: list[LinearHold | None] | None = None
        self._t0_ns: int | None = None
        self._k = 0

    def _build(self, params: dict):
        """The model: one for the n tires, or with per-axle tire parameters a TireGroups of one per
        axle (params.tire_groups)."""
        groups = tire_groups(params, self.n)
        if len(groups) == 1:
            return _bounded(models.build(params, self.n), params)
        return TireGroups(
            [
                (
                    group.tires,
                    _bounded(
                        models.build(group.params, group.tires.stop - group.tires.start),
                        group.params,
                    ),
                )
                for group in groups
            ]
        )

    def _group_models(self) -> list:
        """The model of each of tire_groups(params), in order."""
        return self.model.models if isinstance(self.model, TireGroups) else [self.model]

    @property
    def params(self) -> dict[str, Any]:
        """The validated parameters (set through reconfigure())."""
        return self._params

    @params.setter
    def params(self, params: dict[str, Any]) -> None:
        self._params = params
        self._rate_hz = params["rate_hz"]
        cutoff = params["input_lowpass_hz"]
        self._lowpass_decay = (
            None if cutoff == 0.0 else float(np.exp(-2.0 * np.pi * cutoff / self._rate_hz))
        )

    # --- inputs
    def _per_tire(self, value) -> np.ndarray:
        array = np.array(value, dtype=float, ndmin=1)
        return array if array.shape == (self.n,) else np.broadcast_to(array, (self.n,)).copy()

    def hold_spin(self, omega) -> None:
        """Wheel spin rate(s), rad/s, held until the next sample."""
        self._omega = self._per_tire(omega)
        self._held = None

    def hold_velocity(self, vx, vy) -> None:
        """Wheel-centre velocity over ground in the wheel frame, m/s."""
        self._velocity = (self._per_tire(vx), self._per_tire(vy))
        self._held = None

    def hold_normal_force(self, normal_force) -> None:
        """Normal load(s) Fn, N (scales the load shape; the state is unchanged)."""
        self._normal_force = self._per_tire(normal_force)
        self._held = None

    @property
    def ready(self) -> bool:
        """Both spin and velocity have been received."""
        return self._omega is not None and self._velocity is not None

    @property
    def running(self) -> bool:
        return self._t0_ns is not None

    def inputs(self) -> models.TireInputs:
        """The held inputs; the same object until a new sample arrives (models cache on it)."""
        if self._held is None:
            self._held = models.TireInputs(
                self._omega, self._velocity[0], self._velocity[1], self._normal_force
            )
        return self._held

    # --- stepping
    @property
    def period(self) -> float:
        return 1.0 / self.params["rate_hz"]

    def step_time_ns(self, k: int) -> int:
        return self._t0_ns + round(k * NS / self._rate_hz)

    @property
    def next_step_ns(self) -> int | None:
        return None if self._t0_ns is None else self.step_time_ns(self._k)

    def start(self, t_ns: int) -> None:
        """Initialise at the steady state of the held inputs; the first step is at t_ns (with
        input_time header at the first step of the clock's grid at or after it: first_step_ns)."""
        if not self.ready:
            raise RuntimeError("start() needs spin and velocity inputs")
        self.model.initialize(self.inputs())
        self._smoothed = self.inputs()
        self._t0_ns, self._k = self.first_step_ns(t_ns), 0

    def first_step_ns(self, t_ns: int) -> int:
        """The time of a first step at or after t_ns: t_ns, or with input_time header the first
        multiple of the period since the clock's epoch (grid_ns), so that a node and a replay that
        start at different samples (a lost first message, a restart) step at the same times."""
        return grid_ns(t_ns, self._rate_hz) if self.params["input_time"] == "header" else int(t_ns)

    def stop(self) -> None:
        """Back to waiting: the next start() re-initialises at steady state."""
        self._t0_ns = None

    @property
    def lowpass_decay(self) -> float | None:
        """exp(-2 pi f / rate_hz) of the input low-pass per step; None when
        input_lowpass_hz is 0."""
        return self._lowpass_decay

    def step_inputs(self) -> models.TireInputs:
        """The inputs of the current step: the held ones, or with input_lowpass_hz the first-order
        low-pass y_k = u_k + (y_(k-1) - u_k) exp(-2 pi f / rate_hz) of them (y at start: the held
        inputs; the held object itself again once y is within rounding of it)."""
        held, decay = self._held if self._held is not None else self.inputs(), self._lowpass_decay
        if decay is None or self._smoothed is None or self._smoothed is held:
            return held
        fields = ("omega", "vx", "vy", "normal_force")
        pairs = [(getattr(held, name), getattr(self._smoothed, name)) for name in fields]
        if all(np.all(np.abs(y - u) <= 1e-13 * np.maximum(1.0, np.abs(u))) for u, y in pairs):
            return held
        return models.TireInputs(*(u + (y - u) * decay for u, y in pairs))

    def tick(self) -> ForceSample:
        """Emit the forces at the current step time, then advance one step."""
        inputs = self._smoothed = self.step_inputs()
        forces, substeps = self.model.advance(inputs)
        k = self._k
        self._k = k + 1
        return ForceSample(self.step_time_ns(k), k, forces, substeps)

    def advance_to(self, t_ns: int, inclusive: bool = False) -> list[ForceSample]:
        """All steps with t_k < t_ns (<= if inclusive): call before holding a sample taken at
        t_ns."""
        out = []
        while self._t0_ns is not None:
            next_ns = self.step_time_ns(self._k)
            if next_ns > t_ns or (next_ns == t_ns and not inclusive):
                break
            out.append(self.tick())
        return out

    def run_series(self, stamps_ns: np.ndarray, omega, vx, vy, normal_force=None) -> SeriesRun:
        """A whole time-ordered input series at once (simulate): the same steps, holds and
        start as hold_*() / start() / advance_to() per sample would make, the time loop in the
        model's kernel.

        stamps_ns (R,) increasing; inputs (R,) or (R, n). Steps run from stamps_ns[0] through
        stamps_ns[-1]; step k holds the latest sample at or before t_k.
        """
        held = self.held_series(InputSamples(stamps_ns, omega, vx, vy, normal_force))
        forces, counts = self.run_held(held.inputs)
        return SeriesRun(held.stamps_ns, forces, counts)

    def feed(
        self, stamps_ns: np.ndarray, omega, vx, vy, normal_force=None, final: bool = False
    ) -> FedSteps:
        """Continue over the next samples of a time-ordered series (a long bag in chunks), from
        the current state, step clock and held inputs: for each sample as advance_to(stamp) then
        hold it; with final, also the steps at the last stamp (advance_to(.., inclusive=True)).
        Feeding a series in chunks, the last one final, gives the steps of one run_series; a
        stopped estimator starts at the first sample (steady state).

        stamps_ns (R,) increasing; inputs (R,) or (R, n) (normal_force None: the held one).
        """
        held = self.held_series(
            InputSamples(stamps_ns, omega, vx, vy, normal_force), inclusive=final
        )
        forces, counts = self.run_held(held.inputs)
        return FedSteps(held.stamps_ns, held.rows, forces, counts)

    def _hold_sample(self, row: int, omega, vx, vy, normal_force) -> None:
        self.hold_spin(np.asarray(omega)[row])
        self.hold_velocity(np.asarray(vx)[row], np.asarray(vy)[row])
        if normal_force is not None:
            self.hold_normal_force(np.asarray(normal_force)[row])

    def held_series(
        self, samples: InputSamples, end_ns: int | None = None, inclusive: bool = True
    ) -> HeldSeries:
        """The sample-and-hold part of run_series and feed, for run_held(): sample_and_hold, the
        step inputs then low-passed as tick() does (step_inputs) with input_lowpass_hz."""
        held = self.sample_and_hold(samples, end_ns, inclusive)
        return held._replace(inputs=self.low_passed_steps(held.inputs))

    def sample_and_hold(
        self, samples: InputSamples, end_ns: int | None = None, inclusive: bool = True
    ) -> HeldSeries:
        """The steps the samples settle with the samples' values held at each (not low-passed:
        held_series, or the caller by low_passed_steps()). Not running, it starts at the first
        sample (steady state of it); running, it resumes at its next step. Steps run through
        end_ns (before it unless inclusive; default the last sample's stamp); the last sample
        stays held.

        With params input_hold = linear each input is interpolated linearly in time between its
        own samples (LinearHold; held after the latest), samples.sampled saying which rows are
        samples of which input. Unless inclusive, the steps stop before the earliest of the
        inputs' latest samples (LinearHold.settled_ns, the samples up to end_ns in), as the next
        sample of an input decides the steps after its latest: a series fed in parts, the last
        inclusive, then gives the steps of one call."""
        stamps_ns, omega, vx, vy, normal_force, sampled = samples
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        if not self.running:
            if not len(stamps_ns):
                empty = models.TireInputs(*(np.zeros((0, self.n)),) * 4)
                return HeldSeries(stamps_ns, stamps_ns, empty)
            self._hold_sample(0, omega, vx, vy, normal_force)
            self.start(int(stamps_ns[0]))
            self._linear = None
        if end_ns is None:
            end_ns = int(stamps_ns[-1]) if len(stamps_ns) else self.step_time_ns(self._k) - 1
        before = self.inputs()
        columns = [
            None
            if values is None or not len(stamps_ns)
            else np.broadcast_to(
                np.asarray(values, float).reshape(len(stamps_ns), -1), (len(stamps_ns), self.n)
            )
            for values in (omega, vx, vy, normal_force)
        ]
        linear = self.params["input_hold"] == "linear"
        if linear:
            holds = self._linear = self._linear or [None] * 4
            sampled = (
                np.ones((len(stamps_ns), 4), bool)
                if sampled is None
                else np.asarray(sampled, bool)
            )
            for column, table in enumerate(columns):
                if table is not None:
                    # the value held at the start (or now) is its first knot
                    if holds[column] is None:
                        holds[column] = LinearHold(self.step_time_ns(self._k), before[column])
                    holds[column].add(stamps_ns, table, sampled[:, column])
            if not inclusive:
                end_ns = min(
                    [int(end_ns)] + [hold.settled_ns(end_ns) for hold in holds if hold is not None]
                )
        count = max(
            0, int((int(end_ns) - self._t0_ns) * self.params["rate_hz"] // NS) + 2 - self._k
        )
        steps = self._t0_ns + np.rint(
            np.arange(self._k, self._k + count) * NS / self.params["rate_hz"]
        ).astype(np.int64)
        steps = steps[steps <= end_ns] if inclusive else steps[steps < end_ns]
        rows = np.searchsorted(stamps_ns, steps, side="right") - 1
        shape = (len(steps), self.n)

        def held(column, current):
            if linear and self._linear[column] is not None:
                return self._linear[column].at(steps)
            if columns[column] is None:
                return np.broadcast_to(current, shape).copy()
            return np.vstack([current[None, :], columns[column]])[rows + 1]

        series = models.TireInputs(
            *(held(column, current) for column, current in enumerate(before))
        )
        if len(stamps_ns):
            self._hold_sample(len(stamps_ns) - 1, omega, vx, vy, normal_force)
        self._k += len(steps)
        return HeldSeries(steps, rows, series)

    def low_passed_steps(self, series: models.TireInputs) -> models.TireInputs:
        """Held inputs (T, n) of the next steps as the model gets them: with
        input_lowpass_hz low-passed from the last step's (continuing across calls, as tick()
        does), else themselves."""
        decay = self.lowpass_decay
        if decay is None or not len(series.omega):
            return series
        series = low_passed_inputs(series, decay, self._smoothed)
        self._smoothed = models.TireInputs(*(values[-1].copy() for values in series))
        return series

    def run_held(self, series: models.TireInputs) -> tuple[np.ndarray, np.ndarray]:
        """Forces (T, n, 3) and sub-step counts (T,) of held inputs (T, n), by the model from its
        current state (the one start() initialised, or the last step left)."""
        return models.run_series(self.model, series)

    # --- parameters
    def reconfigure(self, changes: dict[str, Any]) -> str:
        """Apply validated parameter changes as a set; returns "unchanged", "next step" or
        "re-initialise".

        Raises ParameterError (state untouched) if the new set is invalid. Friction, radius
        and load amplitude take effect on the next step with no reset; model, rate, load
        shape, patch geometry and closure history rebuild the model and re-initialise it at
        steady state from the held inputs, keeping the step clock.
        """
        new = validate(changes, base=self.params)
        changed = [name for name in changes if new[name] != self.params[name]]
        if not changed:
            return "unchanged"
        regrouped = len(tire_groups(new, self.n)) != len(tire_groups(self.params, self.n))
        reinitialise = regrouped or any(SPECS[name].on_change == REINITIALISES for name in changed)
        if reinitialise:
            fresh = self._build(new)
            if self.running:
                fresh.initialize(self.inputs())
            self.model = fresh
        else:
            for model, group in zip(self._group_models(), tire_groups(new, self.n)):
                _retuned(model, group.params)
        if "normal_force" in changed:
            self.hold_normal_force(new["normal_force"])
        next_ns = self.step_time_ns(self._k) if self.running and "rate_hz" in changed else None
        self.params = new
        if next_ns is not None:  # the step clock goes on at the new rate from the next step
            self._t0_ns, self._k = self.first_step_ns(next_ns), 0
        return REINITIALISES if reinitialise else "next step"


def grid_ns(t_ns: int, rate_hz: float) -> int:
    """The first time (ns) at or after t_ns of the grid j / rate_hz, j an integer (exact
    arithmetic)."""
    period_ns = Fraction(NS) / Fraction(rate_hz)
    return round(math.ceil(Fraction(int(t_ns)) / period_ns) * period_ns)


def _bounded(model, params: dict):
    """The model, with params friction_bound its outputs bounded by the kernel (the bristle force
    within theta mu_s Fn: no weight-sized damping spikes from held-input jumps or reversals at
    rest); the reference models have no bound."""
    if hasattr(model, "bounded"):
        model.bounded = params["friction_bound"]
    return model


def _retuned(model, params: dict) -> None:
    """The parameters that take effect at the next step, set on a model: friction law, radius,
    bound, kappa, the exact model's integrator."""
    model.law = models.FrictionLaw.from_params(params)
    model.wheel_radius = model_wheel_radius(params)
    _bounded(model, params)
    if getattr(model, "kappa", None) is not None:
        model.kappa = params["kappa"]
    if hasattr(model, "integrator"):
        model.integrator = params["integrator"]


def low_passed(values: np.ndarray, decay: float, last: np.ndarray | None = None) -> np.ndarray:
    """The estimator's input low-pass over a series (T, n): y_k = u_k + (y_(k-1) - u_k) decay
    from y_(-1) = last (n,; default u_0); in closed form over each run of equal inputs,
    u + (y - u) decay^j."""
    out = np.empty_like(values)
    last = values[0] if last is None else last
    changes = np.flatnonzero(np.r_[True, np.any(values[1:] != values[:-1], axis=1)])
    ends = np.r_[changes[1:], len(values)]
    for start, end in zip(changes.tolist(), ends.tolist()):
        u = values[start]
        out[start:end] = u + (last - u) * decay ** np.arange(1, end - start + 1)[:, None]
        last = out[end - 1]
    return out


def low_passed_inputs(
    series: models.TireInputs, decay: float, last: models.TireInputs
) -> models.TireInputs:
    """Every input of series (T, n) low-passed (low_passed) from last, the inputs of the
    step before (n,)."""
    return models.TireInputs(
        *(low_passed(values, decay, previous) for values, previous in zip(series, last))
    )


class LinearHold:
    """An input interpolated linearly in time between its samples (knots), the samples coming in
    parts (a streamed replay): it keeps the knots from the latest one at or before the last step
    asked for on, so that parts give the values of one whole series. Samples more than MAX_GAP_NS
    apart are not interpolated between (a dropout, not a slow input): the earlier one is held."""

    MAX_GAP_NS = NS

    def __init__(self, stamp_ns: int, value):
        self.times = np.array([stamp_ns], dtype=np.int64)
        self.values = np.asarray(value, dtype=float).reshape(1, -1)

    @property
    def latest_ns(self) -> int:
        """The stamp of the latest sample, ns."""
        return int(self.times[-1])

    def settled_ns(self, now_ns: int) -> int:
        """The time before which the steps are settled once every sample up to now_ns is
        in: the latest sample's, unless it is more than MAX_GAP_NS before now_ns (then
        held, whatever comes)."""
        return int(now_ns) if now_ns - self.latest_ns >= self.MAX_GAP_NS else self.latest_ns

    def add(self, stamps_ns: np.ndarray, values: np.ndarray, sampled=None) -> None:
        """Rows of values (R, m) at stamps_ns (R,), increasing; sampled (R,) bool: those that are
        samples. Of knots at one time only the last is kept: an input derived from several
        signals (vehicle mode's wheel velocities from the twist and the steering) is recomputed
        by each of their messages, and the value once all those of an instant are in is the
        sample there (the first, with the others still held from before, would pull the
        interpolation towards a stale mix)."""
        rows = slice(None) if sampled is None else np.asarray(sampled, dtype=bool)
        times = np.r_[self.times, np.asarray(stamps_ns, dtype=np.int64)[rows]]
        values = np.vstack([self.values, np.reshape(values, (len(stamps_ns), -1))[rows]])
        last = np.r_[times[1:] != times[:-1], True]
        self.times, self.values = times[last], values[last]

    def at(self, steps_ns: np.ndarray) -> np.ndarray:
        """(T, m) at steps_ns (T,), increasing, none before the last step asked for: between the
        latest knot at or before each and the next one, held after the latest."""
        before = np.maximum(np.searchsorted(self.times, steps_ns, side="right") - 1, 0)
        after = np.minimum(before + 1, len(self.times) - 1)
        span = (self.times[after] - self.times[before]).astype(float)
        fraction = np.divide(
            (steps_ns - self.times[before]).astype(float),
            span,
            out=np.zeros(len(steps_ns)),
            where=(span > 0) & (span <= self.MAX_GAP_NS),
        )
        start, end = self.values[before], self.values[after]
        if len(steps_ns):
            self.times, self.values = self.times[before[-1] :], self.values[before[-1] :]
        return start + fraction[:, None] * (end - start)


def sample_rows(
    sources: np.ndarray, series: list[np.ndarray], before: list | None, changing: list[set]
) -> np.ndarray:
    """(R, len(series)) bool: which rows of a record series are samples of each input, for
    LinearHold. sources (R,) labels the input message each row records; series[j]: input j's
    values at the rows, before[j] the value held before the first row (None: the first row's).
    A row samples input j if its source has changed input j at it or at an earlier row:
    changing[j], the set of the sources known to, updated, carries that over parts of a series."""
    sources = np.asarray(sources)
    out = np.zeros((len(sources), len(series)), bool)
    for column, values in enumerate(series):
        values = np.asarray(values).reshape(len(sources), -1)
        previous = values[:1] if before is None else np.reshape(before[column], (1, -1))
        changed = np.any(values != np.vstack([previous, values[:-1]]), axis=1)
        for source in dict.fromkeys(sources.tolist()):
            rows = sources == source
            if source not in changing[column]:
                first = np.flatnonzero(rows & changed)
                if not len(first):
                    continue
                changing[column].add(source)
                rows[: first[0]] = False
            out[rows, column] = True
    return out
