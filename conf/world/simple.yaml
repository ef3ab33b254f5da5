# A short square for tests: 3 landmarks, 4 waypoints, one loop of 60 m (about 25 s at 3 m/s).
# Every landmark is at least 3 m from the straight route between the waypoints. The kinematic
# engine turns at full speed (6 m radius at 3 m/s, 0.5 rad/s), so its path cuts the corners:
# it passes 0.2 m from landmark (19, 9), which is a point there, not a cylinder.
name: simple
loops: 1
landmark_radius: 0.3
landmark_height: 2.0
start_pose: [0.0, 0.0, 0.0]
landmarks:
  - [8.0, 4.0]
  - [19.0, 9.0]
  - [6.0, 11.0]
waypoints:
  - [15.0, 0.0]
  - [15.0, 15.0]
  - [0.0, 15.0]
  - [0.0, 0.0]
