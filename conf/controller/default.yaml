# The waypoint follower: the defaults of testbed.sim.controller.ControllerConfig (3 m/s), which
# the `controller` schema is derived from. No value is restated here: docs/app.md lists the
# defaults; override e.g. controller.speed=2.0.
