pjm_controller:
  ros__parameters:
    mu: 1.0
---
pjm_sim:
  ros__parameters:
    substeps: 4
