pjm_controller:
  ros__parameters:
    mu: .nan
