# OMPL planner of task=navigate (testbed/nav/planner.py). Deterministic for a seed: the budget is
# `iterations` (planner samples), not time; time_limit_s is an optional wall-clock cap that
# makes runs irreproducible when it binds.
planner: rrtstar          # rrtstar | informed_rrtstar | rrtconnect | prmstar
iterations: 800           # samples per plan
time_limit_s: null        # [s] optional wall-clock cap per plan
range: 4.0                # [m] longest tree edge (0: OMPL's default)
goal_bias: 0.05           # probability of sampling the goal (RRT*, Informed RRT*)
k_sigma: 2.0              # disc radius = cylinder + robot + k_sigma * landmark std (major axis)
robot_radius: null        # [m] null: bounding circle of the robot's footprint
replan_period_s: 8.0      # [s] replan at least this often (0: never by period)
jump_m: 1.0               # [m] replan when the estimate jumps / strays this far off the path
margin_m: 10.0            # [m] padding of the sampling box around pose, goal and map
goal_threshold: 0.25      # [m] planner's goal region
simplify: true            # shorten exact paths by string pulling
verbose: false            # let OMPL log to the console
