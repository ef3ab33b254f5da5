"""One project exception, with a subclass per layer.

Every message names what is wrong and where: the field, the value, the unit, the file.
"""


class HybridSlamError(Exception):
    """Base class of every error the library raises on purpose."""


class EpisodeError(HybridSlamError, ValueError):
    """An episode (in memory or on disk) breaks the episode contract."""


class ConfigError(HybridSlamError, ValueError):
    """A filter or experiment option is out of its range or unknown."""


class DatasetError(HybridSlamError, ValueError):
    """A recorded dataset file is missing or malformed (names file and line)."""


class InputError(HybridSlamError, ValueError):
    """An array passed to a filter's method (odometry, observations) is not finite or has the
    wrong shape; the message names the argument and the first bad row."""


class DatasetWarning(UserWarning):
    """A recorded dataset loaded, but with something a user should look at (names the file)."""
