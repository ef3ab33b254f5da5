# Plan to goals on the map the robot builds (testbed/nav, docs/navigation.md): obstacles are the
# mapped landmarks inflated by the robot radius and k sigma (conf/planner), the path is replanned
# as the map grows and followed by pure pursuit, steering by truth or by the estimate
# (sim.steer_by).
name: navigate
goals: null             # [[x, y], ...] [m]; null: the world's goals (forest, webmap)
goal_tolerance: 1.0     # [m] distance of the steering pose at which a goal counts as reached
time_limit_s: 120.0     # [s] simulated time after which the run stops
speed: 1.5              # [m/s] pure pursuit's speed set point
lookahead: 2.0          # [m] pure pursuit's look-ahead distance
