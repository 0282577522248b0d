"""Steady-state Magic Formula forces of a .tir file, at camber 0 (Pacejka, "Tire and
Vehicle Dynamics", 3rd ed., 2012, sec. 4.3.2, eqs. 4.E1-4.E78, with gamma = 0, no turn
slip: every zeta_i = 1).

ISO / TYDEX W axes, as the files, which are the package's wheel frame; the forces are the road's
on the tire. What differs between the formats is in MagicFormula. No scipy or rclpy here.
Guide: doc/tir.md.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .tir import TireProperties

#: epsilon_x, epsilon_y, epsilon_K of eqs. 4.E11, 4.E23, 4.E39: keep B finite at zero friction.
EPSILON = 1e-9
#: A_mu of the degressive friction scaling (4.E8).
A_MU = 10.0


class LoadPoint(NamedTuple):
    """Load terms (4.E1, 4.E2): Fz and the scaled nominal load Fz0' = FNOMIN LFZO, N; dfz =
    (Fz - Fz0') / Fz0'; dpi = (p - p0) / p0, the inflation pressure's (MF 6.x)."""

    fz: float
    fz0: float
    dfz: float
    dpi: float


class Curve(NamedTuple):
    """One pure-slip Magic Formula y(s) = D sin(C arctan(B x - E (B x - arctan B x))) + S_V at
    x = s + S_H, E = min(E0 (1 - E1 sgn x), 1) (4.E9 / 4.E19): Fx0 in kappa, Fy0 in tan(alpha).
    slip_stiffness K = dy/ds at x = 0 (4.E15 / 4.E25), with B = K / (C D + epsilon)."""

    stiffness_factor: np.ndarray  # B
    shape_factor: float  # C
    peak: np.ndarray  # D = mu Fz, N
    curvature: float  # E0
    curvature_sign_factor: float  # E1 (PEX4; PEY3)
    horizontal_shift: float  # S_H
    vertical_shift: np.ndarray  # S_V, N
    slip_stiffness: float  # K, N (per unit slip)

    def __call__(self, slip) -> np.ndarray:
        x = np.asarray(slip, float) + self.horizontal_shift
        curvature = np.minimum(
            self.curvature * (1.0 - self.curvature_sign_factor * np.sign(x)), 1.0
        )
        return (
            self.peak * np.sin(magic_angle(self.stiffness_factor, self.shape_factor, curvature, x))
            + self.vertical_shift
        )


class AligningTerms(NamedTuple):
    """The aligning moment's pneumatic trail t(alpha_t) = Dt cos(Ct arctan(Bt a - Et (Bt
    a - arctan Bt a))) cos'alpha at a = alpha_t (4.E43), Et = min(Et0 (1 + Et1 (2/pi)
    arctan(Bt Ct a)), 1), and residual moment Mzr = Dr cos(arctan(Br alpha_r)) (4.E44, Cr = 1), Dr
    without its cos'alpha."""

    trail_stiffness: float  # Bt
    trail_shape: float  # Ct
    peak_trail: float  # Dt, m
    trail_curvature: float  # Et0
    trail_curvature_slope: float  # Et1 (QEZ4)
    trail_shift: float  # S_Ht
    residual_stiffness: float  # Br
    residual_peak: np.ndarray  # Dr, N m
    residual_shift: np.ndarray  # S_Hf = S_Hy + S_Vy / K'y

    def trail(self, alpha_t, cos_alpha) -> np.ndarray:
        """t at alpha_t (the trail's own slip, shifted), m."""
        a = np.asarray(alpha_t, float)
        curvature = np.minimum(
            self.trail_curvature
            * (
                1.0
                + self.trail_curvature_slope
                * (2.0 / np.pi)
                * np.arctan(self.trail_stiffness * self.trail_shape * a)
            ),
            1.0,
        )
        return (
            self.peak_trail
            * np.cos(magic_angle(self.trail_stiffness, self.trail_shape, curvature, a))
            * cos_alpha
        )

    def residual(self, alpha_r, cos_alpha) -> np.ndarray:
        """Mzr at alpha_r (shifted), N m."""
        return (
            self.residual_peak
            * np.cos(np.arctan(self.residual_stiffness * np.asarray(alpha_r, float)))
            * cos_alpha
        )


class Forces(NamedTuple):
    """Road on tire, ISO W axes: fx, fy (N), mz (N m), each of the slips' shape."""

    fx: np.ndarray
    fy: np.ndarray
    mz: np.ndarray


def magic_angle(stiffness_factor, shape_factor, curvature, x) -> np.ndarray:
    """C arctan(B x - E (B x - arctan B x)): the argument of the sine (forces) or cosine (trail,
    combined-slip weights) of every Magic Formula here."""
    bx = stiffness_factor * x
    return shape_factor * np.arctan(bx - curvature * (bx - np.arctan(bx)))


class MagicFormula:
    """The steady-state forces of one .tir file at a load, camber 0 and a forward speed.

    Longitudinal slip kappa = -V_sx / V_cx (positive: traction, Fx > 0), slip angle alpha with
    tan alpha = V_cy / V_cx (positive: the wheel centre moving to its left, which gives Fy < 0 as
    PKY1 < 0), V_cx > 0 (forward). The pure-slip equations at camber 0 of MF 6.x are those of
    PAC2002 and MF 5.2 too, but for what only MF 6.x has: the inflation pressure terms PPX*,
    PPY*, PPZ1 (dpi from INFLPRES and NOMPRES, 0 without them), the slip-speed decay of friction
    LMUV (4.E7) and the degressive friction scaling lambda'_mu (4.E8) of the vertical shifts;
    MF 5.2 and PAC2002 scale the shifts by lambda_mu itself. Scaling factors: the file's L* (LFZO,
    LCX, LMUX, LEX, LKX, LHX, LVX, LCY, LMUY, LEY, LKY, LHY, LVY, LTR, LRES, LXAL, LYKA, LVYKA,
    LS, LMUV).
    """

    def __init__(self, tire: TireProperties):
        self.tire = tire
        self.mf6 = tire.format.startswith("MF 6")
        nominal, inflation = tire.values.get("NOMPRES"), tire.values.get("INFLPRES")
        self.dpi = (
            (inflation - nominal) / nominal
            if self.mf6 and nominal and inflation is not None
            else 0.0
        )

    def load_point(self, load: float) -> LoadPoint:
        fz0 = self.tire.nominal_load * self.tire.value("LFZO")
        return LoadPoint(float(load), fz0, (load - fz0) / fz0, self.dpi)

    def _friction_scales(self, name: str, slip_speed) -> tuple[np.ndarray, np.ndarray]:
        """(lambda*_mu, lambda'_mu) of scaling factor `name` (LMUX, LMUY) at slip speeds V_s (m/s):
        MF 6.x 4.E7 (LMUV, V0 = LONGVL) and 4.E8; PAC2002 and MF 5.2: lambda_mu for both."""
        scale = self.tire.value(name)
        if not self.mf6:
            return np.asarray(scale, float), np.asarray(scale, float)
        reference = self.tire.reference_speed or 1.0
        star = scale / (1.0 + self.tire.value("LMUV") * np.asarray(slip_speed, float) / reference)
        return star, A_MU * star / (1.0 + (A_MU - 1.0) * star)

    def _curve(
        self, axis: str, load: float, slip_speed, stiffness, curvature, curvature_sign_factor
    ) -> Curve:
        """A pure-slip curve of the given slope and curvature, its shape, peak and shifts those
        whose names have `axis` X or Y (4.E11-4.E13, 4.E17, 4.E18; 4.E21-4.E23, 4.E27, 4.E29)."""
        v, p = self.tire.value, self.load_point(load)
        star, prime = self._friction_scales(f"LMU{axis}", slip_speed)
        shape = v(f"PC{axis}1") * v(f"LC{axis}")
        pressure = 1.0 + v(f"PP{axis}3") * p.dpi + v(f"PP{axis}4") * p.dpi**2
        peak = (v(f"PD{axis}1") + v(f"PD{axis}2") * p.dfz) * pressure * star * p.fz
        return Curve(
            stiffness / (shape * peak + EPSILON),
            shape,
            peak,
            curvature,
            curvature_sign_factor,
            (v(f"PH{axis}1") + v(f"PH{axis}2") * p.dfz) * v(f"LH{axis}"),
            p.fz * (v(f"PV{axis}1") + v(f"PV{axis}2") * p.dfz) * v(f"LV{axis}") * prime,
            float(stiffness),
        )

    def longitudinal(self, load: float, slip_speed=0.0) -> Curve:
        """Fx0(kappa), pure longitudinal slip (4.E9-4.E18)."""
        v, p = self.tire.value, self.load_point(load)
        dfz, dpi = p.dfz, p.dpi
        stiffness = (
            p.fz
            * (v("PKX1") + v("PKX2") * dfz)
            * np.exp(v("PKX3") * dfz)
            * (1.0 + v("PPX1") * dpi + v("PPX2") * dpi**2)
            * v("LKX")
        )
        return self._curve(
            "X",
            load,
            slip_speed,
            stiffness,
            (v("PEX1") + v("PEX2") * dfz + v("PEX3") * dfz**2) * v("LEX"),
            v("PEX4"),
        )

    def cornering_stiffness(self, load: float) -> float:
        """K_y alpha = PKY1 Fz0' (1 + PPY1 dpi) sin(PKY4 arctan(Fz / (PKY2 (1 + PPY2 dpi) Fz0')))
        LKY (4.E25 at camber 0), N/rad; negative in ISO signs."""
        v, p = self.tire.value, self.load_point(load)
        return float(
            v("PKY1")
            * p.fz0
            * (1.0 + v("PPY1") * p.dpi)
            * v("LKY")
            * np.sin(v("PKY4") * np.arctan(p.fz / (v("PKY2") * (1.0 + v("PPY2") * p.dpi) * p.fz0)))
        )

    def lateral(self, load: float, slip_speed=0.0) -> Curve:
        """Fy0(tan alpha), pure lateral slip (4.E19-4.E30)."""
        v, dfz = self.tire.value, self.load_point(load).dfz
        return self._curve(
            "Y",
            load,
            slip_speed,
            self.cornering_stiffness(load),
            (v("PEY1") + v("PEY2") * dfz) * v("LEY"),
            v("PEY3"),
        )

    def aligning(self, load: float, slip_speed=0.0) -> AligningTerms:
        """The trail and residual moment's factors (4.E31-4.E49)."""
        v, p = self.tire.value, self.load_point(load)
        star, _ = self._friction_scales("LMUY", slip_speed)
        lateral, dfz = self.lateral(load, slip_speed), p.dfz
        radius = self.tire.unloaded_radius
        return AligningTerms(
            (v("QBZ1") + v("QBZ2") * dfz + v("QBZ3") * dfz**2) * v("LKY") / v("LMUY"),
            v("QCZ1"),
            p.fz
            * radius
            / p.fz0
            * (v("QDZ1") + v("QDZ2") * dfz)
            * (1.0 - v("PPZ1") * p.dpi)
            * v("LTR"),
            (v("QEZ1") + v("QEZ2") * dfz + v("QEZ3") * dfz**2),
            v("QEZ4"),
            v("QHZ1") + v("QHZ2") * dfz,
            v("QBZ9") * v("LKY") / v("LMUY")
            + v("QBZ10") * lateral.stiffness_factor * lateral.shape_factor,
            p.fz * radius * (v("QDZ6") + v("QDZ7") * dfz) * v("LRES") * star,
            lateral.horizontal_shift + lateral.vertical_shift / (lateral.slip_stiffness + EPSILON),
        )

    def pure(self, load: float, kappa, alpha, speed: float) -> Forces:
        """Fx0(kappa), Fy0(alpha), Mz0(alpha), each slip on its own (uncombined, USE_MODE 3);
        kappa and alpha (rad) of one shape, V_cx = speed (m/s)."""
        kappa, tan_alpha, slip_speed, cos_alpha = self._slips(kappa, alpha, speed)
        fy = self.lateral(load, slip_speed)(tan_alpha)
        terms = self.aligning(load, slip_speed)
        mz = -terms.trail(tan_alpha + terms.trail_shift, cos_alpha) * fy + terms.residual(
            tan_alpha + terms.residual_shift, cos_alpha
        )
        return Forces(self.longitudinal(load, slip_speed)(kappa), fy, mz)

    def combined(self, load: float, kappa, alpha, speed: float) -> Forces:
        """Combined slip (4.E50-4.E78): Fx = G_xa Fx0, Fy = G_yk Fy0 + S_Vyk, Mz = -t(alpha_t,eq)
        (Fy - S_Vyk) + Mzr(alpha_r,eq) + s Fx (the PAC2002 / MF 5.2 form; MF 6.x's Fy' is the same
        at camber 0). ValueError without the combined coefficients (tire.has_combined_slip)."""
        if not self.tire.has_combined_slip:
            raise ValueError(f"{self.tire.source}: no combined-slip coefficients")
        v, p = self.tire.value, self.load_point(load)
        kappa, tan_alpha, slip_speed, cos_alpha = self._slips(kappa, alpha, speed)
        longitudinal, lateral = self.longitudinal(load, slip_speed), self.lateral(load, slip_speed)
        # 4.E54-4.E57: Fx's weight in alpha
        shift = v("RHX1")
        fx_weight = _weight(
            v("RBX1") * np.cos(np.arctan(v("RBX2") * kappa)) * v("LXAL"),
            v("RCX1"),
            min(v("REX1") + v("REX2") * p.dfz, 1.0),
            tan_alpha + shift,
            shift,
        )
        fx = fx_weight * longitudinal(kappa)
        # 4.E58-4.E67: Fy's weight in kappa and the kappa-induced side force
        shift = v("RHY1") + v("RHY2") * p.dfz
        fy_weight = _weight(
            v("RBY1") * np.cos(np.arctan(v("RBY2") * (tan_alpha - v("RBY3")))) * v("LYKA"),
            v("RCY1"),
            min(v("REY1") + v("REY2") * p.dfz, 1.0),
            kappa + shift,
            shift,
        )
        induced = (
            lateral.peak
            * (v("RVY1") + v("RVY2") * p.dfz)
            * np.cos(np.arctan(v("RVY4") * tan_alpha))
            * np.sin(v("RVY5") * np.arctan(v("RVY6") * kappa))
            * v("LVYKA")
        )
        fy_prime = fy_weight * lateral(tan_alpha)
        # 4.E71-4.E78: equivalent slips of the trail and residual moment, the Fx lever arm s
        terms = self.aligning(load, slip_speed)
        ratio = longitudinal.slip_stiffness / (lateral.slip_stiffness + EPSILON)
        alpha_t, alpha_r = tan_alpha + terms.trail_shift, tan_alpha + terms.residual_shift
        alpha_t_eq = np.sqrt(alpha_t**2 + (ratio * kappa) ** 2) * np.sign(alpha_t)
        alpha_r_eq = np.sqrt(alpha_r**2 + (ratio * kappa) ** 2) * np.sign(alpha_r)
        fy = fy_prime + induced
        arm = self.tire.unloaded_radius * (v("SSZ1") + v("SSZ2") * fy / p.fz0) * v("LS")
        mz = (
            -terms.trail(alpha_t_eq, cos_alpha) * fy_prime
            + terms.residual(alpha_r_eq, cos_alpha)
            + arm * fx
        )
        return Forces(fx, fy, mz)

    @staticmethod
    def _slips(kappa, alpha, speed: float):
        """(kappa, tan alpha, slip speed V_s = V_cx sqrt(kappa^2 + tan^2 alpha),
        cos'alpha = V_cx / |V_c|)."""
        kappa, alpha = np.broadcast_arrays(np.asarray(kappa, float), np.asarray(alpha, float))
        tan_alpha = np.tan(alpha)
        return kappa, tan_alpha, speed * np.hypot(kappa, tan_alpha), np.cos(alpha)


def _weight(
    stiffness_factor, shape_factor: float, curvature: float, slip, shift: float
) -> np.ndarray:
    """A combined-slip weighting function G = cos(magic angle at slip) / cos(magic angle at shift)
    (4.E56 / 4.E64)."""
    return np.cos(magic_angle(stiffness_factor, shape_factor, curvature, slip)) / np.cos(
        magic_angle(stiffness_factor, shape_factor, curvature, shift)
    )
