"""Recorded datasets as the app's episode source: ``dataset=mrclam`` / ``dataset=victoria_park``.

The Hydra app calls :func:`episode_from_dataset` with the ``dataset`` config group
(``conf/dataset/*.yaml``) when one is selected (:func:`dataset_selected`), instead of
simulating. Keys are checked here, so a typo is an error naming the key, never a silent
default; the loaders check values and files (errors name the file and the line).
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from hybridslam.datasets.mrclam import load_mrclam, locate_dataset
from hybridslam.datasets.victoria_park import load_victoria_park
from hybridslam.episode import Episode
from hybridslam.errors import ConfigError

__all__ = ["dataset_selected", "episode_from_dataset", "DATASET_KEYS"]

DATASET_KEYS = {
    "mrclam": {"name", "path", "dataset", "robot", "start_s", "duration_s", "hide_ids",
               "odometry_std", "observation_std", "time_shift_s", "gain_correction"},
    "victoria_park": {"name", "path"},
    "none": {"name"},
}


def _plain(cfg) -> dict:
    if cfg is None:
        return {}
    if not isinstance(cfg, Mapping):
        try:
            from omegaconf import OmegaConf

            return dict(OmegaConf.to_container(cfg, resolve=True))
        except (ImportError, ValueError) as err:
            raise ConfigError(f"dataset: expected a mapping, got {type(cfg).__name__}") from err
    return {str(k): v for k, v in cfg.items()}


def dataset_selected(cfg) -> bool:
    """Whether the ``dataset`` config names a dataset (not absent, null or ``name: none``)."""
    spec = _plain(cfg)
    return bool(spec) and spec.get("name", "none") not in (None, "none")


def episode_from_dataset(cfg) -> Episode:
    """The episode a ``dataset`` config (a mapping or DictConfig) describes.

    ``name: mrclam`` needs ``path`` (a folder holding ``datasetN/``, or a dataset folder) and
    takes ``dataset``, ``robot``, ``start_s``, ``duration_s``, ``hide_ids``, ``odometry_std``,
    ``observation_std``, ``time_shift_s``, ``gain_correction`` (see
    :func:`hybridslam.datasets.load_mrclam`). ``name: victoria_park`` takes ``path`` (None:
    the file in the gtsam wheel). ``meta['world_name']`` names the source for the app's reports.
    """
    spec = _plain(cfg)
    name = spec.get("name")
    if name not in DATASET_KEYS or name == "none":
        choices = ", ".join(k for k in DATASET_KEYS if k != "none")
        raise ConfigError(f"dataset.name={name!r} is not one of {choices}")
    unknown = set(spec) - DATASET_KEYS[name]
    if unknown:
        raise ConfigError(
            f"dataset: unknown key(s) {', '.join(sorted(unknown))} for dataset {name}; known "
            f"keys are {', '.join(sorted(DATASET_KEYS[name]))}"
        )
    if name == "victoria_park":
        path = spec.get("path")
        episode = load_victoria_park(None if path in (None, "") else os.path.expanduser(path))
        episode.meta["world_name"] = "victoria_park"
        return episode

    path = spec.get("path")
    if path in (None, "", "???"):
        raise ConfigError("dataset.path is required for dataset=mrclam: a folder holding "
                          "dataset6/ (etc.) or a dataset folder")
    number = spec.get("dataset", 6)
    if isinstance(number, bool) or not isinstance(number, int):
        raise ConfigError(f"dataset.dataset must be a dataset number (1-9), got {number!r}")
    folder = locate_dataset(os.path.expanduser(str(path)), number)
    kwargs = {}
    for key in ("start_s", "duration_s", "hide_ids", "time_shift_s", "odometry_std",
                "observation_std", "gain_correction"):
        if spec.get(key) is not None:  # absent or null: the loader's default
            value = spec[key]
            kwargs[key] = tuple(value) if isinstance(value, list | tuple) else value
    robot = spec.get("robot", 1)
    episode, report = load_mrclam(folder, robot, **kwargs)
    episode.meta["world_name"] = f"mrclam-{os.path.basename(folder)}-robot{robot}"
    episode.meta["load_report"] = report.as_dict()
    return episode
