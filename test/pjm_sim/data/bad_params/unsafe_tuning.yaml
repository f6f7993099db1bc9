pjm_controller:
  ros__parameters:
    eta: [5.0, 0.5, 0.1]
