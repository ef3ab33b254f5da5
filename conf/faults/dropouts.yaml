# Sensor dropouts: each 3 s without any observation, starting at 0.1 per second while none
# runs: on average one every 13 s (1 / rate + 3 s), about 23 % of the time blind.
defaults: [none]
dropout_rate_hz: 0.1
dropout_s: 3.0
