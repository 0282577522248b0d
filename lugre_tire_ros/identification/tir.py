"""Magic Formula tire property files (.tir): PAC2002, MF-Tyre 5.2 and MF 6.1 / 6.2.

read_tir reads one into TireProperties: the format, the dimensional values in SI and the
coefficients (defaults for those left out); every problem is one UserError line naming the
file. No scipy or rclpy here.
Guide: doc/tir.md (1. Get a .tir file: what is read).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from ..errors import UserError

#: FITTYP values and PROPERTY_FILE_FORMAT names of the formats read here.
FITTYP_FORMATS = {6: "MF 5.2", 21: "MF 5.2", 61: "MF 6.1", 62: "MF 6.2"}
PROPERTY_FILE_FORMATS = {"PAC2002": "PAC2002", "MF_05": "MF 5.2"}
#: Coefficients without which the steady-state curves are not defined, and what each is.
REQUIRED = {
    "FNOMIN": "nominal load",
    "UNLOADED_RADIUS": "free tire radius",
    "PCX1": "Fx shape factor",
    "PDX1": "Fx peak friction",
    "PKX1": "Fx slip stiffness",
    "PCY1": "Fy shape factor",
    "PDY1": "Fy peak friction",
    "PKY1": "Fy cornering stiffness peak",
    "PKY2": "load of the cornering stiffness peak",
    "QBZ1": "trail slope factor",
    "QCZ1": "trail shape factor",
    "QDZ1": "peak trail",
}
#: The combined-slip weighting functions (Pacejka 2012, eqs. 4.E50-4.E67) need these.
COMBINED = ("RBX1", "RCX1", "RBY1", "RCY1")
#: Values that are not 0 when a file leaves them out (scaling factors L*: 1, by name).
DEFAULTS = {"PKY4": 2.0, "Q_RE0": 1.0}

#: SI value of one unit, by [UNITS] entry and the unit's names (lower case).
UNITS = {
    "LENGTH": {
        "meter": 1.0,
        "metre": 1.0,
        "m": 1.0,
        "mm": 1e-3,
        "millimeter": 1e-3,
        "millimetre": 1e-3,
        "cm": 1e-2,
        "centimeter": 1e-2,
        "centimetre": 1e-2,
        "km": 1e3,
        "kilometer": 1e3,
        "inch": 0.0254,
        "in": 0.0254,
        "foot": 0.3048,
        "feet": 0.3048,
        "ft": 0.3048,
    },
    "FORCE": {
        "newton": 1.0,
        "n": 1.0,
        "kilonewton": 1e3,
        "kn": 1e3,
        "pound_force": 4.4482216152605,
        "lbf": 4.4482216152605,
        "kilogram_force": 9.80665,
        "kgf": 9.80665,
    },
    "ANGLE": {
        "radian": 1.0,
        "radians": 1.0,
        "rad": 1.0,
        "degree": math.pi / 180.0,
        "degrees": math.pi / 180.0,
        "deg": math.pi / 180.0,
    },
    "MASS": {
        "kg": 1.0,
        "kilogram": 1.0,
        "gram": 1e-3,
        "g": 1e-3,
        "pound_mass": 0.45359237,
        "lbm": 0.45359237,
        "tonne": 1e3,
    },
    "TIME": {
        "second": 1.0,
        "sec": 1.0,
        "s": 1.0,
        "millisecond": 1e-3,
        "ms": 1e-3,
        "minute": 60.0,
        "min": 60.0,
        "hour": 3600.0,
        "h": 3600.0,
    },
    "PRESSURE": {
        "pascal": 1.0,
        "pa": 1.0,
        "kpa": 1e3,
        "kilopascal": 1e3,
        "bar": 1e5,
        "psi": 6894.757293168,
    },
}
#: The dimensional values this package reads: (LENGTH, FORCE, TIME) exponents of each.
DIMENSIONS = {
    "UNLOADED_RADIUS": (1, 0, 0),
    "FNOMIN": (0, 1, 0),
    "FZMIN": (0, 1, 0),
    "FZMAX": (0, 1, 0),
    "VERTICAL_STIFFNESS": (-1, 1, 0),
    "LONGVL": (1, 0, -1),
    "VXLOW": (1, 0, -1),
    "NOMPRES": (-2, 1, 0),
    "INFLPRES": (-2, 1, 0),
}
_LINE = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*('[^']*'|\"[^\"]*\"|[^\s$!]+)")


class LoadRange(NamedTuple):
    """FZMIN..FZMAX of the file, N (0 and inf where it gives none)."""

    minimum: float
    maximum: float


class WheelRadius(NamedTuple):
    """A rolling radius, m, and which one it is (for the fitted file's header)."""

    value: float
    source: str


@dataclass(frozen=True)
class TireProperties:
    """A read .tir file: its format (PAC2002, MF 5.2, MF 6.1, MF 6.2), FILE_VERSION (None without
    one) and its numeric values by upper-case name, the dimensional ones in SI units."""

    source: str
    format: str
    file_version: float | None
    values: dict[str, float]

    def value(self, name: str) -> float:
        """The named coefficient, or its default: 1 for a scaling factor L*, DEFAULTS, else 0."""
        if name in self.values:
            return self.values[name]
        return DEFAULTS.get(name, 1.0 if name.startswith("L") and name != "LONGVL" else 0.0)

    @property
    def nominal_load(self) -> float:
        """FNOMIN, N."""
        return self.values["FNOMIN"]

    @property
    def unloaded_radius(self) -> float:
        """UNLOADED_RADIUS R0, m."""
        return self.values["UNLOADED_RADIUS"]

    @property
    def load_range(self) -> LoadRange:
        return LoadRange(self.values.get("FZMIN", 0.0), self.values.get("FZMAX", math.inf))

    @property
    def reference_speed(self) -> float | None:
        """LONGVL, the measurement speed, m/s (None without one)."""
        return self.values.get("LONGVL")

    @property
    def has_combined_slip(self) -> bool:
        """Whether the file has the combined-slip coefficients (COMBINED)."""
        return all(name in self.values for name in COMBINED)

    def rolling_radius(self, load: float) -> WheelRadius:
        """The effective rolling radius at a load (MF-Tyre 5.2 / 6.1, free-rolling at low speed):
        Re = R0 Q_RE0 - (Fz0 / Cz) (DREFF arctan(BREFF Fz / Fz0) + FREFF Fz / Fz0), Fz0 = FNOMIN,
        Cz = VERTICAL_STIFFNESS (linear, so the normalised deflection is Fz / Fz0); the unloaded
        radius R0 where the file lacks Cz, BREFF, DREFF or FREFF."""
        needed = ("VERTICAL_STIFFNESS", "BREFF", "DREFF", "FREFF")
        if (
            not all(name in self.values for name in needed)
            or self.values["VERTICAL_STIFFNESS"] <= 0.0
        ):
            return WheelRadius(
                self.unloaded_radius,
                "UNLOADED_RADIUS (the file has no BREFF, DREFF, FREFF "
                "and VERTICAL_STIFFNESS for the effective radius)",
            )
        v, ratio = self.values, load / self.nominal_load
        drop = (
            v["FNOMIN"]
            / v["VERTICAL_STIFFNESS"]
            * (v["DREFF"] * math.atan(v["BREFF"] * ratio) + v["FREFF"] * ratio)
        )
        return WheelRadius(
            self.unloaded_radius * self.value("Q_RE0") - drop,
            f"effective rolling radius at {load:g} N (BREFF, DREFF, FREFF, VERTICAL_STIFFNESS)",
        )


def read_tir(path: str | Path) -> TireProperties:
    """Read a .tir file; UserError (one line, naming the file) for an unreadable file, a format
    this does not read, an unknown unit or a missing or non-numeric required coefficient.

    A .tir file is a TeimOrbit text file: `[SECTION]` headers, `NAME = value $comment` lines, `!`
    and `$` comment lines and tables (e.g. [SHAPE]) of bare numbers, which are skipped. The format
    is named by FITTYP (6 or 21: MF 5.2, 61: MF 6.1, 62: MF 6.2) or, without FITTYP, by
    PROPERTY_FILE_FORMAT ('PAC2002'; 'MF_05': MF 5.2); [MDI_HEADER] FILE_TYPE, where present, must
    be 'tir' (FILE_VERSION is kept as read). The [UNITS] section is honoured for the dimensional
    values this package reads (radius, loads, vertical stiffness, speeds, pressures), which are
    converted to SI; the Magic Formula coefficients themselves are dimensionless in every format.
    Coefficients a file leaves out take the formats' defaults (0; scaling factors LXX 1; PKY4 2,
    its value in PAC2002 and MF 5.2, whose Ky has it fixed), except those in REQUIRED.
    """
    path = Path(path)
    try:
        text = path.read_text(errors="replace")
    except OSError as exc:
        raise UserError(f"{path}: {exc.strerror or exc}") from None
    section, units, texts, numbers = "", {}, {}, {}
    for line in text.splitlines():
        header = re.fullmatch(r"\s*\[([A-Za-z0-9_ ]+)\]\s*", line)
        if header:
            section = header.group(1).strip().upper()
            continue
        entry = _LINE.match(line)
        if entry is None:
            continue
        name, raw = entry.group(1).upper(), entry.group(2)
        if raw[0] in "'\"":
            (units if section == "UNITS" else texts)[name] = raw[1:-1].strip()
            continue
        try:
            numbers[name] = float(raw.replace("D", "E").replace("d", "e"))
        except ValueError:
            texts[name] = raw
    tire_format = _format_of(path, texts, numbers)
    missing = [name for name in REQUIRED if name not in numbers]
    if missing:
        named = ", ".join(f"{name} ({REQUIRED[name]})" for name in missing)
        wrong = [name for name in missing if name in texts]
        detail = (
            f"; not a number: {', '.join(f'{n} = {texts[n]}' for n in wrong)}" if wrong else ""
        )
        raise UserError(
            f"{path}: a {tire_format} file needs {named}, which it does not have{detail}"
        )
    values = _in_si(path, numbers, units)
    for name in ("FNOMIN", "UNLOADED_RADIUS"):
        if not values[name] > 0.0:
            raise UserError(f"{path}: {name} must be > 0, got {values[name]:g}")
    if values["PKY2"] == 0.0:
        raise UserError(
            f"{path}: PKY2 must not be 0 (the cornering stiffness is PKY1 Fz0 sin(PKY4 arctan(Fz "
            "/ (PKY2 Fz0))))"
        )
    return TireProperties(str(path), tire_format, numbers.get("FILE_VERSION"), values)


def _format_of(path: Path, texts: dict[str, str], numbers: dict[str, float]) -> str:
    """The format named by FITTYP, else PROPERTY_FILE_FORMAT (UserError for any other)."""
    file_type = texts.get("FILE_TYPE")
    if file_type is not None and file_type.lower() != "tir":
        raise UserError(f"{path}: FILE_TYPE '{file_type}' is not a tire property file ('tir')")
    known = (
        f"FITTYP {', '.join(str(k) for k in FITTYP_FORMATS)} or PROPERTY_FILE_FORMAT "
        f"{', '.join(repr(k) for k in PROPERTY_FILE_FORMATS)}"
    )
    if "FITTYP" in numbers:
        fittyp = numbers["FITTYP"]
        if fittyp not in FITTYP_FORMATS:
            raise UserError(
                f"{path}: FITTYP {fittyp:g} is not a format this reads (it reads {known})"
            )
        return FITTYP_FORMATS[int(fittyp)]
    named = texts.get("PROPERTY_FILE_FORMAT")
    if named is None:
        raise UserError(
            f"{path}: neither FITTYP nor PROPERTY_FILE_FORMAT: not a Magic Formula property file "
            f"(this reads {known})"
        )
    if named.upper() not in PROPERTY_FILE_FORMATS:
        raise UserError(
            f"{path}: PROPERTY_FILE_FORMAT '{named}' is not a format this reads (it reads {known})"
        )
    return PROPERTY_FILE_FORMATS[named.upper()]


def _in_si(path: Path, numbers: dict[str, float], units: dict[str, str]) -> dict[str, float]:
    """numbers with the DIMENSIONS values converted from the file's [UNITS] to SI (default SI)."""
    factor = {}
    for quantity, known in UNITS.items():
        unit = units.get(quantity)
        if unit is None:
            factor[quantity] = 1.0
        elif unit.lower() in known:
            factor[quantity] = known[unit.lower()]
        else:
            raise UserError(
                f"{path}: [UNITS] {quantity} = '{unit}' is not a unit this reads "
                f"(one of {', '.join(known)})"
            )
    values = dict(numbers)
    for name, (length, force, time) in DIMENSIONS.items():
        if name not in values:
            continue
        if name in ("NOMPRES", "INFLPRES") and "PRESSURE" in units:
            values[name] *= factor["PRESSURE"]
        else:
            values[name] *= (
                factor["LENGTH"] ** length * factor["FORCE"] ** force * factor["TIME"] ** time
            )
    return values
