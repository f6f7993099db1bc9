pjm_reference:
  ros__parameters:
    scenario: spiral
