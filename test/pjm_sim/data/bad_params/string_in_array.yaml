pjm_controller:
  ros__parameters:
    eta: [0.5, fast, 0.1]
