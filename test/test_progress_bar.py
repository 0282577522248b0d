"""replay's progress bar on a terminal: the share done, the time elapsed and the ETA."""

import io

from lugre_tire_ros.verbs import ProgressBar


def test_eta_extrapolates_the_rate_so_far():
    times = iter([100.0, 101.0, 130.0, 7300.0, 7301.0])  # s: made, then one call each
    stream = io.StringIO()
    bar = ProgressBar(stream, clock=lambda: next(times))
    bar(0, 200)
    assert stream.getvalue().endswith(
        "[........................................] 0/200 messages, 0:01 elapsed\x1b[K"
    )
    bar(50, 200)  # a quarter in 30 s: 90 s to go
    assert stream.getvalue().endswith(
        "[##########..............................] 50/200 messages, 0:30 elapsed, ETA 1:30\x1b[K"
    )
    bar(100, 200)  # half in 2 h: as long again
    assert "2:00:00 elapsed, ETA 2:00:00" in stream.getvalue().rsplit("\r", 1)[1]
    bar(200, 200)
    assert stream.getvalue().endswith(f"[{'#' * 40}] 200/200 messages, done in 2:00:01\x1b[K\n")
