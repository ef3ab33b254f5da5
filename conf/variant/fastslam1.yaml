# FastSLAM 1.0 (Montemerlo et al. 2002): particles proposed from the motion model, one EKF per
# landmark and particle, systematic resampling when ESS < 0.75 M.
name: fastslam1
proposal: fastslam1
particles: 100
resampler: systematic
resample_policy: ess
resample_threshold: 0.75
map_estimate: weighted
association: known
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
stages: []
