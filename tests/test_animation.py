"""The animation, the Rerun recording, the snapshot collector and ``hybridslam-compare``.

Scenario tests run the real pybullet simulation of the ``simple`` world (one loop, ~25 s of
simulated time) through the app; the GIF is read back with Pillow, the ``.rrd`` with rerun's
own reader (``rerun.chunk.RrdReader``).
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from matplotlib import colormaps
from PIL import Image

from hybridslam.episode import load_episode, save_episode
from hybridslam.errors import ConfigError
from hybridslam.identity import episode_sha256
from hybridslam.runner import run_filter, split_epochs
from hybridslam.snapshots import SnapshotCollector
from hybridslam.synthetic import simulate_episode, square_world
from hybridslam.variants import filter_config_from_mapping
from testbed.app import compare as compare_cli
from testbed.app.animation import AnimationOptions, render_animation
from testbed.app.config import build_settings, conf_dir
from testbed.app.run import run
from testbed.app.scene import load_scene

FPS, DURATION_S, DPI = 10.0, 2.0, 40  # at most 20 frames of 300 x 360 pixels
ANIMATION = ["plots.animation=true", "plots.format=gif", f"plots.fps={FPS}",
             f"plots.duration_s={DURATION_S}", f"plots.dpi={DPI}", "plots.figures=false",
             "progress=false", "variant.particles=30"]


def compose_cfg(*overrides):
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()),
                               job_name="test_animation"):
        return compose(config_name="config", overrides=list(overrides))


def app_run(out, *overrides):
    return run(compose_cfg(*overrides), out, overrides)


@pytest.fixture(scope="module")
def simple_run(tmp_path_factory):
    """A short real `simple` run with the animation (the faithful GA-PSO hybrid)."""
    out = tmp_path_factory.mktemp("anim")
    app_run(out, "world=simple", *ANIMATION)
    return out


@pytest.fixture(scope="module")
def rerun_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rrd")
    app_run(out, "world=simple", "variant=fastslam1", "record.rerun=true", "plots=false",
            "progress=false", "variant.particles=20")
    return out


# --- the animation ---------------------------------------------------------------------------
@pytest.mark.sim
def test_animation_has_the_expected_frames_and_size(simple_run):
    episode = load_episode(simple_run / "episode.npz")
    n_epochs = len(split_epochs(episode.obs_step, episode.obs_id))
    max_frames = round(FPS * DURATION_S)
    stride = math.ceil(n_epochs / (max_frames - 1))
    expected = 1 + len(range(0, n_epochs, stride))  # the initial state, then every stride-th
    with Image.open(simple_run / "animation.gif") as gif:
        assert gif.n_frames == expected
        assert gif.size == (round(7.5 * DPI), round(9.0 * DPI))
        assert gif.info["duration"] == pytest.approx(1000 / FPS, abs=10)
    assert 2 < expected <= max_frames


@pytest.mark.sim
def test_first_frame_shows_the_particle_cloud_at_the_start_pose(simple_run, tmp_path):
    scene = load_scene(simple_run)
    # the scene (hybridslam-compare) and metrics.json (hybridslam-report) name the episode
    # alike: they once came from two digest functions hashing different bytes
    metrics = json.loads((simple_run / "metrics.json").read_text())
    assert scene.episode_sha256 == metrics["episode_sha256"]
    start = load_episode(simple_run / "episode.npz").initial_pose
    # sampled from the initial belief N(start, (1 mm, 1 mm, 1 mrad)^2): within 6 sigma
    np.testing.assert_allclose(scene.snapshots["poses"][0], np.tile(start, (30, 1)), atol=6e-3)
    # the same layout rendered again gives the world -> pixel map of the app's frames
    opts = AnimationOptions(fps=FPS, duration_s=DURATION_S, dpi=DPI, format="gif")
    rendered = render_animation(tmp_path / "again", scene, opts)
    with Image.open(simple_run / "animation.gif") as gif:
        gif.seek(0)
        rgb = np.asarray(gif.convert("RGB")).astype(int)
    # equal weights: every particle has the colour of weight 1 (plasma's yellow end)
    target = np.array(colormaps["plasma"](1.0)[:3]) * 255
    near = np.all(np.abs(rgb - target) < 40, axis=2)
    col, row = np.round(rendered.to_pixel(start[:2])[0]).astype(int)
    assert near[row - 3 : row + 4, col - 3 : col + 4].any(), "no particle at the start pose"
    # outside the start's neighbourhood and the zoom inset, the main map has no such pixel
    (_, _), (_, _), (x0, y0, x1, y1) = rendered.panels[0]
    h = rendered.height
    mask = near.copy()
    mask[row - 6 : row + 7, col - 6 : col + 7] = False
    inset_x0 = int(x0 + 0.66 * (x1 - x0)) - 2
    inset_top = int(h - (y0 + 0.34 * (y1 - y0))) - 2
    mask[inset_top:, inset_x0:] = False
    top, bottom = int(h - y1), int(h - y0)
    assert not mask[top:bottom, int(x0) : int(x1)].any()
    # the zoom inset, centred on the cloud, shows it too
    assert near[inset_top:bottom, inset_x0 : int(x1)].any()


@pytest.mark.sim
def test_snapshots_record_the_ga_pso_moves(simple_run):
    snap = load_scene(simple_run).snapshots
    assert set(snap["stage_labels"]) == {"ga", "pso"}
    moved = np.diff(snap["move_offsets"])
    assert moved[0] == 0 and moved[1:].sum() > 0
    assert np.any(snap["move_before"] != snap["move_after"], axis=1).all()


# --- the Rerun recording ---------------------------------------------------------------------
@pytest.mark.sim
def test_rrd_reads_back_with_the_entities_and_time_points(rerun_run):
    from rerun.chunk import RrdReader

    episode = load_episode(rerun_run / "episode.npz")
    n_epochs = len(split_epochs(episode.obs_step, episode.obs_id))
    times: dict[str, set] = {}
    for chunk in RrdReader(rerun_run / "run.rrd").store().stream():
        batch = chunk.to_record_batch()
        entity = chunk.entity_path.lstrip("/")
        seen = times.setdefault(entity, set())
        if "sim_time" in batch.schema.names:
            seen.update(batch.column("sim_time").to_pylist())
    for entity in ("world/particles", "world/estimate/pose", "world/landmarks/estimated",
                   "world/landmarks/ellipses", "world/observations", "world/moves/after",
                   "world/truth/path", "world/landmarks/true", "plots/position_error",
                   "plots/nees", "plots/ess"):
        assert entity in times, entity
    # a recording keeps every epoch, plus the initial state at t = 0
    assert len(times["world/particles"]) == n_epochs + 1
    assert len(times["plots/position_error"]) == len(np.unique(episode.control_t))
    assert len(times["world/truth/path"]) == 0  # static


def test_record_rerun_without_rerun_is_a_config_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun now raises ImportError
    with pytest.raises(ConfigError, match=r"rerun-sdk.*\[viz\]"):
        build_settings(compose_cfg("world=simple", "record.rerun=true"))


def test_compare_names_a_run_folder_that_does_not_exist(tmp_path, capsys):
    """It said the folder 'has no snapshots.npz; run it with plots.animation=true'."""
    (tmp_path / "empty").mkdir()
    (tmp_path / "file").write_text("")
    for name, want in (("nothere", "does not exist"), ("file", "is not a folder"),
                       ("empty", "has no snapshots.npz")):
        assert compare_cli.main([str(tmp_path / name), str(tmp_path / "empty")]) == 2
        err = capsys.readouterr().err
        assert f"run directory '{tmp_path / name}' {want}" in err, err


def test_animation_of_a_baseline_is_a_config_error():
    with pytest.raises(ConfigError, match="plots.animation"):
        build_settings(compose_cfg("variant=ekf_slam", "plots.animation=true"))


def test_plots_option_accepts_bools_and_mappings():
    assert build_settings(compose_cfg("plots=false")).plots is False
    s = build_settings(compose_cfg("plots=false")).animation
    assert s is None
    s = build_settings(compose_cfg("+experiment=showcase"))
    assert s.plots and s.animation is not None and s.record_rerun
    with pytest.raises(ConfigError, match="fps"):
        build_settings(compose_cfg("plots.animation=true", "plots.fps=0"))


# --- the collector ---------------------------------------------------------------------------
def _episode(seed=0):
    rng = np.random.default_rng(seed)
    landmarks, waypoints = square_world(12, 40.0, rng)
    return simulate_episode(landmarks, waypoints, rng, loops=1)


def test_collecting_snapshots_changes_no_number():
    episode = _episode()
    spec = {"name": "ga_pso", "particles": 25, "stages": [{"kind": "ga"}, {"kind": "pso"}]}
    plain = run_filter(episode, filter_config_from_mapping(spec), seed=4)
    snap = SnapshotCollector(every=3, max_frames=8)
    watched = run_filter(episode, filter_config_from_mapping(spec), seed=4, collect=[snap])
    np.testing.assert_array_equal(plain.pose_mean, watched.pose_mean)
    np.testing.assert_array_equal(plain.landmark_mean, watched.landmark_mean)
    out = snap.result()
    n = len(plain.epoch_step)
    # at most 8 epochs kept: the stride doubled from 3 until they fit
    assert out["every"] in (3, 6, 12, 24, 48) and len(out["epoch"]) - 1 <= 8
    np.testing.assert_array_equal(out["epoch"][1:], np.arange(0, n, out["every"]))
    np.testing.assert_array_equal(out["step"][1:], plain.epoch_step[out["epoch"][1:]])


# --- episodes and comparisons ----------------------------------------------------------------
def test_episode_sha256_ignores_compression_and_sees_every_value(tmp_path):
    episode = _episode()
    save_episode(episode, tmp_path / "a.npz")
    arrays = dict(episode.arrays())
    np.savez(tmp_path / "b.npz", **arrays)  # uncompressed, no meta
    digest = episode_sha256(load_episode(tmp_path / "a.npz"))
    assert digest == episode_sha256(load_episode(tmp_path / "b.npz")) == episode_sha256(episode)
    arrays["obs_range"] = arrays["obs_range"].copy()
    arrays["obs_range"][5] += 1e-9
    np.savez(tmp_path / "c.npz", **arrays)
    assert episode_sha256(load_episode(tmp_path / "c.npz")) != digest


@pytest.mark.sim
def test_compare_renders_two_runs_of_one_episode_and_refuses_others(simple_run, tmp_path,
                                                                   capsys):
    replay = tmp_path / "replay"
    app_run(replay, f"episode={simple_run / 'episode.npz'}", "variant=fastslam1", *ANIMATION)
    other = tmp_path / "other"
    app_run(other, "world=simple", "seed=1", *ANIMATION)
    out = tmp_path / "side.gif"
    args = ["--out", str(out), "--fps", str(FPS), "--duration-s", "1", "--dpi", str(DPI),
            "--no-progress"]
    assert compare_cli.main([str(simple_run), str(replay), *args]) == 0
    with Image.open(out) as gif:
        assert gif.size == (round(15.0 * DPI), round(9.0 * DPI))
        assert gif.n_frames == 10
    capsys.readouterr()
    assert compare_cli.main([str(simple_run), str(other), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "different episodes" in err
