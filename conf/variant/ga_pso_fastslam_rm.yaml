# The GA/PSO hybrid that keeps the posterior: fixed-lag resample-move whose independence
# proposals are centred by a GA (uniform crossover of other particles' lag innovations, mutation,
# the fittest child under the particle's own block posterior) refined by a PSO over the lag's
# poses, followed by the random-walk step of fastslam1_rm; every draw accepted by the exact
# Metropolis-Hastings ratio. A centre never uses the particle's own block (or a copy of it).
# docs/algorithms.md section 8.
# lag 2, walk_scale 0.5, trigger resampled (and proposal_scale 1.0) chosen on tuning seeds 0-9 of the
# kinematic webmap (the retired study script) and confirmed on the physics tuning seeds 0-29
# (+experiment=resample_move_tuning: the lowest distance to the posterior reference; docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: ga_pso_fastslam_rm
stages:
- kind: hybridslam.soft.resample_move:ResampleMoveStage
  label: rm
  lag: 2
  proposals:
  - ga_pso
  - walk
  trigger:
  - resampled
