pjm_controller:
  ros__parameters:
    eta: [1.0, 2.0
