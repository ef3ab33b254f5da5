# @package _global_
# The thesis's particle study: robot and landmark RMSE against the number of particles, for
# FastSLAM 1.0, FastSLAM 2.0 and the (faithful) GA-PSO hybrid; held-out seeds 100-109.
#   hybridslam-run -m +experiment=particles hydra/launcher=joblib
#   hybridslam-report multirun/particles/DATE/TIME --baseline fastslam1
# 3 variants x 6 counts x 10 seeds = 180 jobs; the report's "study" figure plots RMSE
# against particles with 95 % margins.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/particles/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      seed: range(100,110)
      variant.particles: 10,20,50,100,200,500
      variant: fastslam1,fastslam2,ga_pso_fastslam
