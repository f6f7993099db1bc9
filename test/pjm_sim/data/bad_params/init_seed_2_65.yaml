pjm_controller:
  ros__parameters:
    init_method: random
    init_seed: 36893488147419103232
