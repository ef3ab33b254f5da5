# No added noise (for tests): the odometry still carries encoder quantisation and wheel slip.
# A filter needs positive definite covariances, so the estimator assumes the floors
# filter_min_v_std 0.02 m/s, filter_min_omega_std 0.01 rad/s, filter_min_range_std 0.01 m and
# filter_min_bearing_std 0.002 rad (defaults in testbed/app/noise.py; override them here or on
# the command line). The recorded episode's covariances are floored at 1e-12 by the simulator.
v_std: 0.0
omega_std: 0.0
range_std: 0.0
bearing_std: 0.0
