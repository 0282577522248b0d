"""The `fleet` section of the benchmarks (`python -m benchmarks`): `replay-many` on 1 and 2
local Dask workers against a plain loop of the single-bag replay in this process, and what that
implies for a cluster."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

from lugre_tire_ros import params as schema

from .tables import Table

#: The issue's workload: bags of BAG_S seconds of 1 kHz input, BAGS of them
#: (quick: fewer, shorter).
BAGS, BAG_S = 20, 60.0
QUICK_BAGS, QUICK_BAG_S = 4, 5.0
#: The paper estimate: bag hours to replay, nodes, worker processes per node (cores, as here).
FLEET_HOURS, NODES, CORES_PER_NODE = 10_000.0, 100, 2


def _import_replay() -> None:
    """Import the replay's modules (in a worker, or before the plain loop)."""
    from lugre_tire_ros import bag  # noqa: F401
    from lugre_tire_ros.api import replay  # noqa: F401


def fleet_table(make_bag, directory: Path, quick: bool = False) -> Table:
    """Wall time of replaying the same bags in a plain loop, on a LocalCluster of 1 worker and of
    2; make_bag(directory, seconds) writes one input bag (copied to give the others)."""
    from lugre_tire_ros.api import fleet

    count, seconds = (QUICK_BAGS, QUICK_BAG_S) if quick else (BAGS, BAG_S)
    inputs = directory / "fleet_inputs"
    inputs.mkdir()
    first = make_bag(inputs, seconds)
    sources = [first] + [
        shutil.copyfile(first, inputs / f"bag_{k:02d}.mcap") for k in range(1, count)
    ]
    params = schema.defaults()
    table = Table(
        "fleet",
        f"replay-many: {count} bags of {seconds:g} s at 1 kHz, exact quartic",
        [
            "run",
            "workers",
            "bags",
            "start_up_s",
            "wall_s",
            "wall_s_per_bag",
            "cpu_s_per_bag",
            "idle_worker_s_per_bag",
            "simulated_h_per_wall_h",
            "speedup_vs_1_worker",
            "load_1min_before",
            "load_1min_after",
        ],
    )

    def loop() -> tuple[float, float, float, float]:
        """(start-up s, wall s, CPU s, worker s not replaying) of the plain loop."""
        out_dir = directory / "fleet_loop"
        out_dir.mkdir()
        _import_replay()
        wall, cpu = time.perf_counter(), time.process_time()
        for source in sources:
            fleet.replay_bag(source, params, {}, out_dir / f"{source.stem}.mcap", None)
        return 0.0, time.perf_counter() - wall, time.process_time() - cpu, 0.0

    def on_dask(workers: int) -> tuple[float, float, float, float]:
        """(start-up s, wall s, CPU s, worker s not replaying) of replay-many on a LocalCluster;
        CPU of the workers and of this process (the client and the scheduler)."""
        out_dir = directory / f"fleet_{workers}"
        out_dir.mkdir()
        began = time.perf_counter()
        with fleet.dask_client(workers=workers) as client:
            client.run(_import_replay)  # the workers' one-time imports: start-up, not a bag's cost
            worker_cpu = client.run(time.process_time)
            started, cpu = time.perf_counter(), time.process_time()
            outcomes = fleet.replay_many(
                fleet.plan(sources, out_dir, csv_too=False), params, {}, 0.0, client
            )
            wall, cpu = time.perf_counter() - started, time.process_time() - cpu
            cpu += sum(
                now - worker_cpu[address] for address, now in client.run(time.process_time).items()
            )
        failed = [o for o in outcomes if o.status != fleet.OK]
        if failed:
            raise RuntimeError(f"fleet benchmark: {failed[0].name}: {failed[0].error}")
        return started - began, wall, cpu, workers * wall - sum(o.wall_s for o in outcomes)

    # (run, workers, (start-up s, wall s, CPU s, idle worker s), load before, load after)
    runs = []
    for run, workers, measure in (
        ("plain loop of replay, this process", 0, loop),
        ("replay-many, LocalCluster of 1", 1, lambda: on_dask(1)),
        ("replay-many, LocalCluster of 2", 2, lambda: on_dask(2)),
    ):
        before = os.getloadavg()[0]
        runs.append((run, workers, measure(), before, os.getloadavg()[0]))
    (_, loop_s, loop_cpu, _), (_, one_s, one_cpu, one_idle), (_, two_s, _, _) = (
        m for _, _, m, _, _ in runs
    )
    for run, workers, (start_s, wall_s, cpu_s, idle_s), before, after in runs:
        table.rows.append(
            [
                run,
                workers,
                count,
                start_s,
                wall_s,
                wall_s / count,
                cpu_s / count,
                idle_s / count,
                count * seconds / wall_s,
                one_s / wall_s if workers else float("nan"),
                before,
                after,
            ]
        )

    cpu_per_bag = one_cpu / count  # a bag's cost, Dask's overhead included
    bags_needed = FLEET_HOURS * 3600.0 / seconds
    cores = NODES * CORES_PER_NODE
    cluster_h = bags_needed * cpu_per_bag / cores / 3600.0
    in_mb, out_mb = (
        first.stat().st_size / 1e6,
        (directory / "fleet_loop" / f"{first.stem}.mcap").stat().st_size / 1e6,
    )
    table.notes += [
        f"speed-up of 2 workers over 1: {one_s / two_s:.2f}x wall (target >= 1.7x on 20 "
        "bags of 60 s).",
        "Dask's overhead per bag against the plain loop: "
        f"{(one_cpu - loop_cpu) / count * 1e3:.0f} ms CPU ({(one_cpu - loop_cpu) / loop_cpu:.1%} "
        f"of a bag's {loop_cpu / count:.3f} s), {(one_s - loop_s) / count * 1e3:.0f} ms wall; "
        f"the one worker was idle {one_idle / count * 1e3:.0f} ms per bag (scheduling, "
        "transfers); start-up (the cluster, the workers' imports) not included.",
        f"paper estimate: {FLEET_HOURS:g} h of bags = {bags_needed:.0f} bags of {seconds:g} s at "
        f"{cpu_per_bag:.3f} CPU s each (replay and Dask) on {NODES} nodes x {CORES_PER_NODE} "
        f"cores, one worker per core: {cluster_h:.2f} h wall ({FLEET_HOURS / cluster_h:.0f} "
        f"simulated h per wall h), {bags_needed / (cluster_h * 3600.0):.0f} tasks/s for the "
        f"scheduler; each bag reads {in_mb:.1f} MB and writes {out_mb:.1f} MB: "
        f"{bags_needed * (in_mb + out_mb) / (cluster_h * 3600.0):.0f} MB/s of shared storage.",
        "The machine is shared: the 1-minute load average (runnable processes on its 2 cores) "
        "is given before and after each run; CPU time is the figure that does not depend on it.",
    ]
    return table
