"""Input and output tables of `simulate`: CSV with a header row, checked with one-line errors.

Inputs t,omega,vx,vy[,normal_force] (one tire, or the four wheels' columns), outputs t,fx,fy,mz
per step; the same reader serves `fit`'s CSV logs.
Guides: doc/offline.md, doc/inputs.md (files).
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core import COLUMN_LIMITS, ColumnProblem, column_problem, steps_problem
from ..errors import UserError, output_path_problem
from ..estimator import NS

REQUIRED = ("t", "omega", "vx", "vy")
OPTIONAL = ("normal_force",)
#: Four-tire tables name every input column per wheel: omega_fl, vx_fl, ..., vy_rr.
WHEELS = ("fl", "fr", "rl", "rr")


#: One cell of a CSV line as written, quotes kept (a quoted cell may hold commas).
_RAW_CELL = re.compile(r'(?:^|(?<=,))("(?:[^"]|"")*"|[^,]*)')


def _per_wheel(names):
    return tuple(f"{name}_{wheel}" for name in names for wheel in WHEELS)


@dataclass(frozen=True)
class InputTable:
    """Time-ordered wheel inputs: t (s), omega (rad/s), vx, vy (m/s), normal_force (N) or None;
    each (T,) for one tire or (T, 4) for four (WHEELS order); extra: the further columns asked
    for that the table has (one-tire tables), by name, each (T,)."""

    t: np.ndarray
    omega: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    normal_force: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def stamps_ns(self, rate_hz: float) -> np.ndarray:
        """t in integer nanoseconds (T,), for the estimator; raises UserError if stepping it at
        rate_hz would take more than core.MAX_STEPS steps."""
        problem = steps_problem(float(self.t[0]), float(self.t[-1]), rate_hz)
        if problem:
            raise UserError(problem)
        return np.round(self.t * NS).astype(np.int64)

    def problem(self) -> ColumnProblem | None:
        """The first value of an input column that fails the node's checks (core.COLUMN_LIMITS),
        named by its column, else None."""
        for name in COLUMN_LIMITS:
            values = getattr(self, name)
            found = None if values is None else column_problem(name, values)
            if found:
                return found
        return None


def read_inputs(path: str | Path, extra: tuple[str, ...] = ()) -> InputTable:
    """Read IN.csv (and of the columns named in extra those it has); raises UserError naming the
    file, row and column of the first problem."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    data = path.read_bytes()
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark is no part of the header
    except UnicodeDecodeError as exc:
        raise UserError(
            f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
    parsed = _parse_plain(path, text, extra)
    if parsed is None:
        lines = [line for line in text.splitlines() if line.strip(" ,\t")]
        if not lines:
            raise UserError(f"{path}: empty file (expected a header row {','.join(REQUIRED)})")
        header = [h.strip() for h in next(csv.reader(lines[:1]))]
        four, wanted = _columns(path, header, extra)
        if len(lines) < 2:
            raise UserError(f"{path}: no data rows")
        index = {name: header.index(name) for name in wanted}
        for r, line in enumerate(lines[1:], start=2):
            cells = _RAW_CELL.findall(line) if '"' in line else ()
            quoted = next(
                (
                    name
                    for name in wanted
                    if index[name] < len(cells) and cells[index[name]].strip()[:1] == '"'
                ),
                None,
            )
            if quoted:
                raise UserError(
                    f"{path}: row {r}, column {quoted}: a quoted cell; write numbers unquoted"
                )
        data = _parse_checked(path, list(csv.reader(lines[1:])), len(header), wanted, index)
    else:
        four, wanted, data = parsed
    t = data[:, 0]
    bad = np.nonzero(np.diff(t) <= 0.0)[0]
    if len(bad):
        raise UserError(
            f"{path}: row {bad[0] + 3}: t = {t[bad[0] + 1]!r} is not after the previous row's "
            f"{t[bad[0]]!r} (t must increase)"
        )
    width = len(WHEELS) if four else 1
    extras = {name: data[:, wanted.index(name)] for name in extra if name in wanted}
    inputs = len(wanted) - len(extras)
    columns = [
        data[:, 1 + k * width : 1 + (k + 1) * width]
        for k in range(4 if inputs > 1 + 3 * width else 3)
    ]
    columns = [c if four else c[:, 0] for c in columns]
    table = InputTable(
        t, columns[0], columns[1], columns[2], columns[3] if len(columns) == 4 else None, extras
    )
    problem = table.problem()
    if problem:
        raise UserError(f"{path}: row {problem.row + 2}: {problem.reason}")
    return table


def _columns(path, header: list[str], extra: tuple[str, ...] = ()) -> tuple[bool, list[str]]:
    """(four-tire table?, the columns read, in order: inputs, then those of extra it has); raises
    UserError naming missing ones."""
    four = "omega" not in header and any(h.startswith("omega_") for h in header)
    required = ("t",) + _per_wheel(REQUIRED[1:]) if four else REQUIRED
    optional = _per_wheel(OPTIONAL) if four else OPTIONAL
    repeated = sorted({name for name in header if header.count(name) > 1})
    if repeated:
        raise UserError(f"{path}: column(s) {', '.join(repeated)} more than once in the header")
    missing = [c for c in required if c not in header]
    if missing:
        raise UserError(
            f"{path}: missing column(s) {', '.join(missing)} (header has {', '.join(header)})"
        )
    return four, list(required) + [c for c in optional if c in header] + [
        c for c in extra if c in header
    ]


def _parse_plain(path, text: str, extra: tuple[str, ...] = ()):
    """(four, wanted, data) read at once when the header is the first line and every other
    non-blank line is len(header) plain finite numbers; else None (then cell by cell, for the
    message that names the first bad cell)."""
    header_end = text.find("\n")
    first_line = text[:header_end].rstrip("\r") if header_end >= 0 else text
    if not first_line.strip() or '"' in first_line or header_end < 0:
        return None
    header = [h.strip() for h in first_line.split(",")]
    if not any(header) or not text[header_end + 1 :].strip():  # a blank first row, or no data
        return None
    four, wanted = _columns(path, header, extra)
    try:
        values = np.loadtxt(
            io.StringIO(text[header_end + 1 :]), delimiter=",", comments=None, ndmin=2, dtype=float
        )
    except ValueError:
        return None
    if not values.shape[0] or values.shape[1] != len(header):
        return None
    values = values[:, [header.index(name) for name in wanted]]
    return (four, wanted, values) if np.all(np.isfinite(values)) else None


def _parse_checked(path, rows, width: int, wanted, index) -> np.ndarray:
    """Cell by cell, for the message that names the row and column of the first bad cell; every row
    has width (the header's) fields."""
    data = np.empty((len(rows), len(wanted)))
    for r, row in enumerate(rows, start=2):
        if len(row) != width:
            raise UserError(f"{path}: row {r}: {len(row)} fields, the header has {width}")
        for c, name in enumerate(wanted):
            try:
                value = float(row[index[name]])
            except (ValueError, IndexError):
                cell = row[index[name]] if index[name] < len(row) else ""
                raise UserError(
                    f"{path}: row {r}, column {name}: not a number ({cell!r})"
                ) from None
            if not math.isfinite(value):
                raise UserError(f"{path}: row {r}, column {name}: not finite ({value})")
            data[r - 2, c] = value
    return data


@contextlib.contextmanager
def atomic_text(path: str | Path):
    """A text file written under a temporary name beside path (created as open() creates any file:
    the umask's mode) and renamed to path when the block ends without an error, removed otherwise.
    UserError, and nothing written, for a path no file can be written at (output_path_problem)."""
    problem = output_path_problem(path)
    if problem:
        raise UserError(f"{os.fspath(path)}: {problem}")
    path = Path(path)
    temporary = path.parent / f".{path.name}.{os.getpid()}.{os.urandom(4).hex()}.part"
    try:
        handle = temporary.open("x", newline="")
    except OSError as exc:
        raise UserError(f"{path}: cannot create ({exc.strerror})") from None
    try:
        yield handle
        handle.close()
        os.replace(temporary, path)
    except BaseException as exc:
        handle.close()
        temporary.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise UserError(f"{path}: cannot write ({exc.strerror})") from None
        raise


def write_atomically(path: str | Path, write) -> None:
    """write(handle) into path by atomic_text."""
    with atomic_text(path) as handle:
        write(handle)


class ForcesCsv:
    """OUT.csv written as it goes, which appears at path only once closed without an error (a
    context manager; atomic_text): header t,fx,fy,mz and one row per step, or
    t,fx_<name>,fy_<name>,mz_<name>,... for forces of several names (default the four wheels), then
    the extra columns by name."""

    def __init__(
        self, path: str | Path, names=WHEELS, per_name: bool = False, extra: tuple[str, ...] = ()
    ):
        self.path = Path(path)
        self._file = atomic_text(path)
        self._handle = self._file.__enter__()
        columns = (
            [f"{name}_{label}" for label in names for name in ("fx", "fy", "mz")]
            if per_name
            else ["fx", "fy", "mz"]
        )
        self._handle.write(",".join(["t", *columns, *extra]) + "\n")

    def write(self, t: np.ndarray, forces: np.ndarray, *extra: np.ndarray) -> None:
        """Rows of t (T,) s and forces (T, 3), or (T, m, 3) for the m names, and the
        extra columns (T,)."""
        table = np.column_stack(
            [t, forces.reshape(len(forces), int(np.prod(forces.shape[1:]))), *extra]
        )
        row = ",".join(["%.17g"] * table.shape[1]) + "\n"
        self._handle.write((row * len(table)) % tuple(table.ravel().tolist()))

    def __enter__(self) -> ForcesCsv:
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        self._file.__exit__(exc_type, exc, traceback)


def write_forces(
    path: str | Path,
    t: np.ndarray,
    forces: np.ndarray,
    names=WHEELS,
    extra: dict[str, np.ndarray] | None = None,
) -> None:
    """OUT.csv (ForcesCsv) of forces (T, 3), or (T, m, 3) for the m names, then the extra columns
    (T,) by name."""
    extra = extra or {}
    with ForcesCsv(path, names, per_name=forces.ndim == 3, extra=tuple(extra)) as table:
        table.write(t, forces, *extra.values())
