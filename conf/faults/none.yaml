# No injected faults (the default). The other files in this group switch faults on; every key
# is listed in testbed/sim/faults.py and docs/robustness.md. Example:
#   hybridslam-run faults=clutter faults.clutter_per_scan=5
dropout_rate_hz: 0.0      # [1/s] sensor dropouts start at this rate ...
dropout_s: 2.0            # [s]   ... and last this long
clutter_per_scan: 0.0     # mean number of false detections per scan (Poisson)
outlier_share: 0.0        # share of observations with a large error
outlier_range_std: 5.0    # [m]
outlier_bearing_std: 0.5  # [rad]
slip_rate_hz: 0.0         # [1/s] wheel slip bursts start at this rate ...
slip_s: 1.0               # [s]   ... last this long ...
slip_excess: 0.5          #       ... and the encoders report (1 + slip_excess) x the speed
odometry_bias_v: 0.0      # [m/s]
odometry_bias_omega: 0.0  # [rad/s]
kidnap_at_s: null         # [s] move the robot once at this time (null: never) ...
kidnap_dx: 3.0            # [m]   ... by this much
kidnap_dy: 2.0            # [m]
kidnap_dtheta: 0.5        # [rad]
