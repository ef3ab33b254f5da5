# The differential-drive robot of testbed/robot.py (its defaults): lengths [m], masses [kg],
# torque [N m]. 0.3 m wheels on a 1.2 m track turn at 10 rad/s at 3 m/s.
track_width: 1.2
wheel_radius: 0.3
wheel_width: 0.12
wheel_mass: 5.0
chassis_mass: 80.0
chassis_length: 1.4
chassis_height: 0.3
ground_clearance: 0.1
caster_radius: 0.15
caster_mass: 2.0
caster_offset: 0.85
wheel_max_torque: 40.0
wheel_friction: 1.0
encoder_ticks_per_rev: 4096   # null: ideal encoders
