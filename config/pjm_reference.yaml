# pjm_reference node parameters (the ScenarioParams defaults, but sample_time = pjm_sim Ts).
# Runs on sim time; a scenario file (regulation.yaml, disturbance.yaml, circle.yaml) overlays it.
pjm_reference:
  ros__parameters:
    scenario: regulation
    duration: 30.0
    goal_offset: [0.4, 0.3, -0.1]
    disturbance_time: 15.0
    disturbance_offset: [-0.2, 0.2, 0.05]
    goal_orientation_offset: [0.0, 0.0, 0.0]
    disturbance_orientation_offset: [0.0, 0.0, 0.0]
    circle_center_offset: [0.1, 0.1, 0.0]
    circle_radius: 0.2
    circle_period: 20.0
    frame_id: odom
    marker_period: 0.1
    sample_time: 0.01
    use_sim_time: true
