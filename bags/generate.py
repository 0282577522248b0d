"""Regenerate the bundled bags: python bags/generate.py [DIRECTORY] (default: this directory);
python bags/generate.py car-log OUT.mcap [PEAK_G]: the synthetic car log of
lugre_tire_ros.api.car_log."""

from __future__ import annotations

import sys
from pathlib import Path

from lugre_tire_ros.api.bundled_bags import generate
from lugre_tire_ros.cli import ensure_ament_prefix

if __name__ == "__main__":
    ensure_ament_prefix()
    if sys.argv[1:2] == ["car-log"]:
        from lugre_tire_ros.api.car_log import Manoeuvre, write_car_log

        log = write_car_log(
            sys.argv[2], Manoeuvre(peak_g=float(sys.argv[3]) if len(sys.argv) > 3 else 0.6)
        )
        print(f"{log.path} ({log.messages} messages)")
    else:
        for path in generate(
            sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parent
        ):
            print(f"{path} ({path.stat().st_size} bytes)")
