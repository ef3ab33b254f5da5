# @package _global_
# Tuning of the fixed-lag resample-move on the physics tuning seeds 0-29 (never the held-out
# 100-129): the control fastslam1_rm over its lag L (epochs) and the random walk's scale on
# the motion innovations, trigger `resampled`, one filter seed, with the posterior reference.
# Rule (docs/results.md): the lowest mean distance to the reference among settings whose median
# NEES is at most 10, else the lowest distance. The GA/PSO variant and the importance-weighted
# one use the same L and walk scale.
#   hybridslam-run -m +experiment=resample_move_tuning hydra/launcher=joblib
#   hybridslam-report multirun/resample_move_tuning/DATE/TIME --baseline fastslam1_rm
# 2 lags x 3 scales x 30 seeds = 180 jobs.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/resample_move_tuning/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      filter_seed: 0
      variant: fastslam1_rm
      seed: range(0,30)
      ++variant.stages.0.lag: 2,4
      ++variant.stages.0.walk_scale: 0.25,0.5,1.0
