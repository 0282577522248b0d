"""`fit TIRE.tir`: LuGre parameters whose steady-state curves follow a Magic Formula tire's.

The measured curves are the file's steady-state Magic Formula (identification.magic_formula) at
one load and forward speed, camber 0: Fx over the slip ratio and Fy over the slip angle; the
model's are its own steady state, every slip point a tire of one model run (slip_inputs maps
slip to the package's inputs). identification.fit fits them, each channel divided by its MF peak;
Mz is reported, not fitted, as are the differences at other loads and speeds.
Guide: doc/tir.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import UserError
from ..estimator import TireForceEstimator
from ..identification.fit import FitResult, Verdict, fit, free_parameters, table_text, with_values
from ..identification.magic_formula import Forces, MagicFormula
from ..identification.tir import TireProperties, WheelRadius, read_tir
from ..model import TireInputs
from ..params import AXLES, NODE_NAME, has_axle_tires, model_wheel_radius, validate
from .tables import write_atomically

#: The fitted ranges: |kappa| <= KAPPA_MAX, |alpha| <= ALPHA_MAX_DEG, POINTS slip points each.
KAPPA_MAX = 0.3
ALPHA_MAX_DEG = 12.0
POINTS = 61
#: The default free set: the stiffness per axis (the slopes at the origin, Kx and Ky, which MF
#: gives per axis) and the friction curve g(v_r) (the peaks and the fall beyond them).
DEFAULT_FREE = "sigma0[0],sigma0[1],mu_k,mu_s,stribeck_velocity"
#: The operating points of the reported differences: (load, speed) as fractions of the
#: fitting ones. The model's forces scale with the load, where the MF's friction and
#: stiffness do not; its fitted friction curve g(v_r) makes its curves depend on the speed,
#: where a PAC2002 / MF 5.2 tire's do not.
OPERATING_FACTORS = ((0.5, 1.0), (1.0, 1.0), (1.5, 1.0), (1.0, 0.5), (1.0, 2.0))
#: The combined-slip grid of the reported differences: kappa x alpha, both ranges.
COMBINED_KAPPAS = 13
COMBINED_ALPHAS = 9
#: The start's mu_s and mu_k, relative to the MF's peak mu and its mean mu at the ends of the
#: ranges. The MF's knee is sharper than the model's steady state at one friction value: on the
#: shared PAC2002 files the fit settles at mu_s about 3 x the peak, mu_k about 0.8-0.95 x the end
#: value and v_s about 1 m/s; started with mu_s near mu_k, or v_s large, it ends at v_s -> 0 (one
#: friction value, about twice the RMS difference) or on the mu_s >= mu_k wall.
START_MU_S = 2.0
START_MU_K = 0.85
#: Slip of the model's slopes at the origin (the start's sigma0): kappa, and tan(alpha).
SMALL_SLIP = 2e-3


class Curves(NamedTuple):
    """Pure-slip curves: fx (R,) N along the kappa sweep, fy (R,) N and mz (R,) N m
    along the alpha sweep."""

    fx: np.ndarray
    fy: np.ndarray
    mz: np.ndarray


class ChannelRms(NamedTuple):
    """RMS difference of the model from the Magic Formula, % of the MF's peak |value|
    on its pure sweep."""

    fx: float
    fy: float
    mz: float


@dataclass(frozen=True)
class Deviation:
    """The fitted set's difference from the MF at one load and speed: pure sweeps, and the combined
    grid (None where the file has no combined-slip coefficients)."""

    load: float  # N
    speed: float  # m/s
    load_factor: float  # of the fitting load
    speed_factor: float  # of the fitting speed
    pure: ChannelRms
    combined: ChannelRms | None


@dataclass(frozen=True)
class TirFit:
    """A fit of one .tir: the file, the operating point, the radius written, the fit, each free
    parameter's verdict and the differences."""

    tire: TireProperties
    load: float  # N
    speed: float  # m/s
    radius: WheelRadius
    result: FitResult
    verdicts: list[Verdict]
    deviations: list[Deviation]


def kappa_sweep() -> np.ndarray:
    return np.linspace(-KAPPA_MAX, KAPPA_MAX, POINTS)


def alpha_sweep() -> np.ndarray:
    """Slip angles, rad."""
    return np.radians(np.linspace(-ALPHA_MAX_DEG, ALPHA_MAX_DEG, POINTS))


def slip_inputs(kappa, alpha, speed: float, radius: float, load: float) -> TireInputs:
    """Held inputs of slip ratios kappa and slip angles alpha (rad, ISO), one tire each:
    vx = V, vy = V tan(alpha), omega = V (1 + kappa) / r, Fn = load."""
    kappa, alpha = np.broadcast_arrays(np.asarray(kappa, float), np.asarray(alpha, float))
    return TireInputs.of(
        speed * (1.0 + kappa) / radius, speed, speed * np.tan(alpha), load, n=kappa.size
    )


def steady_forces(params: dict, kappa, alpha, speed: float, load: float) -> Forces:
    """The model's steady-state forces (sec. 4.4) at each (kappa, alpha), one model run for all."""
    inputs = slip_inputs(kappa, alpha, speed, model_wheel_radius(params), load)
    model = TireForceEstimator(params, n=len(inputs.omega)).model
    model.initialize(inputs)
    out = model.output(inputs)
    return Forces(out[:, 0], out[:, 1], out[:, 2])


def sweep_curves(forces_of) -> Curves:
    """The pure-slip curves of forces_of(kappa, alpha) -> Forces, both sweeps in one call."""
    kappa, alpha = kappa_sweep(), alpha_sweep()
    forces = forces_of(
        np.concatenate([kappa, np.zeros(POINTS)]), np.concatenate([np.zeros(POINTS), alpha])
    )
    return Curves(forces.fx[:POINTS], forces.fy[POINTS:], forces.mz[POINTS:])


def mf_curves(mf: MagicFormula, load: float, speed: float) -> Curves:
    return sweep_curves(lambda kappa, alpha: mf.pure(load, kappa, alpha, speed))


def lugre_curves(params: dict, load: float, speed: float) -> Curves:
    return sweep_curves(lambda kappa, alpha: steady_forces(params, kappa, alpha, speed, load))


def rms_percent(model: Forces | Curves, reference: Forces | Curves, peaks: Curves) -> ChannelRms:
    """Per channel 100 RMS(model - reference) / peak |value| (peaks: the MF's pure curves)."""
    return ChannelRms(
        *(
            100.0 * float(np.sqrt(np.mean((np.asarray(a) - b) ** 2)) / np.abs(peak).max())
            for a, b, peak in zip(model, reference, peaks)
        )
    )


def deviations(mf: MagicFormula, params: dict, load: float, speed: float) -> list[Deviation]:
    """The fitted set's RMS differences from the MF at the OPERATING_FACTORS of load and speed (the
    model's normal_force input the load, as the node's would be)."""
    rows = []
    for load_factor, speed_factor in OPERATING_FACTORS:
        at, going = load_factor * load, speed_factor * speed
        reference = mf_curves(mf, at, going)
        pure = rms_percent(lugre_curves(params, at, going), reference, reference)
        combined = None
        if mf.tire.has_combined_slip:
            kappa, alpha = np.meshgrid(
                np.linspace(-KAPPA_MAX, KAPPA_MAX, COMBINED_KAPPAS),
                np.radians(np.linspace(-ALPHA_MAX_DEG, ALPHA_MAX_DEG, COMBINED_ALPHAS)),
            )
            combined = rms_percent(
                steady_forces(params, kappa.ravel(), alpha.ravel(), going, at),
                mf.combined(at, kappa.ravel(), alpha.ravel(), going),
                reference,
            )
        rows.append(Deviation(at, going, load_factor, speed_factor, pure, combined))
    return rows


def start_values(params: dict, free, mf: MagicFormula, load: float, speed: float) -> dict:
    """params with the free sigma0, mu_s, mu_k and stribeck_velocity started from the MF's curves:
    sigma0 per axis scaled so that the model's slope at the origin is the MF's Kx and Ky (it is
    about proportional to sigma0); mu_s START_MU_S x the larger MF peak mu = D / Fz, mu_k
    START_MU_K x the MF's mean |F| / Fz at the ends of the ranges (within the fixed one of them, if
    one is), v_s the slip speed kappa V at the MF's Fx peak."""
    longitudinal, lateral = mf.longitudinal(load), mf.lateral(load)
    small = np.array([-SMALL_SLIP, SMALL_SLIP])
    slopes = steady_forces(
        params,
        np.concatenate([small, 0.0 * small]),
        np.concatenate([0.0 * small, np.arctan(small)]),
        speed,
        load,
    )
    model_kx = (slopes.fx[1] - slopes.fx[0]) / (2.0 * SMALL_SLIP)
    model_ky = (slopes.fy[3] - slopes.fy[2]) / (2.0 * SMALL_SLIP)
    curves, kappa = mf_curves(mf, load, speed), kappa_sweep()
    traction = kappa > 0.0
    peak = max(float(np.max(longitudinal.peak)), float(np.max(lateral.peak))) / load
    ends = np.abs([curves.fx[0], curves.fx[-1], curves.fy[0], curves.fy[-1]]) / load
    start = {
        "sigma0[0]": params["sigma0"][0] * longitudinal.slip_stiffness / model_kx,
        "sigma0[1]": params["sigma0"][1] * lateral.slip_stiffness / model_ky,
        "mu_s": START_MU_S * peak,
        "mu_k": START_MU_K * float(np.mean(ends)),
        "stribeck_velocity": float(kappa[traction][np.argmax(curves.fx[traction])]) * speed,
    }
    chosen = [p for p in free if p.name in start]
    names = {p.name for p in chosen}
    if "mu_s" not in names:  # mu_s >= mu_k, with the fixed one
        start["mu_k"] = min(start["mu_k"], params["mu_s"])
    if "mu_k" not in names:
        start["mu_s"] = max(start["mu_s"], params["mu_k"])
    return with_values(params, chosen, [start[p.name] for p in chosen]) if chosen else params


def operating_point(
    tire: TireProperties, load: float | None, speed: float | None
) -> tuple[float, float]:
    """(load, speed): the given ones checked, else FNOMIN and LONGVL; UserError for a load outside
    FZMIN..FZMAX, a speed <= 0 or no speed at all."""
    low, high = tire.load_range
    if load is None:
        load = tire.nominal_load
    elif not low <= load <= high:
        raise UserError(
            f"--load {load:g} N is outside {tire.source}'s FZMIN..FZMAX ({low:g}..{high:g} N)"
        )
    if speed is None:
        speed = tire.reference_speed
        if speed is None:
            raise UserError(f"{tire.source} has no LONGVL (its measurement speed): give --speed")
    if not speed > 0.0:
        raise UserError(f"the speed must be > 0 m/s (forward), got {speed:g}")
    return float(load), float(speed)


def run_tir_fit(
    path: str,
    params: dict,
    free_text: str | None,
    output: str,
    load: float | None = None,
    speed: float | None = None,
    plot: str | None = None,
) -> TirFit:
    """Fit the free parameters (default DEFAULT_FREE) to the .tir's curves, then write FITTED.yaml
    (normal_force the load, wheel_radius the file's rolling radius at it) and the plot; nothing is
    written if the input is bad."""
    for target in filter(None, (output, plot)):
        if not Path(target).resolve().parent.is_dir():
            raise UserError(f"{target}: directory {Path(target).parent} does not exist")
    if not Path(path).is_file():
        raise UserError(f"{path}: no such file")
    tire = read_tir(path)
    load, speed = operating_point(tire, load, speed)
    free = free_parameters(free_text or DEFAULT_FREE)
    if has_axle_tires(params) or any(p.parameter.split(".")[0] in AXLES for p in free):
        raise UserError(
            "a .tir is one tire: fit it with the shared tire parameters (no front.* or rear.*), "
            "then put the fitted values under front: or rear: of a car whose axles differ"
        )
    mf = MagicFormula(tire)
    radius = tire.rolling_radius(load)
    start = start_values(
        validate({"normal_force": load, "wheel_radius": radius.value}, base=params),
        free,
        mf,
        load,
        speed,
    )
    measured = mf_curves(mf, load, speed)

    def model_forces(candidate: dict) -> np.ndarray:
        curves = lugre_curves(candidate, load, speed)
        return np.column_stack([curves.fx, curves.fy])

    result = fit(start, free, model_forces, np.column_stack([measured.fx, measured.fy]))
    fitted = TirFit(
        tire,
        load,
        speed,
        radius,
        result,
        result.verdicts(),
        deviations(mf, result.params, load, speed),
    )
    if plot:
        plot_tir_fit(plot, fitted, mf, start)
    write_atomically(output, lambda handle: handle.write(fitted_text(fitted)))
    return fitted


def fitted_text(fitted: TirFit) -> str:
    """FITTED.yaml: the parameters with the fitted values as a node parameter file, under a header
    of the tire, operating point, radius, free parameters' verdicts and differences from the MF."""
    import yaml

    result = fitted.result
    header = [
        f"# lugre-tire fit of {Path(fitted.tire.source).name} ({fitted.tire.format}) at Fz = "
        f"{fitted.load:g} N, V = {fitted.speed:g} m/s, camber 0: "
        f"{', '.join(p.name for p in result.free)}",
        f"# wheel_radius: {fitted.radius.source}",
    ]
    header += [
        f"# {p.name}: {v.status}: {v.reason}"
        for p, v in zip(result.free, fitted.verdicts)
        if v.reason
    ]
    header += [f"# {line}" for line in deviation_lines(fitted)]
    values = {
        name: list(value) if isinstance(value, tuple) else value
        for name, value in result.params.items()
        if value is not None
    }
    body = yaml.safe_dump(
        {NODE_NAME: {"ros__parameters": values}}, sort_keys=False, default_flow_style=None
    )
    return "\n".join(header) + "\n" + body


def deviation_lines(fitted: TirFit) -> list[str]:
    """The RMS differences from the MF, one line per operating point."""
    lines = [
        f"RMS difference from the Magic Formula, % of its peak (|kappa| <= {KAPPA_MAX:g}, "
        f"|alpha| <= {ALPHA_MAX_DEG:g} deg):"
    ]
    for row in fitted.deviations:
        loads, speeds = f"({row.load_factor:g}x),", f"({row.speed_factor:g}x):"
        text = (
            f"  Fz {row.load:6.0f} N {loads:<8} V {row.speed:5.1f} m/s {speeds:<8} "
            f"pure Fx {row.pure.fx:5.2f}  Fy {row.pure.fy:5.2f}  Mz {row.pure.mz:6.2f}"
        )
        if row.combined is not None:
            text += (
                f"   combined Fx {row.combined.fx:5.2f}  Fy {row.combined.fy:5.2f}  "
                f"Mz {row.combined.mz:6.2f}"
            )
        lines.append(text)
    if fitted.deviations[0].combined is None:
        lines.append("  (no combined-slip coefficients in the file: combined slip not compared)")
    return lines


def report_text(fitted: TirFit) -> str:
    return "\n".join(
        [
            table_text(fitted.result, fitted.verdicts),
            f"fitted at Fz = {fitted.load:g} N, V = {fitted.speed:g} m/s ({fitted.tire.format}); "
            f"wheel_radius {fitted.radius.value:.4g} m: {fitted.radius.source}",
            *deviation_lines(fitted),
            f"model runs: {fitted.result.evaluations}",
        ]
    )


def plot_tir_fit(path: str, fitted: TirFit, mf: MagicFormula, start: dict) -> None:
    """Fx(kappa), Fy(alpha), Mz(alpha): the MF and the fitted model at the OPERATING_FACTORS loads
    at the fitting speed, the start at the fitting load."""
    try:
        import matplotlib
    except ImportError:
        raise UserError("--plot needs matplotlib (pip install 'lugre_tire_ros[plot]')") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kappa, alpha = kappa_sweep(), np.degrees(alpha_sweep())
    figure, axes = plt.subplots(1, 3, figsize=(10.5, 3.3))
    panels = (
        ("fx (N)", "slip ratio kappa", kappa),
        ("fy (N)", "slip angle alpha (deg)", alpha),
        ("mz (N m)", "slip angle alpha (deg)", alpha),
    )
    at_speed = [row for row in fitted.deviations if row.speed_factor == 1.0]
    for row, color in zip(at_speed, ("tab:blue", "tab:green", "tab:red")):
        reference, model = (
            mf_curves(mf, row.load, fitted.speed),
            lugre_curves(fitted.result.params, row.load, fitted.speed),
        )
        for k, (axis, (label, xlabel, x)) in enumerate(zip(axes, panels)):
            axis.plot(
                x,
                reference[k],
                color=color,
                lw=1.6,
                label=f"MF {row.load:.0f} N" if k == 0 else None,
            )
            axis.plot(
                x,
                model[k],
                "--",
                color=color,
                lw=1.2,
                label=f"LuGre {row.load:.0f} N" if k == 0 else None,
            )
            axis.set_ylabel(label)
            axis.set_xlabel(xlabel)
    initial = lugre_curves(start, fitted.load, fitted.speed)
    for k, (axis, (_, _, x)) in enumerate(zip(axes, panels)):
        axis.plot(x, initial[k], ":", color="0.5", lw=1, label="start" if k == 0 else None)
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=6, loc="lower right")
    figure.suptitle(
        f"{Path(fitted.tire.source).name}: Magic Formula (solid) and fitted LuGre steady state "
        f"(dashed), V = {fitted.speed:g} m/s",
        fontsize=9,
    )
    figure.tight_layout()
    figure.savefig(path, dpi=80)
    plt.close(figure)
