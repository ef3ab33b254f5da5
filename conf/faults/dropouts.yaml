# Sensor dropouts: on average one every 10 s, each 3 s without any observation.
defaults: [none]
dropout_rate_hz: 0.1
dropout_s: 3.0
