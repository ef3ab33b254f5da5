"""testbed.sim: the pybullet simulation that records :class:`hybridslam.episode.Episode` files.

Layers, each a module that reads whole:

- :mod:`testbed.sim.robot`      -- ``RobotConfig`` and the generated differential-drive URDF
- :mod:`testbed.sim.worlds`     -- ``WorldSpec``: landmarks and waypoints from a YAML path or a
  mapping, random worlds
- :mod:`testbed.sim.world`      -- ``World``: the one object that owns a pybullet client
- :mod:`testbed.sim.display`    -- ``require_display``: refuse ``sim.gui`` where no window opens
- :mod:`testbed.sim.sensor`     -- ray-cast range-bearing sensor (``SensorConfig``)
- :mod:`testbed.sim.odometry`   -- wheel encoders to ``[v, omega]`` (``NoiseConfig``)
- :mod:`testbed.sim.controller` -- waypoint follower over numpy arrays (``ControllerConfig``)
- :mod:`testbed.sim.estimator`  -- the closed-loop ``Estimator`` Protocol, ``ClosedLoopEstimator``
- :mod:`testbed.sim.simulate`   -- ``simulate(...) -> SimResult`` joins them into an episode

Nothing here imports Hydra, omegaconf, matplotlib or :mod:`testbed.app` (a test enforces it);
pybullet is loaded by :mod:`testbed.sim.world` only.
"""
