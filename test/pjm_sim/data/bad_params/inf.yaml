pjm_controller:
  ros__parameters:
    mu: 1.0e+999
