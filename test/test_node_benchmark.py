"""Smoke test of the node benchmark: it runs, and reports every figure (no timing assertions)."""

import numpy as np
import pytest

from benchmarks.node import delivery, missed_steps, run, steps_in

QOS_KEYS = {
    f"{qos}_{key}"
    for qos in ("sensor_data", "default")
    for key in ("steps", "received", "delivered", "missed", "p50_ms", "p99_ms", "max_ms")
}
KEYS = {
    "mode",
    "step_batch",
    "feed_hz",
    "duration_s",
    "rate_hz",
    "load_average",
    "bare_timer_cpu_per_tick_ms",
    "bare_events_timer_cpu_per_tick_ms",
    "node_cpu_s",
    "node_cpu_fraction",
    "node_cpu_per_step_ms",
    "node_cpu_over_bare_timer",
    "node_cpu_over_bare_events_timer",
    "node_estimator_cpu_per_step_ms",
    "node_main_thread_rest_cpu_per_step_ms",
    "node_other_threads_cpu_per_step_ms",
    "feed_cpu_fraction",
    "probe_sensor_data_cpu_fraction",
    "probe_default_cpu_fraction",
    "node_step_rate_hz",
    "node_overruns",
    "node_restarts",
    *QOS_KEYS,
    "missed_steps",
    "sensor_data_p99_ms_beside_bare_timers",
    "sensor_data_delivered_beside_bare_timers",
    "inputs_published",
    "input_to_output_p50_ms",
    "input_to_output_p99_ms",
    "input_to_output_max_ms",
}


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["wheel", "vehicle"])
def test_benchmark_runs_and_reports_every_figure(mode):
    result = run(duration_s=2.0, rate_hz=200.0, step_batch=5, feed_hz=50.0, mode=mode)
    assert set(result) == KEYS
    assert result["mode"] == mode and result["inputs_published"] > 0
    for qos in ("sensor_data", "default"):
        assert 0 < result[f"{qos}_received"] <= result[f"{qos}_steps"]
        assert 0 < result[f"{qos}_p50_ms"] <= result[f"{qos}_p99_ms"] <= result[f"{qos}_max_ms"]
    assert (
        result["bare_timer_cpu_per_tick_ms"] > 0
        and result["bare_events_timer_cpu_per_tick_ms"] > 0
    )
    # The estimator's CPU time, as the node's diagnostics count it, is a part of
    # the node's process CPU.
    assert 0 < result["node_estimator_cpu_per_step_ms"] < result["node_cpu_per_step_ms"]
    assert result["input_to_output_p50_ms"] > 0


def test_delivery_counts_the_grid_steps_of_the_window():
    period = 1_000_000  # ns at 1 kHz
    stamps = (np.array([3, 4, 5, 7, 8, 9, 10, 12]) * period + 250_000).astype(np.int64)
    receipts = stamps + np.array([1, 1, 1, 1, 1, 1, 1, 9]) * 100_000
    # Window [4.0, 11.0) ms holds the grid steps 4.25 ... 10.25 ms: 7, of which 6 were received.
    figures = delivery((stamps, receipts), (4 * period, 11 * period), 1000.0)
    assert (figures["steps"], figures["received"], figures["missed"]) == (7, 6, 1)
    assert figures["delivered"] == pytest.approx(6 / 7)
    assert figures["p50_ms"] == pytest.approx(0.1) and figures["max_ms"] == pytest.approx(0.1)
    assert (
        steps_in((0, 10 * period), 250_000, 1000.0) == 10
        and steps_in((0, 10 * period), 0, 1000.0) == 10
    )


def test_missed_steps_are_the_gaps_in_the_received_stamps():
    period = 1_000_000  # ns at 1 kHz
    stamps = np.array([0, 1, 2, 5, 6, 6, 9]) * period  # 3, 4, 7, 8 absent; 6 twice
    assert missed_steps(stamps, 1000.0) == 4
    assert missed_steps(np.arange(10) * period, 1000.0) == 0
