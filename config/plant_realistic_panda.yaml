# The realistic plant of config/plant_realistic.yaml for the Franka Panda example (issue 22): only pjm_sim keys,
# an overlay on config/robots/franka_panda.yaml (a compare spec merges the two: config/sweeps/estimators_realistic.yaml).
pjm_sim:
  ros__parameters:
    # Measurement: the same motion capture and the same one-sample latency as the youBot's file (a lab's
    # numbers, not the robot's); kept for comparability.
    ee_position_noise_std: 1.0e-4
    joint_position_noise_std: 1.0e-4
    joint_velocity_noise_std: 1.0e-3
    noise_seed: 1
    measurement_delay_steps: 1
    # Acceleration limits, panda_joint1..7 [rad/s^2]: Franka's control-interface specification (the
    # "Robot and interface specifications" limits, also libfranka's rate limiter): 15, 7.5, 10, 12.5, 15, 20, 20.
    joint_acceleration_limits: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
