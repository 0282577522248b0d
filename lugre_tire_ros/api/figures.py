"""The paper's Figures 4, 5 and 6 regenerated from this code (section-5 excitation), as PNG.

`lugre-tire figures` and `make docs` draw them with matplotlib, imported here only.
Guide: doc/model.md (the paper's figures).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import model, params, scenarios
from ..errors import UserError
from ..model import TireInputs
from ..model.friction import FrictionLaw, relax

NORMAL_FORCE = 4000.0


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UserError("figures need matplotlib: pip install 'lugre_tire_ros[plot]'") from None
    return plt


def history(p: dict, excitation) -> np.ndarray:
    """Paper-sign Fx, Fy, Mz (the reaction on the road, -1 x ROS) over the excitation."""
    m = model.build(p)
    out = np.empty((len(excitation.t), 3))
    for k in range(len(excitation.t)):
        u = TireInputs.of(excitation.omega[k], excitation.vx[k], excitation.vy[k], NORMAL_FORCE)
        if k == 0:
            m.initialize(u)
        out[k] = -m.output(u)[0]
        m.step(u)
    return out


def _caption(p: dict, extra: str) -> str:
    import textwrap

    return textwrap.fill(
        f"{extra}; sigma1 = {p['sigma1'][0]} s/m, sigma2 = {p['sigma2'][0]} s/m, mu_k = "
        f"{p['mu_k']}, mu_s = {p['mu_s']}, v_s = {p['stribeck_velocity']} m/s, gamma = "
        f"{p['stribeck_exponent']}, L = {p['patch_length']} m, r = {p['wheel_radius']} m, Fn = "
        f"{NORMAL_FORCE:g} N; omega: 32 -> 0 rad/s in 2 s",
        150,
    )


def _label_rows(axes, names) -> None:
    """y label per row of a (rows, 2) grid of axes, and a light grid on each."""
    for row, name in enumerate(names):
        for ax in axes[row]:
            ax.set_ylabel(name)
            ax.grid(True, alpha=0.3)


def _save(plt, fig, path: Path, title: str, caption: str, bottom: float) -> Path:
    """Title, the parameter caption below the axes, PNG at path."""
    fig.suptitle(title)
    fig.subplots_adjust(bottom=bottom)
    fig.text(0.01, 0.005, caption, fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure4(out: Path, plt) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for column, s0 in enumerate((150.0, 500.0)):
        p = params.validate({"distribution": "uniform", "sigma0": [s0, s0]})
        excitation = scenarios.braking_ramp(4.0, p["wheel_radius"])
        for name, label, style in (
            ("kappa", "kappa = 1.2", "--"),
            ("kappa_ss", "kappa_ss", ":"),
            ("exact", "exact lumped", "-"),
        ):
            f = history(dict(p, model=name), excitation)
            for row in (0, 1):
                axes[row, column].plot(excitation.t, f[:, row], style, label=label)
        axes[0, column].set_title(f"uniform load, sigma0 = {s0:g} 1/m, alpha = 4 deg")
        axes[1, column].set_xlabel("t (s)")
    _label_rows(axes, ("Fx (N)", "Fy (N)"))
    axes[0, 0].legend()
    return _save(
        plt,
        fig,
        out / "figure4.png",
        "Fig. 4: exact lumped vs approximate lumped models",
        _caption(p, "paper sign"),
        bottom=0.12,
    )


def figure5(out: Path, plt) -> Path:
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    for column, alpha in enumerate((4.0, 15.0)):
        p = params.validate({"sigma0": [500.0, 500.0]})
        excitation = scenarios.braking_ramp(alpha, p["wheel_radius"])
        runs = (
            ("trapezoidal", "exact", "trapezoidal (exact)", "-"),
            ("quartic", "exact", "quartic (exact)", "--"),
            ("trapezoidal", "kappa_ss", "approximate lumped (trapezoidal)", ":"),
        )
        for distribution, name, label, style in runs:
            f = history(dict(p, distribution=distribution, model=name), excitation)
            for row in range(3):
                axes[row, column].plot(excitation.t, f[:, row], style, label=label)
        axes[0, column].set_title(f"sigma0 = 500 1/m, alpha = {alpha:g} deg")
        axes[2, column].set_xlabel("t (s)")
    _label_rows(axes, ("Fx (N)", "Fy (N)", "Mz (N m)"))
    axes[0, 0].legend(fontsize=8)
    return _save(
        plt,
        fig,
        out / "figure5.png",
        "Fig. 5: trapezoidal and quartic loads (same Fn and pneumatic trail)",
        _caption(p, f"paper sign; trapezoid a = {p['trapezoid_a']} m, b = {p['trapezoid_b']} m"),
        bottom=0.1,
    )


def figure6(out: Path, plt) -> Path:
    p = params.validate({"sigma0": [500.0, 500.0]})
    law = FrictionLaw.from_params(p)
    xi = np.linspace(0.0, p["patch_length"], 400)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, alpha in zip(axes, (4.0, 15.0)):
        excitation = scenarios.braking_ramp(alpha, p["wheel_radius"])
        for omega in (32.0, 20.0):
            vr = np.array([omega * p["wheel_radius"] - excitation.vx[0], -excitation.vy[0]])
            z = relax(vr[None, :], law.c0(vr)[None, :], xi[:, None] / (omega * p["wheel_radius"]))
            ax.plot(xi, -z[:, 1] * 1e3, label=f"omega = {omega:g} rad/s")
        ax.axvline(p["trapezoid_a"], color="0.7", lw=0.8)
        ax.axvline(p["trapezoid_b"], color="0.7", lw=0.8)
        ax.set_title(f"alpha = {alpha:g} deg")
        ax.set_xlabel("xi (m)   (a, b marked)")
        ax.set_ylabel("z_ss,y (mm, paper sign)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    return _save(
        plt,
        fig,
        out / "figure6.png",
        "Fig. 6: steady-state lateral deflection along the patch",
        _caption(p, "sigma0 = 500 1/m"),
        bottom=0.25,
    )


def make_figures(out_dir: str | Path) -> list[Path]:
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [figure4(out, plt), figure5(out, plt), figure6(out, plt)]


def plot_forces(csv_path: Path, png_path: Path, title: str) -> Path:
    """PNG of fx, fy, mz from a t,fx,fy,mz CSV."""
    plt = _pyplot()
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, column, label in zip(axes, (1, 2, 3), ("fx (N)", "fy (N)", "mz (N m)")):
        ax.plot(data[:, 0] - data[0, 0], data[:, column])
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s, from the first step)")
    axes[0].set_title(title)
    fig.savefig(png_path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return png_path
