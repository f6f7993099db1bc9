pjm_controller:
  ros__parameters:
    eta: {x: 0.5}
