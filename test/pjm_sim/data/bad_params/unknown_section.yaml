pjm_contoller:
  ros__parameters:
    mu: 1.0
