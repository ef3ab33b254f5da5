"""testbed: the pybullet simulation (:mod:`testbed.sim`) and the Hydra app over it
(:mod:`testbed.app`). Importing this package imports nothing heavy."""
