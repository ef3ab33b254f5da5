"""The validators of every config dataclass: the library's (filter, stage and association
options) and the testbed's (robot, sensor, simulation, ...).

Every config is a plain dataclass, so that the Hydra app can build one with
``RobotConfig(**cfg.robot)`` or :func:`from_mapping`; the dataclass checks its own ranges in
``__post_init__`` and raises :class:`~hybridslam.errors.ConfigError` naming the key, the value
and the unit. ``owner`` prefixes the key (``robot.track_width``); an empty owner leaves the bare
key, for options whose caller adds the place (``variant.stages[0].generations``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from hybridslam.compiled import kernel
from hybridslam.errors import ConfigError, InputError


def _name(owner: str, key: str) -> str:
    return f"{owner}.{key}" if owner else key


def check_number(owner: str, key: str, value, *, lo=None, hi=None, lo_open=False,
                 hi_open=False, unit=""):
    """Return ``value`` as a float in ``[lo, hi]`` (an end open where said), else raise."""
    unit_s = f" [{unit}]" if unit else ""
    name = _name(owner, key)
    if isinstance(value, bool):
        raise ConfigError(f"{name} must be a number{unit_s}, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a number{unit_s}, got {value!r}") from err
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be finite{unit_s}, got {value!r}")
    if lo is not None and (x <= lo if lo_open else x < lo):
        op = ">" if lo_open else ">="
        raise ConfigError(f"{name} must be {op} {lo}{unit_s}, got {value!r}")
    if hi is not None and (x >= hi if hi_open else x > hi):
        op = "<" if hi_open else "<="
        raise ConfigError(f"{name} must be {op} {hi}{unit_s}, got {value!r}")
    return x


def check_int(owner: str, key: str, value, *, lo=None, hi=None):
    """Return ``value`` as an int in ``[lo, hi]``; floats like ``4.0`` are accepted."""
    name = _name(owner, key)
    if isinstance(value, bool):
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    if isinstance(value, int | np.integer):
        # exact: float() would round integers beyond 2**53 (seed=9007199254740993)
        n = int(value)
        if lo is not None and n < lo:
            raise ConfigError(f"{name} must be >= {lo}, got {value!r}")
        if hi is not None and n > hi:
            raise ConfigError(f"{name} must be <= {hi}, got {value!r}")
        return n
    if isinstance(value, str) and value.strip().lstrip("+-").isdigit():
        return check_int(owner, key, int(value), lo=lo, hi=hi)
    try:
        x = float(value)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be an integer, got {value!r}") from err
    if not math.isfinite(x) or x != round(x):
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    n = int(round(x))
    if lo is not None and n < lo:
        raise ConfigError(f"{name} must be >= {lo}, got {value!r}")
    if hi is not None and n > hi:
        raise ConfigError(f"{name} must be <= {hi}, got {value!r}")
    return n


def check_choice(owner: str, key: str, value, choices):
    """Return ``value`` if it is one of ``choices``, else raise listing them."""
    if value not in choices:
        raise ConfigError(
            f"{_name(owner, key)} must be one of {', '.join(map(repr, choices))}, got {value!r}"
        )
    return value


def check_bool(owner: str, key: str, value) -> bool:
    """Return ``value`` if it is a bool (``"yes"``, 1 are refused), else raise."""
    if not isinstance(value, bool):
        raise ConfigError(f"{_name(owner, key)} must be true or false, got {value!r}")
    return value


def check_keys(mapping: Mapping, known, where: str, what: str = "key") -> dict:
    """``mapping`` as a dict; a key outside ``known`` raises naming it, ``where`` and the known
    keys, so a typo never silently runs a default."""
    spec = dict(mapping or {})
    unknown = sorted(set(spec) - set(known))
    if unknown:
        raise ConfigError(
            f"{where}: unknown {what}(s) {', '.join(unknown)}; known {what}s are "
            f"{', '.join(sorted(known))}"
        )
    return spec


def set_fields(obj, **values) -> None:
    """Store normalised values on a frozen dataclass from its ``__post_init__``."""
    for key, value in values.items():
        object.__setattr__(obj, key, value)


def from_mapping(cls, mapping: Mapping | None, source: str = ""):
    """Build the dataclass ``cls`` from a mapping (a dict or an OmegaConf ``DictConfig``).

    Unknown keys raise :class:`ConfigError` naming the key, the source and the valid keys, so a
    typo in a YAML file never silently falls back to a default.
    """
    mapping = {} if mapping is None else dict(mapping)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(mapping) - set(names))
    if unknown:
        where = f" in {source}" if source else ""
        raise ConfigError(
            f"unknown {cls.__name__} key(s) {', '.join(map(repr, unknown))}{where}; "
            f"valid keys: {', '.join(names)}"
        )
    try:
        return cls(**mapping)
    except ConfigError as err:
        if source:
            raise ConfigError(f"{source}: {err}") from err
        raise


@kernel
def _all_finite(flat):
    for v in flat:
        if not math.isfinite(v):
            return False
    return True


@kernel
def count_below(flat, bound):
    """How many entries of a 1-D array are below ``bound`` (one pass, for range checks on the
    filter's hot path)."""
    n = 0
    for v in flat:
        if v < bound:
            n += 1
    return n


def check_finite_array(where: str, name: str, value, shape_tail: tuple = ()) -> np.ndarray:
    """``value`` as a float array whose trailing shape is ``shape_tail`` (rows first), every
    entry finite; else :class:`~hybridslam.errors.InputError` naming ``where``, the argument
    and the first bad row (``FastSLAM.predict: odometry row 3 is [nan, 0.1]``)."""
    if type(value) is np.ndarray and value.dtype == np.float64:
        arr = value  # what np.asarray returns for it, without the call (the filter's hot path)
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as err:
            raise InputError(f"{where}: {name} must be numbers, got {value!r}") from err
    if shape_tail:
        if arr.size % math.prod(shape_tail) and arr.size:
            tail = ", ".join(map(str, shape_tail))
            raise InputError(f"{where}: {name} must have shape (N, {tail}), got {arr.shape}")
        if arr.ndim != len(shape_tail) + 1 or arr.shape[1:] != tuple(shape_tail):
            arr = arr.reshape((-1,) + tuple(shape_tail))
    elif arr.ndim != 1:
        arr = arr.reshape(-1)
    if not _all_finite(arr.reshape(-1)):
        bad = ~np.isfinite(arr)
        rows = bad.reshape(arr.shape[0], -1).any(axis=1)
        k = int(np.argmax(rows))
        raise InputError(f"{where}: {name} holds {int(rows.sum())} non-finite row(s), the first "
                         f"row {k} is {arr[k].tolist()}")
    return arr
