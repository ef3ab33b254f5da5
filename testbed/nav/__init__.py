"""testbed.nav: the robot plans its own way to goals on the map it builds (``task=navigate``).

Modules, each one idea:

- :mod:`testbed.nav.geometry`  -- discs, segments and polylines in numpy (collision, clearance)
- :mod:`testbed.nav.obstacles` -- estimated landmarks -> inflated discs (k sigma), robot radius
- :mod:`testbed.nav.planner`   -- OMPL planners (RRT*, PRM*, Informed RRT*, RRT-Connect) over
  discs, deterministic for a seed, silent unless asked
- :mod:`testbed.nav.follower`  -- pure pursuit over a planned polyline
- :mod:`testbed.nav.navigator` -- goals, replanning policy and the record of a navigation run
- :mod:`testbed.nav.metrics`   -- navigation outcomes from the true path and the contact log

Like :mod:`testbed.sim`, nothing here imports Hydra, omegaconf, matplotlib or
:mod:`testbed.app`; :mod:`ompl` is imported by :mod:`testbed.nav.planner` only.
"""
