# Bailey and Nieto's simulator noise (sigmaV 0.3 m/s, sigmaR 0.1 m, sigmaB 1 deg, about 3 deg/s
# of turn-rate noise): the defaults of testbed.sim.odometry.NoiseConfig. The estimator assumes
# the same, floored and inflated by the filter_* keys (testbed.app.noise.FilterNoiseOptions).
# The `noise` schema is derived from both; no value is restated here (docs/app.md lists them).
