"""The vehicle fit's time (issue 23's target: a 60 s four-wheel log at 50 Hz, four free
parameters, <= 10 s wall): calibrate -> fit on the synthetic car log (api.car_log), in process,
with the figures it finds."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from lugre_tire_ros import params as schema
from lugre_tire_ros.api.car_log import CAR_PARAMETERS, TRUE_TIRES, Manoeuvre, write_car_log

from .tables import Table

FREE = "front.sigma0[1],rear.sigma0[1],mu_k,mu_s"
#: The lateral-velocity fusion calibrate suggests for the log's sideslip noise (Hz).
SIDESLIP_HZ = 0.2


def vehicle_fit_table(quick: bool = False) -> Table:
    from lugre_tire_ros.api.calibrate import calibrate, calibrated_file_text
    from lugre_tire_ros.api.fit import run_fit
    from lugre_tire_ros.bag import open_bag
    from lugre_tire_ros.identification.fit import free_parameters

    duration = 18.0 if quick else 60.0
    base = Manoeuvre()
    manoeuvre = Manoeuvre(phases=tuple(phase * duration / base.duration for phase in base.phases))
    table = Table("vehicle_fit", "Vehicle fit on a car log (issue 23 target)", ["figure", "value"])
    with tempfile.TemporaryDirectory(prefix="lugre_tire_vehicle_fit_") as tmp:
        began = time.perf_counter()
        log = write_car_log(Path(tmp, "car.mcap"), manoeuvre, plant="exact")
        generated = time.perf_counter() - began
        start = Path(tmp, "car.yaml")
        start.write_text(
            "lugre_tire:\n  ros__parameters:\n"
            + "".join(
                f"    {name}: {value!r}\n" if isinstance(value, str) else f"    {name}: {value}\n"
                for name, value in CAR_PARAMETERS.items()
            )
        )
        params = schema.load_file(start)
        began = time.perf_counter()
        calibration = calibrate(open_bag(log.path), params)
        calibrated = Path(tmp, "calibrated.yaml")
        calibrated.write_text(
            calibrated_file_text(str(start), calibration.changes(), schema.NODE_NAME)
        )
        calibrated_s = time.perf_counter() - began
        began = time.perf_counter()
        outcome = run_fit(
            str(log.path),
            schema.load_file(calibrated),
            free_parameters(FREE),
            str(Path(tmp, "FITTED.yaml")),
            force=True,
            sideslip_hz=SIDESLIP_HZ,
        )
        fit_s = time.perf_counter() - began
    table.rows += [
        ["log s", duration],
        ["messages", log.messages],
        ["generation wall s (exact plant)", generated],
        ["calibrate wall s", calibrated_s],
        ["fit wall s", fit_s],
        ["fit model runs", outcome.result.evaluations],
    ]
    truth = {
        **{f"{axle}.sigma0[1]": TRUE_TIRES[f"{axle}.sigma0"][1] for axle in ("front", "rear")},
        "mu_k": TRUE_TIRES["mu_k"],
        "mu_s": TRUE_TIRES["mu_s"],
    }
    for parameter, value, verdict in zip(
        outcome.result.free, outcome.result.values, outcome.verdicts
    ):
        table.rows.append(
            [
                f"{parameter.name} (truth {truth[parameter.name]:g})",
                f"{value:.4g}: {verdict.status}",
            ]
        )
    table.notes.append(
        f"free {FREE}, --fuse-sideslip {SIDESLIP_HZ:g}, start at the default tire; target fit "
        "<= 10 s wall"
    )
    return table
