# The default robot with ideal (unquantised) wheel encoders: the odometry then carries only
# the configured noise and whatever the physics adds (wheel slip).
defaults:
  - default
  - _self_

encoder_ticks_per_rev: null
