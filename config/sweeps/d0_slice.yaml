# A small example sweep (see README, "Sweeps"): J_hat(0) entries d0 of arm_joints 2 and 3 on a grid,
# crossed with three seeded Latin-hypercube regulation goals. 5 x 5 x 3 = 75 runs of 15 s.
#   .venv/bin/pjm sweep config/sweeps/d0_slice.yaml --out runs/d0-slice
name: d0-slice
base: ../pjm_controller.yaml          # optional; same format as `pjm run --params` (relative to this file)
scenarios: [regulation]
duration: 15.0                        # s of sim time per run (default: the scenario's)
tolerance: 0.01                       # settling tolerance, m
allow_unsafe_tuning: false            # true: run configurations that violate a tuning bound
keep_bags: false                      # true: DIR/bags/<id>/ for every run
grid:                                 # Cartesian product
  init_d0[4]: {range: [-0.2, 0.2, 5]} # low, high, number of points
  init_d0[5]: [-0.1, -0.03, 0.0, 0.03, 0.1]
sample:                               # seeded points, crossed with the grid
  method: lhs                         # lhs or random
  n: 3
  seed: 0
  axes:
    goal_offset[0]: [-0.4, 0.4]
    goal_offset[1]: [-0.4, 0.4]
