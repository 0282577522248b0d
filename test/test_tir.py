"""The .tir reader and the steady-state Magic Formula: the formula's own identities (slopes at the
origin Kx and Ky, the shifts, the peaks D = mu Fz) on the shared Project Chrono files, ISO signs,
the scaling factors, units and formats on synthetic files, one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lugre_tire_ros.errors import UserError
from lugre_tire_ros.identification.magic_formula import MagicFormula
from lugre_tire_ros.identification.tir import read_tir
from tir_files import SHARED_FILES, shared, write_tir

H = 1e-6  # slip step of the numerical slopes


def load_terms(tire, fz):
    """(Fz0', dfz) computed here from the file's values (4.E1, 4.E2)."""
    fz0 = tire.values["FNOMIN"] * tire.value("LFZO")
    return fz0, (fz - fz0) / fz0


def fx(mf, fz, kappa):
    return mf.pure(fz, np.asarray(kappa, float), 0.0 * np.asarray(kappa, float), 16.0).fx


def fy_of_tan(mf, fz, tan_alpha):
    """Fy at slip angles of the given tangents (the lateral slip of the formula, alpha*)."""
    alpha = np.arctan(np.asarray(tan_alpha, float))
    return mf.pure(fz, 0.0 * alpha, alpha, 16.0).fy


@pytest.fixture(params=SHARED_FILES)
def chrono(request):
    return read_tir(shared(request.param))


def test_the_shared_files_are_read_as_pac2002_with_their_values(chrono):
    assert chrono.format == "PAC2002"
    expected = {
        "sedan_245_40R18_Pac02.tir": (4850.0, 0.344, 16.6, 225.0, 10125.0, None, False),
        "microbus_185_80R14_Pac02.tir": (3800.0, 0.376, 16.7, 190.0, 8550.0, 3.0, True),
    }
    name = chrono.source.rsplit("/", 1)[-1]
    load, radius, speed, low, high, version, combined = expected[name]
    assert (chrono.nominal_load, chrono.unloaded_radius, chrono.reference_speed) == (
        load,
        radius,
        speed,
    )
    assert tuple(chrono.load_range) == (low, high)
    assert chrono.file_version == version and chrono.has_combined_slip is combined


#: The slopes at the origin, from the file's values here: Kx (4.E15) and Ky (4.E25,
#: PKY4 = 2 in PAC2002).
STIFFNESS = {
    "X": lambda v, fz, fz0, dfz: (
        fz * (v("PKX1") + v("PKX2") * dfz) * math.exp(v("PKX3") * dfz) * v("LKX")
    ),
    "Y": lambda v, fz, fz0, dfz: (
        v("PKY1") * fz0 * math.sin(2.0 * math.atan(fz / (v("PKY2") * fz0))) * v("LKY")
    ),
}


@pytest.mark.parametrize("axis", ["X", "Y"])
@pytest.mark.parametrize("factor", [0.5, 1.0, 1.5])
def test_slope_shifts_and_peak_are_the_formula_s(chrono, axis, factor):
    """Fx0(kappa) and Fy0(tan alpha):
    slope K at x = slip + S_H = 0, value S_V there, peaks S_V +- D."""
    v, fz = chrono.value, factor * chrono.nominal_load
    fz0, dfz = load_terms(chrono, fz)
    mf = MagicFormula(chrono)
    force = fx if axis == "X" else fy_of_tan
    shift = (v(f"PH{axis}1") + v(f"PH{axis}2") * dfz) * v(f"LH{axis}")  # 4.E17, 4.E27
    # 4.E18, 4.E29
    vertical = fz * (v(f"PV{axis}1") + v(f"PV{axis}2") * dfz) * v(f"LV{axis}") * v(f"LMU{axis}")
    stiffness = STIFFNESS[axis](v, fz, fz0, dfz)
    slope = (force(mf, fz, -shift + H) - force(mf, fz, -shift - H)) / (2 * H)
    assert slope == pytest.approx(stiffness, rel=1e-6)
    assert force(mf, fz, -shift) == pytest.approx(vertical, abs=1e-9 * fz)
    peak = (v(f"PD{axis}1") + v(f"PD{axis}2") * dfz) * v(f"LMU{axis}") * fz  # D = mu Fz
    values = force(mf, fz, np.linspace(-1.0, 1.0, 200_001)) - vertical
    assert np.max(values) == pytest.approx(peak, rel=1e-6) and np.min(values) == pytest.approx(
        -peak, rel=1e-6
    )
    if axis == "Y":
        # ISO signs
        assert stiffness < 0.0 and mf.cornering_stiffness(fz) == pytest.approx(
            stiffness, rel=1e-12
        )


def test_trail_and_residual_moment_at_their_own_zero_slip_are_their_peaks(chrono):
    v, fz = chrono.value, chrono.nominal_load
    fz0, dfz = load_terms(chrono, fz)
    terms = MagicFormula(chrono).aligning(fz)
    radius = chrono.unloaded_radius
    assert terms.trail(0.0, 1.0) == pytest.approx(
        fz * radius / fz0 * (v("QDZ1") + v("QDZ2") * dfz) * v("LTR")
    )
    assert terms.residual(0.0, 1.0) == pytest.approx(
        fz * radius * (v("QDZ6") + v("QDZ7") * dfz) * v("LRES")
    )
    assert terms.trail_shift == pytest.approx(v("QHZ1") + v("QHZ2") * dfz)  # S_Ht (4.E35)


def test_iso_signs_traction_positive_fx_positive_alpha_negative_fy_and_positive_mz(chrono):
    mf, fz = MagicFormula(chrono), chrono.nominal_load
    forces = mf.pure(fz, np.array([0.1, -0.1, 0.0, 0.0]), np.radians([0.0, 0.0, 2.0, -2.0]), 16.0)
    assert forces.fx[0] > 0.5 * fz and forces.fx[1] < -0.5 * fz
    assert forces.fy[2] < -0.3 * fz and forces.fy[3] > 0.3 * fz
    assert forces.mz[2] > 0.0 > forces.mz[3]  # the trail turns the wheel to its path


def test_combined_slip_is_pure_on_the_axes_and_weakens_each_force_off_them():
    tire = read_tir(shared("microbus_185_80R14_Pac02.tir"))
    mf, fz = MagicFormula(tire), tire.nominal_load
    kappa, zeros = np.linspace(-0.3, 0.3, 13), np.zeros(13)
    alpha = np.radians(np.linspace(-12.0, 12.0, 13))
    np.testing.assert_allclose(
        mf.combined(fz, kappa, zeros, 16.7).fx, mf.pure(fz, kappa, zeros, 16.7).fx, rtol=1e-12
    )
    np.testing.assert_allclose(
        mf.combined(fz, zeros, alpha, 16.7).fy, mf.pure(fz, zeros, alpha, 16.7).fy, rtol=1e-12
    )
    both = mf.combined(fz, np.full(13, 0.1), alpha, 16.7)
    alone = mf.pure(fz, np.full(13, 0.1), alpha, 16.7)
    off_axis = np.abs(alpha) > np.radians(3.0)
    # a friction ellipse of sorts
    assert np.all(np.abs(both.fx[off_axis]) < 0.9 * np.abs(alone.fx[off_axis]))
    assert np.all(np.abs(both.fy[off_axis]) < 0.95 * np.abs(alone.fy[off_axis]))
    sedan = shared("sedan_245_40R18_Pac02.tir")
    with pytest.raises(ValueError, match="no combined-slip coefficients"):
        MagicFormula(read_tir(sedan)).combined(4850.0, kappa, alpha, 16.6)


def test_rolling_radius_is_the_mf_tyre_formula_else_the_free_radius(tmp_path):
    tire = read_tir(write_tir(tmp_path))
    radius = tire.rolling_radius(4000.0)
    assert radius.value == pytest.approx(0.31 - 4000.0 / 200000.0 * (0.25 * math.atan(8.0) + 0.05))
    assert "effective rolling radius" in radius.source
    bare = read_tir(write_tir(tmp_path, BREFF=None))
    assert (
        bare.rolling_radius(4000.0).value == 0.31
        and "UNLOADED_RADIUS" in bare.rolling_radius(4000.0).source
    )


@pytest.mark.parametrize(
    "name, value, check",
    [
        (
            "LKX",
            "2",
            lambda base, scaled: (
                scaled.longitudinal(4000.0).slip_stiffness
                / base.longitudinal(4000.0).slip_stiffness
            ),
        ),
        (
            "LKY",
            "1.5",
            lambda base, scaled: (
                scaled.cornering_stiffness(4000.0) / base.cornering_stiffness(4000.0)
            ),
        ),
        (
            "LMUX",
            "0.5",
            lambda base, scaled: scaled.longitudinal(4000.0).peak / base.longitudinal(4000.0).peak,
        ),
        (
            "LMUY",
            "0.8",
            lambda base, scaled: scaled.lateral(4000.0).peak / base.lateral(4000.0).peak,
        ),
        (
            "LHX",
            "3",
            lambda base, scaled: (
                scaled.longitudinal(4000.0).horizontal_shift
                / base.longitudinal(4000.0).horizontal_shift
            ),
        ),
        (
            "LVY",
            "0.25",
            lambda base, scaled: (
                scaled.lateral(4000.0).vertical_shift / base.lateral(4000.0).vertical_shift
            ),
        ),
        (
            "LTR",
            "1.3",
            lambda base, scaled: (
                scaled.aligning(4000.0).peak_trail / base.aligning(4000.0).peak_trail
            ),
        ),
    ],
)
def test_each_scaling_factor_scales_its_own_term(tmp_path, name, value, check):
    base = MagicFormula(read_tir(write_tir(tmp_path, name="base.tir")))
    scaled = MagicFormula(read_tir(write_tir(tmp_path, name="scaled.tir", **{name: value})))
    assert float(check(base, scaled)) == pytest.approx(float(value), rel=1e-6)


def test_lfzo_scales_the_nominal_load_of_dfz(tmp_path):
    tire = read_tir(write_tir(tmp_path, LFZO="0.8"))
    point = MagicFormula(tire).load_point(4000.0)
    assert point.fz0 == pytest.approx(3200.0) and point.dfz == pytest.approx(0.25)


def test_units_section_is_honoured(tmp_path):
    si = read_tir(write_tir(tmp_path, name="si.tir"))
    other = read_tir(
        write_tir(
            tmp_path,
            name="mm_kn.tir",
            LENGTH="'mm'",
            FORCE="'kN'",
            UNLOADED_RADIUS="310",
            FNOMIN="4",
            FZMIN="0.2",
            FZMAX="8",
            LONGVL="20000",
            VERTICAL_STIFFNESS="0.2",
        )
    )
    for name in ("UNLOADED_RADIUS", "FNOMIN", "FZMIN", "FZMAX", "LONGVL", "VERTICAL_STIFFNESS"):
        assert other.values[name] == pytest.approx(si.values[name], rel=1e-12), name
    kappa, alpha = np.linspace(-0.3, 0.3, 7), np.radians(np.linspace(-12.0, 12.0, 7))
    for a, b in zip(
        *(MagicFormula(tire).pure(3000.0, kappa, alpha, 20.0) for tire in (si, other))
    ):
        np.testing.assert_allclose(a, b, rtol=1e-12)
    assert other.rolling_radius(3000.0).value == pytest.approx(
        si.rolling_radius(3000.0).value, rel=1e-12
    )


def test_mf61_uses_pky4_and_the_inflation_pressure_terms(tmp_path):
    pac = MagicFormula(read_tir(write_tir(tmp_path, name="pac.tir")))
    mf61 = MagicFormula(
        read_tir(
            write_tir(
                tmp_path,
                name="mf61.tir",
                FITTYP="61",
                PKY4="1.8",
                PPX1="-0.3",
                PPX3="0.1",
                NOMPRES="200000",
                INFLPRES="250000",
            )
        )
    )
    assert mf61.tire.format == "MF 6.1" and mf61.dpi == pytest.approx(0.25)
    fz0, fz = 4000.0, 3000.0
    assert mf61.cornering_stiffness(fz) == pytest.approx(
        -18.0 * fz0 * math.sin(1.8 * math.atan(fz / (1.9 * fz0)))
    )
    assert mf61.longitudinal(fz).slip_stiffness == pytest.approx(
        pac.longitudinal(fz).slip_stiffness * (1 - 0.3 * 0.25)
    )
    assert mf61.longitudinal(fz).peak == pytest.approx(
        pac.longitudinal(fz).peak * (1 + 0.1 * 0.25)
    )


@pytest.mark.parametrize(
    "changes, message",
    [
        (
            {"PROPERTY_FILE_FORMAT": "'PAC94'"},
            "PROPERTY_FILE_FORMAT 'PAC94' is not a format this reads",
        ),
        ({"FITTYP": "52"}, "FITTYP 52 is not a format this reads"),
        ({"PROPERTY_FILE_FORMAT": None}, "neither FITTYP nor PROPERTY_FILE_FORMAT"),
        ({"FILE_TYPE": "'mdl'"}, "FILE_TYPE 'mdl' is not a tire property file"),
        (
            {"PKY1": None},
            "a PAC2002 file needs PKY1 (Fy cornering stiffness peak), which it does not have",
        ),
        ({"PKX1": None, "QDZ1": None}, "needs PKX1 (Fx slip stiffness), QDZ1 (peak trail)"),
        ({"PDX1": "'high'"}, "not a number: PDX1 = high"),
        ({"LENGTH": "'furlong'"}, "[UNITS] LENGTH = 'furlong' is not a unit this reads"),
        ({"FNOMIN": "0"}, "FNOMIN must be > 0"),
        ({"PKY2": "0"}, "PKY2 must not be 0"),
    ],
)
def test_a_file_this_cannot_read_is_one_line_naming_it(tmp_path, changes, message):
    path = write_tir(tmp_path, **changes)
    with pytest.raises(UserError) as error:
        read_tir(path)
    text = str(error.value)
    assert message in text and text.startswith(str(path)) and "\n" not in text


def test_mf52_and_mf62_fittyp_are_read(tmp_path):
    assert read_tir(write_tir(tmp_path, FITTYP="6")).format == "MF 5.2"
    assert read_tir(write_tir(tmp_path, FITTYP="21")).format == "MF 5.2"
    assert read_tir(write_tir(tmp_path, FITTYP="62")).format == "MF 6.2"
    assert read_tir(write_tir(tmp_path, PROPERTY_FILE_FORMAT="'MF_05'")).format == "MF 5.2"
