# Full-covariance EKF-SLAM (hybridslam.baselines.ekf_slam, docs/baselines.md): pose and map in
# one state and one covariance; known association, or unknown by nearest neighbour with the
# gate and new-landmark threshold of hybridslam.association (no pruning).
kind: ekf_slam
name: ekf_slam
association: known            # known | unknown
association_options: {}       # gate_probability, new_landmark_probability
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
