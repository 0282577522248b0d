"""Quasi-static corner loads, against hand-computed cases and the equilibrium equations."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from lugre_tire_ros.vehicle import LOAD_FLOOR_FRACTION, VehicleGeometry, normal_loads, static_loads

# m = 1500, a = 1.2, b = 1.6 (L = 2.8), h = 0.5, front track 1.6, rear track 1.5.
CAR = VehicleGeometry(
    mass=1500.0,
    cg_to_front_axle=1.2,
    cg_to_rear_axle=1.6,
    track_front=1.6,
    track_rear=1.5,
    cg_height=0.5,
    wheel_radius=0.3,
)
MG = 1500.0 * 9.80665  # 14709.975 N
# m g b / L / 2 = 8405.7 / 2, m g a / L / 2 = 6304.275 / 2
STATIC = [4202.85, 4202.85, 3152.1375, 3152.1375]


def test_static_split():
    np.testing.assert_allclose(static_loads(CAR), STATIC)
    np.testing.assert_allclose(normal_loads(CAR), STATIC)
    assert static_loads(CAR).sum() == pytest.approx(MG)


def test_longitudinal_transfer_under_acceleration():
    # ax = 2: m ax h / L = 1500 * 2 * 0.5 / 2.8 = 535.7142857 off the front axle,
    # 267.8571429 per wheel.
    loads = normal_loads(CAR, ax=2.0)
    np.testing.assert_allclose(loads, [3934.9928571, 3934.9928571, 3419.9946429, 3419.9946429])
    # braking moves it forward
    np.testing.assert_allclose(
        normal_loads(CAR, ax=-2.0), [4470.7071429, 4470.7071429, 2884.2803571, 2884.2803571]
    )


def test_lateral_transfer_loads_the_right_wheels_for_positive_ay():
    # ay = 3 (to the left): front per wheel (b/L) m ay h / t_f = (1.6/2.8) * 2250 / 1.6
    # = 803.5714286, rear per wheel (a/L) m ay h / t_r = (1.2/2.8) * 2250 / 1.5 = 642.8571429.
    loads = normal_loads(CAR, ay=3.0)
    np.testing.assert_allclose(loads, [3399.2785714, 5006.4214286, 2509.2803571, 3794.9946429])
    # roll moment: 803.5714 * 1.6 + 642.8571 * 1.5 = 2250 = m ay h
    assert (loads[1] - loads[0]) / 2 * 1.6 + (loads[3] - loads[2]) / 2 * 1.5 == pytest.approx(
        2250.0
    )


def test_combined_transfer():
    # ax = 2, ay = 3: the two transfers add; fl = 4202.85 - 267.8571429 - 803.5714286.
    np.testing.assert_allclose(
        normal_loads(CAR, 2.0, 3.0), [3131.4214286, 4738.5642857, 2777.1375, 4062.8517857]
    )


@given(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0))
def test_equilibrium_while_no_wheel_is_clamped(ax, ay):
    # sum Fn = m g; pitch and roll moments about the CG balance the inertial
    # ones (-m ax h, -m ay h).
    loads = normal_loads(CAR, ax, ay)
    assert np.all(loads > LOAD_FLOOR_FRACTION * np.array(STATIC))
    positions = CAR.wheel_positions
    assert loads.sum() == pytest.approx(MG)
    assert loads @ positions[:, 0] == pytest.approx(-1500.0 * ax * 0.5, abs=1e-6)
    assert loads @ positions[:, 1] == pytest.approx(-1500.0 * ay * 0.5, abs=1e-6)


def test_clamp_at_one_percent_of_static():
    # ay = 20: fl unclamped 4202.85 - 5357.1428571 < 0, rl 3152.1375 - 4285.7142857 < 0.
    loads = normal_loads(CAR, ay=20.0)
    np.testing.assert_allclose(loads, [42.0285, 9559.9928571, 31.521375, 7437.8517857])
    assert loads.sum() > MG  # documented: the clamp adds load


def test_vectorised_over_time():
    ax = np.linspace(-3.0, 3.0, 9)
    ay = np.linspace(2.0, -2.0, 9)
    loads = normal_loads(CAR, ax, ay)
    assert loads.shape == (9, 4)
    np.testing.assert_allclose(loads[2], normal_loads(CAR, ax[2], ay[2]))
    np.testing.assert_allclose(loads.sum(axis=1), np.full(9, MG))
    assert normal_loads(CAR, ax).shape == (9, 4)
    assert normal_loads(CAR, 1.0, np.zeros((2, 5))).shape == (2, 5, 4)


def test_zero_cg_height_means_no_transfer():
    flat = VehicleGeometry(
        mass=1500.0,
        cg_to_front_axle=1.2,
        cg_to_rear_axle=1.6,
        track_front=1.6,
        track_rear=1.5,
        cg_height=0.0,
        wheel_radius=0.3,
    )
    np.testing.assert_allclose(normal_loads(flat, 4.0, -6.0), STATIC)
