"""The estimator over held-input series: run_series, feed() in chunks and the live
hold / advance_to path give the same steps, with bounded memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from lugre_tire_ros import estimator, scenarios
from lugre_tire_ros.params import defaults

RADIUS = defaults()["wheel_radius"]


def lock_release_ramp(repeats: int = 1, every: int = 1):
    """(stamps ns, omega, vx, vy): lock_and_release then the 4 deg braking ramp, repeated, sampled
    every `every` ms (the estimator steps at 1 kHz)."""
    cycle = [scenarios.lock_and_release(wheel_radius=RADIUS), scenarios.braking_ramp(4.0, RADIUS)]
    omega, vx, vy = (
        np.tile(np.concatenate([getattr(e, key)[:-1] for e in cycle]), repeats)[::every]
        for key in ("omega", "vx", "vy")
    )
    return np.arange(len(omega), dtype=np.int64) * 1_000_000 * every, omega, vx, vy


def tires(columns, n):
    return [np.repeat(c[:, None], n, axis=1) * np.linspace(1.0, 0.9, n) for c in columns]


@pytest.mark.parametrize("model, n, every", [("exact", 1, 1), ("exact", 3, 3), ("kappa_ss", 2, 1)])
def test_chunks_and_live_steps_equal_one_series(model, n, every):
    p = {**defaults(), "model": model}
    stamps, *columns = lock_release_ramp(every=every)
    columns = tires(columns, n)
    steps, whole, whole_counts = estimator.TireForceEstimator(p, n).run_series(stamps, *columns)
    assert len(steps) == stamps[-1] // 1_000_000 + 1
    x = estimator.TireForceEstimator(p, n)
    bounds = [0, 1, 2, 700, 701, 1500, len(stamps) // 2, len(stamps)]
    parts = []
    for first, stop in zip(bounds[:-1], bounds[1:]):
        sl = slice(first, stop)
        parts.append(x.feed(stamps[sl], *(c[sl] for c in columns), final=stop == len(stamps)))
    chunked = np.concatenate([part[2] for part in parts])
    assert np.array_equal(np.concatenate([part[0] for part in parts]), steps)
    assert np.array_equal(chunked, whole) and np.array_equal(
        np.concatenate([part[3] for part in parts]), whole_counts
    )
    live = estimator.TireForceEstimator(p, n)
    samples = []
    for k, stamp in enumerate(stamps.tolist()):
        samples += live.advance_to(stamp)
        live.hold_spin(columns[0][k])
        live.hold_velocity(columns[1][k], columns[2][k])
        if k == 0:
            live.start(stamp)
    samples += live.advance_to(int(stamps[-1]), inclusive=True)
    assert [s.stamp_ns for s in samples] == steps.tolist()
    assert np.array_equal(np.array([s.forces for s in samples]), whole)


def test_feed_rows_name_the_held_sample():
    stamps, *columns = lock_release_ramp(every=4)
    x = estimator.TireForceEstimator(defaults())
    first = x.feed(stamps[:10], *(c[:10] for c in columns))
    assert np.array_equal(first[1], np.repeat(np.arange(9), 4))  # steps before the last sample
    second = x.feed(stamps[10:12], *(c[10:12] for c in columns), final=True)
    assert np.array_equal(second[1], [-1] * 4 + [0] * 4 + [1])  # -1: the sample held before


def test_memory_of_a_long_series_is_bounded():
    """The traced peak of a series grows with its length only by its inputs and outputs (~150 bytes
    per step), and the closure history holds at most its capacity."""
    stamps, omega, vx, vy = lock_release_ramp(4)

    def peak(steps: int):
        x = estimator.TireForceEstimator(defaults())
        x.run_series(stamps[:100], omega[:100], vx[:100], vy[:100])  # imports and caches
        tracemalloc.start()
        x.run_series(stamps[:steps], omega[:steps], vx[:steps], vy[:steps])
        size = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert x.model.history.records <= x.model.history.capacity
        return size

    short, long = peak(3000), peak(len(stamps))
    assert long - short <= 200 * (len(stamps) - 3000), (short, long)
