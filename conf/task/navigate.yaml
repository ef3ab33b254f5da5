# Plan to goals on the map the robot builds (testbed/nav, docs/navigation.md): obstacles are the
# mapped landmarks inflated by the robot radius and k sigma (conf/planner), the path is replanned
# as the map grows and followed by pure pursuit, steering by truth or by the estimate
# (sim.steer_by).
# Its keys and defaults: testbed.nav.navigator.NavigateConfig (docs/app.md's table).
defaults:
  - navigate_schema
  - _self_

name: navigate
