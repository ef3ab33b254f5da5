"""Where the app's config tree lives, and named worlds in it (no Hydra import, so that the world
tool and tests can use it cheaply).

The repository keeps one copy of the tree, in ``conf/``; a non-editable build copies it into the
wheel as ``testbed/conf`` (``setup.py``). :func:`conf_dir` is the one function that finds it;
everything else (Hydra's ``config_path``, :func:`world_path`, the tests) asks it.
"""

from __future__ import annotations

import os
from pathlib import Path

from hybridslam.errors import ConfigError

__all__ = ["conf_dir", "world_names", "world_path"]

_TESTBED = Path(__file__).resolve().parents[1]
_CANDIDATES = (_TESTBED / "conf", _TESTBED.parent / "conf")


def conf_dir(strict: bool = True) -> Path:
    """The config tree: ``testbed/conf`` in an installed wheel, else the repository's ``conf/``.

    If neither holds a ``config.yaml``: :class:`ConfigError`, or with ``strict=False`` the
    repository path (for Hydra to report as missing).
    """
    for path in _CANDIDATES:
        if (path / "config.yaml").is_file():
            return path
    if not strict:
        return _CANDIDATES[1]
    raise ConfigError(
        "the Hydra config tree (config.yaml) is in neither "
        + " nor ".join(f"'{p}'" for p in _CANDIDATES)
        + "; reinstall the package, or run from a checkout of the repository"
    )


def world_names() -> list[str]:
    """Names of the world files in ``conf/world/`` (the Hydra group ``world``)."""
    return sorted(p.stem for p in (conf_dir() / "world").glob("*.yaml"))


def world_path(name_or_path: str | os.PathLike) -> Path:
    """The YAML file of a world: a path as given (``.yaml``/``.yml``, a path separator, or an
    existing file), else ``conf/world/NAME.yaml``; an unknown name is a :class:`ConfigError`
    listing the known ones."""
    text = os.fspath(name_or_path)
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or os.sep in text or path.exists():
        return path
    folder = conf_dir() / "world"
    candidate = folder / f"{text}.yaml"
    if not candidate.is_file():
        raise ConfigError(
            f"unknown world '{text}': not a file and not in {folder}; "
            f"known worlds: {', '.join(world_names()) or '(none)'}"
        )
    return candidate
