# Drive the world's waypoints `loops` times with the waypoint controller (the default).
name: waypoints
