# Dead reckoning (hybridslam.baselines.dead_reckoning, docs/baselines.md): the odometry
# integrated with the filters' motion model, its covariance propagated by the linearised model
# (so NEES is defined), every landmark placed once from its first sighting.
kind: dead_reckoning
name: dead_reckoning
association: known            # known | unknown (the gate rules of hybridslam.association)
association_options: {}
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
