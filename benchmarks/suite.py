"""`python -m benchmarks` (`make bench`): step cost, accuracy per cost, replay, node, memory,
fleet, friction and .tir fit benchmarks.

Each section returns a Table. Timings are CPU time of this process (time.process_time),
medians over repeats, with wall time alongside; the machine is shared, so CPU time is
the figure to compare.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import resource
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from lugre_tire_ros import model as models, params as schema, scenarios
from lugre_tire_ros.scenarios import Excitation

from .fleet import fleet_table
from .node import memory_run as node_loop, memory_status
from .tables import SECTIONS, Table, machine
from .workloads import looping_excitation, make_bag

FAST = ("exact", "kappa", "kappa_ss")
MODELS = FAST + ("distributed", "grid_250", "grid_1000", "grid_4000")
LOADS = ("uniform", "trapezoidal", "quartic")
SCENARIOS: dict[str, Callable[[float], Excitation]] = {
    "braking_ramp_4deg": lambda r: scenarios.braking_ramp(4.0, r),
    "lock_and_release": lambda r: scenarios.lock_and_release(wheel_radius=r),
}
GRID_RESOLUTIONS = (125, 250, 500, 1000, 2000, 4000, 8000)
#: Finite-resolution solvers of the distributed model in the accuracy table: resolutions
#: (grid intervals or points per patch length) bracketing TARGET_ERROR, and what each is.
SERIES = {
    "grid": (GRID_RESOLUTIONS, "Lagrangian grid, exact along characteristics"),
    "upwind1": ((500, 1000, 2000, 4000, 8000), "Eulerian, 1st-order upwind + RK4"),
    "upwind2": ((25, 50, 100, 200, 400, 800, 1600), "Eulerian, 2nd-order upwind + RK4"),
}
#: Repeat a timed accuracy run (median of 3) when one run takes less CPU than this, s.
REPEAT_BELOW_S = 3.0
TARGET_ERROR = 1e-3
#: The accuracy table's row of the exact model on its offline path, and the runs
#: it is the median of.
OFFLINE_ROW = "exact_offline"
OFFLINE_REPEATS = 5
#: Steps each TireInputs is held for, per live path.
HOLDS = {"live": 1, "live_250hz": 4}
#: The long bag of the streaming replay's memory, s: an hour at 1 kHz.
LONG_BAG_S = 3600.0
#: Duration of each memory workload, s: the issue's 10 minutes (quick: a smoke run).
MEMORY_S = 600.0
QUICK_MEMORY_S = 3.0


def series_of(name: str) -> str | None:
    """The SERIES key of a name S_R (S at resolution R), else None."""
    series = name.rsplit("_", 1)[0]
    return series if "_" in name and series in SERIES else None


def model_params(name: str, load: str) -> dict:
    """Validated parameters of a model name (S_R of SERIES: the distributed model's parameters)."""
    return schema.validate(
        {"model": "distributed" if series_of(name) else name, "distribution": load}
    )


def make_model(name: str, load: str, n: int = 1):
    """A model of MODELS (or S_R for a SERIES S at any resolution R) for n tires, not
    initialised."""
    p = model_params(name, load)
    series = series_of(name)
    if series is None:
        return models.build(p, n)
    common = (
        models.FrictionLaw.from_params(p),
        models.loads.from_params(p),
        p["wheel_radius"],
        1.0 / p["rate_hz"],
        n,
        int(name.rsplit("_", 1)[1]),
    )
    from .eulerian import EulerianModel
    from .grid import GridModel

    return GridModel(*common) if series == "grid" else EulerianModel(*common, scheme=series)


def run_live(
    m,
    excitation: Excitation,
    steps: int,
    n: int,
    normal_force: float,
    out: np.ndarray | None = None,
    hold: int = 1,
) -> int:
    """The live path: model.output and model.step at each of `steps` samples (m already
    initialised at sample 0), with a new TireInputs every `hold` steps (1: every step; 4: inputs
    at 250 Hz for a 1 kHz model, as the node holds them between samples); forces of tire 0 into
    out (steps, 3) if given. Returns the sub-steps taken (the sum of model.step's counts)."""
    substeps = 0
    for k in range(steps):
        if k % hold == 0:
            u = models.TireInputs.of(
                excitation.omega[k], excitation.vx[k], excitation.vy[k], normal_force, n=n
            )
        forces = m.output(u)
        substeps += m.step(u)
        if out is not None:
            out[k] = forces[0]
    return substeps


def initialised(name: str, load: str, n: int, excitation: Excitation):
    m = make_model(name, load, n)
    m.initialize(
        models.TireInputs.of(
            excitation.omega[0],
            excitation.vx[0],
            excitation.vy[0],
            model_params(name, load)["normal_force"],
            n=n,
        )
    )
    return m


def median_times(prepare: Callable[[], Callable[[], None]], repeats: int) -> tuple[float, float]:
    """Median (CPU, wall) seconds of the callables prepare() returns; preparation not timed."""
    cpu, wall = [], []
    for _ in range(repeats):
        job = prepare()
        c0, w0 = time.process_time(), time.perf_counter()
        job()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return float(np.median(cpu)), float(np.median(wall))


def step_plan(quick: bool) -> list[tuple[str, str, str, str, int, int | None]]:
    """(model, load, scenario, path, n, steps or None for the whole scenario) to measure.

    Full: every model x load x scenario for one wheel; batches of 4 quartic only; a batch of 64
    only quartic on the braking ramp, no grid; 300 steps (100 for the distributed model at 64)
    except the fast models at n <= 4 (whole run). Path live_250hz (exact, quartic, n = 1 and 4):
    the live path with inputs held over 4 steps, as the node runs at 1 kHz on 250 Hz sensors.
    Quick: quartic, braking ramp, n = 1 and 4, 30 steps.
    """
    plan = []
    for name in MODELS:
        paths = ("live",) if name.startswith("grid") else ("live", "offline")
        for n in (1, 4) if quick else (1, 4, 64):
            if n == 64 and name.startswith("grid"):
                continue
            for load in ("quartic",) if quick or n > 1 else LOADS:
                for scenario in ("braking_ramp_4deg",) if quick or n == 64 else tuple(SCENARIOS):
                    steps = (
                        30
                        if quick
                        else None
                        if name in FAST and n <= 4
                        else 100
                        if n == 64 and name not in FAST
                        else 300
                    )
                    plan += [(name, load, scenario, path, n, steps) for path in paths]
                    if name == "exact" and load == "quartic" and n <= 4:
                        plan.append((name, load, scenario, "live_250hz", n, steps))
    return plan


def step_table(quick: bool = False) -> Table:
    """µs per step (CPU and wall, median of repeats) of the live and offline paths."""
    from lugre_tire_ros.api.simulate import simulate
    from lugre_tire_ros.api.tables import InputTable

    repeats = 1 if quick else 3
    table = Table(
        "step",
        "Step cost (µs per step, median of %d; CPU time of this process)" % repeats,
        [
            "model",
            "load",
            "scenario",
            "path",
            "n",
            "steps",
            "cpu_us_per_step",
            "wall_us_per_step",
            "cpu_us_per_tire_step",
        ],
    )
    radius = schema.defaults()["wheel_radius"]
    excitations = {name: make(radius) for name, make in SCENARIOS.items()}
    for name, load, scenario, path, n, steps in step_plan(quick):
        excitation = excitations[scenario]
        steps = steps or len(excitation.t)
        if path.startswith("live"):

            def prepare(
                name=name, load=load, n=n, excitation=excitation, steps=steps, hold=HOLDS[path]
            ):
                m = initialised(name, load, n, excitation)
                force = model_params(name, load)["normal_force"]
                return lambda: run_live(m, excitation, steps, n, force, hold=hold)
        else:

            def prepare(name=name, load=load, n=n, excitation=excitation, steps=steps):
                columns = [excitation.omega[:steps], excitation.vx[:steps], excitation.vy[:steps]]
                if n > 1:
                    columns = [np.repeat(c[:, None], n, axis=1) for c in columns]
                inputs = InputTable(excitation.t[:steps], *columns)
                p = model_params(name, load)
                return lambda: simulate(p, inputs)

        cpu, wall = median_times(prepare, repeats)
        table.rows.append(
            [
                name,
                load,
                scenario,
                path,
                n,
                steps,
                1e6 * cpu / steps,
                1e6 * wall / steps,
                1e6 * cpu / steps / n,
            ]
        )
    table.notes += [
        "live: TireInputs.of + model.output + model.step per step (live_250hz: new inputs every "
        "4th step); offline: api.simulate.simulate on an InputTable (estimator included; the "
        "time loop in the model's kernel, model.run), per output sample. grid_R: GridModel at R "
        "points per patch length (no offline path: not a `model` parameter).",
        step_plan.__doc__.split("\n\n")[1].strip().replace("\n    ", " "),
        "steps = the first `steps` samples of the scenario (braking ramp 2001, lock_and_release "
        "1501 samples).",
    ]
    return table


def accuracy_table(
    quick: bool = False,
) -> tuple[Table, dict[str, tuple[float, float, str]], dict[str, tuple[float, float, str]]]:
    """Error against the distributed reference versus µs per step on the 4 deg braking ramp,
    for the exact model (live path, and offline path apart) and each SERIES at increasing
    resolution (live path: they have no other); returns the table and, per series, (cost ratio
    series / exact, series µs/step, 'interpolated' or 'extrapolated') at TARGET_ERROR, against
    the exact model's live path, then against its offline path."""
    load = "quartic"
    radius = schema.defaults()["wheel_radius"]
    # Quick: the same ramp to lock in a quarter of the time (a quarter of the steps).
    excitation = (
        scenarios.braking_ramp(4.0, radius, duration=0.5)
        if quick
        else SCENARIOS["braking_ramp_4deg"](radius)
    )
    steps, force = len(excitation.t), model_params("exact", load)["normal_force"]

    def timed(name: str, out: np.ndarray | None = None):
        """(CPU s, sub-steps, model) of one live run from an initialised model."""
        m = initialised(name, load, 1, excitation)
        c0 = time.process_time()
        substeps = run_live(m, excitation, steps, 1, force, out)
        return time.process_time() - c0, substeps, m

    def run(name: str):
        """Forces (steps, 3), µs per step (median of 3 if cheap), mean sub-steps and states."""
        out = np.empty((steps, 3))
        cpu, substeps, m = timed(name, out)
        if cpu < REPEAT_BELOW_S and not quick:
            cpu = float(np.median([cpu] + [timed(name)[0] for _ in range(2)]))
        return out, 1e6 * cpu / steps, substeps / steps, m.n_states

    def offline():
        """Forces (steps, 3), µs per step (median of OFFLINE_REPEATS) and mean sub-steps of the
        exact model's offline path: api.simulate.simulate of the excitation, estimator included."""
        from lugre_tire_ros.api.simulate import simulate
        from lugre_tire_ros.api.tables import InputTable

        inputs = InputTable(excitation.t, excitation.omega, excitation.vx, excitation.vy)
        p, results = model_params("exact", load), []

        def prepare():
            return lambda: results.append(simulate(p, inputs))

        cpu, _ = median_times(prepare, 1 if quick else OFFLINE_REPEATS)
        _, out, substeps = results[-1]
        assert out.shape == (steps, 3)
        return out, 1e6 * cpu / steps, float(substeps.mean())

    reference, reference_cost, _, _ = run("distributed")
    peak = np.abs(reference).max(axis=0)
    table = Table(
        "accuracy",
        "Accuracy per cost, braking ramp 4 deg%s, quartic load (%d steps)"
        % (" to lock in 0.5 s" if quick else "", steps),
        [
            "model",
            "resolution",
            "error",
            "worst_at",
            "cpu_us_per_step",
            "substeps_per_step",
            "states",
        ],
    )
    names = ["exact"] + [
        f"{series}_{r}"
        for series, (resolutions, _) in SERIES.items()
        for r in (resolutions[:2] if quick else resolutions)
    ]

    def add_row(label: str, resolution, out, cost: float, substeps: float, states: int) -> None:
        relative = np.abs(out - reference) / np.where(peak > 0.0, peak, 1.0)  # (steps, 3)
        step, component = np.unravel_index(np.argmax(relative), relative.shape)
        table.rows.append(
            [
                label,
                resolution,
                float(relative.max()),
                f"{('fx', 'fy', 'mz')[component]} t={excitation.t[step]:.3f} s",
                cost,
                substeps,
                states,
            ]
        )

    for name in names:
        series = series_of(name)
        add_row(series or name, int(name.rsplit("_", 1)[1]) if series else "-", *run(name))
    add_row(OFFLINE_ROW, "-", *offline(), table.rows[0][6])
    exact_error, exact_cost, offline_cost = table.rows[0][2], table.rows[0][4], table.rows[-1][4]

    def ratios_at(error: float, base: float = exact_cost) -> dict[str, tuple[float, float, str]]:
        ratios = {}
        for series in SERIES:
            cost, how = loglog_at(
                [(row[2], row[4]) for row in table.rows if row[0] == series], error
            )
            ratios[series] = (cost / base, cost, how)
        return ratios

    def summary(ratios) -> str:
        return "; ".join(
            f"{series} {ratio:.3g}x ({cost:.4g} µs/step, {how})"
            for series, (ratio, cost, how) in ratios.items()
        )

    ratios, offline_ratios = ratios_at(TARGET_ERROR), ratios_at(TARGET_ERROR, offline_cost)
    table.notes += [
        "error: max over the run of |F - F_ref| / peak |F_ref|, worst of fx, fy, mz; F_ref: "
        f"distributed model (closed-form characteristics + Gauss-Legendre, {reference_cost:.4g} "
        "µs/step); worst_at: where it is. Cost: CPU time of the live path (run_live: "
        "TireInputs.of + output + step per sample), median of 3 runs when one takes under "
        f"{REPEAT_BELOW_S:g} s{' (quick: one run)' if quick else ''}.",
        "exact: moments + closure (ExactLumpedModel). grid: GridModel, particles carried "
        "exactly along characteristics, trapezoidal forces (resolution: points per patch "
        "length). upwind1 / upwind2: EulerianModel, method of lines on a fixed grid "
        "(resolution: intervals per patch length), first-order / second-order (no limiter) "
        "upwind dz/dxi, RK4 with held inputs in sub-steps from the CFL + stiffness stability "
        "bound and C0 dt <= 1, trapezoidal forces with dz/dt from the right-hand side, steady "
        "start of the discretisation. substeps_per_step: mean of model.step's count; states: "
        "model.n_states at the end.",
        f"**cost ratio at equal accuracy {TARGET_ERROR:.1%}, series / exact "
        f"({exact_cost:.4g} µs/step): "
        + summary(ratios)
        + "** (piecewise log-log in error through the series; extrapolated from the two nearest "
        "where marked).",
        f"at the exact model's own error ({exact_error:.2g}): "
        + summary(ratios_at(exact_error))
        + ".",
        f"{OFFLINE_ROW}: the exact model's offline path, api.simulate.simulate of the same "
        "inputs (estimator and model.run, the time loop in the kernel, as simulate and replay "
        f"run it), CPU per output step, median of {1 if quick else OFFLINE_REPEATS}; the "
        "distributed solvers have no offline path, so their live cost is set against it. **Cost "
        f"ratio at equal accuracy {TARGET_ERROR:.1%}, series (live) / exact offline path "
        f"({offline_cost:.4g} µs/step): "
        + summary(offline_ratios)
        + "** (a different pair of paths from the "
        "live / live ratio above).",
    ]
    return table, ratios, offline_ratios


def loglog_at(points: list[tuple[float, float]], x: float) -> tuple[float, str]:
    """y at x on the piecewise log-log line through points (x, y), and 'interpolated' or
    'extrapolated' (from the two nearest points when x is outside their range)."""
    xs, ys = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    order = np.argsort(xs)
    xs, ys, target = xs[order], ys[order], np.log(x)
    inside = xs[0] <= target <= xs[-1]
    i = int(np.clip(np.searchsorted(xs, target), 1, len(xs) - 1))
    slope = (ys[i] - ys[i - 1]) / (xs[i] - xs[i - 1])
    return float(
        np.exp(ys[i - 1] + slope * (target - xs[i - 1]))
    ), "interpolated" if inside else "extrapolated"


def replay_once(bag: Path, output: Path):
    """(ReplayResult, CPU s) of api.replay.replay of bag with the default
    (exact, quartic) model."""
    from lugre_tire_ros.api.replay import replay
    from lugre_tire_ros.bag import open_bag

    c0 = time.process_time()
    result = replay(open_bag(bag), schema.defaults(), output)
    return result, time.process_time() - c0


def replay_table(bag: Path, directory: Path) -> Table:
    """Real-time factor of a replay and its split by phase (wall and CPU), the model's own run
    apart from the rest of the step phase."""
    from lugre_tire_ros.api.replay import PHASES

    result, cpu = replay_once(bag, directory / "replay_out.mcap")
    table = Table(
        "replay",
        "Replay, %g s bag at 1 kHz (inputs both topics), exact quartic" % result.duration,
        ["phase", "wall_s", "cpu_s", "share", "us_per_step"],
    )
    phases = result.phases

    def row(name: str, wall: float, cpu_s: float) -> list:
        return [name, wall, cpu_s, f"{wall / result.wall:.1%}", 1e6 * wall / max(result.steps, 1)]

    for name in PHASES:
        table.rows.append(row(name, getattr(phases, name), phases.cpu[name]))
        if name == "step":
            table.rows += [
                row("step: model", phases.model, phases.cpu["model"]),
                row(
                    "step: sample-and-hold",
                    phases.step - phases.model,
                    phases.cpu["step"] - phases.cpu["model"],
                ),
            ]
    other, other_cpu = result.wall - phases.total, cpu - sum(phases.cpu[name] for name in PHASES)
    table.rows += [
        row("other", other, other_cpu),
        row("all but the model", result.wall - phases.model, cpu - phases.cpu["model"]),
        row("total", result.wall, cpu),
    ]
    table.notes += [
        f"real-time factor {result.real_time_factor:.3g} (bag {result.duration:.3f} s / wall "
        f"{result.wall:.3f} s); CPU {cpu:.3f} s (bag / CPU {result.duration / cpu:.3g}); "
        f"{result.steps} steps, {result.messages} messages."
    ]
    return table


def streamed_replay(bag: str, directory: str) -> dict:
    """One replay of bag to an output bag and a CSV (as the CLI runs it); memory before and
    after."""
    from lugre_tire_ros.api.replay import replay

    start, began = memory_status(), time.perf_counter()
    result = replay(
        bag,
        schema.defaults(),
        Path(directory, "long_out.mcap"),
        csv=Path(directory, "long_out.csv"),
        keep_forces=False,
    )
    return {
        "start": start,
        "end": memory_status(),
        "wall": time.perf_counter() - began,
        "steps": result.steps,
        "messages": result.messages,
        "bag_s": result.duration,
    }


def streaming_table(directory: Path, bag_s: float) -> Table:
    """Peak RSS of a replay (output bag and CSV) of a bag_s-long 1 kHz bag, in a fresh process: the
    replay streams, so its memory does not grow with the log (target: <= 300 MB for an hour)."""
    bag = make_bag(directory, bag_s)
    with concurrent.futures.ProcessPoolExecutor(
        1, mp_context=multiprocessing.get_context("spawn")
    ) as pool:
        r = pool.submit(streamed_replay, str(bag), str(directory)).result()
    table = Table(
        "replay_memory",
        f"Streaming replay of a {bag_s:g} s 1 kHz bag, fresh process",
        ["figure", "value"],
    )
    table.rows += [
        ["bag MB", bag.stat().st_size / 2**20],
        ["messages", r["messages"]],
        ["steps", r["steps"]],
        ["wall s", r["wall"]],
        ["real-time factor", r["bag_s"] / r["wall"]],
        ["RSS before the replay, MB", r["start"]["VmRSS"]],
        ["peak RSS (VmHWM) after, MB", r["end"]["VmHWM"]],
        ["output MB", Path(directory, "long_out.mcap").stat().st_size / 2**20],
        ["CSV MB", Path(directory, "long_out.csv").stat().st_size / 2**20],
    ]
    table.notes.append(
        "exact quartic model, defaults; the process's peak RSS includes the interpreter, NumPy, "
        "rclpy and the model's set-up (the RSS before the replay)."
    )
    return table


#: The node section's runs (benchmarks.node.run keywords), full and quick:
#: step_batch 10 only in full.
NODE_RUNS = {
    "step_batch 1 (default)": {},
    "step_batch 10": {"step_batch": 10},
    "vehicle, 4 tires": {"mode": "vehicle"},
    "integrator rk4": {"extra_params": "    integrator: rk4\n"},
}


def node_table(quick: bool = False) -> Table:
    """benchmarks.node.run at 1 kHz, one column per NODE_RUNS entry (quick: windows of 2 s, no
    step_batch 10); the error in the table if a run fails."""
    from . import node

    runs = {
        name: kwargs
        for name, kwargs in NODE_RUNS.items()
        if not (quick and "step_batch" in kwargs)
    }
    window_s = 2.0 if quick else 30.0
    table = Table("node", "Node at 1 kHz (benchmarks.node.run)", ["figure", *runs])
    results = []
    for kwargs in runs.values():
        try:
            results.append(node.run(duration_s=window_s, rate_hz=1000.0, **kwargs))
        except Exception as exc:  # noqa: BLE001 - the suite reports and goes on
            results.append({"error": f"{type(exc).__name__}: {exc}".replace("\n", " ")[:500]})
    keys = list(dict.fromkeys(key for result in results for key in result))
    table.rows += [[key, *(result.get(key, "") for result in results)] for key in keys]
    table.notes += [
        f"two windows of {window_s:g} s each: CPU beside a bare rclpy 1 kHz timer "
        "(SingleThreadedExecutor) and a bare EventsExecutor timer, then, those stopped, "
        "delivery and latency at two subscriber processes: sensor_data (best effort, keep last "
        "5) and default QoS (reliable, keep last 10); latency = receipt - step stamp (wall "
        "clock). Inputs at 100 Hz from the benchmark's process. Vehicle: tire_force/fl received.",
        "the machine is shared: load_average is os.getloadavg() at the end of each window; "
        "ratios are within one run.",
    ]
    return table


def replay_loop(bag: str, warm_up_s: float, seconds: float) -> dict:
    """Replay bag repeatedly for `seconds` (at least once) after warm_up_s of replays (at least
    one, as the node's run has its first pass of input: glibc's heap settles over the first ~100
    replays, +5 MB of peak RSS, then holds); memory after the warm-up and at the end."""
    with tempfile.TemporaryDirectory() as tmp:

        def replays_for(duration: float) -> tuple[int, float]:
            """(replays, s): replays of bag, at least one, until duration s have passed."""
            began, count = time.perf_counter(), 0
            while count == 0 or time.perf_counter() - began < duration:
                replay_once(Path(bag), Path(tmp, "out.mcap"))
                count += 1
            return count, time.perf_counter() - began

        warm_ups, _ = replays_for(warm_up_s)
        start = memory_status()
        loops, elapsed = replays_for(seconds)
    return {
        "start": start,
        "end": memory_status(),
        "runs": f"{loops} replays after {warm_ups} warming up",
        "records": "-",
        "seconds": elapsed,
    }


def model_loop(seconds: float) -> dict:
    """Step the exact quartic model over the looping excitation for `seconds`; memory after
    the first cycle and at the end, steps run and history records at the end."""
    load, radius = "quartic", schema.defaults()["wheel_radius"]
    cycle = looping_excitation(3.5, radius)  # one cycle: lock_and_release + braking ramp
    m = initialised("exact", load, 1, cycle)
    force = model_params("exact", load)["normal_force"]
    run_live(m, cycle, len(cycle.t) - 1, 1, force)
    start, began, steps = memory_status(), time.perf_counter(), 0
    while time.perf_counter() - began < seconds:
        run_live(m, cycle, len(cycle.t) - 1, 1, force)
        steps += len(cycle.t) - 1
    return {
        "start": start,
        "end": memory_status(),
        "runs": f"{steps} steps ({steps / 1000.0:g} s of input)",
        "records": m.history.records,
        "seconds": time.perf_counter() - began,
    }


def memory_table(bag: Path, bag_s: float, seconds: float) -> Table:
    """RSS and peak RSS growth of a looping replay, of a long model run and of the node over
    `seconds` of input (real time, after the first bag_s), each in a fresh process."""
    table = Table(
        "memory",
        "Memory growth (fresh process each; after the first run -> end)",
        [
            "workload",
            "seconds",
            "runs",
            "rss_start_mb",
            "rss_end_mb",
            "rss_growth_mb",
            "hwm_start_mb",
            "hwm_end_mb",
            "hwm_growth_mb",
            "history_records",
        ],
    )
    jobs = {
        "looping replay": (replay_loop, str(bag), bag_s, seconds),
        "exact model, looping input": (model_loop, seconds),
        "node, looped bag (real time)": (node_loop, str(bag), bag_s, seconds),
    }
    spawn = multiprocessing.get_context("spawn")
    # one a job
    with concurrent.futures.ProcessPoolExecutor(
        1, mp_context=spawn, max_tasks_per_child=1
    ) as pool:
        for workload, (function, *args) in jobs.items():
            r = pool.submit(function, *args).result()
            s, e = r["start"], r["end"]
            table.rows.append(
                [
                    workload,
                    r["seconds"],
                    r["runs"],
                    s["VmRSS"],
                    e["VmRSS"],
                    e["VmRSS"] - s["VmRSS"],
                    s["VmHWM"],
                    e["VmHWM"],
                    e["VmHWM"] - s["VmHWM"],
                    r["records"],
                ]
            )
    table.notes += [
        f"looping replay: its memory after {bag_s:g} s of replays (glibc's heap settles over the "
        f"first ~100 replays) and {seconds:g} s later.",
        f"looping input: lock_and_release + braking ramp 4 deg, repeated; bag: {bag.name}. "
        "history_records: model.history.records of the exact model at the end.",
        "node: `lugre-tire node` (defaults: exact, step_batch 1) on `lugre-tire play --loop` of "
        f"the bag in real time (wall clock), its memory after the first {bag_s:g} s of input "
        f"(one pass) and {seconds:g} s later (benchmarks.node.memory_run).",
    ]
    return table


def cpu_seconds() -> float:
    """User + system CPU time of this process and of its children that have ended, s."""
    return sum(
        usage.ru_utime + usage.ru_stime
        for usage in (
            resource.getrusage(resource.RUSAGE_SELF),
            resource.getrusage(resource.RUSAGE_CHILDREN),
        )
    )


def run(
    out: str | Path = "bench_output",
    quick: bool = False,
    only: tuple[str, ...] = SECTIONS,
    memory_s: float | None = None,
    results: str | Path | None = None,
) -> list[Table]:
    """Run the sections in `only`, print each table and write it under out; returns the tables.
    With results, each table is also kept as a dated result file (Table.write_result)."""
    out = Path(out)
    about = machine()
    print(", ".join(f"{key}: {value}" for key, value in about.items()), flush=True)
    tables = []

    def emit(table: Table) -> None:
        table.write(out, about)
        if results is not None:
            table.write_result(Path(results), about, quick)
        print(f"\n{table.markdown()}\n", flush=True)
        tables.append(table)

    with tempfile.TemporaryDirectory(prefix="lugre_tire_bench_") as tmp:
        bag_s = 5.0 if quick else 60.0
        bag = make_bag(Path(tmp), bag_s) if {"replay", "memory"} & set(only) else None
        for section in SECTIONS:
            if section not in only:
                continue
            began, cpu = time.perf_counter(), cpu_seconds()
            if section == "targets":
                from .targets import targets_table

                emit(targets_table(quick))
            elif section == "step":
                emit(step_table(quick))
            elif section == "accuracy":
                table, ratios, offline_ratios = accuracy_table(quick)
                emit(table)
                print(
                    f"HEADLINE: cost at equal accuracy {TARGET_ERROR:.1%}, distributed solver / "
                    "exact lumped: "
                    + "; ".join(
                        f"{series} ({SERIES[series][1]}) {ratio:.3g}x"
                        for series, (ratio, _, _) in ratios.items()
                    )
                    + "\n"
                )
                print(
                    f"HEADLINE (offline path): cost at equal accuracy {TARGET_ERROR:.1%}, "
                    "distributed solver (live) / exact lumped on its offline path "
                    "(api.simulate): "
                    + "; ".join(
                        f"{series} {ratio:.3g}x"
                        for series, (ratio, _, _) in offline_ratios.items()
                    )
                    + "\n"
                )
            elif section == "replay":
                emit(replay_table(bag, Path(tmp)))
                emit(streaming_table(Path(tmp), 60.0 if quick else LONG_BAG_S))
            elif section == "node":
                emit(node_table(quick))
            elif section == "fleet":
                emit(fleet_table(make_bag, Path(tmp), quick))
            elif section == "friction":
                from .friction import friction_table

                emit(friction_table(quick))
            elif section == "vehicle_fit":
                from .vehicle_fit import vehicle_fit_table

                emit(vehicle_fit_table(quick))
            elif section == "tir":
                from .tir import tir_table

                emit(tir_table())
            else:
                emit(
                    memory_table(
                        bag,
                        bag_s,
                        memory_s
                        if memory_s is not None
                        else QUICK_MEMORY_S
                        if quick
                        else MEMORY_S,
                    )
                )
            print(
                f"[{section}: {time.perf_counter() - began:.1f} s wall, "
                f"{cpu_seconds() - cpu:.1f} s CPU of this process and its children, load average "
                f"{os.getloadavg()[0]:.1f}]",
                flush=True,
            )
    return tables
