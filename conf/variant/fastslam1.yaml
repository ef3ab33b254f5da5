# FastSLAM 1.0 (Montemerlo et al. 2002): particles proposed from the motion model, one EKF per
# landmark and particle, systematic resampling when ESS < 0.75 M.
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - particle_filter_schema
  - _self_

name: fastslam1
