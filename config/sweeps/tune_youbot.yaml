# `pjm tune` on the youBot over every tunable the bounds admit (doc/studies.md, "Tuning").
#   .venv/bin/pjm tune config/sweeps/tune_youbot.yaml --workers 2
# Every key of a sweep spec applies (they define the training runs of each trial); then:
scenarios: [regulation, circle]
duration: 15.0
sample:                                  # training goals (regulation goal and circle centre)
  method: lhs
  n: 1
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
  axes:                                  # (specs allow no YAML anchors: the axes are written twice)
    goal_offset[0]: [-0.4, 0.4]
    goal_offset[1]: [-0.4, 0.4]
    goal_offset[2]: [-0.1, 0.05]
    circle_center_offset[0]: [-0.2, 0.2]
    circle_center_offset[1]: [-0.2, 0.2]
# Each value is drawn in [low, high] cut down by its tuning bound (pjm_control.tuning.upper_bound):
# eta by eq. (24) with the drawn mu, C2 < C1 (A12), every beta entry by (A10) and the discrete (A14).
search:
  mu: {low: 0.2, high: 5.0, log: true}
  eta[0]: [0.02, 6.0]
  eta[1]: [0.02, 6.0]
  eta[2]: [0.02, 6.0]
  c1: [0.3, 2.0]
  c2: [0.05, 2.0]
  beta_x[0]: [0.05, 1.06]
  beta_x[1]: [0.05, 1.06]
  beta_x[2]: [0.05, 1.06]
  beta_x[3]: [0.05, 1.06]
  beta_x[4]: [0.05, 1.06]
  beta_y[0]: [0.05, 1.0]
  beta_y[1]: [0.05, 1.0]
  beta_y[2]: [0.05, 1.0]
  beta_y[3]: [0.05, 1.0]
  beta_y[4]: [0.05, 1.0]
  beta_z[0]: [0.1, 8.16]
  beta_z[1]: [0.1, 8.16]
  beta_z[2]: [0.1, 8.16]
  beta_z[3]: [0.1, 8.16]
  beta_z[4]: [0.1, 8.16]
objective:
  metric: iae                            # iae | settling | rms
  saturation_penalty: 0.0
  unsettled_penalty: 0.5                 # per axis that never settles within tolerance
  estimation_weight: 0.5                 # x final ||epsilon|| (0: control error only)
# trials and startup_trials default to 10 and 2 per searched value (21 values: 210 and 42);
# a run with fewer completed trials says it cannot conclude.
seed: 0
