# Simulation rates and limits: the defaults of testbed.sim.simulate.SimConfig (240 Hz physics,
# 40 Hz control, steer by truth), which the `sim` schema is derived from. No value is restated
# here: docs/app.md lists the defaults.
