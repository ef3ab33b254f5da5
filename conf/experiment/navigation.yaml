# @package _global_
# The navigation study (docs/navigation.md): every estimator steers the robot by its own
# estimate through the forest, planning on its own map. Held-out seeds: the forest (world.seed)
# and the run's noise (seed) both come from `seed`, 100 and up (the tests use 0..5).
#   hybridslam-run -m +experiment=navigation hydra/launcher=joblib   # the full 6 x 30 sweep
#   hybridslam-run -m +experiment=navigation seed='range(100,105)'    # a smaller one
#   hybridslam-report multirun/DATE/TIME                              # the paired table
# Every estimator steers step by step (hybridslam.estimators.online_estimator): the four
# particle filters (at their files' 100 particles), EKF-SLAM and dead reckoning.
defaults:
  - override /world: forest
  - override /task: navigate
  - override /planner: rrtstar

world:
  seed: ${seed}
sim:
  steer_by: estimate
plots: false
progress: false

hydra:
  sweeper:
    params:
      seed: range(100,130)
      variant: fastslam1,fastslam2,ga_pso_fastslam,ga_pso_fastslam_c,ekf_slam,dead_reckoning
