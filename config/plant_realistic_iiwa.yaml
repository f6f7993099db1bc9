# The realistic plant of config/plant_realistic.yaml for the KUKA iiwa example (issue 22): only pjm_sim keys,
# an overlay on config/robots/kuka_iiwa.yaml (a compare spec merges the two: config/sweeps/estimators_realistic.yaml).
pjm_sim:
  ros__parameters:
    # Measurement: the same motion capture and the same one-sample latency as the youBot's file (a lab's
    # numbers, not the robot's); the iiwa's joint encoders are finer than 1e-4 rad, kept for comparability.
    ee_position_noise_std: 1.0e-4
    joint_position_noise_std: 1.0e-4
    joint_velocity_noise_std: 1.0e-3
    noise_seed: 1
    measurement_delay_steps: 1
    # Acceleration limits, lbr_iiwa_joint_1..7 [rad/s^2]. KUKA's data sheet of the LBR iiwa 7 R800 gives
    # the top speeds (98, 98, 100, 130, 140, 180, 180 deg/s) but no acceleration; an ASSUMPTION, no source
    # found: each joint reaches its top speed in ~0.35-0.6 s, i.e. 5 rad/s^2. Replace by measured ramps.
    joint_acceleration_limits: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
