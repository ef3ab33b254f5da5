"""The kinematic episode source (``sim.engine=kinematic``, testbed/app/kinematic.py): the composed
world, noise, sensor and seed through hybridslam.synthetic, through the episode cache under a key
of its own; refused where a run needs physics; the comparison_kinematic preset's episodes are the
earlier kinematic tables' (benchmarks/evaluate_variants.py, retired)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir

from hybridslam.errors import ConfigError
from hybridslam.identity import episode_sha256
from hybridslam.synthetic import simulate_episode
from testbed.app.cache import simulation_key
from testbed.app.config import build_settings, conf_dir
from testbed.app.kinematic import kinematic_episode, kinematic_key
from testbed.app.run import run

KIN = ["sim.engine=kinematic", "world=simple", "plots=false", "progress=false",
       "variant.particles=15"]


def compose_cfg(*overrides):
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
        return compose(config_name="config", overrides=list(overrides))


def _settings(*overrides):
    return build_settings(compose_cfg(*overrides), overrides)


def test_episode_follows_the_composed_world_sensor_noise_and_seed():
    s = _settings(*KIN, "seed=3")
    ep, _, extra = kinematic_episode(s)
    again, _, _ = kinematic_episode(_settings(*KIN, "seed=3"))
    assert episode_sha256(ep) == episode_sha256(again)  # deterministic for a seed
    assert episode_sha256(kinematic_episode(_settings(*KIN, "seed=4"))[0]) != episode_sha256(ep)
    assert extra["waypoints_reached"] and extra["waypoints_total"] == 4
    assert np.allclose(ep.landmarks, s.world.landmarks)
    assert np.allclose(ep.initial_pose, s.world.start_pose)
    assert np.all(np.diff(ep.control_t) > 0) and math.isclose(ep.control_dt[0], 1 / 40)
    every = np.unique(ep.obs_step + 1) % 8  # 5 Hz at 40 Hz: every 8 control steps
    assert np.all(every == 0)
    assert np.allclose(np.diag(ep.odometry_cov), [s.noise.v_std ** 2, s.noise.omega_std ** 2])
    # the sensor: a shorter range sees fewer landmarks; unknown association hides the ids
    short, _, _ = kinematic_episode(_settings(*KIN, "seed=3", "sensor.max_range=8"))
    assert 0 < short.n_observations < ep.n_observations
    hidden, _, _ = kinematic_episode(_settings(*KIN, "seed=3", "sensor=unknown_association",
                                             "variant.association=unknown"))
    assert np.all(hidden.obs_id == -1)
    # the same sightings, each scan in true-bearing order (as the physics sensor's), so the
    # hidden ids cannot be read from landmark-row order
    def pairs(e):
        return sorted(zip(e.obs_step.tolist(), e.obs_true_id.tolist(), strict=True))

    assert pairs(hidden) == pairs(ep)
    from hybridslam.models.observation import predict_observation
    row = {int(i): r for r, i in enumerate(s.world.landmark_ids)}

    def true_bearings(e):
        rows = np.array([row[int(i)] for i in e.obs_true_id])
        return predict_observation(e.truth_pose[e.obs_step], s.world.landmarks[rows])[:, 1]

    same_scan = np.diff(hidden.obs_step) == 0
    assert np.all(np.diff(true_bearings(hidden))[same_scan] >= 0)
    assert np.any(np.diff(true_bearings(ep))[np.diff(ep.obs_step) == 0] < 0)  # known: row order
    # zero noise: the odometry is the true command
    quiet, _, _ = kinematic_episode(_settings(*KIN, "seed=3", "noise=zero"))
    assert np.all(quiet.odometry[:, 0] == s.controller.speed)


def test_key_names_the_engine_and_what_decides_the_episode():
    s = _settings(*KIN)
    key, cond = kinematic_key(s)
    assert key != simulation_key(_settings(*KIN[1:]))  # the physics episode of the same seed
    assert kinematic_key(_settings(*KIN, "variant=fastslam2", "sim.physics_hz=480"))[0] == key
    for other in ("seed=1", "noise=high", "world.loops=2", "controller.speed=2.0",
                  "sensor.max_range=5", "sensor.rate_hz=10"):
        assert kinematic_key(_settings(*KIN, other))[0] != key, other
    assert kinematic_key(_settings(*KIN, "seed=1"))[1] == cond


def test_random_layouts_are_replicates_of_one_kinematic_condition():
    dense = (*KIN, "world=random", "world.n_landmarks=60", "world.density=0.01")
    a = _settings(*dense, "seed=1", "world.seed=1")
    b = _settings(*dense, "seed=2", "world.seed=2")
    assert not np.array_equal(a.world.landmarks, b.world.landmarks)
    assert kinematic_key(a)[1] == kinematic_key(b)[1] and kinematic_key(a)[0] != kinematic_key(b)[0]
    # another kind of random world is another condition
    c = _settings(*dense[:-1], "world.density=0.02", "seed=1", "world.seed=1")
    assert kinematic_key(c)[1] != kinematic_key(a)[1]


@pytest.mark.parametrize("extra, says", [
    ("sim.steer_by=estimate", "sim.steer_by=estimate"),
    ("task=navigate", "task=navigate"),
    ("faults=slip", "faults"),
    ("episode=/nonexistent.npz", "episode="),
    ("sim.engine=ode", "sim.engine"),
])
def test_refused_where_a_run_needs_physics(extra, says):
    over = [*KIN, extra] if extra != "task=navigate" else [*KIN[:1], "world=forest", *KIN[2:],
                                                           extra]
    with pytest.raises(ConfigError, match=says.replace(".", r"\.")) as err:
        _settings(*over)
    if "engine=ode" not in extra:
        assert "kinematic" in str(err.value)


def test_a_kinematic_run_is_cached_and_names_its_engine(tmp_path, capsys):
    over = [*KIN, "cache=true", f"cache_dir={tmp_path / 'cache'}", "seed=2"]
    a = run(compose_cfg(*over), tmp_path / "a", over)
    b = run(compose_cfg(*over, "variant=fastslam2"), tmp_path / "b", over)
    out = capsys.readouterr().out
    assert (a["cache"], b["cache"]) == ("miss", "hit") and "episode cache: hit" in out
    assert a["episode_sha256"] == b["episode_sha256"]
    assert a["mode"] == b["mode"] == "kinematic" and a["engine"] == b["engine"] == "kinematic"
    assert a["episode_key"] == kinematic_key(_settings(*over))[0]
    assert a["status"] == "complete" and a["waypoints_reached"] and b["waypoints_reached"]
    assert "physics_wall_s" not in a and "physics_wall_s" not in b
    assert a["rmse_pose_m"] < 5.0
    # a timeout is an incomplete run, as in physics
    short = [*KIN, "sim.max_duration_s=5"]
    m = run(compose_cfg(*short), tmp_path / "c", short)
    assert m["status"] == "incomplete" and "timed out" in m["incomplete_reasons"][0]


def test_preset_episodes_are_the_earlier_kinematic_tables(tmp_path):
    """comparison_kinematic's episode of seed 100 is the one evaluate_variants.py generated."""
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
        cfg = compose("config", overrides=["+experiment=comparison_kinematic", "seed=100",
                                           "variant=fastslam1"])
    ep, _, _ = kinematic_episode(build_settings(cfg))
    world = yaml.safe_load((conf_dir() / "world" / "webmap.yaml").read_text())
    old = simulate_episode(world["landmarks"], world["waypoints"],
                           np.random.default_rng(np.random.SeedSequence(100).spawn(2)[0]),
                           loops=1, at_waypoint=1.0)
    # the same path and readings bit for bit; the odometry noise differs in the last bit, since
    # noise.omega_std = radians(3) is one ulp above the generator's old default 3 deg/s
    assert math.radians(3.0) - 0.05235987755982988 == pytest.approx(6.9e-18, rel=0.01)
    new, was = ep.arrays(), old.arrays()
    assert new.keys() == was.keys()
    for name in sorted(set(new) - {"odometry", "odometry_cov"}):
        assert np.array_equal(new[name], was[name]), name
    assert np.allclose(ep.odometry, old.odometry, rtol=0, atol=1e-15)
    assert ep.n_steps == 8894  # docs/results.md, Protocol: one loop is 8894 control steps


def test_the_report_names_a_kinematic_group(tmp_path):
    from testbed.app.report.runs import Run
    from testbed.app.report.tables import build_groups

    def one(engine, cond):
        m = {"variant": "fastslam1", "seed": 1, "particles": 10, "episode_sha256": cond * 8,
             "world": "webmap", "condition_key": cond * 8}
        return Run(tmp_path / cond / "metrics.json", {**m, **engine})

    groups = build_groups([one({"engine": "kinematic"}, "a"), one({}, "b")])
    assert sorted(g.name for g in groups) == ["webmap", "webmap (kinematic)"]
