# The ray-cast range-bearing sensor: the defaults of testbed.sim.sensor.SensorConfig (720 rays
# over the forward 180 deg, 30 m, 5 Hz, known association), which the `sensor` schema is
# derived from. No value is restated here: docs/app.md lists the defaults.
