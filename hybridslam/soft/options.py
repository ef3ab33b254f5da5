"""Checked stage options: each stage's options are a frozen dataclass built from a mapping.

:func:`options_from_mapping` rejects unknown keys (listing the known ones) and wraps every range
error with ``where``, so a message reads ``variant.stages[0].generations must be >= 1, got 0``.
The checks themselves are :mod:`hybridslam.checks`'.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from ..checks import check_keys, check_number, set_fields
from ..errors import ConfigError
from .moves import move_class


def options_from_mapping(cls, spec: Mapping, where: str):
    """Build the options dataclass ``cls`` from ``spec`` (without its ``kind``)."""
    spec = check_keys(spec, [f.name for f in dataclasses.fields(cls)], where, "option")
    try:
        return cls(**spec)
    except ConfigError as err:
        raise ConfigError(f"{where}.{err}") from err


def check_common(options, placements) -> type:
    """Check the options every stage has (``label``, ``placement``, ``correction``,
    ``proposal_scale``, ``record_weights``); returns the move class of the correction."""
    from ..checks import check_bool, check_choice

    if not isinstance(options.label, str) or not options.label:
        raise ConfigError(f"label={options.label!r} must be a non-empty string")
    check_choice("", "placement", options.placement, placements)
    move = move_class(options.correction)
    if options.placement not in move.placements:
        raise ConfigError(
            f"correction={options.correction!r} cannot sit at placement={options.placement!r}"
            f" (it may sit at {', '.join(move.placements)})"
        )
    set_fields(options, proposal_scale=check_number(
        "", "proposal_scale", options.proposal_scale, lo=0.0, hi=100.0, lo_open=True))
    check_bool("", "record_weights", options.record_weights)
    return move
