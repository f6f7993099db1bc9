# `pjm tune` on the youBot, regulation + circle (see README, "Tuning").
#   .venv/bin/pjm tune config/sweeps/tune_youbot.yaml --trials 24
# Every key of a sweep spec applies (they define the training runs of each trial); then:
scenarios: [regulation, circle]
duration: 20.0
sample:                                  # training goals (regulation goal and circle centre)
  method: lhs
  n: 2
  seed: 1
  axes:
    goal_offset[0]: [-0.4, 0.4]
    goal_offset[1]: [-0.4, 0.4]
    goal_offset[2]: [-0.1, 0.05]
    circle_center_offset[0]: [-0.2, 0.2]
    circle_center_offset[1]: [-0.2, 0.2]
held_out:                                # the same axes, another seed: goals no trial saw
  method: lhs
  n: 3
  seed: 99
  axes:
    goal_offset[0]: [-0.4, 0.4]
    goal_offset[1]: [-0.4, 0.4]
    goal_offset[2]: [-0.1, 0.05]
    circle_center_offset[0]: [-0.2, 0.2]
    circle_center_offset[1]: [-0.2, 0.2]
search:                                  # drawn inside the tuning bounds (eq. 24, A10, A12, A14)
  mu: {low: 0.2, high: 5.0, log: true}
  eta[0]: [0.05, 2.7]
  eta[1]: [0.05, 2.7]
  eta[2]: [0.02, 2.7]
  c1: [0.3, 1.0]
  c2: [0.05, 1.0]
  beta_x: {scale: [0.3, 1.0]}            # a factor on Table 1's weights (A10 caps it at 1.06)
  beta_y: {scale: [0.3, 1.0]}
  beta_z: {scale: [0.3, 1.0]}
objective:
  metric: iae                            # iae | settling | rms
  saturation_penalty: 0.0
  unsettled_penalty: 0.5                 # per axis that never settles within tolerance
trials: 24
seed: 0
startup_trials: 8
