# The differential-drive robot: the defaults of testbed.sim.robot.RobotConfig, which the
# `robot` schema is derived from (testbed/app/config.py). No value is restated here: docs/app.md
# lists the defaults, `hybridslam-run --cfg job` prints them; override e.g. robot.track_width=1.0.
