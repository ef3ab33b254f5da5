# A dense random forest for task=navigate (testbed/sim/forest.py): n_trees cylinders uniform in
# `area` [m] (centred on the origin) drawn from `seed`, min_separation [m] apart and clearance
# [m] from the start (left edge, heading +x) and the n_goals goals that lead across the field.
# Valid by construction: redrawn until a robot of diameter `passage` [m] can reach every goal
# on the true map. The goals double as waypoints for task=waypoints, but only the planned
# passage is kept clear: a straight route between them can pass within a robot's half-width
# of a trunk (0.55 m from a surface in the default forest), so use task=navigate here.
kind: forest
name: forest
seed: 0
area: [60.0, 40.0]
n_trees: 60
density: null            # [trees/m^2]; if set, overrides n_trees
n_goals: 3
min_separation: 4.5      # [m] between tree centres
clearance: 3.0           # [m] from the start and every goal to a tree centre
passage: 2.6             # [m] diameter of the disc robot that must get through
edge: 3.0                # [m] start and last goal in from the sides
cell: 0.25               # [m] grid of the connectivity check
landmark_radius: 0.3
landmark_height: 2.0
loops: 1
