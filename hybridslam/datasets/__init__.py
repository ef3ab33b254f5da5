"""Loaders of recorded datasets into :class:`~hybridslam.episode.Episode` (numpy only).

:data:`DATASETS` maps a dataset's name to its options dataclass, whose ``load()`` gives the
episode; the app's ``dataset`` config group derives its schemas from these dataclasses.
"""

from .mrclam import LoadReport, MrclamOptions, load_mrclam, locate_dataset
from .victoria_park import VictoriaParkOptions, load_victoria_park

__all__ = ["DATASETS", "LoadReport", "MrclamOptions", "VictoriaParkOptions", "load_mrclam",
           "load_victoria_park", "locate_dataset"]

DATASETS = {"mrclam": MrclamOptions, "victoria_park": VictoriaParkOptions}
