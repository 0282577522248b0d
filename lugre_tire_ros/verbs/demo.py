"""lugre-tire demo --out DIR: replay the bundled braking-ramp bag and plot the forces.

`make demo` runs it; the plot is the docs' landing-page figure.
Guide: README.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "replay a bundled bag through the estimator; write an MCAP, a CSV and a PNG plot"


def bundled_bag(name: str) -> Path:
    """A bag from bags/ of the source tree, or share/lugre_tire_ros/bags of an install."""
    import sys

    for root in (
        Path(__file__).resolve().parents[2] / "bags",
        Path(sys.prefix) / "share" / "lugre_tire_ros" / "bags",
    ):
        if (root / name).is_file():
            return root / name
    from ..errors import UserError

    raise UserError(f"bundled bag {name} not found (run bags/generate.py)")


def add_arguments(parser) -> None:
    parser.add_argument("--out", default="demo_output", metavar="DIR", help="output directory")
    parser.add_argument("--bag", default="braking_ramp_4deg.mcap", help="bundled bag to replay")


def run(args) -> int:
    from ..api.figures import plot_forces
    from . import replay

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    source = bundled_bag(args.bag)
    mcap, csv = out / "tire_force.mcap", out / "tire_force.csv"
    # The replay verb's own parser fills every option's default, so the demo
    # never lags its options.
    replay_parser = argparse.ArgumentParser(prog="lugre-tire replay")
    replay.add_arguments(replay_parser)
    replay_args = replay_parser.parse_args([str(source), "--output", str(mcap), "--csv", str(csv)])
    replay_args.ros_args = []
    status = replay.run(replay_args)
    png = plot_forces(
        csv, out / "tire_force.png", f"lugre_tire_ros demo: {source.name}, exact quartic model"
    )
    for path in (mcap, csv, png):
        print(path)
    return status
