/**:
  ros__parameters:
    gian: 1.0
