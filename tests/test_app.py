"""The Hydra app ``hybridslam-run``: every config option composes and passes its range checks;
one real pybullet run in a subprocess writes every file; its replay gives the same metrics;
known errors exit 2 with one line; a multirun works; the closed loop reports its outcome."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from hybridslam.episode import Episode, load_episode, save_episode
from hybridslam.errors import ConfigError
from hybridslam.synthetic import simulate_episode, square_world
from testbed.app import config as app_config
from testbed.app import outputs
from testbed.app.config import build_settings, conf_dir, noise_overridden
from testbed.app.plots import ellipse_points
from testbed.app.run import run
from testbed.sim.controller import ControllerConfig
from testbed.sim.odometry import NoiseConfig
from testbed.sim.robot import RobotConfig
from testbed.sim.sensor import SensorConfig
from testbed.sim.simulate import SimConfig

CONF = conf_dir()
GROUPS = ("world", "robot", "sensor", "noise", "sim", "controller", "variant")
FILES = ("metrics.json", "trajectory.csv", "landmarks.csv", "groundtruth.tum", "estimate.tum",
         "map.png", "errors.png", "episode.npz")
FINITE_KEYS = ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_aligned_m",
               "rmse_landmarks_aligned_m", "landmarks_mapped", "nees_pose_mean", "neff_mean",
               "ancestors_final", "resamples", "steps", "sim_time_s", "filter_wall_s",
               "total_wall_s", "particles", "seed", "physics_wall_s", "sensing_wall_s")
RMSE_KEYS = ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_aligned_m", "rmse_landmarks_aligned_m")


def compose_cfg(*overrides):
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF), job_name="test_app"):
        return compose(config_name="config", overrides=list(overrides))


def options(group):
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def app(*args, cwd, check=True):
    """``python -m testbed.app.run ARGS`` importing the same testbed as this test."""
    env = dict(os.environ)
    root = str(Path(app_config.__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([root, env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-m", "testbed.app.run", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def load_metrics(folder):
    return json.loads((Path(folder) / "metrics.json").read_text())


# --- composition and checks ---------------------------------------------------------------------
# options that only make sense with another setting
PAIRED = {("sensor", "unknown_association"): ["variant.association=unknown"],
          ("world", "forest"): ["task=navigate"]}


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in options(g)])
def test_every_option_of_every_group_composes_and_checks(group, option):
    cfg = compose_cfg(f"{group}={option}", *PAIRED.get((group, option), []))
    data = yaml.safe_load((CONF / group / f"{option}.yaml").read_text()) or {}
    data.pop("defaults", None)
    node = OmegaConf.to_container(cfg[group], resolve=True)
    for key, value in data.items():
        assert node[key] == value, f"{group}={option}: {key}"
    s = build_settings(cfg)
    if group == "world":
        assert s.world.name == data["name"] and s.world.n_landmarks > 0
    if group == "variant" and data.get("kind") in (None, "particle_filter"):
        assert s.filter_config is not None and s.filter_config.name == data["name"]


def test_groups_of_the_design_are_all_present():
    for group in GROUPS:
        assert options(group), group
    for name in ("default", "zero", "low", "high"):
        assert name in options("noise")
    assert {"fastslam1", "fastslam2"} <= set(options("variant"))
    cfg = compose_cfg()
    assert cfg.variant.name == "ga_pso_fastslam" and cfg.world.name == "webmap"
    assert cfg.sim.gui is False and cfg.sim.physics_hz % cfg.sim.control_hz == 0


def test_default_files_match_the_simulators_own_defaults():
    """conf/*/default.yaml, the schemas and the testbed dataclasses agree, key by key."""
    cfg = compose_cfg()
    pairs = ((RobotConfig, "robot", app_config.RobotSchema),
             (SensorConfig, "sensor", app_config.SensorSchema),
             (NoiseConfig, "noise", app_config.NoiseSchema),
             (SimConfig, "sim", app_config.SimSchema),
             (ControllerConfig, "controller", app_config.ControllerSchema))
    for cls, key, schema in pairs:
        truth = asdict(cls())
        schema_fields = {f.name: f.default for f in fields(schema)}
        assert set(truth) <= set(schema_fields), key
        for name, value in truth.items():
            assert cfg[key][name] == pytest.approx(value), f"{key}.{name}"
            assert schema_fields[name] == pytest.approx(value), f"{key}.{name} schema"


@pytest.mark.parametrize("override", ["robot.track_width=abc", "robot.trackwidth=1.0",
                                      "seed=x", "sim.gui=maybe"])
def test_schema_rejects_wrong_types_and_unknown_keys(override):
    with pytest.raises(ConfigCompositionException):
        compose_cfg(override)


@pytest.mark.parametrize("override,word", [
    ("variant.particles=0", "particles"), ("variant.particles=abc", "particles"),
    ("variant.resampler=nope", "resampler"), ("sim.control_hz=70", "control_hz"),
    ("noise.v_std=-1", "v_std"), ("noise.filter_min_v_std=0", "filter_min_v_std"),
    ("noise.filter_inflation=0", "filter_inflation"), ("seed=-1", "seed"),
    ("sensor.association=unknown", "association"), ("sim.steer_by=nowhere", "steer_by"),
])
def test_ranges_are_checked_before_anything_runs(override, word):
    with pytest.raises(ConfigError, match=word):
        build_settings(compose_cfg("world=simple", override))


def test_noise_overrides_decide_a_replays_noise_source():
    assert noise_overridden([]) == (False, False)
    assert noise_overridden(["noise=high", "seed=2"]) == (True, True)
    assert noise_overridden(["noise.v_std=0.1"]) == (True, False)
    assert noise_overridden(["noise.bearing_std=0.1"]) == (False, True)
    assert noise_overridden(["noise.filter_inflation=2", "episode=x.npz"]) == (False, False)


def test_estimator_noise_floors_inflates_and_prefers_the_episode():
    s = build_settings(compose_cfg("noise=zero", "noise.filter_inflation=2"))
    odo, obs, src = s.estimator_noise.covariances(s.noise)
    np.testing.assert_allclose(np.diag(odo), 2 * np.square([0.02, 0.01]))
    np.testing.assert_allclose(np.diag(obs), 2 * np.square([0.01, 0.002]))
    assert src == {"odometry": "config", "observation": "config"}
    ep = simulate_episode(*square_world(5, 40.0, np.random.default_rng(0)),
                          np.random.default_rng(1), odometry_std=(0.5, 0.1))
    odo, obs, src = s.estimator_noise.covariances(s.noise, ep)
    np.testing.assert_allclose(odo, 2 * ep.odometry_cov)
    assert src == {"odometry": "episode", "observation": "episode"}
    s = build_settings(compose_cfg("noise=high"), overrides=["noise.v_std=0.6"])
    odo, obs, src = s.estimator_noise.covariances(s.noise, ep)
    assert src == {"odometry": "config", "observation": "episode"}
    np.testing.assert_allclose(np.diag(odo), np.square([0.6, s.noise.omega_std]))


# --- writers ------------------------------------------------------------------------------------
def test_atomic_writer_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "metrics.json"
    outputs.write_metrics(target, {"a": 1.0, "nan": float("nan"), "arr": np.arange(2)})
    assert json.loads(target.read_text()) == {"a": 1.0, "nan": None, "arr": [0, 1]}
    with pytest.raises(RuntimeError):
        with outputs.atomic_writer(target) as fh:
            fh.write("{half")
            raise RuntimeError("disk full")
    assert json.loads(target.read_text())["a"] == 1.0
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]
    assert target.stat().st_mode & 0o044  # readable by others, as open() would make it


def test_tum_round_trip_and_quaternions(tmp_path):
    t = np.array([0.1, 0.2, 0.3, 0.4])
    pose = np.array([[1.0, 2.0, 0.0], [1.5, 2.5, np.pi / 2], [2.0, 3.0, -3.1], [0, 0, 3.1]])
    outputs.write_tum(tmp_path / "x.tum", t, pose)
    rows = [ln.split() for ln in (tmp_path / "x.tum").read_text().splitlines()
            if not ln.startswith("#")]
    assert all(len(r) == 8 for r in rows)
    q = np.array(rows, dtype=float)[:, 4:]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    np.testing.assert_allclose(q[1], [0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)],
                               atol=1e-9)
    t2, pose2 = outputs.read_tum(tmp_path / "x.tum")
    np.testing.assert_allclose(t2, t)
    np.testing.assert_allclose(pose2, pose, atol=1e-8)


def test_ellipse_points_lie_on_the_95_percent_contour():
    cov = np.array([[[4.0, 1.0], [1.0, 2.0]]])
    pts = ellipse_points(np.array([[3.0, -1.0]]), cov)[0] - [3.0, -1.0]
    d2 = np.einsum("ni,ij,nj->n", pts, np.linalg.inv(cov[0]), pts)
    np.testing.assert_allclose(d2, 5.991464547107979, rtol=1e-9)


# --- the app end to end -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One real run of the simple world, with the progress bar forced on."""
    tmp = tmp_path_factory.mktemp("app")
    proc = app("world=simple", f"hydra.run.dir={tmp / 'run'}", "progress=true", cwd=tmp)
    return tmp / "run", proc


@pytest.mark.sim
def test_run_writes_every_file_with_sane_contents(recorded):
    out, proc = recorded
    for name in FILES:
        assert (out / name).stat().st_size > 0, name
    assert not [p for p in out.iterdir() if ".tmp" in p.name]
    m = load_metrics(out)
    for key in FINITE_KEYS:
        assert isinstance(m[key], (int, float)) and math.isfinite(m[key]), key
    assert (m["variant"], m["world"], m["seed"], m["particles"]) == (
        "ga_pso_fastslam", "simple", 0, 100)
    assert m["waypoints_reached"] is True and m["landmark_contacts"] == 0
    assert m["landmarks_mapped"] == 3 and m["rmse_pose_m"] < 2.0
    ep = load_episode(out / "episode.npz")
    assert ep.n_steps == m["steps"] and m["sim_time_s"] == pytest.approx(ep.control_t[-1])
    for name, pose in (("groundtruth.tum", ep.truth_pose), ("estimate.tum", None)):
        t, p = outputs.read_tum(out / name)
        np.testing.assert_allclose(t, ep.control_t, atol=1e-8)
        if pose is not None:
            np.testing.assert_allclose(p, pose, atol=1e-8)
    traj = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    assert len(traj) == ep.n_steps
    err = np.hypot(traj["est_x_m"] - traj["true_x_m"], traj["est_y_m"] - traj["true_y_m"])
    assert np.sqrt(np.mean(err**2)) == pytest.approx(m["rmse_pose_m"], rel=1e-6)
    lms = np.genfromtxt(out / "landmarks.csv", delimiter=",", names=True)
    assert len(lms) == 3 and np.all(lms["mapped"] == 1)
    for png in ("map.png", "errors.png"):
        data = (out / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert f"output: {out}" in proc.stdout and "rmse_pose_m" in proc.stdout
    assert "simulating simple" in proc.stderr  # the progress bar


@pytest.mark.sim
def test_replay_of_the_recorded_episode_gives_the_same_metrics(recorded, tmp_path):
    out, _ = recorded
    app(f"episode={out / 'episode.npz'}", f"hydra.run.dir={tmp_path / 'replay'}",
        "plots=false", cwd=tmp_path)
    a, b = load_metrics(out), load_metrics(tmp_path / "replay")
    assert b["mode"] == "replay" and b["world"] == "simple"
    assert b["estimator_noise_source"] == {"odometry": "episode", "observation": "episode"}
    for key in (*RMSE_KEYS, "nees_pose_mean", "neff_mean", "resamples", "ancestors_final"):
        assert a[key] == b[key], key
    assert b["waypoints_reached"] is True  # carried over from the recording's metadata


@pytest.mark.sim
def test_replay_with_noise_on_the_command_line_uses_that_noise(recorded, tmp_path):
    out, _ = recorded
    cfg = compose_cfg(f"episode={out / 'episode.npz'}", "noise=high", "plots=false")
    m = run(cfg, tmp_path, overrides=["noise=high"])
    assert m["estimator_noise_source"] == {"odometry": "config", "observation": "config"}
    assert m["estimator_odometry_std"][0] == pytest.approx(0.6)
    assert m["rmse_pose_m"] != load_metrics(out)["rmse_pose_m"]


@pytest.mark.parametrize("override,word", [("variant.particles=-3", "particles"),
                                           ("episode=/nonexistent.npz", "/nonexistent.npz")])
def test_known_errors_exit_2_with_one_line(override, word, tmp_path):
    proc = app("world=simple", override, f"hydra.run.dir={tmp_path}", cwd=tmp_path, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hybridslam-run: error:") and word in lines[0]
    assert not (tmp_path / "metrics.json").exists()


@pytest.mark.sim
def test_multirun_over_seeds_and_variants_then_the_report(tmp_path):
    app("-m", "seed=0,1", "variant=fastslam1,ga_pso_fastslam", "world=simple", "plots=false",
        "variant.particles=20", f"hydra.sweep.dir={tmp_path / 'sweep'}", cwd=tmp_path)
    runs = [load_metrics(tmp_path / "sweep" / str(i)) for i in range(4)]
    assert sorted((m["variant"], m["seed"]) for m in runs) == [
        ("fastslam1", 0), ("fastslam1", 1), ("ga_pso_fastslam", 0), ("ga_pso_fastslam", 1)]
    assert all(m["particles"] == 20 for m in runs)
    fs1 = {m["seed"]: m for m in runs if m["variant"] == "fastslam1"}
    assert fs1[0]["rmse_pose_m"] != fs1[1]["rmse_pose_m"]  # different noise, other estimates
    # the sweep's report pairs the two variants by episode (tests/test_sweep.py checks it)
    out = subprocess.run([sys.executable, "-m", "testbed.app.report", str(tmp_path / "sweep"),
                          "--out", str(tmp_path / "report"), "--no-figures"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "report" / "summary.md").read_text()
    assert text.startswith("jobs: all 4 jobs of the sweep(s) done")
    assert "2 paired episodes" in text
    assert "| fastslam1 | 2 (2) |" in text and "| ga_pso_fastslam | 2 (2) |" in text


@pytest.mark.sim
def test_closed_loop_reaches_the_waypoints_and_matches_a_replay(tmp_path):
    cfg = compose_cfg("world=simple", "sim.steer_by=estimate", "plots=false",
                      "variant.particles=30", "seed=4")
    m = run(cfg, tmp_path)
    assert m["steer_by"] == "estimate" and m["waypoints_reached"] is True
    assert m["waypoints_visited"] == m["waypoints_total"] == 4 and m["landmark_contacts"] == 0
    # the filter that steered started at the episode's (settled) initial pose, so replaying
    # the recording through the app reproduces the closed-loop numbers (to round-off: the
    # closed loop predicts step by step, a replay in blocks, so sums associate differently)
    ep = load_episode(tmp_path / "episode.npz")
    assert m["filter_initial_pose"] == ep.initial_pose.tolist()
    over = [f"episode={tmp_path / 'episode.npz'}", "plots=false", "variant.particles=30",
            "seed=4"]
    again = run(compose_cfg(*over), tmp_path / "replay", overrides=over)
    for key in RMSE_KEYS + ("nees_pose_mean", "neff_mean", "resamples", "ancestors_final"):
        assert again[key] == pytest.approx(m[key], rel=1e-9), key


@pytest.mark.sim
@pytest.mark.parametrize("variant", ["ekf_slam", "dead_reckoning"])
def test_a_baseline_steers_in_closed_loop_and_matches_its_replay(tmp_path, variant):
    over = ["world=simple", "sim.steer_by=estimate", "plots=false", f"variant={variant}",
            "seed=4", "sim.max_duration_s=30"]
    m = run(compose_cfg(*over), tmp_path, overrides=over)
    assert m["steer_by"] == "estimate" and m["variant"] == variant
    assert m["waypoints_visited"] >= 1 and m["rmse_pose_m"] is not None
    ep = load_episode(tmp_path / "episode.npz")
    replay = [f"episode={tmp_path / 'episode.npz'}", "plots=false", f"variant={variant}",
              "seed=4"]
    again = run(compose_cfg(*replay), tmp_path / "replay", overrides=replay)
    assert m["filter_initial_pose"] == ep.initial_pose.tolist()
    for key in RMSE_KEYS + ("nees_pose_mean",):
        assert again[key] == pytest.approx(m[key], rel=1e-9), key


def test_smoothing_cannot_steer(tmp_path):
    with pytest.raises(ConfigError, match="step by step"):
        run(compose_cfg("world=simple", "sim.steer_by=estimate", "variant=smoothing",
                        "plots=false"), tmp_path)


@pytest.mark.sim
def test_noise_free_run_assumes_the_floor_noise(tmp_path):
    m = run(compose_cfg("world=simple", "noise=zero", "plots=false", "variant.particles=30"),
            tmp_path)
    assert m["estimator_odometry_std"] == pytest.approx([0.02, 0.01])
    assert m["estimator_observation_std"] == pytest.approx([0.01, 0.002])
    for key in FINITE_KEYS:
        assert m[key] is not None and math.isfinite(m[key]), key
    assert m["rmse_pose_m"] < 0.5


def test_replay_without_ground_truth_writes_what_it_can(tmp_path):
    ep = simulate_episode(*square_world(8, 40.0, np.random.default_rng(2)),
                          np.random.default_rng(3))
    kw = ep.arrays()
    for name in ("truth_pose", "landmarks", "landmark_ids"):
        kw.pop(name)
    save_episode(Episode(**kw, meta={"world_name": "square"}), tmp_path / "in.npz")
    m = run(compose_cfg(f"episode={tmp_path / 'in.npz'}", "variant.particles=20"),
            tmp_path / "out")
    assert m["world"] == "square" and m["rmse_pose_m"] is None and m["landmarks_mapped"] == 8
    assert not (tmp_path / "out" / "groundtruth.tum").exists()
    for name in ("estimate.tum", "trajectory.csv", "landmarks.csv", "map.png", "errors.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0, name


@pytest.mark.mrclam
def test_dataset_mrclam_runs_any_variant_with_the_datasets_tuned_noise(mrclam_dir, tmp_path):
    base = ["dataset=mrclam", f"dataset.path={mrclam_dir}", "dataset.duration_s=120",
            "plots=false", "progress=false"]
    fs = run(compose_cfg(*base), tmp_path / "fs1", overrides=base)
    dr = run(compose_cfg(*base, "variant=dead_reckoning"), tmp_path / "dr", overrides=base)
    assert fs["mode"] == dr["mode"] == "dataset"
    assert fs["world"] == dr["world"] and "robot1" in fs["world"]
    assert fs["estimator_noise_source"]["odometry"] == "episode"
    # the tuned noise of conf/dataset/mrclam.yaml reaches the filter
    assert fs["estimator_odometry_std"] == pytest.approx([0.05, 0.2])
    assert fs["landmarks_mapped"] >= 5  # robot 1 sees 6 landmarks in its first 120 s
    assert fs["rmse_pose_m"] < dr["rmse_pose_m"]
    # what the loader kept and dropped is in the run's metrics
    assert fs["load_report"]["robot"] == 1 and fs["load_report"]["n_dropped_unknown"] == 0
    assert fs["load_report"]["n_observations"] > 0
    for name in ("metrics.json", "trajectory.csv", "estimate.tum", "groundtruth.tum"):
        assert (tmp_path / "fs1" / name).stat().st_size > 0


def test_dataset_and_episode_together_are_refused(tmp_path):
    cfg = compose_cfg("dataset=mrclam", "dataset.path=/nowhere", "episode=/x.npz")
    with pytest.raises(ConfigError, match="either episode"):
        build_settings(cfg)


def test_record_weights_saves_every_stage_call_and_plots_it(tmp_path):
    over = ["world=simple", "variant=ga_pso_fastslam", "variant.particles=30",
            "record.weights=true", "progress=false"]
    m = run(compose_cfg(*over), tmp_path, overrides=over)
    with np.load(tmp_path / "weights.npz", allow_pickle=False) as w:
        stages = set(w["stage"].tolist())
        assert stages == {"ga", "pso"}
        assert w["log_weights_before"].shape == w["log_weights_after"].shape
        assert w["log_weights_before"].shape[1] == 30
        # one GA record per observation epoch
        assert int(np.sum(w["stage"] == "ga")) == m["epochs"]
        assert np.all((w["ess_after"] >= 1) & (w["ess_after"] <= 30 + 1e-9))
    assert (tmp_path / "weights.png").stat().st_size > 10_000


def test_record_weights_needs_a_variant_with_stages():
    with pytest.raises(ConfigError, match="record.weights"):
        build_settings(compose_cfg("variant=fastslam1", "record.weights=true"))
