"""lugre-tire bench: a pointer to the benchmarks, which are not part of the installed package.

It says to run `make bench` (or `python -m benchmarks`) in a checkout, and exits with status 2.
Guide: doc/performance.md.
"""

from __future__ import annotations

import sys

HELP = (
    "where the benchmarks are: `make bench` (python -m benchmarks) in a checkout of the repository"
)


def add_arguments(parser) -> None:
    parser.add_argument("rest", nargs="*", help="ignored")


def run(args) -> int:
    print(
        "lugre-tire bench: the benchmarks are not installed with the package; in a checkout of "
        "the repository run `make bench` (or `python -m benchmarks --help`)",
        file=sys.stderr,
    )
    return 2
