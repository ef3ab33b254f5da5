# @package _global_
# The comparison study: every variant on the held-out physics episodes (webmap, one loop,
# seeds 100-129), three filter seeds each, with the episode cache and the posterior reference.
#   hybridslam-run -m +experiment=comparison hydra/launcher=joblib
#   hybridslam-report multirun/comparison/DATE/TIME
# 8 variants x 30 seeds x 3 filter seeds = 720 jobs. The variants of one episode run side by
# side (`variant` varies fastest), so the first job of each seed simulates the episode and
# computes its reference while the job beside it waits on the cache lock. To simulate the
# episodes in parallel first (docs/app.md, "Warming the cache"):
#   hybridslam-run -m +experiment=comparison variant=dead_reckoning filter_seed=0 \
#       hydra/launcher=joblib hydra.sweep.dir=multirun/warm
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
