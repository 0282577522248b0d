#!/usr/bin/env python3
"""Replay the comma2k19 RAV4 minute in vehicle mode and compare the summed tire forces with m a.

    python scripts/rav4_check.py BAG [--out DIR]

BAG is the comma2k19 RAV4 minute (comma2k19_rav4_2018-08-02_seg40), a third-party log that is
not in this repository.
Writes DIR/rav4.csv and DIR/rav4.png (sum Fx vs m a_x, sum Fy vs m a_y from the phone IMU,
both low-passed to 1 Hz) and prints the agreement (bias, RMS difference, correlation).
A minute of highway driving with CAN wheel speeds is a plumbing and plausibility check,
not a validation: the IMU is a phone of unknown mounting and no lateral velocity is measured.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REMAPS = {
    "/vehicle/wheel_speeds": "/joint_states",
    "/vehicle/twist": "/body_twist",
    "/vehicle/steering_wheel_angle": "/steering_wheel_angle",
}


def low_pass(t: np.ndarray, x: np.ndarray, seconds: float) -> np.ndarray:
    """Centred moving average over `seconds` (uniform enough sampling assumed)."""
    width = max(1, int(round(seconds / np.median(np.diff(t)))))
    kernel = np.ones(width) / width
    return np.convolve(
        np.pad(x, (width // 2, width - 1 - width // 2), mode="edge"), kernel, mode="valid"
    )


def compare(bag: Path, out: Path) -> dict:
    from lugre_tire_ros.api.params_file import load_params
    from lugre_tire_ros.api.replay import replay
    from lugre_tire_ros.api.tables import write_forces
    from lugre_tire_ros.bag import open_bag

    params = load_params(str(ROOT / "config" / "rav4_2018.yaml"))
    reader = open_bag(bag)
    result = replay(reader, params, None, REMAPS)
    out.mkdir(parents=True, exist_ok=True)
    write_forces(out / "rav4.csv", result.t, result.forces, ("fl", "fr", "rl", "rr", "body"))
    imu_t, imu_a = [], []
    for message in open_bag(bag).messages(topics=["/imu"]):
        msg = reader.deserialize(message)
        imu_t.append(message.log_time_ns / 1e9)
        imu_a.append((msg.linear_acceleration.x, msg.linear_acceleration.y))
    imu_t, imu_a = np.array(imu_t), np.array(imu_a)
    body = result.forces[:, 4, :2]
    t = result.t
    mass = params["mass"]
    figures = {}
    smooth_force = np.column_stack([low_pass(t, body[:, i], 1.0) for i in range(2)])
    smooth_ma = np.column_stack([low_pass(imu_t, mass * imu_a[:, i], 1.0) for i in range(2)])
    ma_on_steps = np.column_stack([np.interp(t, imu_t, smooth_ma[:, i]) for i in range(2)])
    for i, axis in enumerate("xy"):
        difference = smooth_force[:, i] - ma_on_steps[:, i]
        figures[axis] = {
            "bias_N": float(difference.mean()),
            "rms_N": float(np.sqrt(np.mean(difference**2))),
            "correlation": float(np.corrcoef(smooth_force[:, i], ma_on_steps[:, i])[0, 1]),
            "rms_ma_N": float(np.sqrt(np.mean(ma_on_steps[:, i] ** 2))),
        }
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        for i, axis in enumerate("xy"):
            axes[i].plot(t - t[0], smooth_force[:, i], label=f"sum F{axis} (tires, 1 s mean)")
            axes[i].plot(t - t[0], ma_on_steps[:, i], label=f"m a_{axis} (phone IMU, 1 s mean)")
            axes[i].set_ylabel(f"F{axis} (N)")
            axes[i].grid(True, alpha=0.3)
            axes[i].legend(fontsize=8)
        axes[1].set_xlabel("t (s)")
        axes[0].set_title("comma2k19 RAV4, vehicle mode: summed tire forces vs m a")
        fig.savefig(out / "rav4.png", dpi=110, bbox_inches="tight")
        plt.close(fig)
    except ImportError:
        pass
    figures["steps"] = result.steps
    figures["finite"] = bool(np.all(np.isfinite(result.forces)))
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag", help="the comma2k19 RAV4 minute (a rosbag2 bag directory or .mcap)")
    parser.add_argument("--out", default="rav4_output")
    args = parser.parse_args()
    if not Path(args.bag).exists():
        print(f"rav4_check: {args.bag}: no such bag", file=sys.stderr)
        return 2
    figures = compare(Path(args.bag), Path(args.out))
    for key, value in figures.items():
        print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
