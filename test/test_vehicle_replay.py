"""Vehicle mode through the offline replay: the real RAV4 log (skipped without shared data)."""

from pathlib import Path

import numpy as np
import pytest

from lugre_tire_ros.api.params_file import load_params
from lugre_tire_ros.api.replay import replay
from lugre_tire_ros.bag import open_bag
from lugre_tire_ros.inputs import output_topics

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT.parent / "shared" / "data" / "comma2k19" / "comma2k19_rav4_2018-08-02_seg40"
REMAPS = {
    "/vehicle/wheel_speeds": "/joint_states",
    "/vehicle/twist": "/body_twist",
    "/vehicle/steering_wheel_angle": "/steering_wheel_angle",
}


@pytest.mark.skipif(not BAG.exists(), reason="../shared/data/comma2k19 is absent")
def test_rav4_log_replays_in_vehicle_mode(tmp_path):
    params = load_params(str(ROOT / "config" / "rav4_2018.yaml"))
    result = replay(open_bag(BAG), params, tmp_path / "out.mcap", REMAPS, duration=1.0)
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
