pjm_sim:
  ros__parameters:
    frame_id: 2001-12-14
