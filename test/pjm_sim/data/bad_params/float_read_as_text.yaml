pjm_reference:
  ros__parameters:
    duration: 1.0e9
