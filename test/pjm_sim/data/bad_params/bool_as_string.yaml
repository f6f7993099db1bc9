pjm_sim:
  ros__parameters:
    gui: "true"
