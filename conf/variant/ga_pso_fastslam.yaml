# The hybrid GA-PSO-FastSLAM, faithful: per epoch 1. motion-model sample, 2. landmark EKFs,
# 3. importance weights, 4. GA on the weights, 5. resampling, 6. PSO on the pose estimates.
# No correction: each observation is counted more than once (docs/algorithms.md).
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - particle_filter_schema
  - _self_

name: ga_pso_fastslam
stages:
- kind: ga
- kind: pso
  placement: after_resampling
