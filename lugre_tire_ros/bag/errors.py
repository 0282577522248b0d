"""The one exception type of the bag layer.

BagError names the bag and says what is wrong with it in one line; the CLI prints it and exits
with status 2.
Guide: doc/inputs.md (files).
"""

from __future__ import annotations

import os


class BagError(Exception):
    """A problem with a bag file the user gave us, as a one-line "FILE: problem" message."""

    def __init__(self, path: str | os.PathLike, problem: str):
        self.path = os.fspath(path)
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{self.path}: {self.problem}")
