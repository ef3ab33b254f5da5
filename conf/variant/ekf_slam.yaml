# Full-covariance EKF-SLAM (hybridslam.baselines.ekf_slam, docs/baselines.md): pose and map in
# one state and one covariance; known association, or unknown by nearest neighbour with the
# gate and new-landmark threshold of hybridslam.association (no pruning).
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - ekf_slam_schema
  - _self_

kind: ekf_slam
name: ekf_slam
