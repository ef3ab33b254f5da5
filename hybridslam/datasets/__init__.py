"""Loaders of recorded datasets into :class:`~hybridslam.episode.Episode` (numpy only)."""

from .mrclam import LoadReport, load_mrclam, locate_dataset

__all__ = ["LoadReport", "load_mrclam", "locate_dataset"]
