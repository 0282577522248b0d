"""The verbs of `lugre-tire` (one module each), and the options they share."""
from __future__ import annotations

import argparse


def add_threads_argument(parser) -> None:
    """--threads N of the verbs that run the exact model's offline path (simulate, replay)."""
    def count(text: str) -> int:
        if not text.isdigit() or int(text) < 1:
            raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
        return int(text)

    parser.add_argument("--threads", type=count, metavar="N",
                        help="threads of the exact model's offline path (default: the cores, at most 4; "
                             "the result does not depend on it)")


def apply_threads(args) -> None:
    if args.threads is not None:
        from ..model import offline
        offline.THREADS = args.threads
