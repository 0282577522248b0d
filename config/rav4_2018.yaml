# Vehicle mode for a 2018 Toyota RAV4 XLE (4th generation, XA40, 2016 facelift), gasoline,
# two occupants: the comma2k19 RAV4 minute, a third-party log. SI units.
# "Spec" = Toyota's published U.S. specifications for the 4th-generation RAV4 (as reprinted
# in press reviews); "assumption" = an estimate. Replay the log with
#   lugre-tire replay BAG -o rav4.mcap --params config/rav4_2018.yaml --csv rav4.csv \
#     --remap /vehicle/wheel_speeds:=/joint_states /vehicle/twist:=/body_twist \
#             /vehicle/steering_wheel_angle:=/steering_wheel_angle
# or scripts/rav4_check.py BAG, which also plots the summed forces against m a from the IMU.
lugre_tire:
  ros__parameters:
    mode: vehicle
    # CAN wheel speeds are linear speeds in m/s (no radius applied).
    wheel_joints: [wheel_fl, wheel_fr, wheel_rl, wheel_rr]
    wheel_speed_unit: m/s
    steering_source: steering_wheel
    # Derived from spec steering 2.68 turns lock to lock and 36.7 ft (11.19 m) turning
    # circle: outer-wheel lock asin(L / 5.593 m) = 28.4 deg, front-axle-centre (Ackermann)
    # angle 32.7 deg, so 482.4 deg / 32.7 deg = 14.7, within the commonly quoted 13.7-14.8.
    steering_ratio: 14.7
    # The log's twist has only linear.x (CAN speed): take vy = 0 at the rear axle and the yaw
    # rate from the steering (kinematic bicycle); the twist is the rear-axle speed.
    body_twist: twist
    kinematic_yaw_rate: true
    reference_point: [-1.569, 0.0]
    # The phone IMU is noisy and its mounting is unknown: no load transfer from it.
    acceleration_source: none
    # Assumption: curb ~1600 kg (spec range 3,435-3,610 lb = 1558-1637 kg over the gasoline
    # trims) plus driver and front passenger at 75 kg each. Below the spec GVWR 4,600 lb.
    mass: 1750.0
    # Spec wheelbase 2660 mm. Assumption: 59 % of the load on the front axle (FWD-based SUV):
    # a = 0.41 L = 1.091 m, b = 0.59 L = 1.569 m.
    cg_to_front_axle: 1.091
    cg_to_rear_axle: 1.569
    # Spec track, front / rear: 61.4 / 61.4 in = 1560 mm.
    track_front: 1.560
    track_rear: 1.560
    # Assumption: CG height of a compact SUV with two occupants; no published value.
    cg_height: 0.60
    # Tire-size arithmetic, spec tire P225/65R17: unloaded radius 215.9 + 146.25 = 362.2 mm;
    # assumption: effective rolling radius ~ r0 - deflection / 3 with ~20 mm deflection.
    wheel_radius: 0.355
    # Tire friction: the package defaults (Canudas de Wit et al. 2003, sigma0 = 500 1/m),
    # which are not identified for this tire; the contact patch of a 225 mm passenger tire
    # at ~4 kN is about 0.15 m long (assumption).
    patch_length: 0.15
    distribution: trapezoidal
    trapezoid_a: 0.03
    trapezoid_b: 0.09
    frame_id: wheel
    body_frame_id: base_link
    # From `lugre-tire calibrate` on the comma2k19 minute (see README): the wheel speeds relative
    # to the CAN vehicle speed in free rolling (spread about 0.001 each), and the steering-wheel
    # angle while driving straight (-0.2 deg, spread 0.4 deg; the yaw rate is not measured, so
    # straight = low a_y only).
    wheel_speed_scale: [0.999447, 0.999148, 1.000704, 1.000902]
    steering_offset: -0.0034907
