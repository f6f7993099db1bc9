pjm_recorder:
  ros__parameters:
    topics: [/clock]
