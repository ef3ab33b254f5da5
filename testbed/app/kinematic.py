"""The kinematic episode source (``sim.engine=kinematic``): the composed world driven by
:func:`hybridslam.synthetic.simulate_episode` instead of pybullet.

The generator is a unicycle that turns toward the next waypoint at up to
``controller.max_turn_rate`` and drives at ``controller.speed``; its odometry is the true
``[v, omega]`` plus ``N(0, diag(noise.v_std, noise.omega_std)^2)`` every control step, and its
observations are the true range and bearing of every landmark within ``sensor.max_range`` and
``sensor.fov_deg`` plus ``N(0, diag(noise.range_std, noise.bearing_std)^2)``, every
``sim.control_hz / sensor.rate_hz`` steps. So the noise is exactly the filter's model (the
episodes of the kinematic tables in ``docs/results.md``), where a physics episode adds wheel
slip, encoder quantisation and ray-cast detections.

What it reads (and so what its :func:`kinematic_key` hashes): the world's landmarks, ids,
waypoints, loops and start pose; ``controller.speed``, ``at_waypoint``, ``max_turn_rate``;
``sensor.fov_deg``, ``max_range``, ``rate_hz``, ``association``; the simulated ``noise``;
``sim.control_hz`` and ``max_duration_s``; the seed. The rest of ``robot``, ``sensor``, ``sim``
and ``controller`` (wheels, rays, physics rate, gains, accelerations) has no counterpart
here and is ignored. The episode's noise stream is the first child of ``SeedSequence(seed)``,
as in the retired ``benchmarks/evaluate_variants.py``, so its webmap episodes are the ones of
the old tables (the same path and readings bit for bit; the odometry noise to 1e-15, as
``noise.omega_std`` is ``radians(3)``, one ulp above that script's 3 deg/s). Closed loop,
``task=navigate`` and ``faults`` need physics and are refused (:func:`refuse_without_physics`).
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from hybridslam.checks import check_choice, set_fields
from hybridslam.errors import ConfigError
from hybridslam.identity import episode_key

__all__ = ["ENGINES", "KINEMATIC_VERSION", "EngineOptions", "refuse_without_physics",
           "kinematic_config", "kinematic_episode", "kinematic_key"]

ENGINES = ("pybullet", "kinematic")


@dataclass(frozen=True)
class EngineOptions:
    """The ``sim`` group's choice of episode generator.

    Attributes
    ----------
    engine : str
        ``pybullet`` (the physics testbed, :func:`testbed.sim.simulate.simulate`) or
        ``kinematic`` (:func:`hybridslam.synthetic.simulate_episode`, this module).
    """

    engine: str = "pybullet"

    def __post_init__(self):
        set_fields(self, engine=check_choice("sim", "engine", self.engine, ENGINES))


def _digest(paths) -> str:
    h = hashlib.sha256()
    for path in paths:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


_LIB = Path(__file__).resolve().parents[2] / "hybridslam"
#: the generator's version in every kinematic episode key: the source of the code that makes
#: the episode (generator, motion and observation models, angle wrapping, this module) and
#: numpy's version (its random streams); any edit is a new key, never a stale hit
KINEMATIC_VERSION = "kinematic.1+src.{}+numpy.{}".format(
    _digest([_LIB / "synthetic.py", _LIB / "angles.py", _LIB / "models" / "motion.py",
             _LIB / "models" / "observation.py", Path(__file__).resolve()]),
    np.__version__)


def refuse_without_physics(s) -> None:
    """Refuse what a kinematic episode cannot do (it has no physics, no filter in the loop)."""
    if s.sim.steer_by == "estimate":
        raise ConfigError("sim.engine=kinematic drives the waypoints by the true pose; a closed "
                          "loop (sim.steer_by=estimate) needs sim.engine=pybullet")
    if s.task is not None:
        raise ConfigError("task=navigate plans around obstacles in the physics simulation; "
                          "sim.engine=kinematic has none (use sim.engine=pybullet)")
    if s.faults is not None:
        raise ConfigError("faults (slip, dropouts, clutter, ...) are injected into the physics "
                          "simulation; sim.engine=kinematic cannot take them (use faults=none "
                          "or sim.engine=pybullet)")


def observe_every(s) -> int:
    """Control steps per observation, ``sim.control_hz / sensor.rate_hz`` (a whole number)."""
    from ..sim.simulate import _observe_every  # the physics source's rule and error

    return _observe_every(s.sensor, s.sim)


def kinematic_config(s, with_seed: bool = True) -> dict:
    """Exactly what decides a kinematic episode (see the module docstring), with
    ``engine: kinematic``, so that it never shares a key with a physics episode."""
    w = s.world
    out = {
        "engine": "kinematic",
        "world": {"landmarks": w.landmarks, "landmark_ids": w.landmark_ids,
                  "waypoints": w.waypoints, "loops": w.loops, "start_pose": w.start_pose},
        "controller": {k: getattr(s.controller, k)
                       for k in ("speed", "at_waypoint", "max_turn_rate")},
        "sensor": {k: getattr(s.sensor, k)
                   for k in ("fov_deg", "max_range", "rate_hz", "association")},
        "noise": asdict(s.noise),
        "sim": {"control_hz": s.sim.control_hz, "max_duration_s": s.sim.max_duration_s},
    }
    if not with_seed and getattr(w, "generator", None):
        # a random world's condition is its generator without its draw (as for a simulation,
        # testbed.app.cache.simulation_config): each layout is a replicate, and they pool
        from .cache import world_condition

        out["world"] = world_condition(w)
    if with_seed:
        out["seed"] = s.seed
    return out


def kinematic_key(s) -> tuple[str, str]:
    """``(episode_key, condition_key)`` of the run's kinematic episode."""
    return (episode_key(kinematic_config(s), KINEMATIC_VERSION),
            episode_key(kinematic_config(s, with_seed=False), KINEMATIC_VERSION))


def kinematic_episode(s):
    """``(episode, None, extra)`` of the run's kinematic episode (the shape of a simulation
    for :func:`testbed.app.cache.cached_simulation`)."""
    from hybridslam.models.observation import predict_observation
    from hybridslam.synthetic import simulate_episode

    w, n = s.world, s.noise
    max_steps = int(math.ceil(s.sim.max_duration_s * s.sim.control_hz - 1e-9))
    episode_seq, _ = np.random.SeedSequence(s.seed).spawn(2)
    t0 = time.perf_counter()
    episode = simulate_episode(
        w.landmarks, w.waypoints, np.random.default_rng(episode_seq), loops=w.loops,
        speed=s.controller.speed, control_dt=1.0 / s.sim.control_hz,
        observe_every=observe_every(s), max_range=s.sensor.max_range,
        fov=math.radians(s.sensor.fov_deg), max_turn_rate=s.controller.max_turn_rate,
        at_waypoint=s.controller.at_waypoint, odometry_std=(n.v_std, n.omega_std),
        observation_std=(n.range_std, n.bearing_std), initial_pose=w.start_pose,
        max_steps=max_steps)
    if s.sensor.association != "known":
        # the generator lists a scan's sightings by landmark row: hidden ids must not be
        # readable from the order, so sort each scan by true bearing, as the physics sensor
        z = predict_observation(episode.truth_pose[episode.obs_step],
                                w.landmarks[episode.obs_true_id])
        order = np.lexsort((z[:, 1], episode.obs_step))
        episode = replace(episode, **{f: getattr(episode, f)[order] for f in
                                      ("obs_step", "obs_range", "obs_bearing", "obs_id",
                                       "obs_true_id")})
    # the generator numbers landmarks by row; the world may give them other ids
    true_id = w.landmark_ids[episode.obs_true_id]
    shown = true_id if s.sensor.association == "known" else np.full_like(true_id, -1)
    episode = replace(episode, obs_id=shown, obs_true_id=true_id, landmark_ids=w.landmark_ids,
                      meta={**episode.meta, "engine": "kinematic", "world": w.describe(),
                            "world_name": w.name, "seed": s.seed})
    reached = episode.n_steps < max_steps  # the generator stops early only at the route's end
    total = int(len(w.waypoints) * w.loops)
    extra = {
        "filter_initial_pose": episode.initial_pose.tolist(),
        "waypoints_reached": bool(reached),
        "waypoints_visited": total if reached else None,
        "waypoints_total": total,
        "kinematic_wall_s": time.perf_counter() - t0,
    }
    return episode, None, extra
