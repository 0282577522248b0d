"""`python -m benchmarks --quick --only step`: the step table's rows and numbers (no timing
limits)."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.suite import MODELS

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_quick_step_table_has_every_model_path_and_batch(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--quick", "--only", "step", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    assert "### Step cost" in result.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["step.csv", "step.md"]
    assert "numpy: " in (tmp_path / "step.md").read_text()
    with (tmp_path / "step.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    keys = {(r["model"], r["path"], int(r["n"])) for r in rows}
    expected = {
        (m, path, n)
        for m in MODELS
        for n in (1, 4)
        for path in (("live",) if m.startswith("grid") else ("live", "offline"))
    }
    expected |= {("exact", "live_250hz", n) for n in (1, 4)}
    assert keys == expected and len(rows) == len(expected)
    for row in rows:
        assert (
            row["load"] == "quartic"
            and row["scenario"] == "braking_ramp_4deg"
            and row["steps"] == "30"
        )
        for column in ("cpu_us_per_step", "wall_us_per_step", "cpu_us_per_tire_step"):
            value = float(row[column])
            assert math.isfinite(value) and value > 0.0, (row, column)


def test_a_result_is_kept_by_date_with_the_machine(tmp_path):
    from benchmarks.tables import Table, machine

    about = machine()
    table = Table("step", "Step cost", ["model", "cpu_us"], [["exact", 3.7]])
    run = table.write_result(tmp_path, about)
    quick = table.write_result(tmp_path, about, quick=True)
    day = about["date"].split()[0]
    assert run == tmp_path / day and quick == tmp_path / f"{day}-quick"
    assert sorted(p.name for p in run.iterdir()) == ["machine.csv", "step.csv", "step.md"]
    with (run / "machine.csv").open(newline="") as handle:
        assert {row["key"]: row["value"] for row in csv.DictReader(handle)} == about
    assert (run / "step.csv").read_text().splitlines() == ["model,cpu_us", "exact,3.7"]
    assert (run / "step.md").read_text().startswith(f"date: {about['date']}, platform: ")
