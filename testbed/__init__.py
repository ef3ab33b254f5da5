"""testbed: the pybullet simulation that records :class:`hybridslam.episode.Episode` files.

Layers, each a module that reads whole:

- :mod:`testbed.robot`      -- ``RobotConfig`` and the generated differential-drive URDF
- :mod:`testbed.worlds`     -- ``WorldSpec``: landmarks and waypoints from YAML, random worlds
- :mod:`testbed.world`      -- ``World``: the one object that owns a pybullet client
- :mod:`testbed.sensor`     -- ray-cast range-bearing sensor (``SensorConfig``)
- :mod:`testbed.odometry`   -- wheel encoders to ``[v, omega]`` (``NoiseConfig``)
- :mod:`testbed.controller` -- waypoint follower over numpy arrays (``ControllerConfig``)
- :mod:`testbed.simulate`   -- ``simulate(...) -> SimResult`` joins them into an episode
- :mod:`testbed.world_cli`  -- ``hybridslam-world``: render a world, write a random one to YAML

Importing this package imports nothing heavy; pybullet is loaded by :mod:`testbed.world` only.
"""
