# fastslam1_rm with importance-weighted block proposals (Doucet, Briers and Senecal 2006) instead
# of the Metropolis-Hastings step: each random-walk block carries the weight pi(b') / pi(b) and
# the particle keeps the old or the new block unbiasedly. docs/algorithms.md section 8.
# lag 2, walk_scale 0.5, trigger resampled (and proposal_scale 1.0) chosen on tuning seeds 0-9 of the
# kinematic webmap (docs/results.md, benchmarks/study_resample_move.py).
name: fastslam1_rm_is
proposal: fastslam1
particles: 100
resampler: systematic
resample_policy: ess
resample_threshold: 0.75
map_estimate: weighted
association: known
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
stages:
  - kind: "hybridslam.soft.resample_move:ResampleMoveStage"
    label: rm
    correction: importance
    lag: 2
    proposals: [walk]
    sweeps: 1
    walk_scale: 0.5
    trigger: [resampled]
