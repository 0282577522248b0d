"""The benchmarks' command line:

python -m benchmarks [--out DIR] [--results DIR] [--quick] [--only SECTION ...] [--memory-s S]
"""

from __future__ import annotations

import argparse
import sys

from .tables import SECTIONS

HELP = (
    "benchmark step cost, accuracy per cost, replay, the node and memory; tables as CSV + Markdown"
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=HELP)
    parser.add_argument(
        "--out",
        default="bench_output",
        metavar="DIR",
        help="output directory (default bench_output)",
    )
    parser.add_argument(
        "--results",
        metavar="DIR",
        help="also keep each table as a dated result, DIR/<date>[-quick]/SECTION.{csv,md} with "
        "DIR/<date>/machine.csv (make bench: doc/results, shown on the performance page)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="small sizes: every section in under 2 minutes"
    )
    parser.add_argument(
        "--only",
        nargs="+",
        choices=SECTIONS,
        default=SECTIONS,
        metavar="SECTION",
        help=f"sections to run, of {', '.join(SECTIONS)} (default all)",
    )
    parser.add_argument(
        "--memory-s",
        type=float,
        metavar="S",
        help="duration of each memory workload, s (default 600, 3 with --quick)",
    )
    args = parser.parse_args(argv)
    from .suite import run as run_suite

    run_suite(args.out, args.quick, tuple(args.only), args.memory_s, args.results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
