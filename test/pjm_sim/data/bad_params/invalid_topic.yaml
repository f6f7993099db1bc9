pjm_recorder:
  ros__parameters:
    topics: [/pjm/error, /pjm/eror]
