"""Vehicle geometry and rigid-body kinematics, against hand-computed cases."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings, strategies as st

from lugre_tire_ros.vehicle import (
    WHEELS,
    VehicleGeometry,
    spin_from_linear,
    steering_from_wheel_angle,
    wheel_velocities,
)

RAV4 = Path(__file__).resolve().parents[1] / "config" / "rav4_2018.yaml"

# a = 1.2, b = 1.6 (L = 2.8), front track 1.6, rear track 1.5: wheels at
# fl (1.2, 0.8), fr (1.2, -0.8), rl (-1.6, 0.75), rr (-1.6, -0.75).
CAR = VehicleGeometry(
    mass=1500.0,
    cg_to_front_axle=1.2,
    cg_to_rear_axle=1.6,
    track_front=1.6,
    track_rear=1.5,
    cg_height=0.5,
    wheel_radius=0.3,
)
PARAMS = dict(
    mass=1500.0,
    cg_to_front_axle=1.2,
    cg_to_rear_axle=1.6,
    track_front=1.6,
    track_rear=1.5,
    cg_height=0.5,
    wheel_radius=0.3,
)
FRONT = np.array([1.0, 1.0, 0.0, 0.0])


def test_wheel_order_and_positions():
    assert WHEELS == ("fl", "fr", "rl", "rr")
    np.testing.assert_allclose(
        CAR.wheel_positions, [[1.2, 0.8], [1.2, -0.8], [-1.6, 0.75], [-1.6, -0.75]]
    )
    assert CAR.wheelbase == pytest.approx(2.8)
    assert CAR.reference_point == (0.0, 0.0)


def test_straight_driving_all_wheels_roll_forward():
    vx, vy = wheel_velocities(CAR, 20.0, 0.0, 0.0, np.zeros(4))
    np.testing.assert_allclose(vx, [20.0] * 4)
    np.testing.assert_allclose(vy, [0.0] * 4, atol=1e-15)


def test_pure_yaw_about_cg():
    # v = r e_z x p = (-r y, r x) with r = 0.5 rad/s: fl (1.2, 0.8) -> (-0.4,
    # 0.6), backward and left.
    vx, vy = wheel_velocities(CAR, 0.0, 0.0, 0.5, 0.0)
    np.testing.assert_allclose(vx, [-0.4, 0.4, -0.375, 0.375])
    np.testing.assert_allclose(vy, [0.6, 0.6, -0.8, -0.8])


def test_steady_cornering_with_front_steer():
    # vx = 15, vy = 0, r = 0.3, delta = 0.05 on the fronts; cos 0.05 = 0.99875026,
    # sin 0.05 = 0.04997917.
    # body frame: fl (15 - 0.3*0.8, 0.3*1.2) = (14.76, 0.36); fr (15.24, 0.36);
    #             rl (15 - 0.3*0.75, -0.3*1.6) = (14.775, -0.48); rr (15.225, -0.48).
    # fl wheel frame: vx = 0.99875026*14.76 + 0.04997917*0.36 = 14.7595463,
    #                 vy = -0.04997917*14.76 + 0.99875026*0.36 = -0.3781424.
    vx, vy = wheel_velocities(CAR, 15.0, 0.0, 0.3, 0.05 * FRONT)
    np.testing.assert_allclose(vx, [14.7595463, 15.2389465, 14.775, 15.225], atol=1e-7)
    np.testing.assert_allclose(vy, [-0.3781424, -0.4021324, -0.48, -0.48], atol=1e-7)
    # Velocity angle in the wheel frame = body-frame velocity angle - delta:
    # fl atan(0.36/14.76) - 0.05 = 0.0243854 - 0.05; rl atan(-0.48/14.775) = -0.0324759.
    np.testing.assert_allclose(
        np.arctan2(vy, vx), [-0.0256146, -0.0263823, -0.0324759, -0.0315167], atol=1e-7
    )
    # The rotation keeps each wheel's speed: fl hypot(14.76, 0.36) = 14.7643896.
    np.testing.assert_allclose(np.hypot(vx, vy)[0], 14.7643896, atol=1e-7)


def test_reference_point_not_at_cg():
    # Twist measured 1 m ahead of the CG: vx_ref = 10, vy_ref = 0.5, r = 0.2.
    # fl offset (0.2, 0.8) -> (10 - 0.16, 0.5 + 0.04) = (9.84, 0.54);
    # rr offset (-2.6, -0.75) -> (10 + 0.15, 0.5 - 0.52) = (10.15, -0.02).
    ahead = VehicleGeometry(**PARAMS, reference_point=(1.0, 0.0))
    vx, vy = wheel_velocities(ahead, 10.0, 0.5, 0.2, 0.0)
    np.testing.assert_allclose(vx, [9.84, 10.16, 9.85, 10.15])
    np.testing.assert_allclose(vy, [0.54, 0.54, -0.02, -0.02], atol=1e-12)
    # Same motion described at the CG: v_cg = v_ref + r e_z x (0 - p_ref) = (10, 0.5 - 0.2).
    vx_cg, vy_cg = wheel_velocities(CAR, 10.0, 0.3, 0.2, 0.0)
    np.testing.assert_allclose(vx_cg, vx)
    np.testing.assert_allclose(vy_cg, vy, atol=1e-12)


# timing is not what these test; a loaded machine exceeds the 200 ms default
@settings(deadline=None)
@given(st.floats(-40, 40), st.floats(-5, 5), st.floats(-2, 2), st.floats(-3, 3), st.floats(-3, 3))
def test_reference_point_is_a_change_of_description_only(vx, vy, r, x_ref, y_ref):
    moved = VehicleGeometry(**PARAMS, reference_point=(x_ref, y_ref))
    # velocity of the reference point from the CG twist: (vx - r y_ref, vy + r x_ref)
    expected = wheel_velocities(CAR, vx, vy, r, 0.1 * FRONT)
    got = wheel_velocities(moved, vx - r * y_ref, vy + r * x_ref, r, 0.1 * FRONT)
    np.testing.assert_allclose(got, expected, atol=1e-9)


def test_vectorised_shapes():
    t = np.linspace(0.0, 1.0, 7)
    vx, vy = wheel_velocities(CAR, 10.0 + t, 0.1 * t, 0.2 * t, np.outer(0.05 * t, FRONT))
    assert vx.shape == vy.shape == (7, 4)
    row_vx, row_vy = wheel_velocities(
        CAR, 10.0 + t[3], 0.1 * t[3], 0.2 * t[3], 0.05 * t[3] * FRONT
    )
    np.testing.assert_allclose(vx[3], row_vx)
    np.testing.assert_allclose(vy[3], row_vy)
    assert wheel_velocities(CAR, 10.0 + t, 0.0, 0.0, np.zeros(4))[0].shape == (7, 4)
    assert wheel_velocities(CAR, np.ones((2, 3)), 0.0, 0.1, 0.0)[1].shape == (2, 3, 4)


def test_steering_from_wheel_angle_parallel():
    # 1.4 rad at the steering wheel / 14 = 0.1 rad on both fronts.
    np.testing.assert_allclose(steering_from_wheel_angle(1.4, 14.0), [0.1, 0.1, 0.0, 0.0])
    angles = steering_from_wheel_angle(np.array([-1.4, 0.0, 2.8]), 14.0)
    assert angles.shape == (3, 4)
    np.testing.assert_allclose(angles, [[-0.1, -0.1, 0, 0], [0, 0, 0, 0], [0.2, 0.2, 0, 0]])


def test_steering_ackermann():
    # delta = 0.1: tan(delta) = 0.1003347, turn radius at the rear-axle centre
    # R = 2.8 / 0.1003347 = 27.906604; delta_l = atan(2.8 / (R - 0.8)) = 0.1029308 (inner),
    # delta_r = atan(2.8 / (R + 0.8)) = 0.0972310.
    angles = steering_from_wheel_angle(1.4, 14.0, CAR)
    np.testing.assert_allclose(angles, [0.1029308, 0.0972310, 0.0, 0.0], atol=1e-7)
    # cot(delta_r) - cot(delta_l) = track / wheelbase; mirror image for a right turn.
    assert 1 / math.tan(angles[1]) - 1 / math.tan(angles[0]) == pytest.approx(1.6 / 2.8)
    np.testing.assert_allclose(
        steering_from_wheel_angle(-1.4, 14.0, CAR), [-0.0972310, -0.1029308, 0, 0], atol=1e-7
    )
    np.testing.assert_allclose(steering_from_wheel_angle(0.0, 14.0, CAR), np.zeros(4))


@settings(deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(0.5, 40.0))
def test_ackermann_wheels_roll_without_side_slip(delta, speed):
    # Kinematic turn about a centre on the rear-axle line: rear-axle centre moves at (v, 0),
    # r = v tan(delta) / L.
    at_rear_axle = VehicleGeometry(**PARAMS, reference_point=(-1.6, 0.0))
    steer = steering_from_wheel_angle(delta, 1.0, CAR)
    _, vy = wheel_velocities(at_rear_axle, speed, 0.0, speed * math.tan(delta) / 2.8, steer)
    np.testing.assert_allclose(vy, np.zeros(4), atol=1e-9 * speed)


def test_spin_from_linear():
    assert spin_from_linear(20.0, 0.32) == pytest.approx(62.5)
    np.testing.assert_allclose(
        spin_from_linear(np.array([[0.0, 3.2], [-3.2, 32.0]]), 0.32), [[0, 10], [-10, 100]]
    )
    with pytest.raises(ValueError, match="wheel_radius"):
        spin_from_linear(1.0, 0.0)


def test_steering_ratio_checked():
    with pytest.raises(ValueError, match="ratio"):
        steering_from_wheel_angle(1.0, 0.0)


def test_from_params_and_validation():
    assert VehicleGeometry.from_params(PARAMS) == CAR
    moved = VehicleGeometry.from_params(
        {**PARAMS, "reference_point": [-1.6, 0.0], "steering_ratio": 15.0}
    )
    assert moved.reference_point == (-1.6, 0.0) and moved.steering_ratio == 15.0
    with pytest.raises(ValueError, match="'mass'.*1500.0"):
        VehicleGeometry.from_params({**PARAMS, "mass": 1500})
    with pytest.raises(ValueError, match="'wheelbase'.*unknown"):
        VehicleGeometry.from_params({**PARAMS, "wheelbase": 2.8})
    without_height = dict(PARAMS)
    del without_height["cg_height"]
    with pytest.raises(ValueError, match="'cg_height'.*missing"):
        VehicleGeometry.from_params(without_height)
    for name, bad in [
        ("mass", -1.0),
        ("cg_to_front_axle", 0.0),
        ("track_rear", float("nan")),
        ("cg_height", -0.1),
        ("wheel_radius", 0.0),
        ("steering_ratio", -14.0),
    ]:
        with pytest.raises(ValueError, match=f"'{name}'"):
            VehicleGeometry(**{**PARAMS, name: bad})
    with pytest.raises(ValueError, match="'reference_point'"):
        VehicleGeometry(**PARAMS, reference_point=(1.0,))
    assert VehicleGeometry(**{**PARAMS, "cg_height": 0.0}).cg_height == 0.0


def test_rav4_parameter_file():
    from lugre_tire_ros.params import load_file
    from lugre_tire_ros.vehicle.adapter import GEOMETRY_KEYS, geometry_from_params

    section = yaml.safe_load(RAV4.read_text())["lugre_tire"]["ros__parameters"]
    assert all(isinstance(section[key], (float, list)) for key in GEOMETRY_KEYS)
    rav4 = geometry_from_params(load_file(RAV4))
    assert rav4.wheelbase == pytest.approx(2.660)
    # front axle share
    assert rav4.cg_to_rear_axle / rav4.wheelbase == pytest.approx(0.59, abs=0.001)
    assert max(rav4.wheel_radius) < 0.0254 * 17 / 2 + 0.65 * 0.225  # below unloaded 225/65R17
