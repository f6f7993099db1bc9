pjm_sim:
  ros__parameters:
    frame_id: "od\0om"
