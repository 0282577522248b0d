"""Parameters for the command-line verbs: the shared YAML file plus overrides, with one-line
errors.

The file is a ROS 2 parameter file (`lugre_tire: ros__parameters:`), as the node reads it.
Reference: doc/parameters.md.
"""

from __future__ import annotations

from pathlib import Path

from .. import params as schema
from ..errors import UserError


def load_params(path: str | None, overrides: dict | None = None) -> dict:
    """Defaults, then the file's `lugre_tire.ros__parameters`, then overrides; all validated."""
    base = schema.defaults()
    if path:
        if not Path(path).is_file():
            raise UserError(f"{path}: no such parameter file")
        try:
            base = schema.load_file(path)
        except schema.ParameterError as exc:
            raise UserError(f"{path}: {exc}") from None
        except ValueError as exc:
            raise UserError(str(exc)) from None
    return schema.validate(overrides or {}, base=base)
