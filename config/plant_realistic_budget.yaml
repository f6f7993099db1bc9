# The realistic youBot plant of config/plant_realistic.yaml (its pjm_sim section, copied: a test keeps the
# two equal) with an excitation chosen from a disturbance budget (issue 22, part 3; doc/plant_realism.md):
#   .venv/bin/pjm run identify --engine core --params config/plant_realistic_budget.yaml
pjm_sim:
  ros__parameters:
    # End effector measured by motion capture. OptiTrack/Vicon-grade systems are specified at
    # sub-millimetre accuracy; 0.1 mm (1e-4 m) per axis is the typical static jitter of a marker
    # cluster and the value issue 22's replay used (sigma_chi 0.1 mm). Not a youBot number: a lab's.
    ee_position_noise_std: 1.0e-4
    # Joint positions. Arm encoders (youbot_driver config/youbot-manipulator.cfg): 4000 ticks per
    # motor turn through gears 1/156 (joints 1-2), 1/100 (3), 1/71 (4-5): one tick = 2 pi / (4000 x 71)
    # = 2.2e-5 rad at worst, quantization std = tick / sqrt(12) = 6.4e-6 rad. The base "joints"
    # (base_x, base_y [m], base_yaw [rad]) come from the platform's pose, which a lab measures by the
    # same motion capture (~1e-4 m; wheel odometry, 4000 ticks x 9405/364 gear x 0.0475 m radius per
    # youbot-base.cfg, resolves 3 um but drifts). One std serves every joint, so it is the larger,
    # 1e-4 (m or rad), as in issue 22's replay (sigma_q 1e-4 rad).
    joint_position_noise_std: 1.0e-4
    # Joint velocities: the controller does not read them (it uses q and chi only), and a drive's
    # velocity estimate is the encoder difference over 1 ms; 1e-3 (m/s or rad/s) is a stated
    # assumption, no data-sheet number was found.
    joint_velocity_noise_std: 1.0e-3
    noise_seed: 1
    # Latency: a motion-capture pipeline (camera exposure, processing, network) delivers a pose
    # 5-10 ms late, i.e. one sample at Ts = 10 ms; the EtherCAT joint read-out adds under 1 ms. One
    # sample, applied to both /joint_states and /ee_pose (the plant has one delay line).
    measurement_delay_steps: 1
    # Acceleration limits, command_joints order: base_x, base_y [m/s^2], base_yaw [rad/s^2],
    # arm_joint_1..5 [rad/s^2]. No KUKA data sheet or youbot_driver file found in this session states
    # them (youbot-base.cfg and youbot-manipulator.cfg give gears and encoders only; the TMCL drives'
    # ramp acceleration is a firmware parameter). Reasoning: the platform (~20 kg) reaches its
    # 0.8 m/s top speed (the URDF's limit) in about 0.8 s, i.e. 1 m/s^2, the order ROS navigation
    # configurations use for mobile bases; yaw likewise 1.5 rad/s^2. Arm joints reach their 90 deg/s
    # (1.57 rad/s) limit in ~0.5 s: 3 rad/s^2. Replace them by measured ramps of your robot.
    joint_acceleration_limits: [1.0, 1.0, 1.5, 3.0, 3.0, 3.0, 3.0, 3.0]
pjm_controller:
  ros__parameters:
    # Budget: at most 1 mm RMS and 5 mm peak end-effector deviation per axis on the controller's model,
    # and every joint's commanded excitation within the plant's ramps above (the same values, joint_names
    # order). The scale of excitation_amplitude and the task share (up to excitation_task_share) follow.
    excitation_budget_rms: 1.0e-3
    excitation_budget_peak: 5.0e-3
    excitation_task_share: 1.0
    joint_acceleration_limits: [1.0, 1.0, 1.5, 3.0, 3.0, 3.0, 3.0, 3.0]
    # RLS on the commanded omega: the measured one, (q(k) - q(k-1)) / Ts, carries 1.4e-2 rad/s of noise
    # from the 1e-4 encoder/pose noise, as much as the budgeted excitation itself, and biases least
    # squares towards zero (errors in variables); the command is noise-free (doc/plant_realism.md).
    estimator: rls
    omega_source: commanded
pjm_recorder:
  ros__parameters:
    # Run the unexcited twin too, so that report.json's excitation_deviation measures the cost.
    unexcited_twin: true
