# @package _global_
# The thesis's number-of-runs study: how the mean robot RMSE and its 95 % margin settle as
# episodes are added (the report's "runs" figure), FastSLAM 1.0 against GA-PSO-FastSLAM on the
# 30 held-out seeds, one filter seed.
#   hybridslam-run -m +experiment=runs hydra/launcher=joblib
#   hybridslam-report multirun/runs/DATE/TIME
# 2 variants x 30 seeds = 60 jobs.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      seed: range(100,130)
      variant: fastslam1,ga_pso_fastslam
