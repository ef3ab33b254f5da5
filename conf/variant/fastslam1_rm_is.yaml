# fastslam1_rm with importance-weighted block proposals (Doucet, Briers and Senecal 2006) instead
# of the Metropolis-Hastings step: each random-walk block carries the weight pi(b') / pi(b) and
# the particle keeps the old or the new block unbiasedly. docs/algorithms.md section 8.
# lag 2, walk_scale 0.5, trigger resampled (and proposal_scale 1.0) chosen on tuning seeds 0-9 of the
# kinematic webmap (the retired study script) and confirmed on the physics tuning seeds 0-29
# (+experiment=resample_move_tuning: the lowest distance to the posterior reference; docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam1_rm_is
stages:
- kind: hybridslam.soft.resample_move:ResampleMoveStage
  label: rm
  correction: importance
  lag: 2
  proposals:
  - walk
  trigger:
  - resampled
