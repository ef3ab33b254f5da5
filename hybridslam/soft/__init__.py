"""Soft-computing stages for FastSLAM: a genetic algorithm (GA) and particle swarm (PSO).

A variant's ``stages`` list holds mappings, each with a ``kind`` and that stage's options::

    stages:
      - {kind: ga, generations: 3, population_share: 0.5, correction: none}
      - {kind: pso, placement: after_resampling, topology: particle, correction: metropolis}

:func:`build_stages` turns the list into stage objects (unknown kinds or options raise
:class:`~hybridslam.errors.ConfigError` naming ``where[i].key``); the filter calls each at its
place in the epoch: ``proposal`` (after the pose sample, before the update), ``weights`` (after
the weights, before resampling) or ``after_resampling``. Stages compose freely and in order.
``kind`` is a key of :data:`STAGE_KINDS` or ``module:Class`` (a :class:`Stage` subclass of
one's own, with its ``Options``).

- :mod:`hybridslam.soft.stage`: the shape of a stage (``label``, ``placement``,
  ``needs_prior``, ``centres(ctx)``) and how it is called;
- :mod:`hybridslam.soft.ga`: GA-FastSLAM's stage (weights placement);
- :mod:`hybridslam.soft.pso`: PSO-FastSLAM's stage (proposal or after resampling);
- :mod:`hybridslam.soft.moves`: the moves that apply a stage's centres, faithful or corrected
  (importance, Metropolis);
- :mod:`hybridslam.soft.target`: the per-particle target and its Laplace approximation;
- :mod:`hybridslam.soft.record`: per-epoch weights before and after each stage as arrays.

The algorithms, their constants and why the corrected moves exist: ``docs/algorithms.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..errors import ConfigError
from .ga import GAOptions, GAStage
from .moves import MOVES, FaithfulMove, ImportanceMove, MetropolisMove, Move
from .named import named_class
from .options import options_from_mapping
from .pso import PSOOptions, PSOStage
from .record import weights_record_arrays
from .stage import Stage

__all__ = [
    "MOVES",
    "FaithfulMove",
    "GAOptions",
    "GAStage",
    "ImportanceMove",
    "MetropolisMove",
    "Move",
    "PSOOptions",
    "PSOStage",
    "STAGE_KINDS",
    "Stage",
    "build_stage",
    "build_stages",
    "weights_record_arrays",
]

STAGE_KINDS = {"ga": GAStage, "pso": PSOStage}


def stage_class(kind, where: str = "stage") -> type:
    """The stage class a ``kind`` names: a key of :data:`STAGE_KINDS` or ``module:Class``."""
    return named_class(kind, STAGE_KINDS, Stage, f"{where}.kind",
                       check=lambda cls: cls.Options is not None)


def build_stage(spec: Mapping, where: str = "stage"):
    """One stage object from a mapping with ``kind`` and options."""
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where} must be a mapping with a 'kind', got {spec!r}")
    spec = dict(spec)
    if "kind" not in spec:
        raise ConfigError(f"{where}.kind is missing; kinds are {', '.join(STAGE_KINDS)}")
    kind = spec.pop("kind")
    stage_cls = stage_class(kind, where)
    spec.setdefault("label", kind.rpartition(":")[2] if isinstance(kind, str) else kind)
    return stage_cls(options_from_mapping(stage_cls.Options, spec, where))


def build_stages(specs: Sequence, where: str = "stages") -> list:
    """Stage objects for a list of mappings, in order; labels made unique (``pso``, ``pso_2``)
    so that every stage's records stay apart."""
    if isinstance(specs, (str, bytes, Mapping)) or not isinstance(specs, Sequence):
        raise ConfigError(f"{where} must be a list of stage mappings, got {specs!r}")
    stages, seen = [], {}
    for i, spec in enumerate(specs):
        if isinstance(spec, Mapping) and "label" not in spec and "kind" in spec:
            kind = spec["kind"]
            seen[kind] = seen.get(kind, 0) + 1
            if seen[kind] > 1:
                spec = {**spec, "label": f"{kind}_{seen[kind]}"}
        stages.append(build_stage(spec, where=f"{where}[{i}]"))
    labels = [s.label for s in stages]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise ConfigError(f"{where}: stage label(s) {', '.join(dup)} used more than once")
    return stages
