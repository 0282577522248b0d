"""The `replay-many` verb: replay many bags on Dask, one task per bag.

    lugre-tire replay-many INPUTS... --out-dir DIR [--params P.yaml] [--csv]
        [--scheduler ADDRESS] [--workers N] [--force]

Guide: doc/fleet.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HELP = (
    "replay many bags in parallel on Dask (local worker processes or a cluster): "
    "DIR/<bag>.mcap each, DIR/index.csv"
)


def _workers(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def add_arguments(parser) -> None:
    parser.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="bag files (.mcap), bag directories or glob patterns (quoted: expanded here, "
        "e.g. 'logs/**/*.mcap')",
    )
    parser.add_argument(
        "--out-dir",
        required=True,
        metavar="DIR",
        help="DIR/<bag>.mcap (and .csv) per bag, as `replay` writes them; DIR/index.csv",
    )
    parser.add_argument(
        "--params", metavar="P.yaml", help="ROS 2 parameter file (lugre_tire: ros__parameters)"
    )
    parser.add_argument(
        "--remap",
        nargs="+",
        action="extend",
        default=[],
        metavar="FROM:=TO",
        help="read an input topic under another name, e.g. /joint_states:=/robot/joint_states",
    )
    parser.add_argument(
        "--csv",
        action="store_true",
        help="also write DIR/<bag>.csv (t,fx,fy,mz, t in bag time, s)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running Dask scheduler, e.g. tcp://host:8786 (its workers must see the bags and "
        "DIR at the same paths); default: a local cluster",
    )
    parser.add_argument(
        "--workers",
        type=_workers,
        metavar="N",
        help="worker processes of the local cluster (default: one per core)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="replay every bag (default: skip those whose outputs are newer than the "
        "bag and P.yaml)",
    )


def _report(progress, outcome) -> None:
    """One line per finished bag on stderr: bags done / total, failures, simulated h per wall h."""
    reason = f" ({outcome.error})" if outcome.error else ""
    print(
        f"[{progress.done}/{progress.total}] {outcome.name}: {outcome.status}{reason} | "
        f"{progress.failed} failed | {progress.simulated_hours_per_wall_hour:.3g} simulated "
        "h per wall h",
        file=sys.stderr,
        flush=True,
    )


def run(args) -> int:
    from ..api import fleet
    from ..api.params_file import load_params
    from ..api.replay import parse_remaps
    from ..errors import UserError

    if args.scheduler is not None and args.workers is not None:
        raise UserError(
            "--workers sizes the local cluster; the cluster at --scheduler has its own workers"
        )
    remaps = parse_remaps(args.remap)
    params = load_params(args.params)
    jobs = fleet.plan(fleet.input_bags(args.inputs, args.out_dir), args.out_dir, args.csv)
    out_dir = Path(args.out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{out_dir}: cannot create ({exc.strerror})") from None
    # Outputs count as up to date when newer than their bag and than this: the parameter file,
    # or with --force the start of this run (so that only a retried task finds its outputs done).
    not_before = (
        time.time() if args.force else Path(args.params).stat().st_mtime if args.params else 0.0
    )
    previous = fleet.previous_outcomes(out_dir)
    kept = {
        job.name: fleet.kept(job, previous)
        for job in jobs
        if not args.force and fleet.up_to_date(job, not_before)
    }
    pending = [job for job in jobs if job.name not in kept]
    print(
        f"{fleet.bag_count(len(jobs))}: {len(kept)} up to date, {len(pending)} to replay",
        file=sys.stderr,
        flush=True,
    )
    replayed = {}
    if pending:
        with fleet.dask_client(args.scheduler, args.workers) as client:
            workers = len(client.scheduler_info()["workers"])
            print(
                f"Dask scheduler {client.scheduler.address}: {workers} workers"
                + ("; the bags wait for workers to join" if not workers else ""),
                file=sys.stderr,
                flush=True,
            )
            outcomes = fleet.replay_many(pending, params, remaps, not_before, client, _report)
        fleet.remove_temporaries(pending)
        replayed = {outcome.name: outcome for outcome in outcomes}
    outcomes = [kept.get(job.name) or replayed[job.name] for job in jobs]
    index = fleet.write_index(out_dir, outcomes)
    print(fleet.summary_table(outcomes))
    print(f"index: {index}")
    return 1 if any(outcome.status == fleet.FAILED for outcome in outcomes) else 0
