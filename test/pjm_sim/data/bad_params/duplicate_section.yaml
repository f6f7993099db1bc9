pjm_sim:
  ros__parameters:
    substeps: 4
pjm_sim:
  ros__parameters:
    substeps: 8
