# FastSLAM 1.0 with the fixed-lag resample-move (Gilks and Berzuini 2001; Beevers and Huang 2007),
# the control of ga_pso_fastslam_rm without GA/PSO: after every resampling each particle's last
# `lag` epoch poses take a random-walk step on their motion innovations, accepted by the exact
# Metropolis-Hastings ratio (motion terms x predictive likelihoods of its landmark EKFs re-run over
# the lag). Copies of one ancestor then diverge in path and map. docs/algorithms.md section 8.
# lag 2, walk_scale 0.5, trigger resampled (and proposal_scale 1.0) chosen on tuning seeds 0-9 of the
# kinematic webmap (the retired study script) and confirmed on the physics tuning seeds 0-29
# (+experiment=resample_move_tuning: the lowest distance to the posterior reference; docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam1_rm
stages:
- kind: hybridslam.soft.resample_move:ResampleMoveStage
  label: rm
  lag: 2
  proposals:
  - walk
  trigger:
  - resampled
