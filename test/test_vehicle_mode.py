"""Vehicle mode: car signals to four tires, load transfer, and the summed body wrench."""

import numpy as np
import pytest

from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.estimator import TireForceEstimator
from lugre_tire_ros.model import TireInputs
from lugre_tire_ros.vehicle.adapter import VehicleInputs, geometry_from_params
from lugre_tire_ros.vehicle.loads import normal_loads
from model_runs import peak_relative_error


def vehicle(**overrides):
    estimator = TireForceEstimator(dict({"mode": "vehicle"}, **overrides), n=4)
    return estimator, VehicleInputs(estimator)


def settle(estimator, seconds=0.2):
    if not estimator.running:
        estimator.start(0)
    return estimator.advance_to(estimator.next_step_ns + int(seconds * 1e9), inclusive=True)[
        -1
    ].forces


def test_straight_free_rolling_gives_no_force():
    estimator, car = vehicle()
    car.hold_wheel_speeds(np.full(4, 20.0 / 0.3))
    car.hold_body_twist(20.0, 0.0, 0.0)
    forces = settle(estimator)
    np.testing.assert_allclose(forces, 0.0, atol=1e-9)
    np.testing.assert_allclose(car.body_wrench(forces), 0.0, atol=1e-9)


def test_wheel_speeds_in_m_per_s_are_divided_by_the_radius():
    estimator, car = vehicle(wheel_speed_unit="m/s")
    car.hold_wheel_speeds([20.0, 20.0, 20.0, 20.0])
    car.hold_body_twist(20.0, 0.0, 0.0)
    np.testing.assert_allclose(estimator.inputs().omega, 20.0 / 0.3)
    np.testing.assert_allclose(settle(estimator), 0.0, atol=1e-9)


def test_left_steer_pushes_front_tires_left_and_yaws_left():
    estimator, car = vehicle()
    car.hold_wheel_speeds(np.full(4, 20.0 / 0.3))
    car.hold_body_twist(20.0, 0.0, 0.0)
    car.hold_steering_wheel_angle(0.3)
    forces = settle(estimator)
    assert np.all(forces[:2, 1] > 0.0) and np.allclose(forces[2:, :2], 0.0, atol=1e-9)
    wrench = car.body_wrench(forces)
    assert wrench[1] > 0.0 and wrench[2] > 0.0
    geometry = geometry_from_params(estimator.params)
    # hand check of the yaw moment: front lateral forces at the front axle, ~ a * sum(fy)
    assert wrench[2] == pytest.approx(geometry.cg_to_front_axle * wrench[1], rel=0.05)


def test_load_transfer_scales_each_tire_exactly():
    estimator, car = vehicle()
    car.hold_wheel_speeds(np.full(4, 19.0 / 0.3))  # braking at 5 % slip
    car.hold_body_twist(20.0, 0.3, 0.0)
    static = settle(estimator)
    car.hold_acceleration(-4.0, 2.0)
    moved = settle(estimator, 0.001)
    geometry = geometry_from_params(estimator.params)
    ratio = normal_loads(geometry, -4.0, 2.0) / normal_loads(geometry)
    np.testing.assert_allclose(moved, static * ratio[:, None], rtol=1e-9)
    assert ratio[0] > 1.0 and ratio[3] < 1.0  # braking loads the front, a left turn the right side


def test_time_varying_load_of_fixed_shape_scales_exactly_as_the_distributed_model():
    p = params.validate({})
    excitation = scenarios.lock_and_release(wheel_radius=0.3)
    load = 4000.0 * (1.0 + 0.3 * np.sin(2 * np.pi * 3.0 * excitation.t))

    def run(p):
        m, out = model.build(p), []
        for k in range(len(excitation.t)):
            u = TireInputs.of(excitation.omega[k], excitation.vx[k], excitation.vy[k], load[k])
            if k == 0:
                m.initialize(u)
            out.append(m.output(u)[0])
            m.step(u)
        return np.array(out)

    exact, reference = run(p), run(dict(p, model="distributed"))
    error = peak_relative_error(exact, reference)
    assert error[:2].max() <= 1e-3 and error[2] <= 2e-3
