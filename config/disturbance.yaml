# Scenario disturbance: the goal moves by disturbance_offset at disturbance_time, 30 s.
# pjm_reference section only (loadable by RunConfig.load and as a ROS params file).
pjm_reference:
  ros__parameters:
    scenario: disturbance
    duration: 30.0
    goal_offset: [0.4, 0.3, -0.1]
    disturbance_time: 15.0
    disturbance_offset: [-0.2, 0.2, 0.05]
    circle_center_offset: [0.1, 0.1, 0.0]
    circle_radius: 0.2
    circle_period: 20.0
    frame_id: odom
