"""Vehicle mode through the offline replay: the real RAV4 log (third-party: skipped without it)."""

from pathlib import Path

import numpy as np

from lugre_tire_ros.api.params_file import load_params
from lugre_tire_ros.api.replay import replay
from lugre_tire_ros.bag import open_bag
from lugre_tire_ros.inputs import output_topics
from third_party import RAV4_MINUTE, needs_rav4_minute

ROOT = Path(__file__).resolve().parents[1]
REMAPS = {
    "/vehicle/wheel_speeds": "/joint_states",
    "/vehicle/twist": "/body_twist",
    "/vehicle/steering_wheel_angle": "/steering_wheel_angle",
}


@needs_rav4_minute
def test_rav4_log_replays_in_vehicle_mode(tmp_path):
    params = load_params(str(ROOT / "config" / "rav4_2018.yaml"))
    result = replay(open_bag(RAV4_MINUTE), params, tmp_path / "out.mcap", REMAPS, duration=1.0)
    assert result.forces.shape == (result.steps, 5, 3) and result.steps > 900
    assert np.all(np.isfinite(result.forces))
    assert sum(result.dropped.values()) == 0
    topics = {info.name: info.message_count for info in open_bag(tmp_path / "out.mcap").topics()}
    for topic, _ in output_topics(params):
        assert topics["/" + topic] == result.steps
    # the body force is the sum of the four tires' forces rotated into the body frame
    assert np.all(
        np.abs(result.forces[:, 4, 0]) <= np.abs(result.forces[:, :4, :2]).sum(axis=(1, 2)) + 1e-9
    )
