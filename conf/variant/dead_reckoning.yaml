# Dead reckoning (hybridslam.baselines.dead_reckoning, docs/baselines.md): the odometry
# integrated with the filters' motion model, its covariance propagated by the linearised model
# (so NEES is defined), every landmark placed once from its first sighting.
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - dead_reckoning_schema
  - _self_

kind: dead_reckoning
name: dead_reckoning
