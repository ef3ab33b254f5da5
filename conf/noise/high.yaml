# Twice the default odometry noise, three times the default sensor noise.
v_std: 0.6                      # [m/s]
omega_std: 0.10471975511965977  # [rad/s] = 6 deg/s
range_std: 0.3                  # [m]
bearing_std: 0.05235987755982989   # [rad] = 3 deg
