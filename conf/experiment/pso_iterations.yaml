# @package _global_
# The thesis's PSO study: robot and landmark RMSE of GA-PSO-FastSLAM against the number of PSO
# iterations (its second stage), held-out seeds 100-109, M = 100.
#   hybridslam-run -m +experiment=pso_iterations hydra/launcher=joblib
#   hybridslam-report multirun/pso_iterations/DATE/TIME
# 6 values x 10 seeds = 60 jobs.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/pso_iterations/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      variant: ga_pso_fastslam
      seed: range(100,110)
      ++variant.stages.1.iterations: 1,2,3,5,8,12
