"""Benchmark result tables: printed as Markdown, written as CSV and Markdown with the machine."""

from __future__ import annotations

import csv
import datetime
import math
import os
import platform
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: The sections of `python -m benchmarks`, in running order.
SECTIONS = (
    "targets",
    "step",
    "accuracy",
    "replay",
    "node",
    "memory",
    "fleet",
    "friction",
    "vehicle_fit",
    "tir",
)


def machine() -> dict[str, str]:
    """Date (UTC), platform, CPU model and count, Python and NumPy versions."""
    cpu = platform.processor() or ""
    try:
        cpu = next(
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        )
    except (OSError, StopIteration):
        pass
    return {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "platform": platform.platform(),
        "cpu": f"{cpu} x {os.cpu_count()}",
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def cell(value) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


@dataclass
class Table:
    """One section's results: `name` is the file stem, `notes` go under the Markdown table."""

    name: str
    title: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def column(self, name: str) -> list:
        index = self.columns.index(name)
        return [row[index] for row in self.rows]

    def markdown(self) -> str:
        lines = [
            f"### {self.title}",
            "",
            "| " + " | ".join(self.columns) + " |",
            "|" + "|".join("---" for _ in self.columns) + "|",
        ]
        lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in self.rows]
        return "\n".join(lines + [""] + [f"- {note}" for note in self.notes])

    def write(self, directory: Path, about: dict[str, str]) -> None:
        """DIR/name.csv (the rows) and DIR/name.md (machine, table, notes)."""
        directory.mkdir(parents=True, exist_ok=True)
        with (directory / f"{self.name}.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(self.columns)
            writer.writerows([cell(v) for v in row] for row in self.rows)
        header = ", ".join(f"{key}: {value}" for key, value in about.items())
        (directory / f"{self.name}.md").write_text(f"{header}\n\n{self.markdown()}\n")

    def write_result(self, results: Path, about: dict[str, str], quick: bool = False) -> Path:
        """The table as a dated result: results/<YYYY-MM-DD>[-quick]/name.{csv,md} plus
        machine.csv, the machine's description (date, platform, CPU, Python, NumPy) as
        key,value rows. Returns the run's directory. A later run of the same day and kind
        replaces that day's table."""
        directory = result_directory(results, about, quick)
        self.write(directory, about)
        with (directory / "machine.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["key", "value"])
            writer.writerows(about.items())
        return directory


def result_directory(results: Path, about: dict[str, str], quick: bool = False) -> Path:
    """results/<the date of about>, with -quick for a --quick run (small sizes, not for the
    record)."""
    return Path(results) / (about["date"].split()[0] + ("-quick" if quick else ""))
