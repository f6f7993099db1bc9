# Full pose (issue 24, doc/pose.md): franka_panda.yaml with task pose (m = 6, n = 7: a 1-D null space).
#   .venv/bin/pjm run regulation --params config/robots/franka_panda_pose.yaml --engine core
# Worked example: the Franka Emika Panda that ships in pybullet_data, arm joints only, fingers held.
#   .venv/bin/pjm run regulation --params config/robots/franka_panda.yaml --engine core
# The URDF has 9 movable joints (7 arm joints, 2 finger joints); the simulator commands the 7 arm
# joints (command_joints, the order of the Float64MultiArray, like a JointGroupVelocityController's
# joints) and holds the fingers where q0 puts them. /joint_states still carries all 9.
pjm_sim:
  ros__parameters:
    # pjm run sets it from pjm_controller.task; the launch file and the nodes need it here (doc/pose.md).
    task: pose
    urdf_path: franka_panda/panda.urdf
    # Between the fingertips, fixed to the hand: the fingers do not move it.
    ee_link: panda_grasptarget
    command_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6,
      panda_joint7]
    # q0 names the joints it sets (q0_joints), the others start at 0 clipped into their limits:
    # the usual "ready" posture of the arm, the fingers half open (0.02 m of 0.04 m each).
    q0_joints: [panda_joint2, panda_joint4, panda_joint6, panda_joint7, panda_finger_joint1,
      panda_finger_joint2]
    q0: [-0.785, -2.356, 1.571, 0.785, 0.02, 0.02]
pjm_controller:
  ros__parameters:
    task: pose
    # World-frame rotation axis of each joint at q0, x y z joint by joint (the URDF's joint axes
    # carried through the forward kinematics at q0, 3 decimals).
    init_angular_axes: [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -0.707, 0.0, 0.707, 0.0, -1.0, 0.0,
      1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]
    # Exactly the simulator's command_joints, in the same order (pjm run refuses anything else).
    joint_names: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6,
      panda_joint7]
    init_joint_types: [revolute, revolute, revolute, revolute, revolute, revolute, revolute]
    # Joint 1 turns about the vertical: it cannot change the height (criterion i). Joint 7 rolls
    # the flange about its own axis, on which the grasp target lies: it does not move the end
    # effector (axis none, zero column, criterion i).
    init_joint_axes: [z, any, any, any, any, any, none]
    # Generalized J_hat(0), eqs. (7)-(9): small "minimum change" entries in D_i whose signs are
    # read off the ready posture (hand ahead of the base in +x, elbow up): joint 1 swings the hand
    # in +y, the shoulder (2) and wrist (6) pitch push it forward and down, the elbow (4) forward
    # and up, the rolls (3, 5) sideways. The PJM learns the rest.
    init_b0: [0.0, 0.05, 0.0, 0.03, 0.0, 0.02, 0.0]
    init_c0: [0.05, 0.0, 0.03, 0.0, 0.02, 0.0, 0.0]
    init_d0: [0.0, -0.05, 0.0, 0.05, 0.0, -0.01, 0.0]
pjm_reference:
  ros__parameters:
    goal_orientation_offset: [0.2, -0.15, 0.25]
    disturbance_orientation_offset: [-0.1, 0.1, -0.15]
    # A fixed-base arm: goals within its reach around chi(0), as for the iiwa.
    goal_offset: [0.1, 0.1, -0.1]
    disturbance_offset: [-0.1, 0.05, 0.05]
    circle_center_offset: [0.0, 0.0, 0.0]
    circle_radius: 0.1
pjm_recorder:
  ros__parameters:
    # pjm run and pjm_graph set it from pjm_controller.task; a recorder in its own process needs it here.
    task: pose
