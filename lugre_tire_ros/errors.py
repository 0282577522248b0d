"""Errors a user can cause and fix, and the check of an output path.

The CLI prints a UserError as one line on stderr and exits with status 2, never a traceback.
Guide: doc/inputs.md.
"""

import os
import stat


class UserError(Exception):
    """A problem with what the user gave us (a file, an argument, a value)."""


def output_path_problem(path) -> str | None:
    """Why no output file can be written at path (str or PathLike), else None: an empty path, one
    that exists and is not a regular file (a directory, or a device such as /dev/full, which a
    rename would replace), or one whose directory does not exist."""
    text = os.fspath(path)
    if not text:
        return "the output path is empty"
    try:
        mode = os.stat(text).st_mode
    except FileNotFoundError:
        directory = os.path.dirname(text) or "."
        return None if os.path.isdir(directory) else f"directory {directory} does not exist"
    except OSError as exc:
        return f"cannot write there ({exc.strerror})"
    if stat.S_ISDIR(mode):
        return "is a directory; give a file name"
    return None if stat.S_ISREG(mode) else "exists and is not a regular file; give a file name"
