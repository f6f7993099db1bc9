# Every estimator on the ideal and the realistic plant (issue 22, part 4): 6 robot variants x 2 scenarios
# x 4 estimators = 48 runs of 20 s, each with its unexcited twin (the excitation's cost, doc/plant_realism.md).
#   nice -n 10 .venv/bin/pjm compare config/sweeps/estimators_realistic.yaml --workers 2
# "realistic": noise, a one-sample delay and acceleration ramps (config/plant_realistic*.yaml). The
# excitation is the default null-space one (the "+ exc" rows of config/sweeps/estimators.yaml).
name: estimators-realistic
robots:                                  # name: parameter file(s), merged in order ('' = the youBot defaults)
  youbot: ''
  youbot-realistic: ../plant_realistic.yaml
  iiwa: ../robots/kuka_iiwa.yaml
  iiwa-realistic: [../robots/kuka_iiwa.yaml, ../plant_realistic_iiwa.yaml]
  panda: ../robots/franka_panda.yaml
  panda-realistic: [../robots/franka_panda.yaml, ../plant_realistic_panda.yaml]
scenarios: [identify, regulation]
duration: 20.0
cases:
  - {label: pjm + exc, estimator: pjm, excitation: nullspace, unexcited_twin: true}
  - {label: broyden + exc, estimator: broyden, excitation: nullspace, unexcited_twin: true}
  - {label: rls + exc, estimator: rls, excitation: nullspace, unexcited_twin: true}
  - {label: kalman + exc, estimator: kalman, excitation: nullspace, unexcited_twin: true}
