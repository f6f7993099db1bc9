pjm_controller:
  ros__parameters:
    etta: [0.5, 0.5, 0.1]
