"""Typed schemas of the ``hybridslam-run`` config tree, and the run's checked ``Settings``.

Hydra composes ``conf/config.yaml`` over the groups ``world``, ``robot``, ``sensor``, ``noise``,
``sim``, ``controller``, ``variant`` and ``dataset`` onto :class:`AppConfig`, which this module
registers in Hydra's ConfigStore as ``app_schema``. The schemas give *types*:
``robot.track_width=abc`` or an unknown key like ``robot.trackwidth=1`` fails at composition.
*Ranges* are checked when :func:`build_settings` turns the composed config into the simulator's
and estimator's own config objects (:class:`testbed.sim.robot.RobotConfig`,
:class:`hybridslam.config.FilterConfig`, ...), which raise
:class:`~hybridslam.errors.ConfigError` naming the key, value and unit.

One source per fact: every schema is *derived* from the dataclass that uses the values
(:func:`schema_of`), so field names, types and defaults are written once, in that dataclass;
the group files ``conf/*/default.yaml`` hold no values (docs/app.md lists the defaults, and
``hybridslam-run --cfg job`` prints the composed config).

=================  ==========================================================================
group              schema derived from
=================  ==========================================================================
``robot``          :class:`testbed.sim.robot.RobotConfig`
``sensor``         :class:`testbed.sim.sensor.SensorConfig`
``noise``          :class:`testbed.sim.odometry.NoiseConfig` + :class:`.noise.FilterNoiseOptions`
``sim``            :class:`testbed.sim.simulate.SimConfig` + :class:`.kinematic.EngineOptions`
``controller``     :class:`testbed.sim.controller.ControllerConfig`
``dataset``        :class:`hybridslam.datasets.MrclamOptions`, ``VictoriaParkOptions``
                   (``dataset/NAME_schema``, named in each group file's defaults list)
=================  ==========================================================================

Two nodes are deliberately loose: ``world`` (explicit landmark lists or generator keys, checked
by :func:`testbed.sim.worlds.load_world`) and ``variant`` (particle-filter keys, soft-computing
``stages`` or a baseline's own ``kind`` and keys, checked by
:func:`hybridslam.variants.filter_config_from_mapping` and the baseline runners). The noise
the estimator assumes is :mod:`testbed.app.noise`.
"""

from __future__ import annotations

import dataclasses
import logging
import typing
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, fields, make_dataclass
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, MissingMandatoryValue, OmegaConf

from hybridslam.baselines.common import ASSOCIATION_KEYS, COMMON_KEYS
from hybridslam.baselines.smoothing import SmoothingOptions, import_gtsam
from hybridslam.checks import check_choice, check_int, from_mapping
from hybridslam.config import FIELDS as FILTER_FIELDS
from hybridslam.config import FilterConfig
from hybridslam.datasets import DATASETS
from hybridslam.errors import ConfigError
from hybridslam.estimators import ONLINE_BASELINES
from hybridslam.readings import INVALID_READINGS
from hybridslam.resampling import get_resampler
from hybridslam.variants import filter_config_from_mapping

from ..nav.navigator import NavigateConfig
from ..nav.planner import PlannerConfig
from ..sim.controller import ControllerConfig
from ..sim.display import require_display
from ..sim.faults import FaultConfig
from ..sim.odometry import NoiseConfig
from ..sim.robot import RobotConfig
from ..sim.sensor import SensorConfig
from ..sim.simulate import SimConfig
from ..sim.world_checks import check_goals, check_world
from ..sim.worlds import WorldSpec, load_world
from .kinematic import EngineOptions, refuse_without_physics
from .noise import EstimatorNoise, FilterNoiseOptions, noise_overridden
from .paths import conf_dir

__all__ = [
    "AppConfig",
    "EstimatorNoise",
    "Settings",
    "build_settings",
    "conf_dir",
    "noise_overridden",
    "register_schemas",
    "schema_of",
]


def _schema_field(f: dataclasses.Field, hints: dict):
    kind, default = hints[f.name], f.default
    if default is dataclasses.MISSING:
        return f.name, kind, field(default_factory=f.default_factory)
    if isinstance(default, tuple):  # OmegaConf has no tuples: a list, one default per schema
        return f.name, list[float], field(default_factory=lambda d=default: list(d))
    return f.name, kind, field(default=default)


def schema_of(name: str, *config_classes, extra: tuple = ()):
    """A mutable dataclass with the fields of ``config_classes`` (names, types and defaults),
    plus ``extra`` ``(name, type, field)`` entries, as a Hydra schema, so that the config class
    and the schema never drift apart. (The config classes themselves are frozen, which Hydra
    would turn into read-only nodes that overrides cannot set.) Ranges stay with the config
    classes, checked when :func:`build_settings` builds them."""
    specs = list(extra)
    for cls in config_classes:
        hints = typing.get_type_hints(cls)
        specs += [_schema_field(f, hints) for f in fields(cls)]
    return make_dataclass(name, specs)


RobotSchema = schema_of("RobotSchema", RobotConfig)
SensorSchema = schema_of("SensorSchema", SensorConfig)
NoiseSchema = schema_of("NoiseSchema", NoiseConfig, FilterNoiseOptions)
SimSchema = schema_of("SimSchema", SimConfig, EngineOptions)
ControllerSchema = schema_of("ControllerSchema", ControllerConfig)
# one schema per loader of hybridslam.datasets.DATASETS, stored as dataset/NAME_schema
DATASET_SCHEMAS = {
    name: schema_of(f"{cls.__name__}Schema", cls, extra=(("name", str, field(default=name)),))
    for name, cls in DATASETS.items()
}
FaultsSchema = schema_of("FaultsSchema", FaultConfig)
PlannerSchema = schema_of("PlannerSchema", PlannerConfig)
NavigateSchema = schema_of("NavigateSchema", NavigateConfig,
                           extra=(("name", str, field(default="navigate")),))
TASKS = ("waypoints", "navigate")


def _variant_field(f: dataclasses.Field):
    # FilterConfig's array and container fields are loose nodes here; it checks them itself
    default = (field(default_factory=f.default_factory) if f.default is dataclasses.MISSING
               else field(default=f.default))
    return f.name, Any, default


_VARIANT_BOOKKEEPING = (("kind", str | None, field(default=None)),
                        ("description", str | None, field(default=None)))


def variant_schema(name: str, keys, *option_classes):
    """A Hydra schema of the variant group: the fields of :class:`FilterConfig` named in
    ``keys`` (all, for a particle filter), with its defaults, plus ``kind``/``description`` and
    the fields of a baseline's own ``option_classes``. A variant file then states only what
    differs from those defaults."""
    specs = [_variant_field(f) for f in fields(FilterConfig) if f.name in keys]
    for cls in option_classes:
        specs += [_variant_field(f) for f in fields(cls)]
    return make_dataclass(name, [*_VARIANT_BOOKKEEPING, *specs])


# one schema per estimator kind, stored as variant/KIND_schema
VARIANT_SCHEMAS = {
    "particle_filter": variant_schema("ParticleFilterSchema", FILTER_FIELDS),
    "dead_reckoning": variant_schema("DeadReckoningSchema", COMMON_KEYS | ASSOCIATION_KEYS),
    "ekf_slam": variant_schema("EkfSlamSchema", COMMON_KEYS | ASSOCIATION_KEYS),
    "smoothing": variant_schema("SmoothingSchema", COMMON_KEYS, SmoothingOptions),
}


@dataclass
class RecordSchema:
    """What a run records beyond its metrics: ``weights`` saves every epoch's log weights
    before and after each GA/PSO stage (``weights.npz``, ``weights.png``); ``rerun`` writes a
    Rerun recording ``run.rrd`` (needs the ``[viz]`` extra, :mod:`testbed.app.rerun_log`)."""

    weights: bool = False
    rerun: bool = False


def _plots_default() -> dict:
    from .animation import AnimationOptions

    return {"figures": True, "animation": False, **asdict(AnimationOptions())}


@dataclass
class AppConfig:
    """The whole run.

    Attributes
    ----------
    world, variant : loose mappings (see the module docstring)
    seed : root of the simulation's noise streams and the filter's seed
    episode : path of an ``.npz`` episode to replay instead of simulating, or None
    world_file : path of a YAML world file (read as data, ``yaml.safe_load``) used instead of
        the ``world`` group; ``world=PATH.yaml`` on the command line becomes this key
        (:func:`testbed.app.run.main`)
    invalid_readings : ``drop`` (drop invalid observations, bridge invalid odometry) or
        ``error``, for replayed episodes and datasets (:mod:`hybridslam.readings`)
    overwrite : replace a run already in the output folder (its files are removed first)
    resume : in a sweep, skip the jobs whose folder holds a finished run
        (:mod:`testbed.app.rundir`)
    progress : show a progress bar on stderr; None: only when stderr is a terminal
    compile_ahead : on a fresh install, compile the filter's kernels in a second process while
        the physics runs (:mod:`hybridslam.warmup`); nothing starts once they are cached
    plots : a mapping (``figures``: write ``map.png`` and ``errors.png``; ``animation``: write
        ``animation.gif``/``.mp4``, with the options of
        :class:`testbed.app.animation.AnimationOptions`), or a bool: ``false`` none of them,
        ``true`` the defaults
    """

    world: dict[str, Any] = MISSING
    robot: RobotSchema = field(default_factory=RobotSchema)
    sensor: SensorSchema = field(default_factory=SensorSchema)
    noise: NoiseSchema = field(default_factory=NoiseSchema)
    sim: SimSchema = field(default_factory=SimSchema)
    controller: ControllerSchema = field(default_factory=ControllerSchema)
    faults: FaultsSchema = field(default_factory=FaultsSchema)
    variant: Any = MISSING  # one of VARIANT_SCHEMAS, by the variant file's defaults list
    dataset: dict[str, Any] = field(default_factory=lambda: {"name": "none"})
    seed: int = 0
    episode: str | None = None
    world_file: str | None = None
    invalid_readings: str = "drop"
    overwrite: bool = False
    resume: bool = False
    progress: bool | None = None
    compile_ahead: bool = True
    # Any, so that plots=false (tests, sweeps) and plots.animation=true both override it
    plots: Any = field(default_factory=_plots_default)
    record: RecordSchema = field(default_factory=lambda: RecordSchema())
    # {"name": "waypoints"}, or task=navigate's NavigateSchema (its file's defaults list)
    task: Any = field(default_factory=lambda: {"name": "waypoints"})
    planner: PlannerSchema = field(default_factory=PlannerSchema)
    # testbed.app.evidence: filter seed, episode cache, posterior reference
    filter_seed: int | None = None
    cache: bool = False
    cache_dir: str | None = None
    reference: bool = False
    reference_particles: int = 10_000
    reference_seed: int = 0
    reference_runs: int = 1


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
    compile_ahead: bool
    record_weights: bool
    animation: Any = None  # AnimationOptions, or None: no animation
    record_rerun: bool = False
    faults: FaultConfig | None = None
    task: NavigateConfig | None = None
    planner: PlannerConfig | None = None
    invalid_readings: str = "drop"
    overwrite: bool = False
    resume: bool = False
    engine: str = "pybullet"  # sim.engine: pybullet or kinematic (testbed.app.kinematic)

    @property
    def mode(self) -> str:
        """The episode source (:data:`testbed.app.sources.SOURCES`): ``dataset``, ``replay``,
        ``kinematic`` (``sim.engine=kinematic``) or ``simulate``."""
        if self.dataset is not None:
            return "dataset"
        if self.episode is not None:
            return "replay"
        return "kinematic" if self.engine == "kinematic" else "simulate"


def _plain(node) -> dict:
    if isinstance(node, DictConfig):
        return OmegaConf.to_container(node, resolve=True)
    return dict(node)


def build_settings(cfg, overrides: Iterable[str] = ()) -> Settings:
    """Check the composed ``cfg`` (an :class:`AppConfig` DictConfig) and build the run's objects.

    ``overrides`` are the command line's (Hydra's ``overrides.task``); they decide where a
    replay takes its estimator noise from (see :class:`EstimatorNoise`). A value that is
    still mandatory (``???``, e.g. ``dataset.path`` of ``dataset=mrclam``) is a ConfigError
    naming the key.
    """
    try:
        return _build_settings(cfg, list(overrides))
    except MissingMandatoryValue as err:
        key = getattr(err, "full_key", None) or "a value"
        raise ConfigError(f"{key} is required and has no value; set {key}=...") from err


#: config groups whose ``NAME_schema`` entries (register_schemas) are the types that the
#: group's yaml files build on, not options to choose
SCHEMA_GROUPS = ("variant", "dataset", "task")


def refuse_schema_choices(overrides) -> None:
    """A ConfigError for ``variant=particle_filter_schema`` and the like: Hydra lists the
    schemas among the group's options, and choosing one composed its defaults silently (a
    ``variant=ekf_slam_schema`` run was FastSLAM 1.0 labelled fastslam1)."""
    for arg in overrides:
        key, sep, value = str(arg).partition("=")
        group = key.lstrip("+~").split("@")[0]
        if sep and group in SCHEMA_GROUPS and any(v.strip().endswith("_schema")
                                                   for v in value.split(",")):
            raise ConfigError(
                f"{group}={value} names a schema (the types {group} files build on), not a "
                f"{group}; choose a file of conf/{group}/ (hybridslam-run --help lists them)")


def _build_settings(cfg, overrides: list) -> Settings:
    refuse_schema_choices(overrides)
    seed = check_int("config", "seed", cfg.seed, lo=0)
    robot = from_mapping(RobotConfig, _plain(cfg.robot))
    episode = None if cfg.episode in (None, "") else Path(str(cfg.episode)).expanduser()
    n = _plain(cfg.noise)
    filter_keys = {f.name for f in fields(FilterNoiseOptions)}
    noise = from_mapping(NoiseConfig, {k: v for k, v in n.items() if k not in filter_keys})
    assumed = from_mapping(FilterNoiseOptions, {k: v for k, v in n.items() if k in filter_keys})
    odo_cfg, obs_cfg = noise_overridden(overrides)
    sim_keys = _plain(cfg.sim)
    engine = from_mapping(EngineOptions, {k: sim_keys.pop(k) for k in ("engine",)
                                          if k in sim_keys}).engine
    sim = from_mapping(SimConfig, sim_keys)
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
    invalid_readings = check_choice("", "invalid_readings",
                                    cfg.get("invalid_readings", "drop"), INVALID_READINGS)
    association = (filter_config.association if filter_config is not None
                   else variant.get("association", "known"))
    if dataset is not None and dataset.get("hide_ids") and association != "unknown":
        raise ConfigError("dataset.hide_ids=true hides the landmark ids, but "
                          f"variant.association={association} needs them; set "
                          "variant.association=unknown")
    if variant.get("kind") == "smoothing":
        import_gtsam()  # the optional dependency, named with its install hint
    world_file = cfg.get("world_file")
    if world_file not in (None, "") and (episode is not None or dataset is not None):
        raise ConfigError("world_file (world=PATH) simulates a world; it cannot go with "
                          "episode= or dataset=")
    if world_file not in (None, "") and any(o.lstrip("+~").startswith("world.")
                                             for o in overrides):
        raise ConfigError("world.KEY overrides apply to the world group, not to a world file "
                          f"'{world_file}'; edit the file instead")
    faults = from_mapping(FaultConfig, _plain(cfg.faults), "faults") if "faults" in cfg else None
    if engine == "kinematic" and (episode is not None or dataset is not None):
        raise ConfigError("sim.engine=kinematic generates an episode of the world; it cannot "
                          "go with episode= or dataset=")
    if faults is not None and faults.active and (episode is not None or dataset is not None):
        raise ConfigError("faults are injected into the simulation; a replayed episode or a "
                          "dataset cannot take them (use faults=none)")
    if episode is None and dataset is None:
        if filter_config is not None and (
            sensor.association == "unknown" and filter_config.association == "known"
        ):
            raise ConfigError("sensor.association=unknown hides the landmark ids, but "
                              "variant.association=known needs them; set "
                              "variant.association=unknown")
        if sim.steer_by == "estimate" and filter_config is None and (
                variant.get("kind") not in ONLINE_BASELINES):
            raise ConfigError(f"sim.steer_by=estimate needs an estimator that runs step by "
                              f"step (a particle filter, {', '.join(ONLINE_BASELINES)}), not "
                              f"variant.kind={variant.get('kind')!r}")
    settings = Settings(
        seed=seed,
        episode=episode,
        dataset=dataset,
        world=None if (episode is not None or dataset is not None) else checked_world(
            _plain(cfg.world) if world_file in (None, "") else Path(str(world_file)).expanduser(),
            robot, route=_plain(cfg).get("task", {}).get("name", "waypoints") == "waypoints"),
        robot=robot,
        sensor=sensor,
        noise=noise,
        sim=sim,
        controller=from_mapping(ControllerConfig, _plain(cfg.controller)),
        variant=variant,
        filter_config=filter_config,
        estimator_noise=EstimatorNoise(assumed.filter_inflation, assumed.min_std, odo_cfg,
                                       obs_cfg),
        progress=cfg.progress,
        compile_ahead=cfg.compile_ahead,
        plots=_plots(cfg.plots)[0],
        record_weights=_record_weights(cfg, filter_config),
        animation=_plots(cfg.plots, filter_config, check_variant=True)[1],
        record_rerun=_record_rerun(cfg, filter_config),
        faults=faults if faults is not None and faults.active else None,
        task=_navigate_task(cfg, episode is not None or dataset is not None),
        planner=from_mapping(PlannerConfig, _plain(cfg.planner)) if "planner" in cfg else None,
        invalid_readings=invalid_readings,
        overwrite=bool(cfg.get("overwrite", False)),
        resume=bool(cfg.get("resume", False)),
        engine=engine,
    )
    if settings.mode == "kinematic":
        refuse_without_physics(settings)
    if settings.mode == "simulate" and sim.gui:
        require_display()  # pybullet's GUI ends the process from C where no window can open
    if settings.mode == "simulate" and settings.world.landmark_height <= sensor.mount_height:
        raise ConfigError(f"world.landmark_height={settings.world.landmark_height} m is not above "
                          f"sensor.mount_height={sensor.mount_height} m: every ray of the scanner "
                          "passes over the landmarks, so it would never see one; raise the "
                          "landmarks or lower the sensor")
    if settings.task is not None:
        _navigation_goals(settings)
    return settings


def _navigation_goals(settings: Settings) -> None:
    """The goals exist, are [x, y] pairs, lie clear of the landmarks for the planner's robot
    (:func:`testbed.sim.world_checks.check_goals`), and a plan's goal region lies inside the
    claim radius."""
    from ..nav.obstacles import robot_radius as footprint_radius

    goals = settings.task.goal_array(settings.world.goals)
    planner = settings.planner
    if planner is not None and planner.goal_threshold >= settings.task.claim_radius:
        # an exact plan may end goal_threshold short: the robot would stop there unclaimed
        raise ConfigError(f"planner.goal_threshold={planner.goal_threshold} m must be below "
                          f"task.claim_radius={settings.task.claim_radius} m: a plan that ends "
                          "that far from its goal counts as exact, and the robot stops at its "
                          "end without claiming the goal")
    rr = (planner.robot_radius if planner is not None and planner.robot_radius is not None
          else footprint_radius(settings.robot))
    check_goals(settings.world, goals, rr)


def _navigate_task(cfg, recorded: bool) -> NavigateConfig | None:
    """``task``: None for ``waypoints``, the checked :class:`NavigateConfig` for ``navigate``."""
    task = _plain(cfg.task) if "task" in cfg else {"name": "waypoints"}
    name = task.pop("name", "waypoints")
    if name not in TASKS:
        raise ConfigError(f"task.name {name!r} is not one of {', '.join(TASKS)}")
    if name == "waypoints":
        if task:
            raise ConfigError(f"task=waypoints takes no keys, got {', '.join(sorted(task))}")
        return None
    if recorded:
        raise ConfigError("task=navigate plans in a simulation; it cannot replay an episode "
                          "or a dataset")
    return from_mapping(NavigateConfig, task)


def _plots(node, filter_config=None, check_variant: bool = False):
    """``(figures, AnimationOptions or None)`` of the ``plots`` option: a bool (``true``: the
    figures, no animation; ``false``: nothing) or a mapping (``figures``, ``animation`` and
    the :class:`~testbed.app.animation.AnimationOptions`)."""
    from .animation import AnimationOptions

    if isinstance(node, bool):
        return node, None
    if not isinstance(node, DictConfig | dict):
        raise ConfigError(f"plots={node!r} must be true, false or a mapping of plot options")
    opts = _plain(node)
    figures = opts.pop("figures", True)
    animation = opts.pop("animation", False)
    for key, value in (("figures", figures), ("animation", animation)):
        if not isinstance(value, bool):
            raise ConfigError(f"plots.{key}={value!r} must be true or false")
    options = from_mapping(AnimationOptions, opts, "plots")
    if not animation:
        return figures, None
    if check_variant and filter_config is None:
        raise ConfigError("plots.animation=true animates a particle filter's epochs; the chosen "
                          "variant is a baseline (try variant=fastslam1)")
    return figures, options


def _record_rerun(cfg, filter_config) -> bool:
    on = bool(cfg.record.rerun)
    if not on:
        return False
    if filter_config is None:
        raise ConfigError("record.rerun=true records a particle filter's epochs; the chosen "
                          "variant is a baseline (try variant=fastslam1)")
    from .rerun_log import require_rerun

    require_rerun()
    return True


def checked_world(mapping, robot: RobotConfig, route: bool = True) -> WorldSpec:
    """The world node (or a world file's path) as a :class:`WorldSpec`, checked for collisions
    before any simulation (:func:`testbed.sim.world_checks.check_world`: errors raise, warnings
    go to the log; ``route=False`` where a planner finds the way)."""
    world = load_world(mapping)
    for message in check_world(world, robot, route=route):
        logging.getLogger(__name__).warning(message)
    return world


def _record_weights(cfg, filter_config) -> bool:
    on = bool(cfg.record.weights)
    if on and (filter_config is None or not filter_config.stages):
        raise ConfigError("record.weights=true records what GA/PSO stages do to the weights; "
                          "the chosen variant has no stages (try variant=ga_pso_fastslam)")
    return on


def register_schemas() -> None:
    """Store :class:`AppConfig` as ``app_schema`` (the first entry of config.yaml's defaults)
    and each dataset schema as ``dataset/NAME_schema`` (the first entry of
    ``conf/dataset/NAME.yaml``'s defaults)."""
    cs = ConfigStore.instance()
    cs.store(name="app_schema", node=AppConfig)
    for name, schema in DATASET_SCHEMAS.items():
        cs.store(group="dataset", name=f"{name}_schema", node=schema)
    for kind, schema in VARIANT_SCHEMAS.items():
        cs.store(group="variant", name=f"{kind}_schema", node=schema)
    cs.store(group="task", name="navigate_schema", node=NavigateSchema)


register_schemas()


def _composed(group: str, name: str, overrides) -> dict:
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from .paths import conf_dir

    register_schemas()
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()),
                               job_name=f"{group}_config"):
        cfg = compose(config_name="config", overrides=[f"{group}={name}", *overrides])
    return dict(OmegaConf.to_container(cfg[group]))


def dataset_config(name: str, *overrides: str) -> dict:
    """The ``dataset`` node Hydra composes for ``dataset=NAME`` and ``overrides`` (e.g.
    ``"dataset.robot=2"``), as a plain dict: the group file over its schema, for scripts and
    tests that load a dataset as the app would. An unset required value stays ``"???"``."""
    return _composed("dataset", name, overrides)


def variant_spec(name: str, *overrides: str) -> dict:
    """The variant mapping Hydra composes for ``variant=NAME`` and ``overrides`` (e.g.
    ``"variant.particles=20"``): ``conf/variant/NAME.yaml`` over its schema, as a plain dict
    for :func:`hybridslam.variants.run_variant` (scripts and tests run a variant as the app
    would)."""
    return _composed("variant", name, overrides)


def dataset_selected(cfg) -> bool:
    """Whether the ``dataset`` config names a dataset (not absent, null or ``name: none``)."""
    spec = _plain(cfg) if cfg is not None else {}
    return bool(spec) and spec.get("name", "none") not in (None, "none")
