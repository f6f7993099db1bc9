pjm_sim:
  ros__parameters:
    substeps: 4.0
