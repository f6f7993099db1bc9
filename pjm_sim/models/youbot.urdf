<?xml version="1.0"?>
<!--
  KUKA youBot as the kinematic model of Morales-Diaz et al. (2023): SE(2) x T^5.
  8 movable joints, in this order:
    base_x, base_y (prismatic), base_yaw (revolute), arm_joint_1 .. arm_joint_5 (revolute).

  Primitive shapes only (no meshes). Visual geometry is approximate and for the GUI only;
  there are no <collision> elements: the simulator models no contacts (no floor, no self-collision).

  Sources of the numbers (named in a comment by each one):
    "arm.urdf.xacro", "limits.urdf.xacro", "base.urdf.xacro", "plate.urdf.xacro",
    "gripper.urdf.xacro", "finger_convex.dae", "youbot.urdf.xacro":
        files of the public youbot_description package (github.com/mas-group/youbot_description,
        kinetic-devel; joint origins, axes and limits are identical in github.com/youbot/youbot_description).
    "real platform spec": KUKA youBot data sheet.
    "chosen: ...": a modelling choice of this package, with its reason.
  Angles in the descriptions are given in degrees; they are written here in radians.

  Frames: world = odom frame, z up, floor at z = 0. base_link origin at the geometric centre of the
  platform box, 0.0815 m above the floor. ee_link = gripper fingertip centre (fingers closed).
-->
<robot name="youbot">

  <!-- Fixed root: the odom/world frame (the simulator loads the model with a fixed base). -->
  <link name="world"/>

  <!-- ============================ omnidirectional base: SE(2) ============================ -->
  <!-- Prismatic x. Origin z = 0.0815 m: height of base_link above the floor =
       wheel radius 0.0475 (base.urdf.xacro wheel_radius) + 0.034 (base.urdf.xacro caster_offset_z = -0.034,
       wheel centre below base_link). -->
  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="base_x_link"/>
    <origin xyz="0 0 0.0815" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <!-- lower/upper: chosen: +-10 m, a workspace much larger than the paper's tasks, so effectively free.
         velocity 0.8 m/s: real platform spec (youBot base maximum speed 0.8 m/s);
         above the paper's +-0.6 saturation.
         effort 500 N: chosen: generous drive force for the ~30 kg robot (the simulator multiplies it
         by SimConfig.max_force_scale for its velocity servo). -->
    <limit lower="-10.0" upper="10.0" velocity="0.8" effort="500.0"/>
  </joint>

  <!-- Massless-in-effect intermediate link of the planar base (chosen: 1 g, needed by the physics engine). -->
  <link name="base_x_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <!-- Prismatic y (world y, since base_x does not rotate the frame). -->
  <joint name="base_y" type="prismatic">
    <parent link="base_x_link"/>
    <child link="base_y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- same choices and sources as base_x -->
    <limit lower="-10.0" upper="10.0" velocity="0.8" effort="500.0"/>
  </joint>

  <link name="base_y_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <!-- Yaw of the platform about the vertical axis through base_link. -->
  <joint name="base_yaw" type="revolute">
    <parent link="base_y_link"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- lower/upper +-2*pi: chosen: the real platform turns without limit; one full turn either way
         covers every heading from the start pose without angle wrapping (a revolute joint keeps the
         joint-limit logic uniform).
         velocity 1.0 rad/s: chosen: the youBot data sheet gives no yaw-rate limit; 1.0 rad/s is above
         the paper's +-0.6 rad/s saturation.
         effort 200 N m: chosen, as for base_x. -->
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="1.0" effort="200.0"/>
  </joint>

  <!-- Platform: box 0.570 x 0.360 x 0.100 m (base.urdf.xacro base_size_x/y/z), 22.0 kg (base.urdf.xacro base_mass),
       centred on base_link (base.urdf.xacro). Inertia: chosen: solid box of these dimensions
       (the description's tensor is a placeholder inconsistent with the box). -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="22.0"/>
      <inertia ixx="0.25592" ixy="0" ixz="0" iyy="0.61398" iyz="0" izz="0.83325"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.570 0.360 0.100"/></geometry>
      <material name="dark_grey"><color rgba="0.25 0.25 0.25 1"/></material>
    </visual>
    <!-- four wheels, visual only: radius 0.0475 m (base.urdf.xacro wheel_radius) at (+-0.228, +-0.158, -0.034)
         (base.urdf.xacro caster_offset_x/y/z); width 0.05 m chosen for display. -->
    <visual>
      <origin xyz="0.228 0.158 -0.034" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="black"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.228 -0.158 -0.034" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.228 0.158 -0.034" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.228 -0.158 -0.034" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <!-- Rear plate: at (-0.159, 0, 0.046) on base_link (youbot.urdf.xacro), 2.397 kg (plate.urdf.xacro).
       Box 0.20 x 0.30 x 0.01 m and its inertia: chosen, display/plausible mass distribution only. -->
  <joint name="plate_joint" type="fixed">
    <parent link="base_link"/>
    <child link="plate_link"/>
    <origin xyz="-0.159 0 0.046" rpy="0 0 0"/>
  </joint>

  <link name="plate_link">
    <inertial>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <mass value="2.397"/>
      <inertia ixx="0.01800" ixy="0" ixz="0" iyy="0.00801" iyz="0" izz="0.02597"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.20 0.30 0.01"/></geometry>
      <material name="dark_grey"/>
    </visual>
  </link>

  <!-- ================================ 5-DOF arm: T^5 ================================ -->
  <!-- Arm mount on base_link at (0.143, 0, 0.046) (youbot.urdf.xacro, arm origin). -->
  <joint name="arm_joint_0" type="fixed">
    <parent link="base_link"/>
    <child link="arm_link_0"/>
    <origin xyz="0.143 0 0.046" rpy="0 0 0"/>
  </joint>

  <!-- mass 0.961 kg (limits.urdf.xacro link_0_mass); inertia 0.01 diag at origin (arm.urdf.xacro). -->
  <link name="arm_link_0">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.961"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.048" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.096"/></geometry>
      <material name="dark_grey"/>
    </visual>
  </link>

  <!-- origin (0.024, 0, 0.096), yaw 170 deg (arm.urdf.xacro); axis -z (arm.urdf.xacro);
       limits [0, 338 deg = (169+169) deg] (limits.urdf.xacro joint_1_limit);
       velocity pi/2 rad/s, effort 9.5 N m (arm.urdf.xacro). -->
  <joint name="arm_joint_1" type="revolute">
    <parent link="arm_link_0"/>
    <child link="arm_link_1"/>
    <origin xyz="0.024 0 0.096" rpy="0 0 2.9670597283903604"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="5.899212871740834" velocity="1.5707963267948966" effort="9.5"/>
  </joint>

  <!-- mass 1.390 kg, centre of mass (14.89, 2.13, 2.13) mm, diagonal inertia (limits.urdf.xacro link_1_*). -->
  <link name="arm_link_1">
    <inertial>
      <origin xyz="0.01489 0.00213 0.00213" rpy="0 0 0"/>
      <mass value="1.390"/>
      <inertia ixx="0.0029525" ixy="0" ixz="0" iyy="0.0060091" iyz="0" izz="0.0058821"/>
    </inertial>
    <visual>
      <origin xyz="0.016 0 0.0095" rpy="0 0 0"/>
      <geometry><box size="0.10 0.09 0.019"/></geometry>
      <material name="orange"><color rgba="1.0 0.45 0.0 1"/></material>
    </visual>
  </link>

  <!-- origin (0.033, 0, 0.019), pitch -65 deg (arm.urdf.xacro); axis +y (arm.urdf.xacro);
       limits [0, 155 deg = (90+65) deg] (limits.urdf.xacro joint_2_limit);
       velocity pi/2 rad/s, effort 9.5 N m (arm.urdf.xacro). -->
  <joint name="arm_joint_2" type="revolute">
    <parent link="arm_link_1"/>
    <child link="arm_link_2"/>
    <origin xyz="0.033 0 0.019" rpy="0 -1.1344640137963142 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.705260340591211" velocity="1.5707963267948966" effort="9.5"/>
  </joint>

  <!-- mass 1.318 kg, centre of mass (10.53, -30.7, 85.97) mm, diagonal inertia (limits.urdf.xacro link_2_*).
       Link length 0.155 m along z (next joint origin). -->
  <link name="arm_link_2">
    <inertial>
      <origin xyz="0.01053 -0.0307 0.08597" rpy="0 0 0"/>
      <mass value="1.318"/>
      <inertia ixx="0.0031145" ixy="0" ixz="0" iyy="0.0005843" iyz="0" izz="0.0031631"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.032 0.0775" rpy="0 0 0"/>
      <geometry><box size="0.074 0.060 0.20"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <!-- origin (0, 0, 0.155), pitch 146 deg (arm.urdf.xacro); axis +y (arm.urdf.xacro);
       limits [-297 deg = -(146+151) deg, 0] (limits.urdf.xacro joint_3_limit);
       velocity pi/2 rad/s, effort 6.0 N m (arm.urdf.xacro). -->
  <joint name="arm_joint_3" type="revolute">
    <parent link="arm_link_2"/>
    <child link="arm_link_3"/>
    <origin xyz="0 0 0.155" rpy="0 2.548180707911721 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-5.183627878423159" upper="0.0" velocity="1.5707963267948966" effort="6.0"/>
  </joint>

  <!-- mass 0.821 kg, centre of mass (0.1, 20.7, 71.07) mm, diagonal inertia (limits.urdf.xacro link_3_*).
       Link length 0.135 m along z. -->
  <link name="arm_link_3">
    <inertial>
      <origin xyz="0.0001 0.0207 0.07107" rpy="0 0 0"/>
      <mass value="0.821"/>
      <inertia ixx="0.00172767" ixy="0" ixz="0" iyy="0.00041967" iyz="0" izz="0.0018468"/>
    </inertial>
    <visual>
      <origin xyz="0 0.028 0.0675" rpy="0 0 0"/>
      <geometry><box size="0.064 0.054 0.17"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <!-- origin (0, 0, 0.135), pitch -102.5 deg (arm.urdf.xacro); axis +y (arm.urdf.xacro);
       limits [0, 205 deg = (102.5+102.5) deg] (limits.urdf.xacro joint_4_limit);
       velocity pi/2 rad/s, effort 2.0 N m (arm.urdf.xacro). -->
  <joint name="arm_joint_4" type="revolute">
    <parent link="arm_link_3"/>
    <child link="arm_link_4"/>
    <origin xyz="0 0 0.135" rpy="0 -1.7889624832941877 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="3.5779249665883754" velocity="1.5707963267948966" effort="2.0"/>
  </joint>

  <!-- mass 0.769 kg, centre of mass (0.11, -20.0, 50.19) mm, diagonal inertia (limits.urdf.xacro link_4_*).
       Link length 0.130 m along z (next joint origin). -->
  <link name="arm_link_4">
    <inertial>
      <origin xyz="0.00011 -0.02 0.05019" rpy="0 0 0"/>
      <mass value="0.769"/>
      <inertia ixx="0.0006764" ixy="0" ixz="0" iyy="0.0010573" iyz="0" izz="0.0006610"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.010 0.060" rpy="0 0 0"/>
      <geometry><box size="0.058 0.080 0.12"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <!-- origin (-0.002, 0, 0.130), yaw 167.5 deg (arm.urdf.xacro); axis -z (arm.urdf.xacro);
       limits [0, 335 deg = (167.5+167.5) deg] (limits.urdf.xacro joint_5_limit);
       velocity pi/2 rad/s, effort 1.0 N m (arm.urdf.xacro). -->
  <joint name="arm_joint_5" type="revolute">
    <parent link="arm_link_4"/>
    <child link="arm_link_5"/>
    <origin xyz="-0.002 0 0.130" rpy="0 0 2.923426497090502"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="5.846852994181004" velocity="1.5707963267948966" effort="1.0"/>
  </joint>

  <!-- mass 0.687 kg, centre of mass (0, 1.15, -16.83) mm, diagonal inertia (limits.urdf.xacro link_5_*). -->
  <link name="arm_link_5">
    <inertial>
      <origin xyz="0 0.00115 -0.01683" rpy="0 0 0"/>
      <mass value="0.687"/>
      <inertia ixx="0.0001934" ixy="0" ixz="0" iyy="0.0001602" iyz="0" izz="0.0000689"/>
    </inertial>
    <visual>
      <origin xyz="0.003 0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.054 0.096 0.022"/></geometry>
      <material name="dark_grey"/>
    </visual>
  </link>

  <!-- ================================ gripper (rigid) ================================ -->
  <!-- Palm at the arm_link_5 origin, no offset (youbot.urdf.xacro, gripper origin 0 0 0).
       mass 0.1 kg (gripper.urdf.xacro); inertia: chosen: solid box 0.050 x 0.094 x 0.054 m
       (gripper.urdf.xacro commented palm box; the description's 0.01 diag is a placeholder). -->
  <joint name="gripper_palm_joint" type="fixed">
    <parent link="arm_link_5"/>
    <child link="gripper_palm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="gripper_palm_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="9.79e-5" ixy="0" ixz="0" iyy="4.51e-5" iyz="0" izz="9.45e-5"/>
    </inertial>
    <visual>
      <origin xyz="0.003 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.050 0.094 0.054"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <!-- Fingers are fixed (closed, finger joint at 0; the paper's model has no gripper DOF).
       Finger origins (0.004, +-0.008, 0.046) on the palm, left one yawed by pi (gripper.urdf.xacro);
       mass 0.01 kg each (gripper.urdf.xacro); box 0.014 x 0.020 x 0.045 m spanning z in [-0.0121, 0.0329]
       of the finger frame (bounding box of youbot_description meshes/youbot_gripper/finger_convex.dae). -->
  <joint name="gripper_finger_joint_l" type="fixed">
    <parent link="gripper_palm_link"/>
    <child link="gripper_finger_link_l"/>
    <origin xyz="0.004 0.008 0.046" rpy="0 0 3.141592653589793"/>
  </joint>

  <link name="gripper_finger_link_l">
    <inertial>
      <origin xyz="0 0 0.0104" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2.0e-6" ixy="0" ixz="0" iyy="1.9e-6" iyz="0" izz="5.0e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0014 0.0104" rpy="0 0 0"/>
      <geometry><box size="0.014 0.019 0.045"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <joint name="gripper_finger_joint_r" type="fixed">
    <parent link="gripper_palm_link"/>
    <child link="gripper_finger_link_r"/>
    <origin xyz="0.004 -0.008 0.046" rpy="0 0 0"/>
  </joint>

  <link name="gripper_finger_link_r">
    <inertial>
      <origin xyz="0 0 0.0104" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2.0e-6" ixy="0" ixz="0" iyy="1.9e-6" iyz="0" izz="5.0e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0014 0.0104" rpy="0 0 0"/>
      <geometry><box size="0.014 0.019 0.045"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <!-- End-effector point: fingertip centre, between the closed fingers, on the palm:
       x 0.004 (finger joint origin x, gripper.urdf.xacro),
       y 0 (fingers symmetric at +-0.008, gripper.urdf.xacro),
       z 0.0789 = 0.046 (palm to finger joint, gripper.urdf.xacro) + 0.0329 (finger tip above the finger
       frame, bounding box of finger_convex.dae).
       Inertial origin zero (chosen): the link frame, its centre of mass and the Jacobian point coincide.
       1 g (chosen: negligible, needed by the physics engine). -->
  <joint name="ee_joint" type="fixed">
    <parent link="gripper_palm_link"/>
    <child link="ee_link"/>
    <origin xyz="0.004 0 0.0789" rpy="0 0 0"/>
  </joint>

  <link name="ee_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.006"/></geometry>
      <material name="red"><color rgba="0.9 0.1 0.1 1"/></material>
    </visual>
  </link>

</robot>
