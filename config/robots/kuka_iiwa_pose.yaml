# Full pose (issue 24, doc/pose.md): kuka_iiwa.yaml with task pose (m = 6, n = 7: a 1-D null space).
#   .venv/bin/pjm run regulation --params config/robots/kuka_iiwa_pose.yaml --engine core
# Worked example: the KUKA iiwa that ships in pybullet_data, driven by the same controller.
#   .venv/bin/pjm run regulation --params config/robots/kuka_iiwa.yaml --engine core
# An empty urdf_path means the youBot; a relative one is looked up in pybullet_data.
pjm_sim:
  ros__parameters:
    # pjm run sets it from pjm_controller.task; the launch file and the nodes need it here (doc/pose.md).
    task: pose
    urdf_path: kuka_iiwa/model.urdf
    ee_link: lbr_iiwa_link_7
    # Bent posture: the straight-up zero configuration is singular for a position task.
    q0: [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]
pjm_controller:
  ros__parameters:
    task: pose
    # Without excitation the iiwa's 6 x 7 estimate loses rank on the way (measured: the run stalls
    # 0.10 m and 0.8 degrees from the goal, doc/pose.md); the null-space excitation (its defaults,
    # faded out by 20 s) lets eq. (4) see every direction of J*.
    excitation: nullspace
    # World-frame rotation axis of each joint at q0, x y z joint by joint (the URDF's joint axes
    # carried through the forward kinematics at q0, 3 decimals).
    init_angular_axes: [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.565, 0.0, 0.825, 0.0, -1.0, 0.0,
      0.974, 0.0, -0.227, 0.0, 1.0, 0.0, 0.516, 0.0, -0.857]
    joint_names: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4,
      lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
    init_joint_types: [revolute, revolute, revolute, revolute, revolute, revolute, revolute]
    # Joint 1 turns about the vertical: it cannot change the height (criterion i).
    init_joint_axes: [z, any, any, any, any, any, any]
    # Generalized J_hat(0), eqs. (7)-(9) for an arm: small "minimum change" entries in D_i
    # chosen only so that J_hat(0) has full row rank; the PJM learns the rest.
    init_b0: [0.0, 0.05, 0.0, -0.05, 0.0, 0.03, 0.0]
    init_c0: [0.05, 0.0, 0.03, 0.0, 0.02, 0.0, 0.0]
    init_d0: [0.0, -0.04, 0.0, 0.05, 0.0, -0.01, 0.0]
pjm_reference:
  ros__parameters:
    goal_orientation_offset: [0.2, -0.15, 0.25]
    disturbance_orientation_offset: [-0.1, 0.1, -0.15]
    # A fixed-base arm: goals within its reach around chi(0).
    goal_offset: [0.1, 0.1, -0.1]
    disturbance_offset: [-0.1, 0.05, 0.05]
    circle_center_offset: [0.0, 0.0, 0.0]
    circle_radius: 0.1
pjm_recorder:
  ros__parameters:
    # pjm run and pjm_graph set it from pjm_controller.task; a recorder in its own process needs it here.
    task: pose
