# Bailey and Nieto's simulator noise: sigmaV 0.3 m/s, sigmaR 0.1 m, sigmaB 1 deg; their 3 deg
# steering noise is about 3 deg/s of turn-rate noise here. The estimator assumes the same
# (see testbed/app_config.py: filter_inflation and the filter_min_*_std floors).
v_std: 0.3                      # [m/s]
omega_std: 0.05235987755982989  # [rad/s] = 3 deg/s
range_std: 0.1                  # [m]
bearing_std: 0.017453292519943295  # [rad] = 1 deg
filter_inflation: 1.0
