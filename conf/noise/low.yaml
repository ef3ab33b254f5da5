# A third of the default odometry noise, half of the default sensor noise.
v_std: 0.1                      # [m/s]
omega_std: 0.017453292519943295 # [rad/s] = 1 deg/s
range_std: 0.05                 # [m]
bearing_std: 0.008726646259971648  # [rad] = 0.5 deg
