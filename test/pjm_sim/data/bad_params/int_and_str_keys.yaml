pjm_controller:
  ros__parameters:
    1: 0.5
    zeta: 0.5
