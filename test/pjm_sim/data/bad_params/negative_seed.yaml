pjm_controller:
  ros__parameters:
    init_seed: -1
