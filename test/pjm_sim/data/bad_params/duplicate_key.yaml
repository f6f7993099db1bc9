pjm_controller:
  ros__parameters:
    mu: 1.0
    xi: 0.01
    mu: 2.0
