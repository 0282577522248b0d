"""The estimator's offline path in segments (estimator.SEGMENT_ROWS): the same results as one
model.run over the whole series, with bounded memory."""
from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from lugre_tire_ros import estimator, scenarios
from lugre_tire_ros.model import offline
from lugre_tire_ros.params import defaults

RADIUS = defaults()["wheel_radius"]


def lock_release_ramp(repeats: int = 1):
    """(stamps ns, omega, vx, vy) at 1 kHz: lock_and_release then the 4 deg braking ramp, repeated."""
    cycle = [scenarios.lock_and_release(wheel_radius=RADIUS), scenarios.braking_ramp(4.0, RADIUS)]
    omega, vx, vy = (np.tile(np.concatenate([getattr(e, key)[:-1] for e in cycle]), repeats)
                     for key in ("omega", "vx", "vy"))
    return np.arange(len(omega), dtype=np.int64) * 1_000_000, omega, vx, vy


def series_run(p, n, segment_rows, monkeypatch, deferred=False):
    """(forces, counts, estimator) of the series by run_series, or (deferred) as the batched node
    steps it: defer(), advance_to and hold per sample, finish()."""
    monkeypatch.setattr(estimator, "SEGMENT_ROWS", segment_rows)
    stamps, *columns = lock_release_ramp()
    columns = [np.repeat(c[:, None], n, axis=1) * np.linspace(1.0, 0.9, n) for c in columns]
    x = estimator.TireForceEstimator(p, n)
    if not deferred:
        _, forces, counts = x.run_series(stamps, *columns)
        return forces, counts, x
    x.defer()
    for k, stamp in enumerate(stamps.tolist()):
        x.advance_to(stamp)
        x.hold_spin(columns[0][k])
        x.hold_velocity(columns[1][k], columns[2][k])
        if k == 0:
            x.start(stamp)
    x.advance_to(int(stamps[-1]), inclusive=True)
    forces, counts = x.finish()
    return forces, counts, x


@pytest.mark.parametrize("model, n, deferred", [("exact", 1, False), ("exact", 3, False), ("exact", 1, True),
                                                ("kappa", 2, False)])
def test_segments_equal_one_run(model, n, deferred, monkeypatch):
    p = {**defaults(), "model": model}
    whole, whole_counts, _ = series_run(p, n, 10**9, monkeypatch, deferred)
    calls = []
    if model == "exact":
        run = offline.run
        monkeypatch.setattr(offline, "run", lambda m, inputs, resume=False: calls.append(inputs.omega.shape)
                            or run(m, inputs, resume))
    segmented, counts, x = series_run(p, n, 600, monkeypatch, deferred)
    assert len(whole) == len(segmented) > 4 * 600 // n
    # segments differ from one run only in rounding (offline._records sums S and Lambda in the
    # live history's order, so a resumed run continues them exactly)
    assert np.abs(segmented - whole).max() <= 1e-12 * np.abs(whole).max()
    assert np.array_equal(counts, whole_counts)
    if model == "exact":
        assert len(calls) > 2 and all(rows * tires <= 600 for rows, tires in calls)
        assert x.model.history.records <= x.model.history.capacity


def test_memory_of_a_segmented_run_is_bounded(monkeypatch):
    """The peak traced memory of the offline path hardly grows with the length of the series
    (the inputs and outputs do, ~100 bytes per step) and the history holds at most its capacity."""
    monkeypatch.setattr(estimator, "SEGMENT_ROWS", 1000)
    stamps, omega, vx, vy = lock_release_ramp(4)

    def peak(steps: int):
        x = estimator.TireForceEstimator(defaults())
        x.run_series(stamps[:100], omega[:100], vx[:100], vy[:100])         # imports and caches
        tracemalloc.start()
        x.run_series(stamps[:steps], omega[:steps], vx[:steps], vy[:steps])
        size = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert x.model.history.records <= x.model.history.capacity
        return size

    short, long = peak(3000), peak(len(stamps))
    assert long - short <= 200 * (len(stamps) - 3000), (short, long)
