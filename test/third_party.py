"""Third-party data the tests read: beside the checkout (../shared/data), never copied into the
repository; a test that needs one is skipped when it is absent."""

from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
#: The rosbag2 project's test bags.
ROSBAG2_TEST_BAGS = SHARED / "rosbag2"
#: A minute of the comma2k19 data set (a 2018 Toyota RAV4 on the highway), converted by rosbags.
RAV4_MINUTE = SHARED / "comma2k19" / "comma2k19_rav4_2018-08-02_seg40"
#: Magic Formula .tir files of Project Chrono (BSD-3).
TIR_FILES = SHARED / "tir"

needs_rosbag2_test_bags = pytest.mark.skipif(
    not ROSBAG2_TEST_BAGS.is_dir(), reason="the third-party rosbag2 test bags are absent"
)
needs_rav4_minute = pytest.mark.skipif(
    not RAV4_MINUTE.exists(), reason="the third-party comma2k19 log is absent"
)
