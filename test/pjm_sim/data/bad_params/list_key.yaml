pjm_controller:
  ros__parameters:
    ? [a, b]
    : 0.5
