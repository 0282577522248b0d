"""Vehicle geometry and mass: the rigid body that carries the four tires.

Body frame (REP 103): origin at the centre of gravity (CG) projected on the ground plane,
x forward, y left, z up. Wheels are ordered ``WHEELS``: front-left, front-right, rear-left,
rear-right; every (..., 4) array in this package follows that order.
Guide: doc/vehicle.md.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields
from typing import Any, Mapping

import numpy as np

from ..params import ParameterError

WHEELS = ("fl", "fr", "rl", "rr")


def check_number(
    name: str, value: Any, minimum: float | None = 0.0, inclusive: bool = False
) -> float:
    """``value`` as a finite float above ``minimum`` (or at it, if ``inclusive``); else
    ParameterError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(name, f"expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, f"must be finite, got {value!r}")
    if minimum is not None and (value < minimum if inclusive else value <= minimum):
        raise ParameterError(
            name, f"must be {'>=' if inclusive else '>'} {minimum:g}, got {value!r}"
        )
    return value


@dataclass(frozen=True)
class VehicleGeometry:
    """Mass and dimensions of a four-wheeled vehicle, in SI units.

    mass: total mass m (kg), including occupants and load.
    cg_to_front_axle, cg_to_rear_axle: longitudinal distances a, b (m) from the CG to the
        front and rear axle lines, both > 0; wheelbase L = a + b.
    track_front, track_rear: lateral distance between the wheel centres of an axle (m).
    cg_height: CG height h above the ground (m), >= 0.
    wheel_radius: effective rolling radius r (m), one for every wheel or four (fl, fr, rl, rr);
        stored as four.
    reference_point: (x, y) in m, relative to the CG, of the point whose velocity the
        body twist is measured at (e.g. the rear-axle centre or the IMU); default the CG.
    steering_ratio: steering-wheel angle over road-wheel angle, > 0; None if unknown.
    """

    mass: float
    cg_to_front_axle: float
    cg_to_rear_axle: float
    track_front: float
    track_rear: float
    cg_height: float
    wheel_radius: float | tuple[float, float, float, float]
    reference_point: tuple[float, float] = (0.0, 0.0)
    steering_ratio: float | None = None

    def __post_init__(self) -> None:
        for name in ("mass", "cg_to_front_axle", "cg_to_rear_axle", "track_front", "track_rear"):
            object.__setattr__(self, name, check_number(name, getattr(self, name)))
        radius = self.wheel_radius
        radius = radius.tolist() if isinstance(radius, np.ndarray) else radius
        radius = list(radius) if isinstance(radius, (list, tuple)) else [radius] * len(WHEELS)
        if len(radius) != len(WHEELS):
            raise ParameterError(
                "wheel_radius", f"expected one value or four, got {self.wheel_radius!r}"
            )
        object.__setattr__(
            self, "wheel_radius", tuple(check_number("wheel_radius", r) for r in radius)
        )
        object.__setattr__(
            self, "cg_height", check_number("cg_height", self.cg_height, inclusive=True)
        )
        point = self.reference_point
        if isinstance(point, np.ndarray):
            point = point.tolist()
        if not isinstance(point, (tuple, list)) or len(point) != 2:
            raise ParameterError(
                "reference_point", f"expected [x, y], got {self.reference_point!r}"
            )
        object.__setattr__(
            self,
            "reference_point",
            tuple(check_number("reference_point", v, minimum=None) for v in point),
        )
        if self.steering_ratio is not None:
            object.__setattr__(
                self, "steering_ratio", check_number("steering_ratio", self.steering_ratio)
            )

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> VehicleGeometry:
        """Build from a mapping keyed by the field names (e.g. the ``vehicle:`` section of a YAML
        file).

        As for ROS double parameters, numbers must be written as floats (1650.0, not 1650).
        Raises ParameterError (a ValueError) naming an unknown, missing or invalid key.
        """
        known = {f.name: f for f in fields(cls)}
        for name, value in params.items():
            if name not in known:
                raise ParameterError(name, "unknown vehicle parameter")
            values = (
                value
                if name in ("reference_point", "wheel_radius") and isinstance(value, (list, tuple))
                else [value]
            )
            for v in values:
                if v is not None and not isinstance(v, float):
                    hint = (
                        f" (write {v}.0)" if isinstance(v, int) and not isinstance(v, bool) else ""
                    )
                    raise ParameterError(name, f"expected a float, got {v!r}{hint}")
        missing = [
            name for name, f in known.items() if f.default is MISSING and name not in params
        ]
        if missing:
            raise ParameterError(missing[0], "missing vehicle parameter")
        return cls(**params)

    @property
    def wheelbase(self) -> float:
        """L = a + b (m)."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def wheel_radii(self) -> np.ndarray:
        """Rolling radius of each wheel (m), shape (4,), order ``WHEELS``."""
        return np.array(self.wheel_radius)

    @property
    def wheel_positions(self) -> np.ndarray:
        """Wheel-centre positions (x, y) relative to the CG (m), shape (4, 2), order ``WHEELS``."""
        a, b = self.cg_to_front_axle, self.cg_to_rear_axle
        half_f, half_r = self.track_front / 2.0, self.track_rear / 2.0
        return np.array([[a, half_f], [a, -half_f], [-b, half_r], [-b, -half_r]])
