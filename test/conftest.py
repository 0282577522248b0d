"""Fixtures shared by the test modules."""

import os
import sys
import zlib

import pytest
from hypothesis import settings

# Property tests draw the same examples on every run (a failure reproduces; CI is not a
# lottery) and have no deadline (timing is not what they test; a loaded machine exceeds
# hypothesis's 200 ms).
settings.register_profile("deterministic", derandomize=True, deadline=None, database=None)
settings.load_profile("deterministic")


@pytest.fixture
def ros_env(monkeypatch, request):
    """Environment of a test's ROS processes, also set for its own nodes: a ROS domain (1..101,
    whose DDS ports stay below Linux's ephemeral range) of this pytest process and test module, and
    localhost-only discovery. Modules that need it for longer define their own."""
    domain = 1 + (os.getpid() * 7 + zlib.crc32(request.module.__name__.encode())) % 101
    env = {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    return dict(
        os.environ,
        **env,
        AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix,
        PYTHONUNBUFFERED="1",
    )
