# J_hat(0) methods against each other on two scenarios: 2 x 4 = 8 runs.
#   .venv/bin/pjm sweep config/sweeps/init_methods.yaml --workers 2
scenarios: [regulation, circle]
duration: 10.0
cases:                                # each case is a set of values; `label` names it in the results
  - {label: paper, init: paper}
  - {label: zero, init: zero}
  - {label: true J(q0), init: 'true'}
  - {label: random seed 1, init: random, init_seed: 1}
