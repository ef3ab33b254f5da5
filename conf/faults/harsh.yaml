# Everything at once: dropouts, clutter, outliers, slip, bias (no kidnapping).
defaults: [none]
dropout_rate_hz: 0.1
clutter_per_scan: 1.0
outlier_share: 0.05
slip_rate_hz: 0.05
odometry_bias_v: 0.02
odometry_bias_omega: 0.005
