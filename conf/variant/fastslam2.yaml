# FastSLAM 2.0 (Montemerlo et al. 2003): the proposal is refined by the observed landmarks, so
# far fewer particles are needed than for 1.0.
name: fastslam2
proposal: fastslam2
particles: 100
resampler: systematic
resample_policy: ess
resample_threshold: 0.75
map_estimate: weighted
association: known
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
stages: []
