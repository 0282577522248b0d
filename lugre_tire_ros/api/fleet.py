"""Replay many bags on Dask (`lugre-tire replay-many`): which bags, which outputs, which are up to
date, one Dask task per bag, progress, the summary table and DIR/index.csv.

Each task replays one bag in a worker process through `replay_bag`, the single call of the
one-bag replay (api.replay), so every output is what `replay` writes for that bag alone. Outputs
appear under their final names only complete (written to a temporary name, then renamed); a bag
is up to date when all its outputs exist and are newer than the bag and the parameter file.
dask.distributed is imported only when there are bags to replay.
Guide: doc/fleet.md.
"""

from __future__ import annotations

import contextlib
import csv
import glob
import logging
import os
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError

OK, UP_TO_DATE, FAILED = "ok", "up to date", "failed"
#: Columns of the summary table and of DIR/index.csv.
COLUMNS = ("bag", "status", "steps", "bag_s", "wall_s", "input", "error")
INDEX = "index.csv"
#: MCAP's magic, which ends every complete MCAP file.
MCAP_MAGIC = b"\x89MCAP0\r\n"
#: s to wait for an existing scheduler to answer.
CONNECT_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class BagJob:
    """One input bag (a .mcap file or bag directory, absolute) and its outputs in the out dir."""

    name: str  # the outputs' stem: the file's name without .mcap, or the directory's
    source: Path
    bag: Path  # DIR/<name>.mcap
    table: Path | None  # DIR/<name>.csv (--csv), else None

    @property
    def outputs(self) -> list[Path]:
        return [path for path in (self.bag, self.table) if path is not None]


@dataclass(frozen=True)
class BagOutcome:
    """What became of one bag: steps and bag_s (bag time covered, s) as replay reported them,
    wall_s the replay's wall time (s); None where unknown (a failure, an up-to-date bag without
    an earlier index row)."""

    name: str
    source: Path
    status: str  # OK, UP_TO_DATE or FAILED
    steps: int | None = None
    bag_s: float | None = None
    wall_s: float | None = None
    error: str = ""  # one line: why FAILED (without the bag's path in front), or OK's warnings

    def row(self) -> list[str]:
        """The outcome's cells in COLUMNS order."""
        figures = [
            ("" if value is None else form % value)
            for value, form in ((self.steps, "%d"), (self.bag_s, "%.3f"), (self.wall_s, "%.3f"))
        ]
        return [self.name, self.status, *figures, str(self.source), self.error]


@dataclass
class Progress:
    """Bags replayed so far of total, failures among them, bag time they covered (s) and wall
    time since the first was handed to Dask (s)."""

    total: int
    done: int = 0
    failed: int = 0
    simulated_s: float = 0.0
    wall_s: float = 0.0

    @property
    def simulated_hours_per_wall_hour(self) -> float:
        return self.simulated_s / self.wall_s if self.wall_s > 0 else 0.0

    def add(self, outcome: BagOutcome, wall_s: float) -> None:
        self.done += 1
        self.failed += outcome.status == FAILED
        self.simulated_s += outcome.bag_s or 0.0
        self.wall_s = wall_s


def input_bags(specs: Iterable[str], out_dir: str | os.PathLike) -> list[Path]:
    """The bags that INPUTS name (bag files, bag directories, glob patterns; ** spans directories),
    absolute, in the order given, each once; a pattern's matches in out_dir (earlier outputs) left
    out. UserError for an input that does not exist or a pattern matching nothing."""
    out_dir = Path(out_dir).resolve()
    found: dict[Path, None] = {}
    for spec in specs:
        if glob.has_magic(spec):
            every = sorted(glob.glob(os.path.expanduser(spec), recursive=True))
            matches = [
                Path(match) for match in every if out_dir not in Path(match).resolve().parents
            ]
            if not matches:
                raise UserError(
                    f"{spec}: matches no file" + (f" outside --out-dir {out_dir}" if every else "")
                )
        elif Path(spec).expanduser().exists():
            matches = [Path(spec).expanduser()]
        else:
            raise UserError(f"{spec}: no such file or directory")
        found.update((path.resolve(), None) for path in matches)
    return list(found)


def plan(sources: list[Path], out_dir: str | os.PathLike, csv_too: bool) -> list[BagJob]:
    """One job per bag with its outputs in out_dir; UserError when two bags would give the
    same output name or an output would overwrite an input."""
    out_dir = Path(out_dir).resolve()
    jobs: dict[str, BagJob] = {}
    for source in sources:
        name = (
            source.name[: -len(".mcap")]
            if source.is_file() and source.name.endswith(".mcap")
            else source.name
        )
        if name in jobs:
            raise UserError(
                f"{source} and {jobs[name].source} would both be written to "
                f"{out_dir / name}.mcap; give bags of distinct names"
            )
        job = BagJob(
            name, source, out_dir / f"{name}.mcap", out_dir / f"{name}.csv" if csv_too else None
        )
        for output in job.outputs:
            if output == source or source in output.parents:
                raise UserError(f"{output}: is the input bag; give another --out-dir")
        jobs[name] = job
    return list(jobs.values())


def modified(path: Path) -> float:
    """Last modification time (s since the epoch) of a file, or of a directory and its entries."""
    times = [path.stat().st_mtime]
    if path.is_dir():
        times += [entry.stat().st_mtime for entry in os.scandir(path)]
    return max(times)


def up_to_date(job: BagJob, not_before: float) -> bool:
    """Whether every output of job exists, is complete and was written after not_before
    (s since the epoch) and after the bag itself."""
    try:
        written = min(path.stat().st_mtime for path in job.outputs)
        newer = written > max(not_before, modified(job.source))
        with job.bag.open("rb") as stream:
            stream.seek(-len(MCAP_MAGIC), os.SEEK_END)
            return newer and stream.read() == MCAP_MAGIC
    except OSError:
        return False


def replay_bag(source: Path, params: dict, remaps: dict[str, str], bag: Path, table: Path | None):
    """Replay one bag to its outputs exactly as `lugre-tire replay SOURCE -o BAG [--csv TABLE]`
    does; returns api.replay's ReplayResult. The one call of the single-bag replay."""
    from .replay import replay

    return replay(source, params, bag, remaps, csv=table, keep_forces=False)


def one_line(exc: BaseException) -> str:
    """An exception as one line: its message for the errors a bag or a file can cause, with its
    type name for anything else."""
    from ..bag import BagError

    text = (
        str(exc)
        if isinstance(exc, (UserError, BagError, OSError))
        else f"{type(exc).__name__}: {exc}"
    )
    return " ".join(text.split())


def replay_job(job: BagJob, params: dict, remaps: dict[str, str], not_before: float) -> BagOutcome:
    """The Dask task of one bag (runs in a worker). A bag up to date since not_before is left
    as it is: so a task retried after its worker died once its outputs were in place writes
    nothing twice. Any error is this bag's outcome, never the run's."""
    if up_to_date(job, not_before):
        return BagOutcome(job.name, job.source, UP_TO_DATE)
    began = time.perf_counter()
    try:
        result = replay_bag(job.source, params, remaps, job.bag, job.table)
    except Exception as exc:  # noqa: BLE001 - one bag's failure is its line in the summary
        error = one_line(exc).removeprefix(f"{job.source}: ")
        return BagOutcome(
            job.name, job.source, FAILED, wall_s=time.perf_counter() - began, error=error
        )
    warnings = "; ".join("warning: " + " ".join(text.split()) for text in result.warnings)
    return BagOutcome(
        job.name,
        job.source,
        OK,
        result.steps,
        result.duration,
        time.perf_counter() - began,
        warnings,
    )


def local_workers() -> int:
    """One worker process per core this process may run on."""
    return (
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator:
    """A dask.distributed Client of the scheduler at address `scheduler`, else of a LocalCluster
    of `workers` single-threaded worker processes (default local_workers()), closed on exit."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise UserError(
            "replay-many runs on dask.distributed, which is not installed: "
            "pip install 'lugre_tire_ros[fleet]' (or apt install python3-distributed)"
        ) from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise UserError(f"--scheduler {scheduler}: cannot connect ({one_line(exc)})") from None
        with client:
            yield client
        return
    import dask

    # Dask gives worker processes MALLOC_TRIM_THRESHOLD_=65536, which stops glibc from moving its
    # mmap threshold up: every large NumPy temporary of the model is then mapped and unmapped (a
    # 60 s bag's replay: 4.5x the page faults, 1.6x the CPU time). Unset for these workers.
    with (
        dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}),
        LocalCluster(
            n_workers=workers or local_workers(),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def replay_many(
    jobs: list[BagJob],
    params: dict,
    remaps: dict[str, str],
    not_before: float,
    client,
    progress: Callable[[Progress, BagOutcome], None] | None = None,
) -> list[BagOutcome]:
    """Replay jobs as tasks on the Dask client's cluster; outcomes in the order of jobs.

    A task whose worker dies is run again on another (Dask reschedules it); one whose workers
    died distributed.scheduler.allowed-failures times is that bag's failure.
    progress(progress, outcome) is called as each bag finishes.
    """
    from dask.distributed import as_completed

    # keys are the cluster's: distinct from those of any other run on it
    run = uuid.uuid4().hex[:8]
    began = time.perf_counter()
    futures = {
        client.submit(
            replay_job, job, params, remaps, not_before, key=f"replay-{job.name}-{run}"
        ): job
        for job in jobs
    }
    outcomes: dict[str, BagOutcome] = {}
    state = Progress(len(jobs))
    for future in as_completed(futures):
        job = futures[future]
        try:
            outcome = future.result()
        except Exception as exc:  # noqa: BLE001 - the task itself catches all but its workers' deaths
            outcome = BagOutcome(
                job.name, job.source, FAILED, error=f"worker lost: {one_line(exc)}"
            )
        outcomes[job.name] = outcome
        state.add(outcome, time.perf_counter() - began)
        if progress is not None:
            progress(state, outcome)
    return [outcomes[job.name] for job in jobs]


def remove_temporaries(jobs: list[BagJob]) -> None:
    """Delete what writers of these outputs left under temporary names (.NAME.*.part beside
    each output) when their process was killed; call once no task of them runs."""
    for job in jobs:
        for output in job.outputs:
            for temporary in output.parent.glob(f".{glob.escape(output.name)}.*.part"):
                temporary.unlink(missing_ok=True)


def previous_outcomes(out_dir: str | os.PathLike) -> dict[str, dict[str, str]]:
    """{bag: row} of DIR/index.csv as an earlier run wrote it ({} without one)."""
    try:
        with (Path(out_dir) / INDEX).open(newline="") as handle:
            return {row["bag"]: row for row in csv.DictReader(handle) if row.get("bag")}
    except (OSError, csv.Error, UnicodeDecodeError):
        return {}


def kept(job: BagJob, previous: dict[str, dict[str, str]]) -> BagOutcome:
    """The outcome of an up-to-date bag, with the figures (and warnings) of its row in
    the earlier index."""
    row = previous.get(job.name, {})
    if row.get("status") not in (OK, UP_TO_DATE) or row.get("input") != str(job.source):
        return BagOutcome(job.name, job.source, UP_TO_DATE)
    try:
        figures = [
            None if not row[column] else kind(row[column])
            for column, kind in (("steps", int), ("bag_s", float), ("wall_s", float))
        ]
    except (KeyError, ValueError):
        return BagOutcome(job.name, job.source, UP_TO_DATE)
    return BagOutcome(job.name, job.source, UP_TO_DATE, *figures, row.get("error") or "")


def bag_count(count: int) -> str:
    """ "1 bag", "2 bags"."""
    return f"{count} bag" + ("" if count == 1 else "s")


def summary_table(outcomes: list[BagOutcome]) -> str:
    """The outcomes as an aligned text table (COLUMNS) and a totals line."""
    rows = [list(COLUMNS)] + [outcome.row() for outcome in outcomes]
    widths = [max(len(row[k]) for row in rows) for k in range(len(COLUMNS))]
    lines = [
        "  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip() for row in rows
    ]
    counts = {
        status: sum(o.status == status for o in outcomes) for status in (OK, UP_TO_DATE, FAILED)
    }
    hours = sum(o.bag_s or 0.0 for o in outcomes if o.status == OK) / 3600.0
    lines.append(
        f"{bag_count(len(outcomes))}: {counts[OK]} replayed ({hours:.4g} h of bag time), "
        f"{counts[UP_TO_DATE]} up to date, {counts[FAILED]} failed"
    )
    return "\n".join(lines)


def write_index(out_dir: str | os.PathLike, outcomes: list[BagOutcome]) -> Path:
    """DIR/index.csv: the summary table's rows (COLUMNS), written by tables.atomic_text (a
    temporary name, then renamed into place); returns its path."""
    from .tables import atomic_text

    path = Path(out_dir) / INDEX
    with atomic_text(path) as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        writer.writerows(outcome.row() for outcome in outcomes)
    return path
