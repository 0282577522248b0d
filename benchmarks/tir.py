"""`python -m benchmarks --only tir`: the time of `lugre-tire fit TIRE.tir` (issue 25's
target: <= 10 s) and its RMS differences from the Magic Formula, one row per .tir file found.

The files are those of LUGRE_TIRE_TIR_DIR, else of shared/data/tir beside the checkout (where the
tests read the Project Chrono files); none found: one row saying so.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from lugre_tire_ros import params as schema

from .friction import _cpu_with_children
from .tables import Table

#: Where the .tir files are looked for without LUGRE_TIRE_TIR_DIR.
SHARED_TIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "tir"


def tir_files() -> list[Path]:
    folder = Path(os.environ.get("LUGRE_TIRE_TIR_DIR") or SHARED_TIR)
    return sorted(folder.glob("*.tir")) if folder.is_dir() else []


def tir_table() -> Table:
    """Per file: wall and CPU time (the Jacobian's worker processes included) of the fit in
    process at FNOMIN and LONGVL with the default free set, its model runs and the RMS
    differences (% of peak) at api.fit_tir.OPERATING_FACTORS of FNOMIN and LONGVL (--quick or
    not: one fit takes seconds)."""
    from lugre_tire_ros.api.fit_tir import run_tir_fit

    table = Table(
        "tir",
        "Fit of a Magic Formula tire (issue 25 target: <= 10 s)",
        [
            "file",
            "format",
            "fit_wall_s",
            "fit_cpu_s",
            "model_runs",
            "load_factor",
            "speed_factor",
            "rms_fx_pct",
            "rms_fy_pct",
            "rms_mz_pct",
            "combined_rms_fx_pct",
            "combined_rms_fy_pct",
            "combined_rms_mz_pct",
        ],
    )
    files = tir_files()
    with tempfile.TemporaryDirectory(prefix="lugre_tire_tir_") as tmp:
        for path in files:
            wall, cpu = time.perf_counter(), _cpu_with_children()
            fitted = run_tir_fit(str(path), schema.defaults(), None, str(Path(tmp, "FITTED.yaml")))
            wall, cpu = time.perf_counter() - wall, _cpu_with_children() - cpu
            for row in fitted.deviations:
                combined = list(row.combined) if row.combined is not None else ["", "", ""]
                table.rows.append(
                    [
                        path.name,
                        fitted.tire.format,
                        wall,
                        cpu,
                        fitted.result.evaluations,
                        row.load_factor,
                        row.speed_factor,
                        *row.pure,
                        *combined,
                    ]
                )
    if not files:
        table.rows.append(
            [
                "no .tir files (set LUGRE_TIRE_TIR_DIR, or put them in shared/data/tir beside the "
                "checkout)"
            ]
            + [""] * (len(table.columns) - 1)
        )
    table.notes += [
        "fit: `lugre-tire fit TIRE.tir` in process, default free set (sigma0 per axis, mu_k, "
        "mu_s, stribeck_velocity), at FNOMIN and LONGVL, |kappa| <= 0.3 and |alpha| <= 12 deg; "
        "the times repeat on every row of a file",
        "rms_*_pct: RMS difference of the fitted model's steady state from the MF, % of the "
        "MF's peak, at load_factor x FNOMIN and speed_factor x LONGVL (combined: a 13 x 9 "
        "kappa-alpha grid, where the file has the coefficients)",
    ]
    return table
