"""Episode identity (hybridslam/identity.py), the episode cache (testbed/app/cache.py) and the
filter seed: hashes independent of compression, keys sensitive to what decides an episode,
misses on a stale or corrupt file, parallel writers safe, closed loop never cached."""

from __future__ import annotations

import multiprocessing as mp

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from hybridslam.episode import load_episode, save_episode
from hybridslam.errors import ConfigError
from hybridslam.identity import episode_key, episode_sha256
from hybridslam.synthetic import simulate_episode, square_world
from testbed.app.cache import EpisodeCache, cache_root, condition_key, simulation_key
from testbed.app.config import build_settings, conf_dir
from testbed.app.run import run
from testbed.sim.version import SIM_VERSION, source_digest


def _episode(seed=5):
    rng = np.random.default_rng(seed)
    landmarks, waypoints = square_world(8, 30.0, rng)
    return simulate_episode(landmarks, waypoints, rng, loops=1)


def compose_cfg(*overrides):
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
        return compose(config_name="config", overrides=list(overrides))


def test_episode_sha256_ignores_compression_and_meta_but_not_data(tmp_path):
    ep = _episode()
    h = episode_sha256(ep)
    save_episode(ep, tmp_path / "a.npz")  # compressed
    np.savez(tmp_path / "b.npz", **ep.arrays())  # uncompressed, no meta
    assert episode_sha256(load_episode(tmp_path / "a.npz")) == h
    assert episode_sha256(load_episode(tmp_path / "b.npz")) == h
    ep.meta["note"] = "anything"
    assert episode_sha256(ep) == h
    ep.obs_range[3] += 1e-12
    assert episode_sha256(ep) != h
    assert episode_sha256(_episode(6)) != h


def test_episode_sha256_sees_the_bridged_odometry_factors_the_filters_read():
    # the estimators inflate a bridged step's odometry covariance by meta's factor, so the
    # posterior reference (keyed by the digest) must not be shared across different factors
    ep = _episode()
    h = episode_sha256(ep)
    ep.meta["odometry_cov_scale"] = []  # nothing bridged: the same data
    assert episode_sha256(ep) == h
    ep.meta["odometry_cov_scale"] = [[3, 4.0]]
    bridged = episode_sha256(ep)
    assert bridged != h
    ep.meta["odometry_cov_scale"] = [[3, 9.0]]
    assert episode_sha256(ep) not in (h, bridged)
    ep.meta["odometry_cov_scale"] = [[4, 4.0]]
    assert episode_sha256(ep) not in (h, bridged)


def test_episode_key_is_canonical_and_sensitive():
    cfg = {"noise": {"v_std": 0.3}, "seed": 1, "world": {"landmarks": np.array([[1.0, 2.0]])}}
    same = {"world": {"landmarks": [[1.0, 2.0]]}, "seed": 1, "noise": {"v_std": 0.3}}
    assert episode_key(cfg, "1") == episode_key(same, "1")
    assert episode_key(cfg, "1") != episode_key(cfg, "2")
    assert episode_key(cfg, "1") != episode_key({**cfg, "seed": 2}, "1")
    assert SIM_VERSION.split("+")[1] == f"src.{source_digest()}"


def test_simulation_key_covers_the_episode_config_only():
    s = build_settings(compose_cfg("world=simple"))
    key = simulation_key(s)
    assert key == simulation_key(build_settings(compose_cfg("world=simple", "variant=fastslam2",
                                                            "noise.filter_inflation=2")))
    for other in ("seed=1", "noise=high", "world.loops=2", "controller.speed=2.0",
                  "sim.control_hz=20", "sensor.max_range=5", "faults=harsh", "faults=kidnap"):
        assert simulation_key(build_settings(compose_cfg("world=simple", other))) != key, other
    # the condition leaves the seed out, not the faults (a faulted episode was once served a
    # clean one from the cache, and pooled with clean runs in the report)
    assert condition_key(build_settings(compose_cfg("world=simple", "seed=1"))) == condition_key(s)
    assert condition_key(build_settings(compose_cfg("world=simple", "faults=slip"))) != \
        condition_key(s)
    assert simulation_key(build_settings(compose_cfg("world=simple", "faults=none"))) == key


def test_goals_key_only_a_navigation_episode():
    # the waypoints task never reads the goals: other goals, same episode and condition
    a = build_settings(compose_cfg("world=webmap"))
    b = build_settings(compose_cfg("world=webmap", "world.goals=[[10.0,60.0]]"))
    assert a.world.goals is not None and a.world.goals.tolist() != b.world.goals.tolist()
    assert simulation_key(a) == simulation_key(b) and condition_key(a) == condition_key(b)
    a, b = (build_settings(compose_cfg("world=webmap", "task=navigate", *x))
            for x in ((), ("world.goals=[[10.0,60.0]]",)))
    assert simulation_key(a) != simulation_key(b) and condition_key(a) != condition_key(b)


def test_cache_misses_on_absent_stale_or_corrupt_files(tmp_path):
    cache = EpisodeCache(tmp_path)
    ep = _episode()
    assert cache.load("ab" * 32) is None
    path = cache.store("ab" * 32, ep)
    assert episode_sha256(cache.load("ab" * 32)) == episode_sha256(ep)
    # a file under the wrong name (another key) is a miss
    (cache.path("cd" * 32)).parent.mkdir(parents=True, exist_ok=True)
    cache.path("cd" * 32).write_bytes(path.read_bytes())
    assert cache.load("cd" * 32) is None
    # truncated or tampered data is a miss
    path.write_bytes(path.read_bytes()[:100])
    assert cache.load("ab" * 32) is None
    tampered = load_episode(cache.store("ab" * 32, ep))
    tampered.meta["episode_sha256"] = "0" * 64
    save_episode(tampered, cache.path("ab" * 32))
    assert cache.load("ab" * 32) is None


def _writer(root, key, seed, n):
    cache = EpisodeCache(root)
    ep = _episode(5)
    for _ in range(n):
        cache.store(key, ep)
        got = cache.load(key)
        if got is None or episode_sha256(got) != episode_sha256(ep):
            raise SystemExit(1)


def test_parallel_writers_of_one_key_never_corrupt_it(tmp_path):
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(tmp_path, "ef" * 32, s, 15)) for s in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0, 0]
    assert EpisodeCache(tmp_path).load("ef" * 32) is not None
    assert not [p for p in (tmp_path / "episodes").rglob("*tmp*")]  # no temporary left over


def test_cache_root_default_and_override(tmp_path, monkeypatch):
    monkeypatch.delenv("HYBRIDSLAM_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_root() == tmp_path / "xdg" / "hybridslam"
    monkeypatch.setenv("HYBRIDSLAM_CACHE_DIR", str(tmp_path / "env"))
    assert cache_root() == tmp_path / "env"
    assert cache_root(str(tmp_path / "set")) == tmp_path / "set"


@pytest.mark.sim
def test_closed_loop_is_never_cached_and_says_so(tmp_path, capsys):
    over = ["world=simple", "sim.steer_by=estimate", "plots=false", "variant.particles=15",
            "cache=true", f"cache_dir={tmp_path / 'cache'}", "filter_seed=3"]
    m = run(compose_cfg(*over), tmp_path / "run", over)
    assert m["cache"] == "closed-loop" and m["filter_seed"] == 3 and m["seed"] == 0
    assert "never cached" in capsys.readouterr().out
    assert not (tmp_path / "cache" / "episodes").exists()


@pytest.mark.sim
def test_filter_seed_defaults_to_seed_and_changes_only_the_filter(tmp_path):
    over = ["world=simple", "plots=false", "variant.particles=15", "seed=2"]
    a = run(compose_cfg(*over), tmp_path / "a", over)
    b = run(compose_cfg(*over, "filter_seed=2"), tmp_path / "b", over)
    c = run(compose_cfg(*over, "filter_seed=9"), tmp_path / "c", over)
    assert a["filter_seed"] == 2 and a["cache"] == "off"
    assert a["rmse_pose_m"] == b["rmse_pose_m"]
    assert c["episode_sha256"] == a["episode_sha256"] and c["rmse_pose_m"] != a["rmse_pose_m"]


@pytest.mark.sim
def test_reference_runs_once_per_episode_and_is_shared(tmp_path, capsys, monkeypatch):
    over = ["world=simple", "plots=false", "variant.particles=15", "cache=true",
            f"cache_dir={tmp_path / 'cache'}", "reference=true", "reference_particles=300"]
    a = run(compose_cfg(*over, "variant=fastslam1"), tmp_path / "a", over)
    b = run(compose_cfg(*over, "variant=fastslam2"), tmp_path / "b", over)
    assert (a["reference_cache"], b["reference_cache"]) == ("miss", "hit")
    assert a["reference_rmse_pose_m"] == b["reference_rmse_pose_m"]
    assert 0.0 < a["rmse_pose_ref_m"] and a["rmse_pose_ref_m"] != b["rmse_pose_ref_m"]
    assert a["landmarks_ref_common"] == 3
    assert "reference: FastSLAM 1.0 x 300 (hit" in capsys.readouterr().out
    # an edit of the filter's code makes a new key: the old code's reference is not served
    from testbed.app import reference
    version = reference.filter_code_version()
    assert version == reference.filter_code_version() and version.count("+") == 2
    monkeypatch.setattr(reference, "filter_code_version", lambda: version + "-edited")
    c = run(compose_cfg(*over, "variant=fastslam1"), tmp_path / "c", over)
    assert c["reference_cache"] == "miss"


def test_the_scoring_modules_never_compute_a_reference(tmp_path, monkeypatch):
    """What the reference's key leaves out (``SCORING_MODULES``) must not decide its numbers:
    none of them runs during a reference's computation, none is imported by a module that does
    (a constant read from it), none holds a compiled kernel (which a profiler would not see)."""
    import ast
    import shutil
    import sys
    from pathlib import Path

    import hybridslam
    from testbed.app import reference

    root = Path(hybridslam.__file__).resolve().parent
    scoring = set(reference.SCORING_MODULES)
    assert scoring <= {p.relative_to(root).as_posix() for p in root.rglob("*.py")}
    ran = set()

    def profile(frame, event, arg):
        name = frame.f_code.co_filename
        # reference_variant builds the spec, which is hashed into the key itself
        if name.startswith(str(root)) and frame.f_code.co_name != "reference_variant":
            ran.add(Path(name).relative_to(root).as_posix())

    noise = (np.diag([0.3 ** 2, 0.05 ** 2]), np.diag([0.1 ** 2, 0.02 ** 2]))
    reference.reference_estimate(_episode(), noise, 40, 0, use_cache=False)  # compile first
    sys.setprofile(profile)
    try:
        reference.reference_estimate(_episode(), noise, 40, 0, use_cache=False)
    finally:
        sys.setprofile(None)
    assert {"fastslam/filter.py", "landmarks.py", "resampling.py"} <= ran
    assert not ran & scoring
    stems = {Path(name).stem for name in scoring}
    for path in root.rglob("*.py"):
        name = path.relative_to(root).as_posix()
        text = path.read_text()
        if name in scoring:
            assert "numba" not in text and "njit" not in text, name
        if name not in ran:
            continue
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "")
                                                     .startswith("hybridslam")):
                parts = {*(node.module or "").split("."), *(a.name for a in node.names)}
            elif isinstance(node, ast.Import):
                parts = {p for a in node.names if a.name.startswith("hybridslam")
                         for p in a.name.split(".")}
            else:
                continue
            assert not parts & stems, (name, ast.unparse(node))
    # an edit of a scoring module keeps the key; an edit elsewhere changes it
    copy = tmp_path / "hybridslam"
    shutil.copytree(root, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(hybridslam, "__file__", str(copy / "__init__.py"))
    version = reference.filter_code_version.__wrapped__()
    assert version == reference.filter_code_version()
    (copy / "stats.py").write_text((copy / "stats.py").read_text() + "\n# edited\n")
    assert reference.filter_code_version.__wrapped__() == version
    (copy / "landmarks.py").write_text((copy / "landmarks.py").read_text() + "\n# edited\n")
    assert reference.filter_code_version.__wrapped__() != version


@pytest.mark.sim
def test_reference_runs_pool_independent_references_and_measure_their_error(tmp_path, capsys):
    over = ["world=simple", "plots=false", "variant.particles=15", "cache=true",
            f"cache_dir={tmp_path / 'cache'}", "reference=true", "reference_particles=300"]
    one = run(compose_cfg(*over), tmp_path / "one", over)
    two = run(compose_cfg(*over, "reference_runs=2"), tmp_path / "two", over)
    # the first run (seed 0) is the single reference's, served from the cache
    assert one["reference_cache"] == "miss" and two["reference_cache"] == "1 hit, 1 miss"
    assert one["reference_runs"] == 1 and one["rmse_pose_post_m"] is None
    assert two["reference_runs"] == 2 and two["rmse_pose_ref_m"] != one["rmse_pose_ref_m"]
    assert two["reference_mc_pose_m"] > 0.0 and two["reference_mc_landmarks_m"] > 0.0
    assert two["msd_pose_post_m2"] == pytest.approx(
        two["rmse_pose_ref_m"] ** 2 - two["reference_mc_pose_m"] ** 2 / 2)
    assert "2 runs, one run's Monte Carlo error" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="reference_runs"):
        run(compose_cfg(*over, "reference_runs=0"), tmp_path / "zero", over)
    # the reference's own filter at a reference seed is that reference run: refused
    same = [o for o in over if not o.startswith("variant.particles")]
    same += ["variant=fastslam1", "variant.particles=300", "filter_seed=1"]
    with pytest.raises(ConfigError, match="reference run 1 itself"):
        run(compose_cfg(*same, "reference_runs=2"), tmp_path / "same", same)
    apart = run(compose_cfg(*same[:-1], "filter_seed=2", "reference_runs=2"),
                tmp_path / "apart", same)
    assert apart["msd_pose_post_m2"] is not None


def test_reference_distances_are_zero_against_itself_and_measure_offsets():
    from hybridslam.reference import reference_distances

    pose = np.zeros((4, 3))
    ids, lm = np.array([0, 1, 2]), np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    d = reference_distances(pose, ids, lm, pose, ids, lm)
    assert d["rmse_pose_ref_m"] == 0.0 and d["rmse_landmarks_ref_m"] == 0.0
    shifted = pose + np.array([3.0, 4.0, 1.0])
    d = reference_distances(shifted, ids[:2], lm[:2] + [0.0, 2.0], pose, ids, lm)
    assert d["rmse_pose_ref_m"] == pytest.approx(5.0)
    assert d["rmse_landmarks_ref_m"] == pytest.approx(2.0) and d["landmarks_ref_common"] == 2
    assert reference_distances(pose, ids, lm, pose, ids, lm, True)["rmse_landmarks_ref_m"] is None



def _settings(*over):
    return build_settings(compose_cfg(*over), list(over))


def test_forest_draws_are_replicates_of_one_condition_and_navigation_keys_hold_the_planner():
    nav = ("world=forest", "task=navigate", "sim.steer_by=estimate")
    a, b = _settings(*nav, "seed=1", "world.seed=1"), _settings(*nav, "seed=2", "world.seed=2")
    assert not np.array_equal(a.world.landmarks, b.world.landmarks)
    # another draw of the same kind of forest: the same condition, another set-up
    assert condition_key(a) == condition_key(b)
    assert simulation_key(a) != simulation_key(b)
    # another kind of forest, planner or task is another condition and set-up
    for other in (("world.n_trees=40",), ("planner=prmstar",), ("task.claim_radius=0.3",),
                  ("world.landmark_radius=0.5",), ("world.loops=2",)):
        c = _settings(*nav, "seed=1", "world.seed=1", *other)
        assert condition_key(c) != condition_key(a), other
        assert simulation_key(c) != simulation_key(a), other
    # the connectivity grid is part of the kind (it decides which draws are accepted)
    assert condition_key(_settings(*nav, "seed=1", "world.seed=1", "world.cell=0.2")) \
        != condition_key(a)
    # a fixed world keeps its landmarks in the condition
    w1, w2 = _settings("world=webmap", "seed=1"), _settings("world=webmap", "seed=2")
    assert condition_key(w1) == condition_key(w2)
    assert condition_key(w1) != condition_key(_settings("world=simple", "seed=1"))


@pytest.mark.parametrize("other", ["world.loops=2", "world.landmark_radius=0.6",
                                   "world.landmark_height=3.0", "world.start_pose=[5.0,5.0,1.0]",
                                   "+world.waypoints=[[0,0],[50,0],[50,50]]"])
def test_a_random_worlds_condition_holds_the_keys_no_draw_decides(other):
    # a sweep world.landmark_radius=0.3,0.6 of random worlds is two conditions, never one mean
    base = ("world=random", "world.n_landmarks=40")
    a, b = _settings(*base, "seed=1"), _settings(*base, "seed=1", other)
    assert simulation_key(a) != simulation_key(b) and condition_key(a) != condition_key(b)
    # while another draw of either is a replicate of it
    assert condition_key(b) == condition_key(_settings(*base, "seed=2", other))
    assert condition_key(a) == condition_key(_settings(*base, "seed=2"))


@pytest.mark.sim
def test_a_cache_hit_keeps_the_fault_report(tmp_path):
    over = ["world=simple", "faults=clutter", "variant=dead_reckoning", "cache=true",
            f"cache_dir={tmp_path / 'cache'}", "plots=false", "progress=false"]
    miss = run(compose_cfg(*over), tmp_path / "miss", over)
    hit = run(compose_cfg(*over), tmp_path / "hit", over)
    assert miss["cache"] == "miss" and hit["cache"] == "hit"
    assert miss["faults"]["clutter_added"] > 0 and hit["faults"] == miss["faults"]
