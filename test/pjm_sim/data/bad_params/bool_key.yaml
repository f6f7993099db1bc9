pjm_controller:
  ros__parameters:
    yes: 0.5
