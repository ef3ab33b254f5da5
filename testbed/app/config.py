"""Typed schemas of the ``hybridslam-run`` config tree, and where that tree lives.

Hydra composes ``conf/config.yaml`` over the groups ``world``, ``robot``, ``sensor``, ``noise``,
``sim`` and ``variant`` onto :class:`AppConfig`, which this module registers in Hydra's
ConfigStore as ``app_schema``. The schemas give *types*: ``robot.track_width=abc`` or an
unknown key like ``robot.trackwidth=1`` fails at composition. *Ranges* are checked when
:func:`build_settings` turns the composed config into the simulator's and estimator's own
config objects (:class:`testbed.sim.robot.RobotConfig`, :class:`hybridslam.config.FilterConfig`,
...), which raise :class:`~hybridslam.errors.ConfigError` naming the key, value and unit.

Two nodes are deliberately loose: ``world`` (explicit landmark lists or generator keys, checked
by :func:`testbed.sim.worlds.load_world`) and ``variant`` (particle-filter keys, soft-computing
``stages`` or a baseline's own ``kind`` and keys, checked by
:func:`hybridslam.variants.filter_config_from_mapping` and the baseline runners).

The estimator's noise
---------------------
``noise`` sets the simulated odometry and sensor noise, and by default the estimator assumes the
same: ``estimator cov = filter_inflation * floor(nominal cov)``, where ``floor`` raises each
standard deviation to at least ``filter_min_*_std`` (a noise-free simulation still has
encoder quantisation and wheel slip, and a filter needs positive definite covariances). The
variant's ``odometry_cov_scale`` / ``observation_cov_scale`` multiply on top.
"""

from __future__ import annotations

import math
import typing
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, make_dataclass
from pathlib import Path
from typing import Any

import numpy as np
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from hybridslam.checks import check_int, check_number, from_mapping
from hybridslam.config import FilterConfig
from hybridslam.errors import ConfigError
from hybridslam.resampling import get_resampler
from hybridslam.variants import filter_config_from_mapping

from ..sim.controller import ControllerConfig
from ..sim.odometry import NoiseConfig
from ..sim.robot import RobotConfig
from ..sim.sensor import SensorConfig
from ..sim.simulate import SimConfig
from ..sim.worlds import WorldSpec, load_world
from .sources import dataset_selected

__all__ = [
    "AppConfig",
    "EstimatorNoise",
    "Settings",
    "build_settings",
    "conf_dir",
    "noise_overridden",
    "register_schemas",
]


def conf_dir(strict: bool = True) -> Path:
    """The config tree: ``testbed/conf`` in an installed wheel, else the repository's ``conf/``.

    The repository keeps one copy, in ``conf/``; the build copies it into the wheel as
    ``testbed/conf`` (see ``setup.py``), so that a non-editable install finds it. If neither
    exists: :class:`ConfigError`, or with ``strict=False`` the repository path (for Hydra to
    report as missing).
    """
    testbed = Path(__file__).resolve().parents[1]
    candidates = (testbed / "conf", testbed.parent / "conf")
    for path in candidates:
        if (path / "config.yaml").is_file():
            return path
    if not strict:
        return candidates[1]
    raise ConfigError(
        "the Hydra config tree (config.yaml) is in neither "
        + " nor ".join(f"'{p}'" for p in candidates)
        + "; reinstall the package, or run from a checkout of the repository"
    )


def _schema_of(config_cls, name: str):
    """A mutable copy of a simulator config dataclass as a Hydra schema: the same field names,
    types and defaults, so that the two never drift apart. (The config classes themselves are
    frozen, which Hydra would turn into read-only nodes that overrides cannot set.) Ranges stay
    with the config class, checked when :func:`build_settings` builds it."""
    hints = typing.get_type_hints(config_cls)
    return make_dataclass(name, [(f.name, hints[f.name], field(default=f.default))
                                 for f in fields(config_cls)])


RobotSchema = _schema_of(RobotConfig, "RobotSchema")
SensorSchema = _schema_of(SensorConfig, "SensorSchema")
SimSchema = _schema_of(SimConfig, "SimSchema")
ControllerSchema = _schema_of(ControllerConfig, "ControllerSchema")


@dataclass
class NoiseSchema:
    """Simulated noise (first four, see :class:`testbed.sim.odometry.NoiseConfig`) and what the
    estimator assumes of it (see the module docstring)."""

    v_std: float = 0.3  # [m/s]
    omega_std: float = math.radians(3.0)  # [rad/s]
    range_std: float = 0.1  # [m]
    bearing_std: float = math.radians(1.0)  # [rad]
    filter_inflation: float = 1.0  # factor on both estimator covariances
    filter_min_v_std: float = 0.02  # [m/s]
    filter_min_omega_std: float = 0.01  # [rad/s]
    filter_min_range_std: float = 0.01  # [m]
    filter_min_bearing_std: float = 0.002  # [rad]


@dataclass
class RecordSchema:
    """What a run records beyond its metrics: ``weights`` saves every epoch's log weights
    before and after each GA/PSO stage (``weights.npz``, ``weights.png``)."""

    weights: bool = False


@dataclass
class AppConfig:
    """The whole run.

    Attributes
    ----------
    world, variant : loose mappings (see the module docstring)
    seed : root of the simulation's noise streams and the filter's seed
    episode : path of an ``.npz`` episode to replay instead of simulating, or None
    progress : show a progress bar on stderr; None: only when stderr is a terminal
    plots : write ``map.png`` and ``errors.png``
    """

    world: dict[str, Any] = MISSING
    robot: RobotSchema = field(default_factory=RobotSchema)
    sensor: SensorSchema = field(default_factory=SensorSchema)
    noise: NoiseSchema = field(default_factory=NoiseSchema)
    sim: SimSchema = field(default_factory=SimSchema)
    controller: ControllerSchema = field(default_factory=ControllerSchema)
    variant: dict[str, Any] = MISSING
    dataset: dict[str, Any] = field(default_factory=lambda: {"name": "none"})
    seed: int = 0
    episode: str | None = None
    progress: bool | None = None
    plots: bool = True
    record: RecordSchema = field(default_factory=lambda: RecordSchema())
    # testbed.app.evidence: filter seed, episode cache, posterior reference
    filter_seed: int | None = None
    cache: bool = False
    cache_dir: str | None = None
    reference: bool = False
    reference_particles: int = 10_000
    reference_seed: int = 0


@dataclass(frozen=True)
class EstimatorNoise:
    """What the estimator assumes; see the module docstring.

    Attributes
    ----------
    inflation : factor on both covariances
    min_std : (4,) floors of ``[v, omega, range, bearing]`` [m/s, rad/s, m, rad]
    odometry_from_config, observation_from_config : take the ``noise`` config's covariance even
        when a replayed episode records its own (the command line overrode ``noise``)
    """

    inflation: float
    min_std: tuple
    odometry_from_config: bool = True
    observation_from_config: bool = True

    def covariances(self, noise: NoiseConfig, episode=None):
        """(odometry_cov (2, 2), observation_cov (2, 2), sources dict) for the filter.

        ``episode``: a replayed episode, whose recorded covariances are used unless the command
        line overrode the noise (or the episode has none).
        """
        out, sources = [], {}
        for kind, nominal, floor in (
            ("odometry", noise.odometry_cov, self.min_std[:2]),
            ("observation", noise.observation_cov, self.min_std[2:]),
        ):
            recorded = None if episode is None else getattr(episode, f"{kind}_cov")
            use_config = recorded is None or getattr(self, f"{kind}_from_config")
            cov = np.array(nominal if use_config else recorded, dtype=float)
            sources[kind] = "config" if use_config else "episode"
            # raise each variance to its floor; adding a diagonal keeps the matrix PD
            cov = cov + np.diag(np.maximum(np.square(floor) - np.diag(cov), 0.0))
            out.append(self.inflation * cov)
        return out[0], out[1], sources


@dataclass(frozen=True)
class Settings:
    """A composed config turned into the objects the run uses, every range checked.

    ``world`` is None when an episode is replayed; ``filter_config`` is None for a baseline
    variant (one with a ``kind``), which :func:`hybridslam.variants.run_variant` dispatches.
    """

    seed: int
    episode: Path | None
    dataset: dict | None
    world: WorldSpec | None
    robot: RobotConfig
    sensor: SensorConfig
    noise: NoiseConfig
    sim: SimConfig
    controller: ControllerConfig
    variant: dict
    filter_config: FilterConfig | None
    estimator_noise: EstimatorNoise
    progress: bool | None
    plots: bool
    record_weights: bool


_ODOMETRY_KEYS = {"noise", "noise.v_std", "noise.omega_std"}
_OBSERVATION_KEYS = {"noise", "noise.range_std", "noise.bearing_std"}


def noise_overridden(overrides: Iterable[str]) -> tuple[bool, bool]:
    """Whether command-line ``overrides`` set the odometry noise and the observation noise
    (``noise=NAME`` sets both; ``noise.v_std=...`` the odometry one, ...)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    keys = {o.key_or_group.lstrip("+~") for o in OverridesParser.create().parse_overrides(
        list(overrides))}
    return bool(keys & _ODOMETRY_KEYS), bool(keys & _OBSERVATION_KEYS)


def _plain(node) -> dict:
    if isinstance(node, DictConfig):
        return OmegaConf.to_container(node, resolve=True)
    return dict(node)


def build_settings(cfg, overrides: Iterable[str] = ()) -> Settings:
    """Check the composed ``cfg`` (an :class:`AppConfig` DictConfig) and build the run's objects.

    ``overrides`` are the command line's (Hydra's ``overrides.task``); they decide where a
    replay takes its estimator noise from (see :class:`EstimatorNoise`).
    """
    seed = check_int("config", "seed", cfg.seed, lo=0)
    episode = None if cfg.episode in (None, "") else Path(str(cfg.episode)).expanduser()
    n = _plain(cfg.noise)
    filter_keys = [k for k in n if k.startswith("filter_")]
    noise = from_mapping(NoiseConfig, {k: v for k, v in n.items() if k not in filter_keys})
    floors = tuple(
        check_number("noise", f"filter_min_{q}_std", n[f"filter_min_{q}_std"], lo=0.0,
                     lo_open=True, unit=u)
        for q, u in (("v", "m/s"), ("omega", "rad/s"), ("range", "m"), ("bearing", "rad"))
    )
    inflation = check_number("noise", "filter_inflation", n["filter_inflation"], lo=0.0,
                             lo_open=True)
    odo_cfg, obs_cfg = noise_overridden(overrides)
    sim = from_mapping(SimConfig, _plain(cfg.sim))
    sensor = from_mapping(SensorConfig, _plain(cfg.sensor))
    variant = _plain(cfg.variant)
    if "particles" in variant:
        variant["particles"] = check_int("variant", "particles", variant["particles"], lo=1)
    filter_config = None
    if variant.get("kind") in (None, "particle_filter"):
        try:
            filter_config = filter_config_from_mapping(variant, "variant")
        except ConfigError:
            raise
        except (TypeError, ValueError) as err:  # e.g. particles=abc reaching int()
            raise ConfigError(f"variant: {err}") from err
        try:  # FilterConfig leaves the name to the first resampling, after the simulation
            get_resampler(filter_config.resampler)
        except ConfigError as err:
            raise ConfigError(f"variant: {err}") from err
    dataset = _plain(cfg.dataset) if dataset_selected(cfg.get("dataset")) else None
    if dataset is not None and episode is not None:
        raise ConfigError("set either episode=PATH or dataset=NAME, not both")
    if episode is None and dataset is None:
        if filter_config is not None and (
            sensor.association == "unknown" and filter_config.association == "known"
        ):
            raise ConfigError("sensor.association=unknown hides the landmark ids, but "
                              "variant.association=known needs them; set "
                              "variant.association=unknown")
        if sim.steer_by == "estimate" and filter_config is None:
            raise ConfigError(f"sim.steer_by=estimate needs a particle-filter variant, not "
                              f"variant.kind={variant.get('kind')!r}")
    return Settings(
        seed=seed,
        episode=episode,
        dataset=dataset,
        world=None if (episode is not None or dataset is not None) else load_world(
            _plain(cfg.world)
        ),
        robot=from_mapping(RobotConfig, _plain(cfg.robot)),
        sensor=sensor,
        noise=noise,
        sim=sim,
        controller=from_mapping(ControllerConfig, _plain(cfg.controller)),
        variant=variant,
        filter_config=filter_config,
        estimator_noise=EstimatorNoise(inflation, floors, odo_cfg, obs_cfg),
        progress=cfg.progress,
        plots=bool(cfg.plots),
        record_weights=_record_weights(cfg, filter_config),
    )


def _record_weights(cfg, filter_config) -> bool:
    on = bool(cfg.record.weights)
    if on and (filter_config is None or not filter_config.stages):
        raise ConfigError("record.weights=true records what GA/PSO stages do to the weights; "
                          "the chosen variant has no stages (try variant=ga_pso_fastslam)")
    return on


def register_schemas() -> None:
    """Store :class:`AppConfig` as ``app_schema`` (the first entry of config.yaml's defaults)."""
    ConfigStore.instance().store(name="app_schema", node=AppConfig)


register_schemas()
