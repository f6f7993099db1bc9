# Estimators side by side (issue 21): 3 robots x 3 scenarios x 10 cases = 90 runs of 20 s.
#   .venv/bin/pjm compare config/sweeps/estimators.yaml --workers 2
# A sweep spec (see config/sweeps/d0_slice.yaml) with `robots` instead of `base`; doc/estimators.md
# shows the measured table.
name: estimators
robots:                                  # name: parameter file ('' = the youBot defaults)
  youbot: ''
  iiwa: ../robots/kuka_iiwa.yaml
  panda: ../robots/franka_panda.yaml
scenarios: [identify, regulation, circle]
duration: 20.0
cases:
  - {label: pjm, estimator: pjm, excitation: none}
  - {label: pjm + exc, estimator: pjm, excitation: nullspace}
  - {label: pjm eta_z 0.5726, estimator: pjm, 'eta[2]': 0.5726, excitation: none}
  - {label: pjm eta_z 0.5726 + exc, estimator: pjm, 'eta[2]': 0.5726, excitation: nullspace}
  - {label: broyden, estimator: broyden, excitation: none}
  - {label: broyden + exc, estimator: broyden, excitation: nullspace}
  - {label: rls, estimator: rls, excitation: none}
  - {label: rls + exc, estimator: rls, excitation: nullspace}
  - {label: kalman, estimator: kalman, excitation: none}
  - {label: kalman + exc, estimator: kalman, excitation: nullspace}
