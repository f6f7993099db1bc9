pjm_sim:
  ros__parameters:
    sample_time: 1.0e-9
pjm_controller:
  ros__parameters:
    sample_time: 1.0e-9
