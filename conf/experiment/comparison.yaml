# @package _global_
# The comparison study: every variant on the held-out physics episodes (webmap, one loop,
# seeds 100-129), three filter seeds each, with the episode cache and the posterior reference.
#   hybridslam-run -m +experiment=comparison hydra/launcher=joblib
#   hybridslam-report multirun/comparison/DATE/TIME
# 8 variants x 30 seeds x 3 filter seeds = 720 jobs. The outer loop is the filter seed, so the
# first 30 jobs (filter seed 0 of FastSLAM 1.0) simulate the 30 episodes in parallel without
# waiting on each other's cache locks; every later job replays a cached episode.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/comparison/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      filter_seed: 0,1,2
      seed: range(100,130)
      variant: fastslam1,fastslam2,ga_fastslam,pso_fastslam,ga_pso_fastslam,ga_pso_fastslam_c,dead_reckoning,ekf_slam
