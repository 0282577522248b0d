"""The verbs of `lugre-tire` (one module each), and the output they share.

Each verb module has HELP, add_arguments(parser) and run(args) -> exit status (cli.py); the work
is in lugre_tire_ros.api. ProgressBar is the progress line of the long verbs.
Guide: doc/offline.md.
"""

from __future__ import annotations

import sys
import time


def _duration_text(seconds: float) -> str:
    minutes, secs = divmod(int(round(seconds)), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class ProgressBar:
    """``[####....] done/total messages, 0:12 elapsed, ETA 0:30`` redrawn in place on a terminal's
    stderr; the ETA extrapolates the rate since the bar was made. Call as progress(done, total)."""

    WIDTH = 40

    def __init__(self, stream=None, clock=time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.start = clock()

    def __call__(self, done: int, total: int) -> None:
        elapsed = self.clock() - self.start
        filled = self.WIDTH * min(done, total) // max(total, 1)
        if done >= total:
            timing = f"done in {_duration_text(elapsed)}"
        elif done > 0 and elapsed > 0:
            timing = (
                f"{_duration_text(elapsed)} elapsed, ETA "
                f"{_duration_text(elapsed * (total - done) / done)}"
            )
        else:
            timing = f"{_duration_text(elapsed)} elapsed"
        self.stream.write(
            f"\r[{'#' * filled}{'.' * (self.WIDTH - filled)}] {done}/{total} messages, "
            f"{timing}\x1b[K" + ("\n" if done >= total else "")
        )
        self.stream.flush()
