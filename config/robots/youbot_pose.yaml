# Full pose (issue 24, doc/pose.md): the youBot regulating position and orientation (m = 6, n = 8).
#   .venv/bin/pjm run regulation --params config/robots/youbot_pose.yaml --engine core
pjm_sim:
  ros__parameters:
    # pjm run sets it from pjm_controller.task; the launch file and the nodes need it here (doc/pose.md).
    task: pose
pjm_controller:
  ros__parameters:
    task: pose
    # World-frame rotation axis of each joint at q0, x y z joint by joint (from the URDF: base_x,
    # base_y prismatic, base_yaw and arm_joint_1 vertical -- the arm's joint 1 axis points down --,
    # arm_joint_2..4 pitch about +y, arm_joint_5 rolls about the gripper's axis, tilted in x-z).
    init_angular_axes: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0,
      0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, -0.766, 0.0, 0.643]
pjm_reference:
  ros__parameters:
    goal_orientation_offset: [0.2, -0.15, 0.25]
    disturbance_orientation_offset: [-0.1, 0.1, -0.15]
pjm_recorder:
  ros__parameters:
    # pjm run and pjm_graph set it from pjm_controller.task; a recorder in its own process needs it here.
    task: pose
