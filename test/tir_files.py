"""Magic Formula property files for the tests: the shared Project Chrono files (read where they
are, never copied) and small synthetic ones (made-up coefficients) written from text."""

from __future__ import annotations

from pathlib import Path

import pytest

from third_party import TIR_FILES

#: The shared .tir files (third-party: test/third_party.py); the tests skip without them.
SHARED = TIR_FILES
SHARED_FILES = ("sedan_245_40R18_Pac02.tir", "microbus_185_80R14_Pac02.tir")

#: A made-up PAC2002 tire: every required coefficient and a few more, CRLF line
#: ends, comments, a table.
SYNTHETIC = """[MDI_HEADER]
FILE_TYPE                ='tir'
FILE_VERSION             =3.0
! a comment line
$---------------------------------------------------------------units
[UNITS]
LENGTH                   ='meter'
FORCE                    ='newton'
ANGLE                    ='radian'
[MODEL]
PROPERTY_FILE_FORMAT     ='PAC2002'
LONGVL                   = 20                   $Measurement speed
[DIMENSION]
UNLOADED_RADIUS          = 0.31                 $Free tyre radius
[SHAPE]
{radial width}
 1.0    0.0
 1.0    0.4
[VERTICAL]
VERTICAL_STIFFNESS       = 200000
BREFF                    = 8
DREFF                    = 0.25
FREFF                    = 0.05
FNOMIN                   = 4000                 $Nominal wheel load
[VERTICAL_FORCE_RANGE]
FZMIN                    = 200
FZMAX                    = 8000
[SCALING_COEFFICIENTS]
LFZO                     = 1
[LONGITUDINAL_COEFFICIENTS]
PCX1                     = 1.6
PDX1                     = 1.15
PDX2                     = -0.12
PEX1                     = 0.3
PEX4                     = 0.02
PKX1                     = 21
PKX2                     = 0.4
PKX3                     = 0.2
PHX1                     = 0.001
PVX1                     = 0.002
[LATERAL_COEFFICIENTS]
pcy1                     = 1.4                  $lower case names are read
PDY1                     = 1.0
PDY2                     = -0.15
PEY1                     = -0.2
PKY1                     = -18
PKY2                     = 1.9
PHY1                     = 0.002
PVY1                     = 0.03
[ALIGNING_COEFFICIENTS]
QBZ1                     = 10
QCZ1                     = 1.2
QDZ1                     = 0.1
QDZ6                     = -0.005
QBZ9                     = 9
QHZ1                     = 0.004
""".replace("\n", "\r\n")


def write_tir(folder: Path, text: str = SYNTHETIC, name: str = "tire.tir", **changes: str) -> Path:
    """text with each NAME = value line of `changes` replaced (or, if absent, added under [MODEL])
    (value None: the line removed), written to folder/name."""
    lines = text.split("\r\n")
    for key, value in changes.items():
        at = [i for i, line in enumerate(lines) if line.split("=")[0].strip().upper() == key]
        if value is None:
            lines = [line for i, line in enumerate(lines) if i not in at]
        elif at:
            lines[at[0]] = f"{key} = {value}"
        else:
            lines.insert(lines.index("[MODEL]") + 1, f"{key} = {value}")
    path = folder / name
    path.write_text("\r\n".join(lines))
    return path


def shared(name: str) -> Path:
    path = SHARED / name
    if not path.is_file():
        pytest.skip(f"the third-party .tir file {name} is absent")
    return path
