# pjm_sim node parameters (the SimParams defaults). See README for units and bounds.
# The simulator is the clock source: it stamps from its own sim time and keeps use_sim_time false.
pjm_sim:
  ros__parameters:
    sample_time: 0.01
    substeps: 4
    mode: realtime
    # The controller's task (pjm_controller.task): pose publishes the 6 x n /pjm/true_jacobian (doc/pose.md).
    task: position
    real_time_factor: 1.0
    command_timeout: 0.5
    urdf_path: ''
    ee_link: ''
    gui: false
    frame_id: odom
    duration: 0.0
    wait_for_recorder: false
    # Measurement realism (doc/plant_realism.md; config/plant_realistic.yaml has youBot values): off.
    ee_position_noise_std: 0.0
    joint_position_noise_std: 0.0
    joint_velocity_noise_std: 0.0
    noise_seed: 0
    measurement_delay_steps: 0
