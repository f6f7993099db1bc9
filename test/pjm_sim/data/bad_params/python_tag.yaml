pjm_controller:
  ros__parameters:
    mu: !!python/object/apply:os.system ["true"]
