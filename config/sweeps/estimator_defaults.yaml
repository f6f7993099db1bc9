# How the estimators' defaults were chosen (doc/estimators.md): youBot, identify (null-space excitation)
# and regulation (none), 15 settings x 2 scenarios = 30 runs.
#   .venv/bin/pjm sweep config/sweeps/estimator_defaults.yaml --workers 2
name: estimator-defaults
scenarios: [identify, regulation]
cases:
  - {label: pjm, estimator: pjm}
  - {label: broyden a=1, estimator: broyden, broyden_step: 1.0}
  - {label: broyden a=0.5, estimator: broyden, broyden_step: 0.5}
  - {label: broyden a=0.1, estimator: broyden, broyden_step: 0.1}
  - {label: rls l=0.99 p=10, estimator: rls, rls_forgetting: 0.99}
  - {label: rls l=0.995 p=10, estimator: rls, rls_forgetting: 0.995}
  - {label: rls l=0.999 p=10, estimator: rls, rls_forgetting: 0.999}
  - {label: rls l=0.995 p=1, estimator: rls, rls_initial_covariance: 1.0, rls_covariance_bound: 1.0}
  - {label: rls l=0.995 p=100, estimator: rls, rls_initial_covariance: 100.0, rls_covariance_bound: 100.0}
  - {label: rls l=0.995 unbounded, estimator: rls, rls_covariance_bound: 0.0}
  - {label: kalman q=1e-6 r=1e-4, estimator: kalman}
  - {label: kalman q=1e-8 r=1e-4, estimator: kalman, kalman_process_noise: 1.0e-8}
  - {label: kalman q=1e-4 r=1e-4, estimator: kalman, kalman_process_noise: 1.0e-4}
  - {label: kalman q=1e-6 r=1e-2, estimator: kalman, kalman_measurement_noise: 1.0e-2}
  - {label: kalman q=1e-6 r=1e-6, estimator: kalman, kalman_measurement_noise: 1.0e-6}
