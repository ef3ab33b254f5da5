# A generated world: n_landmarks cylinders uniform in an area centred on the origin, placed with
# `seed`, kept `clearance` [m] away from the route and `min_separation` [m] from each other; the
# route is a loop of n_waypoints on a jittered ellipse through the area. `density`
# [landmarks/m^2], if set, rescales `area` (same aspect ratio) to n_landmarks / density.
# Write an editable explicit copy with:  hybridslam-world random --write-yaml my_world.yaml
name: random
n_landmarks: 100
seed: 0
area: [230.0, 190.0]
density: null
n_waypoints: 8
clearance: 3.0
min_separation: 2.0
loops: 1
landmark_radius: 0.3
landmark_height: 2.0
start_pose: [0.0, 0.0, 0.0]
