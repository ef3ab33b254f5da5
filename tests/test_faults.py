"""Injected faults (issue 9, section 5): off by default and then bit for bit the old episode;
on the pybullet robot every variant keeps running, the metrics record the damage, and with
unknown association the gate keeps most clutter out of the map's landmarks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from hybridslam.config import FilterConfig
from hybridslam.errors import ConfigError
from hybridslam.evaluation import evaluate
from hybridslam.runner import OnlineRun
from hybridslam.variants import run_variant
from testbed.app.config import build_settings, conf_dir, variant_spec
from testbed.app.paths import world_path
from testbed.app.run import run
from testbed.sim.faults import FaultConfig, FaultInjector
from testbed.sim.odometry import NoiseConfig
from testbed.sim.robot import RobotConfig
from testbed.sim.sensor import SensorConfig
from testbed.sim.simulate import SimConfig, simulate
from testbed.sim.worlds import load_world

pytestmark = pytest.mark.sim
VARIANT_DIR = Path(__file__).resolve().parents[1] / "conf" / "variant"
VARIANTS = {p.stem: variant_spec(p.stem) for p in sorted(VARIANT_DIR.glob("*.yaml"))}
HARSH = FaultConfig(dropout_rate_hz=0.2, dropout_s=2.0, clutter_per_scan=1.0, outlier_share=0.1,
                    slip_rate_hz=0.2, slip_s=1.0, odometry_bias_v=0.05, odometry_bias_omega=0.01,
                    kidnap_at_s=12.0, kidnap_dx=1.5, kidnap_dy=-1.0, kidnap_dtheta=0.3)


def _sim(faults=None, world="simple", association="known", seconds=40.0, seed=3):
    return simulate(load_world(world_path(world)), RobotConfig(),
                    SensorConfig(association=association),
                    NoiseConfig(), SimConfig(max_duration_s=seconds), seed, faults=faults)


@pytest.fixture(scope="module")
def clean():
    return _sim()


@pytest.fixture(scope="module")
def faulty():
    return _sim(HARSH)


def test_fault_config_checks_its_ranges():
    with pytest.raises(ConfigError, match="faults.outlier_share must be <= 1.0"):
        FaultConfig(outlier_share=2.0)
    with pytest.raises(ConfigError, match=r"faults.dropout_s must be >= 0.0 \[s\]"):
        FaultConfig(dropout_s=-1)
    assert not FaultConfig().active and FaultConfig(kidnap_at_s=0.0).active


def test_injector_scan_dropout_and_clutter():
    sensor = SensorConfig()
    inj = FaultInjector(FaultConfig(clutter_per_scan=4.0), sensor, np.arange(5), 0.025,
                        np.random.default_rng(0))
    r, b, shown, true = inj.scan(0, np.array([5.0, 7.0]), np.array([-0.2, 0.3]), np.array([1, 2]))
    assert np.all(np.diff(b) >= 0) and r.size == 2 + inj.counts["clutter_added"]
    assert np.sum(true == -1) == inj.counts["clutter_added"] > 0
    assert set(shown[true == -1]) <= set(range(5)) and np.all(r > 0)
    inj = FaultInjector(FaultConfig(dropout_rate_hz=1e9, dropout_s=1.0), sensor, np.arange(5),
                        0.025, np.random.default_rng(0))
    inj.step()
    out = inj.scan(0, np.array([5.0]), np.array([0.1]), np.array([1]))
    assert all(a.size == 0 for a in out) and inj.counts["observations_dropped"] == 1


def test_faults_off_is_the_old_episode(clean):
    again = _sim(FaultConfig())
    for name, value in clean.episode.arrays().items():
        np.testing.assert_array_equal(getattr(again.episode, name), value, err_msg=name)
    assert again.faults is None and "faults" not in again.episode.meta


def test_the_damage_is_recorded(clean, faulty):
    f = faulty.faults
    assert f["scans_dropped"] > 0 and f["observations_dropped"] > 0
    assert f["clutter_added"] > 0 and f["outliers"] > 0 and f["slip_steps"] > 0
    assert f["kidnapped_at_step"] == int(12.0 * 40) - 1
    assert faulty.episode.meta["faults"] == f
    ep = faulty.episode
    # the truth jumps at the kidnapping, the odometry does not see it
    k = f["kidnapped_at_step"]
    jump = np.hypot(*(ep.truth_pose[k, :2] - ep.truth_pose[k - 1, :2]))
    assert jump > 1.0 and np.abs(ep.odometry[k, 0]) < 5.0
    assert np.sum(ep.obs_true_id == -1) == f["clutter_added"]


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_variant_keeps_running_and_does_worse(variant, clean, faulty):
    spec = dict(VARIANTS[variant])
    if spec.get("kind") in (None, "particle_filter"):
        spec["particles"] = 20
    res_clean = run_variant(clean.episode, spec, seed=1)
    res = run_variant(faulty.episode, spec, seed=1)
    for name in ("pose_mean", "pose_cov", "landmark_mean", "landmark_cov"):
        assert np.all(np.isfinite(getattr(res, name))), name
    m_clean, m = evaluate(res_clean, clean.episode), evaluate(res, faulty.episode)
    assert np.isfinite(m["rmse_pose_m"])
    # a kidnapping nothing can observe directly, slip and bias: the path is worse
    assert m["rmse_pose_m"] > m_clean["rmse_pose_m"], (variant, m["rmse_pose_m"],
                                                       m_clean["rmse_pose_m"])


def test_the_app_writes_the_faults_into_metrics(tmp_path):
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="t"):
        overrides = ["world=simple", "faults=harsh", "variant=fastslam1", "variant.particles=10",
                     "plots=false", "progress=false", "sim.max_duration_s=20"]
        cfg = compose(config_name="config", overrides=overrides)
        replay = compose(config_name="config", overrides=["episode=x.npz", "faults=clutter"])
    metrics = run(cfg, tmp_path, overrides)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["faults"]["config"]["clutter_per_scan"] == 1.0
    assert saved["faults"]["scans_dropped"] == metrics["faults"]["scans_dropped"] > 0
    with pytest.raises(ConfigError, match="faults are injected into the simulation"):
        build_settings(replay)


def test_the_gate_rejects_most_clutter():
    """Unknown association on webmap with 3 false detections per scan: the share of clutter
    the best particle's lineage associated with an existing landmark."""
    sim = _sim(FaultConfig(clutter_per_scan=3.0), world="webmap", association="unknown",
               seconds=40.0, seed=4)
    ep = sim.episode
    floor = np.diag(np.square([0.02, 0.01])), np.diag(np.square([0.01, 0.002]))
    online = OnlineRun(FilterConfig(particles=20, association="unknown"), ep.initial_pose,
                       np.maximum(ep.odometry_cov, floor[0]),
                       np.maximum(ep.observation_cov, floor[1]), 0)
    z = np.column_stack([ep.obs_range, ep.obs_bearing])
    scans, nxt = [], 0
    for k in np.unique(ep.obs_step).tolist():
        online.advance(ep.odometry[nxt:k + 1], ep.control_dt[nxt:k + 1])
        nxt = k + 1
        rows = np.flatnonzero(ep.obs_step == k)
        online.observe(k, z[rows], ep.obs_id[rows])
        scans.append(rows)
    f = online.filter
    best = int(np.argmax(f.particles.weights()))
    associated = np.zeros(ep.n_observations, dtype=bool)
    for (_, used, new), rows in zip(f.associator.lineage_slots(best), scans, strict=True):
        associated[rows] = used & ~new
    clutter = ep.obs_true_id == -1
    assert clutter.sum() == sim.faults["clutter_added"] > 300
    rejected = 1.0 - associated[clutter].mean()
    real_kept = associated[~clutter].mean()
    print(f"clutter rejected by the gate: {rejected:.3f} of {clutter.sum()}; "
          f"real observations associated: {real_kept:.3f}")
    assert rejected > 0.9 and real_kept > 0.9


def test_a_kidnapped_robot_keeps_driving_along_its_new_heading():
    # the velocity turns with the robot: the encoders see no braking, the truth no skid
    turn = FaultConfig(kidnap_at_s=2.0, kidnap_dtheta=1.0)
    ep = _sim(turn, seconds=3.0).episode
    k = int(2.0 * 40) - 1
    v_before, v_after = ep.odometry[k - 5:k, 0].mean(), ep.odometry[k + 1:k + 8, 0].mean()
    assert v_after == pytest.approx(v_before, rel=0.05)
    step = ep.truth_pose[k + 8, :2] - ep.truth_pose[k + 2, :2]
    heading = ep.truth_pose[k + 5, 2]
    skid = np.arctan2(step[1], step[0]) - heading
    assert abs((skid + np.pi) % (2 * np.pi) - np.pi) < np.radians(3.0)
