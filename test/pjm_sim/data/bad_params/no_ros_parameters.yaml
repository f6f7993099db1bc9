pjm_controller:
  mu: 1.0
