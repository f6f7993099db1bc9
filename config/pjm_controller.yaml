# PJM/FREN controller parameters (paper defaults: Tables 1-2). See README for units, bounds, equations.
pjm_controller:
  ros__parameters:
    sample_time: 0.01
    joint_names: [base_x, base_y, base_yaw, arm_joint_1, arm_joint_2, arm_joint_3,
      arm_joint_4, arm_joint_5]
    eta: [0.5726, 0.5745, 0.1045]
    mu: 1.0
    xi: 0.01
    c1: 0.7
    c2: 0.5
    beta_x: [1.0, 0.75, 0.5, 0.75, 1.0]
    beta_y: [1.0, 0.75, 0.5, 0.75, 1.0]
    beta_z: [1.0, 2.5, 5.0, 7.5, 8.16]
    beta_bound: [1.06, 1.0, 8.16]
    fren_shape: triangular
    fren_small: [0.1, 0.1, 0.04]
    fren_large: [0.4, 0.4, 0.16]
    omega_sat: 0.6
    omega_0: 0.2
    omega_source: measured
    init_method: paper
    init_joint_types: [prismatic, prismatic, revolute, revolute, revolute, revolute,
      revolute, revolute]
    init_joint_axes:
    - x
    - 'y'
    - z
    - z
    - any
    - any
    - any
    - any
    init_b0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    init_c0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    init_d0: [0.0, 0.0, 0.0, -0.06, -0.05, -0.03, 0.02, 0.03]
    init_domain: [-0.1, 0.1]
    jacobian_bound: 2.0
    init_seed: 0
    excitation: none
    excitation_amplitude: [0.4]
    excitation_band: [2.0, 8.0]
    excitation_components: 2
    excitation_seed: 0
    excitation_duration: 20.0
    excitation_fade: 5.0
    excitation_task_share: 0.3
    excitation_stop_residual: 0.0
    excitation_residual_window: 1.0
    excitation_budget_rms: 0.0        # m; > 0 sizes the excitation from a disturbance budget (doc/plant_realism.md)
    excitation_budget_peak: 0.0       # m; 0 = no peak budget
    estimator: pjm
    broyden_step: 0.5
    broyden_min_speed: 0.001
    rls_forgetting: 0.995
    rls_initial_covariance: 10.0
    rls_covariance_bound: 10.0
    kalman_process_noise: 1.0e-06
    kalman_measurement_noise: 0.0001
    kalman_initial_covariance: 1.0
    task: position
    eta_orientation: [0.5, 0.5, 0.5]
    beta_rx: [1.0, 0.75, 0.5, 0.75, 1.0]
    beta_ry: [1.0, 0.75, 0.5, 0.75, 1.0]
    beta_rz: [1.0, 0.75, 0.5, 0.75, 1.0]
    beta_bound_orientation: [2.0, 2.0, 2.0]
    fren_small_orientation: [0.1, 0.1, 0.1]
    fren_large_orientation: [0.4, 0.4, 0.4]
    allow_unsafe_tuning: false
    state_timeout: 0.5
    autostart: false
