#!/usr/bin/env python3
"""A minute of vehicle-mode inputs at rest against a minute at 20 m/s: the offline path's cost.

    python scripts/standstill_cost.py [SECONDS]

Four tires at the default 1 kHz, 25 Hz inputs with 5 mm/s RMS velocity noise on every wheel;
prints the steps, wall and CPU time, and the largest |F| / Fn, of each run.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from lugre_tire_ros.estimator import NS, TireForceEstimator


def main() -> int:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    rng = np.random.default_rng(1)
    t = np.arange(0.0, seconds, 0.04)
    shape, load = (len(t), 4), 4000.0
    for label, speed in (("at 20 m/s", 20.0), ("at rest", 0.0)):
        estimator = TireForceEstimator({"mode": "vehicle"}, n=4)
        omega = np.full(shape, speed / estimator.params["wheel_radius"])
        vx, vy = speed + 0.005 * rng.standard_normal(shape), 0.005 * rng.standard_normal(shape)
        wall, cpu = time.perf_counter(), time.process_time()
        steps, forces, _ = estimator.run_series(
            np.round(t * NS).astype(np.int64), omega, vx, vy, np.full(shape, load)
        )
        print(
            f"{label}: {len(steps)} steps, wall {time.perf_counter() - wall:.1f} s, CPU "
            f"{time.process_time() - cpu:.1f} s, max |F|/Fn "
            f"{np.hypot(*forces[..., :2].T).max() / load:.4f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
