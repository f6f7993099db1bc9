# pjm_recorder node parameters (the RecorderParams defaults).
# bag_path must be given (e.g. by the launch file); an existing bag is never overwritten.
# topics: [] (the default, omitted here because rcl cannot type an empty list) records every interface topic.
pjm_recorder:
  ros__parameters:
    bag_path: ''
    storage: mcap
    state_reliability: reliable
    tf_frame_id: odom
    metadata_file: ''
    task: position                    # the controller's task: pose also records the task-pose topics (doc/pose.md)
    unexcited_twin: false             # core engine only: record the run without excitation on /pjm/unexcited_ee_pose
    use_sim_time: true
