"""Checked stage options: each stage's options are a frozen dataclass built from a mapping.

:func:`options_from_mapping` rejects unknown keys (listing the known ones) and wraps every range
error with ``where``, so a message reads ``variant.stages[0].generations=0 must be >= 1``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from ..errors import ConfigError


def check_int(name, value, lo=None, hi=None) -> int:
    """An integer in ``[lo, hi]`` (bools and fractional numbers are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value:
        raise ConfigError(f"{name}={value!r} must be an integer")
    value = int(value)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(f"{name}={value!r} must lie in [{lo}, {hi}]")
    return value


def check_float(name, value, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
    """A finite number in the interval given (open ends where said)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name}={value!r} must be a number")
    value = float(value)
    bad = value != value or (lo is not None and (value < lo or (lo_open and value == lo)))
    bad = bad or (hi is not None and (value > hi or (hi_open and value == hi)))
    if bad:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        raise ConfigError(f"{name}={value!r} must lie in {left}{lo}, {hi}{right}")
    return value


def check_choice(name, value, choices) -> str:
    if value not in choices:
        raise ConfigError(f"{name}={value!r} is not one of {', '.join(choices)}")
    return value


def check_bool(name, value) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{name}={value!r} must be true or false")
    return value


def options_from_mapping(cls, spec: Mapping, where: str):
    """Build the options dataclass ``cls`` from ``spec`` (without its ``kind``)."""
    known = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(spec) - set(known))
    if unknown:
        raise ConfigError(
            f"{where}: unknown option(s) {', '.join(unknown)}; "
            f"options of this stage are {', '.join(known)}"
        )
    try:
        return cls(**dict(spec))
    except ConfigError as err:
        raise ConfigError(f"{where}.{err}") from err
