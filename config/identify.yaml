# Scenario identify: hold the end effector at chi(0) while the controller excites the robot, 20 s
# (issue 11: how well J_hat learns J*). Not in the paper. goal_offset is unused.
# pjm_reference and pjm_controller sections (loadable by RunConfig.load and as a ROS params file).
pjm_reference:
  ros__parameters:
    scenario: identify
    duration: 20.0
    frame_id: odom
pjm_controller:
  ros__parameters:
    excitation: nullspace
