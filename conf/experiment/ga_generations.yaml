# @package _global_
# The thesis's GA study: robot and landmark RMSE of GA-PSO-FastSLAM against the number of GA
# generations (its first stage), held-out seeds 100-109, M = 100.
#   hybridslam-run -m +experiment=ga_generations hydra/launcher=joblib
#   hybridslam-report multirun/ga_generations/DATE/TIME
# 6 values x 10 seeds = 60 jobs.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/ga_generations/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      variant: ga_pso_fastslam
      seed: range(100,110)
      ++variant.stages.0.generations: 1,2,3,5,8,12
