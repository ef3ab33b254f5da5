# Wheel slip bursts (one every 20 s on average, 1 s long, encoders 50 % fast) and a small bias.
defaults: [none]
slip_rate_hz: 0.05
odometry_bias_v: 0.02
odometry_bias_omega: 0.005
