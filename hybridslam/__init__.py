"""hybridslam: vectorised FastSLAM and soft-computing variants over numpy arrays.

The library never imports pybullet or Hydra. It reads an :class:`~hybridslam.episode.Episode`
(odometry, observations, optional ground truth) and returns estimates and metrics.
"""

from .angles import wrap_angle
from .episode import Episode, load_episode, save_episode
from .errors import ConfigError, DatasetError, EpisodeError, HybridSlamError

__all__ = [
    "ConfigError",
    "DatasetError",
    "Episode",
    "EpisodeError",
    "HybridSlamError",
    "load_episode",
    "save_episode",
    "wrap_angle",
]
__version__ = "0.1.0"
