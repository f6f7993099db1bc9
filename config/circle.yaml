# Scenario circle: circle of circle_radius around chi(0) + circle_center_offset, period circle_period, 40 s.
# pjm_reference section only (loadable by RunConfig.load and as a ROS params file).
pjm_reference:
  ros__parameters:
    scenario: circle
    duration: 40.0
    goal_offset: [0.4, 0.3, -0.1]
    disturbance_time: 15.0
    disturbance_offset: [-0.2, 0.2, 0.05]
    circle_center_offset: [0.1, 0.1, 0.0]
    circle_radius: 0.2
    circle_period: 20.0
    frame_id: odom
