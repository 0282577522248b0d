"""`python -m benchmarks --only targets`: the figures of issue 12's target table, one row each.

Timings are best-of-N CPU time (time.thread_time / process_time) of this process, or wall
time of a whole child process; ratios are taken within one run. The machine is shared:
os.getloadavg() is printed with the table.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lugre_tire_ros import model as models, params as schema
from lugre_tire_ros.estimator import TireForceEstimator

from .ranges import LUMPED, run_draw, schema_draws
from .tables import Table
from .workloads import looping_excitation, make_bag

RATE_HZ = 1000.0
#: The parameters of the exact model's RK4 rows (issue 24).
RK4 = {"integrator": "rk4"}


def drive(duration_s: float, rate_hz: float = RATE_HZ):
    """(t, omega, vx, vy) of a moderate drive at 20 m/s: slip ratio +-3 % at 0.5 Hz and slip angle
    +-2 deg at 0.3 Hz (the regime a car spends most of its time in)."""
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    radius = schema.defaults()["wheel_radius"]
    vx = np.full_like(t, 20.0)
    return (
        t,
        (1.0 + 0.03 * np.sin(np.pi * t)) * vx / radius,
        vx,
        vx * np.tan(np.radians(2.0 * np.sin(0.6 * np.pi * t))),
    )


def braking_loop(duration_s: float, rate_hz: float = RATE_HZ):
    """(t, omega, vx, vy) of the lock-and-release + 4 deg braking ramp cycle, looped (stiff: the
    wheel locks every 3.5 s)."""

    e = looping_excitation(duration_s - 1.0 / rate_hz, schema.defaults()["wheel_radius"], rate_hz)
    return e.t, e.omega, e.vx, e.vy


def best_of(job, repeats: int, clock=time.thread_time) -> float:
    times = []
    for _ in range(repeats):
        start = clock()
        job()
        times.append(clock() - start)
    return min(times)


def tick_us(parameters: dict, n: int, steps: int, repeats: int) -> float:
    """Best-of CPU µs of estimator.tick() (the node's step) with new wheel speeds every 4th step
    (250 Hz sensors at 1 kHz), on the drive excitation; parameters over the defaults."""
    t, omega, vx, vy = drive(steps / RATE_HZ)
    x = TireForceEstimator(schema.validate(parameters), n)
    x.hold_spin(np.full(n, omega[0]))
    x.hold_velocity(np.full(n, vx[0]), np.full(n, vy[0]))
    x.start(0)

    def job():
        for k in range(steps):
            if k % 4 == 0:
                x.hold_spin(np.full(n, omega[k]))
            x.tick()

    return 1e6 * best_of(job, repeats) / steps


def series_s(parameters: dict, inputs, repeats: int) -> float:
    """Best-of CPU s of model.run over (t, omega, vx, vy) of one tire;
    parameters over the defaults."""
    t, omega, vx, vy = inputs
    series = models.TireInputs(
        omega[:, None].copy(),
        vx[:, None].copy(),
        vy[:, None].copy(),
        np.full((len(t), 1), schema.defaults()["normal_force"]),
    )
    p = schema.validate(parameters)
    return best_of(lambda: models.build(p).run(series), repeats, time.process_time)


def simulate_s(inputs, repeats: int, **overrides) -> float:
    import lugre_tire_ros

    return best_of(
        lambda: lugre_tire_ros.simulate(*inputs, **overrides), repeats, time.process_time
    )


def child_wall_s(command: list[str], repeats: int) -> float:
    """Best-of wall s of a whole `lugre-tire` child process (interpreter start included)."""

    def job():
        subprocess.run(
            [sys.executable, "-m", "lugre_tire_ros.cli", *command],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    return best_of(job, repeats, time.perf_counter)


def startup_s(modules: str, repeats: int) -> float:
    """Best-of CPU s (user + system) of a child process that only imports modules: interpreter
    start-up and imports, CPU rather than wall as the machine is shared."""

    def child_cpu() -> float:
        used = [sum(resource.getrusage(resource.RUSAGE_CHILDREN)[:2])]
        subprocess.run([sys.executable, "-c", f"import {modules}"], check=True)
        return sum(resource.getrusage(resource.RUSAGE_CHILDREN)[:2]) - used[0]

    return min(child_cpu() for _ in range(repeats))


def simulate_phases(csv_in: Path, csv_out: Path) -> dict[str, float]:
    """CPU s of each phase of the `simulate` verb in this process:
    read (CSV), model, write (CSV)."""
    from lugre_tire_ros.api.simulate import simulate
    from lugre_tire_ros.api.tables import read_inputs, write_forces

    clock, phases = time.process_time(), {}
    table = read_inputs(csv_in)
    phases["read"], clock = time.process_time() - clock, time.process_time()
    steps, forces, _ = simulate(schema.validate({}), table)
    phases["model"], clock = time.process_time() - clock, time.process_time()
    write_forces(csv_out, steps, forces)
    phases["write"] = time.process_time() - clock
    return phases


def replay_phases(bag: Path, out: Path) -> dict[str, float]:
    """CPU s of each phase of `replay` in this process (api.replay.PhaseTimes): read, decode
    (CDR and input checks), hold (sample-and-hold), model, encode (WrenchStamped CDR), write."""
    from lugre_tire_ros.api.replay import replay

    cpu = replay(bag, schema.validate({}), out, keep_forces=False).phases.cpu
    return {
        "read": cpu["read"],
        "decode": cpu["deserialize"],
        "hold": cpu["step"] - cpu["model"],
        "model": cpu["model"],
        "encode": cpu["serialize"],
        "write": cpu["write"],
    }


def breakdown_note(verb: str, startup: float, phases: dict[str, float]) -> str:
    return (
        f"`{verb}` breakdown, CPU s: start-up and imports {startup:.2f} (a child importing what "
        "the verb imports), then in process "
        + ", ".join(f"{name} {value:.2f}" for name, value in phases.items())
    )


def worst_steps(draws_per_model: int, steps: int) -> dict[str, tuple[float, int]]:
    """Per lumped model, the worst CPU µs per step and the most sub-steps (pieces) of one step over
    benchmarks.ranges' draws (those of test/test_schema_ranges.py)."""
    worst = {}
    for model in LUMPED:
        runs = [run_draw(draw) for draw in schema_draws(model, draws_per_model, steps)]
        worst[model] = (
            max(run.step_us for run in runs),
            max(int(run.substeps.max()) for run in runs),
        )
    return worst


def targets_table(quick: bool = False) -> Table:
    repeats = 3 if quick else 7
    live_steps = 2000 if quick else 10000
    duration = 60.0
    table = Table(
        "targets", "Targets of issues 12 and 24 (measured)", ["what", "figure", "target"]
    )
    rows = table.rows
    live = {
        (m, n): tick_us({"model": m}, n, live_steps, repeats)
        for m, n in (("exact", 1), ("exact", 4), ("kappa", 1), ("kappa_ss", 1))
    }
    live["rk4", 1] = tick_us(RK4, 1, live_steps, repeats)
    rows.append(
        [
            "live step from Python (estimator.tick), exact quartic, 1 wheel",
            f"{live['exact', 1]:.2f} µs",
            "≤ 10 µs (stretch 3)",
        ]
    )
    rows.append(["same, 4 wheels", f"{live['exact', 4]:.2f} µs", "≤ 20 µs"])
    rows.append(["κ_ss step (estimator.tick)", f"{live['kappa_ss', 1]:.2f} µs", "≤ 3 µs"])
    rows.append(
        [
            "live step, exact quartic, integrator rk4, 1 wheel (closed_form: the first row)",
            f"{live['rk4', 1]:.2f} µs: {live['rk4', 1] / live['exact', 1]:.2f}× closed_form",
            "≤ 10 µs",
        ]
    )
    inputs = {"drive": drive(duration), "braking loop": braking_loop(duration)}
    series = {
        (m, name): series_s({"model": m}, inputs[name], 1 if quick else 3)
        for m in ("exact", "kappa", "kappa_ss")
        for name in inputs
    }
    series.update(
        {("rk4", name): series_s(RK4, inputs[name], 1 if quick else 3) for name in inputs}
    )
    rows.append(
        [
            "integrator rk4 / closed_form, series in process (model.run, 60 s, exact quartic)",
            "; ".join(
                f"{name} {series['rk4', name]:.3f} s / {series['exact', name]:.3f} s CPU = "
                f"{series['rk4', name] / series['exact', name]:.2f}"
                for name in inputs
            ),
            "(reported)",
        ]
    )
    rows.append(
        [
            "exact / κ_ss cost, series in process (model.run, 60 s)",
            "; ".join(
                f"{name} {series['exact', name] / series['kappa_ss', name]:.2f}" for name in inputs
            ),
            "≤ 3 (stretch 2)",
        ]
    )
    for name in inputs:
        cpu = simulate_s(inputs[name], 1 if quick else 3)
        rows.append(
            [
                f"lugre_tire_ros.simulate, exact quartic, 60 s at 1 kHz, {name}",
                f"{cpu:.3f} s CPU: {duration / cpu:.0f}× real time",
                "≥ 1000× (stretch 3000×)",
            ]
        )
    slower = [
        f"{m} {path} {ratio:.2f}"
        for m in ("kappa", "kappa_ss")
        for path, ratio in [("live", live[m, 1] / live["exact", 1])]
        + [(f"series {name}", series[m, name] / series["exact", name]) for name in inputs]
    ]
    rows.append(["approximate / exact cost (live tick; series)", "; ".join(slower), "never > 1"])
    worst = worst_steps(10 if quick else 40, 200)
    rows.append(
        [
            "worst step over the schema's ranges (simulate, 200 steps of each draw; "
            "sub-steps or pieces)",
            "; ".join(f"{m} {us:.1f} µs ({count})" for m, (us, count) in worst.items()),
            "≤ 20 µs",
        ]
    )
    with tempfile.TemporaryDirectory(prefix="lugre_tire_targets_") as tmp:
        csv_in = Path(tmp, "in.csv")
        t, omega, vx, vy = inputs["drive"]
        with csv_in.open("w") as handle:
            handle.write("t,omega,vx,vy\n")
            np.savetxt(handle, np.column_stack([t, omega, vx, vy]), delimiter=",", fmt="%.17g")
        wall = child_wall_s(
            ["simulate", "--input", str(csv_in), "--output", str(Path(tmp, "out.csv"))],
            1 if quick else 3,
        )
        rows.append(
            [
                "`simulate` verb, 60 s CSV (drive), whole process",
                f"{wall:.2f} s wall: {duration / wall:.0f}×",
                "≥ 200×",
            ]
        )
        notes = [
            breakdown_note(
                "simulate",
                startup_s(
                    "lugre_tire_ros.cli, lugre_tire_ros.api.simulate, lugre_tire_ros.api.tables", 3
                ),
                simulate_phases(csv_in, Path(tmp, "out.csv")),
            )
        ]
        bag = make_bag(Path(tmp), duration)
        wall = child_wall_s(
            ["replay", str(bag), "-o", str(Path(tmp, "out.mcap"))], 1 if quick else 3
        )
        rows.append(
            [
                "`replay`, 60 s bag of 1 kHz inputs (braking loop), whole process",
                f"{wall:.2f} s wall: {duration / wall:.0f}×",
                "≥ 200×",
            ]
        )
        notes.append(
            breakdown_note(
                "replay",
                startup_s("lugre_tire_ros.cli, lugre_tire_ros.api.replay", 3),
                replay_phases(bag, Path(tmp, "out.mcap")),
            )
        )
    table.notes += [
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores while measuring "
        "(shared machine): figures are best-of-N CPU time, or wall time of a whole "
        "child process.",
        "live: estimator.tick() on the drive excitation, new wheel speeds every 4th step; "
        "series: model.run of 60 s at 1 kHz, one tire, from steady state; drive: 20 m/s, slip "
        "±3 % at 0.5 Hz, slip angle ±2° at 0.3 Hz; braking loop: lock-and-release + 4° braking "
        "ramp, looped (the wheel locks every 3.5 s).",
        "worst step: benchmarks.ranges' draws (seed 26, 40 per model, 10 with --quick) of every "
        "tire parameter over its schema range at 1 kHz, inputs drawn each step within the "
        "node's checks; CPU per step of the run, set-up excluded. κ and κ_ss sub-step |omega r| "
        "/ L, which reaches 3e6 1/s at the ranges' corners.",
        "node rows (CPU, delivery, latency): `--only node`; memory rows: `--only memory`.",
        *notes,
    ]
    return table
