rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    pjm/engine: ros
    pjm/init: paper
    pjm/interrupted: 'false'
    pjm/params.yaml: "pjm_sim:\n  ros__parameters: {sample_time: 0.01, substeps: 4,
      mode: lockstep, real_time_factor: 1.0,\n    command_timeout: 0.5, urdf_path:
      '', ee_link: '', gui: false, frame_id: odom}\npjm_controller:\n  ros__parameters:\n\
      \    sample_time: 0.01\n    joint_names: [base_x, base_y, base_yaw, arm_joint_1,
      arm_joint_2, arm_joint_3,\n      arm_joint_4, arm_joint_5]\n    eta: [0.5726,
      0.5745, 0.1045]\n    mu: 1.0\n    xi: 0.01\n    c1: 0.7\n    c2: 0.5\n    beta_x:
      [1.0, 0.75, 0.5, 0.75, 1.0]\n    beta_y: [1.0, 0.75, 0.5, 0.75, 1.0]\n    beta_z:
      [1.0, 2.5, 5.0, 7.5, 8.16]\n    beta_bound: [1.06, 1.0, 8.16]\n    fren_shape:
      triangular\n    fren_small: [0.1, 0.1, 0.04]\n    fren_large: [0.4, 0.4, 0.16]\n\
      \    omega_sat: 0.6\n    omega_0: 0.2\n    omega_source: measured\n    init_method:
      paper\n    init_joint_types: [prismatic, prismatic, revolute, revolute, revolute,
      revolute,\n      revolute, revolute]\n    init_joint_axes:\n    - x\n    - 'y'\n\
      \    - z\n    - z\n    - any\n    - any\n    - any\n    - any\n    init_b0:
      [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n    init_c0: [0.0, 0.0, 0.0, 0.0,
      0.0, 0.0, 0.0, 0.0]\n    init_d0: [0.0, 0.0, 0.0, -0.06, -0.05, -0.03, 0.02,
      0.03]\n    init_domain: [-0.1, 0.1]\n    jacobian_bound: 2.0\n    init_seed:
      0\n    allow_unsafe_tuning: false\npjm_reference:\n  ros__parameters:\n    scenario:
      regulation\n    duration: 0.1\n    goal_offset: [0.4, 0.3, -0.1]\n    disturbance_time:
      15.0\n    disturbance_offset: [-0.2, 0.2, 0.05]\n    circle_center_offset: [0.1,
      0.1, 0.0]\n    circle_radius: 0.2\n    circle_period: 20.0\n    frame_id: odom\n\
      pjm_recorder:\n  ros__parameters: {bag_path: '', storage: mcap, state_reliability:
      reliable}\n"
    pjm/steps: '10'
    pjm/wall_time_s: '0.06966956299993399'
  duration:
    nanoseconds: 100000000
  files:
  - duration:
      nanoseconds: 100000000
    message_count: 121
    path: bag.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 121
  relative_file_paths:
  - bag.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 11
    topic_metadata:
      name: /clock
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 11
    topic_metadata:
      name: /joint_states
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 11
    topic_metadata:
      name: /ee_pose
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 11
    topic_metadata:
      name: /pjm/true_jacobian
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 11
    topic_metadata:
      name: /velocity_controller/commands
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 11
    topic_metadata:
      name: /pjm/jacobian
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 11
    topic_metadata:
      name: /pjm/error
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 11
    topic_metadata:
      name: /pjm/gains
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 11
    topic_metadata:
      name: /pjm/fren_input
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 11
    topic_metadata:
      name: /pjm/reference
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PointStamped
      type_description_hash: 
        RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
  - message_count: 11
    topic_metadata:
      name: /pjm/reference_velocity
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  version: 9
