"""`lugre-tire fit TIRE.tir`: the slip-to-input mapping's signs, the model's steady state, the
fit's acceptance on the shared files (Fx and Fy within 3 % of the MF peak in RMS at FNOMIN),
the differences it reports, the fitted file as a node parameter file, and bad input -> one
line, exit 2, no file."""

from __future__ import annotations

import csv
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from lugre_tire_ros import params as schema
from lugre_tire_ros.api import fit_tir
from lugre_tire_ros.identification.magic_formula import MagicFormula
from lugre_tire_ros.identification.tir import read_tir
from lugre_tire_ros.model import TireInputs
from tir_files import SHARED_FILES, shared, write_tir

#: Measured on the shared files (2026-12-24): the model's Mz is far from the MF's, see doc/tir.md.
MZ_RMS_ABOVE = 20.0


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lugre_tire_ros.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_slip_maps_to_inputs_with_the_signs_of_both_conventions(tmp_path):
    """kappa > 0 (traction): omega r > vx and fx > 0 in both; alpha > 0: vy > 0 and
    fy < 0, mz > 0 in both."""
    mf = MagicFormula(read_tir(write_tir(tmp_path)))
    params = schema.validate(
        {"normal_force": 4000.0, "wheel_radius": 0.3, "sigma0": [200.0, 150.0]}
    )
    kappa, alpha = np.array([0.1, -0.1, 0.0, 0.0]), np.radians([0.0, 0.0, 3.0, -3.0])
    inputs = fit_tir.slip_inputs(kappa, alpha, 20.0, 0.3, 4000.0)
    # v_rx = kappa V
    np.testing.assert_allclose(inputs.omega * 0.3 - inputs.vx, 20.0 * kappa, atol=1e-12)
    # the package's alpha
    np.testing.assert_allclose(np.arctan2(inputs.vy, inputs.vx), alpha, atol=1e-15)
    model, magic = (
        fit_tir.steady_forces(params, kappa, alpha, 20.0, 4000.0),
        mf.pure(4000.0, kappa, alpha, 20.0),
    )
    for forces in (model, magic):
        assert forces.fx[0] > 500.0 and forces.fx[1] < -500.0  # traction, braking
        assert forces.fy[2] < -500.0 and forces.fy[3] > 500.0  # sliding to its left: pushed right
        assert forces.mz[2] > 0.0 > forces.mz[3]


def test_steady_forces_are_the_model_s_steady_state(tmp_path):
    """Held for 2 s from the steady state, the model's forces do not move."""
    params = schema.validate({"normal_force": 4000.0, "wheel_radius": 0.3})
    kappa, alpha = np.array([0.05, -0.2, 0.1]), np.radians([0.0, 4.0, -8.0])
    steady = fit_tir.steady_forces(params, kappa, alpha, 20.0, 4000.0)
    inputs = fit_tir.slip_inputs(kappa, alpha, 20.0, 0.3, 4000.0)
    model = fit_tir.TireForceEstimator(params, n=3).model
    series = TireInputs(*(np.tile(values, (2000, 1)) for values in inputs))
    forces, _ = model.run(series)
    np.testing.assert_allclose(forces[-1], np.column_stack(steady), rtol=1e-7, atol=1e-6)


def rms_lines(stdout: str) -> dict[tuple[float, float], list[float]]:
    """The printed differences: (load factor, speed factor) -> [Fx, Fy, Mz, (combined Fx, Fy, Mz)]
    %."""
    rows = {}
    for line in stdout.splitlines():
        match = re.match(
            r"\s+Fz\s+\d+ N \(([\d.]+)x\),\s+V\s+[\d.]+ m/s \(([\d.]+)x\):\s+(.*)", line
        )
        if match:
            rows[float(match.group(1)), float(match.group(2))] = [
                float(x) for x in re.findall(r"(?:Fx|Fy|Mz)\s+([\d.]+)", match.group(3))
            ]
    return rows


@pytest.mark.parametrize("name", SHARED_FILES)
def test_fitted_fx_and_fy_follow_the_shared_files_within_3_percent_of_the_peak(tmp_path, name):
    path = shared(name)
    out, plot = tmp_path / "FITTED.yaml", tmp_path / "fit.png"
    result = cli("fit", str(path), "-o", str(out), "--plot", str(plot))
    assert result.returncode == 0, result.stderr
    print(result.stdout)
    tire = read_tir(path)
    fitted = schema.load_file(out)  # loads as a node parameter file
    assert fitted["normal_force"] == tire.nominal_load
    assert fitted["wheel_radius"] == pytest.approx(
        tire.rolling_radius(tire.nominal_load).value, rel=1e-12
    )
    mf = MagicFormula(tire)
    reference = fit_tir.mf_curves(mf, tire.nominal_load, tire.reference_speed)
    model = fit_tir.lugre_curves(fitted, tire.nominal_load, tire.reference_speed)
    rms = fit_tir.rms_percent(model, reference, reference)
    assert rms.fx <= 3.0 and rms.fy <= 3.0, rms
    assert rms.mz > MZ_RMS_ABOVE  # what LuGre does not follow
    printed = rms_lines(result.stdout)
    assert sorted(printed) == [(0.5, 1.0), (1.0, 0.5), (1.0, 1.0), (1.0, 2.0), (1.5, 1.0)]
    assert len(printed[1.0, 1.0]) == (6 if tire.has_combined_slip else 3)
    np.testing.assert_allclose(printed[1.0, 1.0][:3], rms, atol=0.006)  # printed with two decimals
    off = [(0.5, 1.0), (1.5, 1.0), (1.0, 0.5), (1.0, 2.0)]  # the MF's friction falls with load;
    # the fitted g(v_r) bends with speed
    assert all(max(printed[point][:2]) > 3.0 for point in off)
    for default in ("sigma0[0]", "sigma0[1]", "mu_k", "mu_s", "stribeck_velocity"):
        assert re.search(rf"^{re.escape(default)}\s", result.stdout, re.M), default
    assert 10_000 < plot.stat().st_size < 100_000


def test_fitted_file_writes_floats_as_floats_and_only_the_free_ones_change(tmp_path):
    path, out = write_tir(tmp_path), tmp_path / "FITTED.yaml"
    result = cli(
        "fit", str(path), "-o", str(out), "--free", "mu_k", "--load", "3000", "--speed", "15"
    )
    assert result.returncode == 0, result.stderr
    values = yaml.safe_load(out.read_text())["lugre_tire"]["ros__parameters"]
    floats = [
        name for name, spec in schema.SPECS.items() if spec.kind == "float" and name in values
    ]
    assert len(floats) > 20 and all(isinstance(values[name], float) for name in floats)
    fitted, defaults = schema.load_file(out), schema.defaults()
    changed = {name for name in defaults if fitted[name] != defaults[name]}
    assert changed == {"mu_k", "normal_force", "wheel_radius"}
    assert fitted["normal_force"] == 3000.0
    assert "at Fz = 3000 N, V = 15 m/s" in out.read_text() and "V = 15 m/s" in result.stdout


#: Bad input: (changes to the synthetic file, arguments, what the one line says). car.yaml: a car
#: with per-axle tires; csv: a log, not a .tir.
BAD = {
    "missing": ({"PKY1": None}, [], "needs PKY1"),
    "format": ({"FITTYP": "52"}, [], "FITTYP 52"),
    "load_high": ({}, ["--load", "8000.5"], "FZMIN..FZMAX (200..8000 N)"),
    "load_low": ({}, ["--load", "100"], "--load 100 N is outside"),
    "speed": ({}, ["--speed", "0"], "speed must be > 0"),
    "free": ({}, ["--free", "sigma0,grip"], "'grip'"),
    "log_option": ({}, ["--holdout", "0.2"], "are for a log, not a .tir"),
    "axle_free": ({}, ["--free", "front.sigma0"], "a .tir is one tire"),
    "axle_params": ({}, ["--params", "car.yaml"], "a .tir is one tire"),
    "csv_load": (None, ["--free", "mu_k", "--load", "3000"], "for a .tir input only"),
}
CAR = (
    "lugre_tire:\n"
    "  ros__parameters:\n"
    "    mode: vehicle\n"
    "    front:\n"
    "      sigma0: [300.0, 300.0]\n"
)


@pytest.mark.parametrize("case", BAD)
def test_bad_tir_input_is_one_line_exit_2_and_no_file(tmp_path, case, monkeypatch):
    changes, arguments, expected = BAD[case]
    monkeypatch.chdir(tmp_path)
    Path("car.yaml").write_text(CAR)
    if changes is None:
        path = tmp_path / "log.csv"
        path.write_text("t,omega,vx,vy,fx\n0,60,20,0,-100\n")
    else:
        path = write_tir(tmp_path, **changes)
    result = cli("fit", str(path), "-o", "FITTED.yaml", "--plot", "fit.png", *arguments)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith(
        "lugre-tire fit: error:"
    ), result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([path.name, "car.yaml"])
    assert expected in result.stderr


def test_bench_tir_section_has_a_row_per_file_and_load(tmp_path):
    """`python -m benchmarks --only tir` on a folder of one synthetic file: a row per operating
    point, figures finite (the time is printed, not judged here)."""
    folder = tmp_path / "tires"
    folder.mkdir()
    write_tir(folder)
    result = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--only", "tir", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ, LUGRE_TIRE_TIR_DIR=str(folder)),
        cwd=Path(__file__).resolve().parents[1],
    )
    assert result.returncode == 0, result.stderr
    assert "### Fit of a Magic Formula tire" in result.stdout
    with (tmp_path / "out" / "tir.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["file"], float(r["load_factor"]), float(r["speed_factor"])) for r in rows] == [
        ("tire.tir", *point) for point in fit_tir.OPERATING_FACTORS
    ]
    for row in rows:
        assert all(
            math.isfinite(float(row[k])) and float(row[k]) > 0.0
            for k in ("fit_wall_s", "model_runs", "rms_fx_pct", "rms_fy_pct", "rms_mz_pct")
        )
        assert row["combined_rms_fx_pct"] == ""  # the file has no combined slip
