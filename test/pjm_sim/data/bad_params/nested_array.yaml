pjm_controller:
  ros__parameters:
    eta: [[0.5], [0.5], [0.1]]
