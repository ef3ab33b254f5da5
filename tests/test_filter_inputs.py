"""The filters' own API checks its inputs, and bridged odometry steps carry a larger covariance
(issue 9, sections 1 and 4): ``FastSLAM.predict(..., cov_scale)``, the baselines' factor from
``meta["odometry_cov_scale"]``, non-finite input named, the empty block, stage mappings."""

from __future__ import annotations

import numpy as np
import pytest
from test_episode import _fields

from hybridslam.baselines.dead_reckoning import dead_reckoning
from hybridslam.config import FilterConfig
from hybridslam.episode import Episode, load_episode, save_episode
from hybridslam.errors import ConfigError, InputError
from hybridslam.fastslam import FastSLAM
from hybridslam.readings import episode_cov_scale
from hybridslam.runner import OnlineRun, run_filter
from hybridslam.soft.ga import GAStage
from hybridslam.variants import run_variant

ODO = np.diag([0.05**2, 0.02**2])
OBS = np.diag([0.1**2, 0.01**2])


def _filter(proposal, m=50, seed=0):
    cfg = FilterConfig(proposal=proposal, particles=m)
    return FastSLAM(cfg, np.zeros(3), ODO, OBS, np.random.default_rng(seed))


def _block(b=6):
    return np.tile([[1.0, 0.2]], (b, 1)), np.full(b, 0.1)


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_no_factor_and_unit_factors_are_the_same_run_bit_for_bit(proposal):
    odo, dt = _block()
    a, b = _filter(proposal), _filter(proposal)
    pa = a.predict(odo, dt)
    pb = b.predict(odo, dt, np.ones(len(dt)))
    np.testing.assert_array_equal(pa, pb)
    if proposal == "fastslam2":
        np.testing.assert_array_equal(a.particles.pose_covs, b.particles.pose_covs)


def test_fastslam1_factor_scales_the_noise_by_its_square_root():
    odo, dt = _block(1)
    scaled, nominal4 = _filter("fastslam1"), _filter("fastslam1")
    nominal4.proposal.odometry_cov = 4 * ODO
    nominal4.proposal._chol = np.linalg.cholesky(4 * ODO)
    np.testing.assert_allclose(scaled.predict(odo, dt, [4.0]), nominal4.predict(odo, dt),
                               rtol=1e-12, atol=1e-15)
    # and differs from the unscaled draw
    assert not np.allclose(_filter("fastslam1").predict(odo, dt), nominal4.predict(odo, dt))


def test_fastslam2_factor_scales_the_covariance_growth():
    odo, dt = _block(3)
    f = _filter("fastslam2")
    covs = f.predict(odo, dt, [1.0, 3.0, 1.0])
    g = _filter("fastslam2")
    g.predict(odo[:1], dt[:1])
    g.proposal.odometry_cov = 3 * ODO
    g.predict(odo[1:2], dt[1:2])
    g.proposal.odometry_cov = ODO
    g.predict(odo[2:], dt[2:])
    np.testing.assert_allclose(f.particles.pose_covs, g.particles.pose_covs, rtol=1e-12)
    assert covs.shape == (3, 50, 3)


def _bridged_episode(tmp_path):
    kw = _fields()
    kw["odometry"][[3, 4, 5], 0] = np.nan
    path = tmp_path / "dirty.npz"
    np.savez(path, **kw)
    return load_episode(path, invalid_readings="drop")


def test_bridged_steps_reach_every_estimator(tmp_path):
    ep = _bridged_episode(tmp_path)
    scale = episode_cov_scale(ep)
    np.testing.assert_array_equal(scale[2:7], [1, 2, 3, 4, 1])
    clean = Episode(**{**ep.arrays()}, meta={})
    assert episode_cov_scale(clean) is None
    # dead reckoning: the variance grows faster through the bridge
    p_b = dead_reckoning(ep.initial_pose, ep.odometry, ep.control_dt, ODO, None, scale)[1]
    p_n = dead_reckoning(ep.initial_pose, ep.odometry, ep.control_dt, ODO)[1]
    assert np.all(np.trace(p_b[5:], axis1=1, axis2=2) > np.trace(p_n[5:], axis1=1, axis2=2))
    np.testing.assert_array_equal(p_b[:3], p_n[:3])
    for spec in ({"proposal": "fastslam1", "particles": 10},
                 {"proposal": "fastslam2", "particles": 10},
                 {"kind": "dead_reckoning"}, {"kind": "ekf_slam"}):
        with_scale = run_variant(ep, spec, seed=1)
        without = run_variant(clean, spec, seed=1)
        assert np.all(np.isfinite(with_scale.pose_mean))
        assert np.all(np.isfinite(with_scale.pose_cov))
        assert not np.array_equal(with_scale.pose_cov, without.pose_cov), spec


def test_a_rewritten_clean_episode_keeps_its_factors(tmp_path):
    ep = _bridged_episode(tmp_path)
    save_episode(ep, tmp_path / "again.npz")
    again = load_episode(tmp_path / "again.npz", invalid_readings="drop")
    assert again.meta["invalid_readings"]["odometry_bridged"] == 3
    np.testing.assert_array_equal(episode_cov_scale(again), episode_cov_scale(ep))


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_non_finite_input_is_named(proposal):
    f = _filter(proposal, 5)
    odo, dt = _block(4)
    odo[2, 1] = np.nan
    with pytest.raises(InputError, match=r"FastSLAM.predict: odometry .* row 2 is \[1.0, nan\]"):
        f.predict(odo, dt)
    with pytest.raises(InputError, match=r"FastSLAM.predict: dt .* row 0"):
        f.predict(odo[:1] * 0, [np.inf])
    with pytest.raises(InputError, match="dt must be >= 0"):
        f.predict(odo[:1] * 0, [-1.0])
    with pytest.raises(InputError, match="cov_scale"):
        f.predict(odo[:1] * 0, [0.1], [0.0])
    with pytest.raises(InputError, match=r"FastSLAM.update: z .* row 1"):
        f.update([[5.0, 0.1], [np.inf, 0.0]], [1, 2])
    with pytest.raises(InputError, match="ids must be 2 integers"):
        f.update([[5.0, 0.1], [6.0, 0.0]], [1])
    with pytest.raises(InputError, match="FastSLAM.update_unknown: z"):
        f.update_unknown([[np.nan, 0.1]])
    # nothing was changed by the refused calls
    assert np.all(np.isfinite(f.particles.poses))


def test_empty_block_is_a_no_op():
    f = _filter("fastslam1", 7)
    before = f.particles.poses.copy()
    path = f.predict(np.zeros((0, 2)), np.zeros(0))
    assert path.shape == (0, 7, 3)
    np.testing.assert_array_equal(f.particles.poses, before)


def test_online_step_rejects_non_finite_input():
    run = OnlineRun(FilterConfig(particles=5), np.zeros(3), ODO, OBS, seed=0)
    with pytest.raises(InputError, match=r"OnlineRun.step: odometry_row .* \[nan, 0.0\]"):
        run.step([np.nan, 0.0], 0.1)
    with pytest.raises(InputError, match="OnlineRun.step: dt"):
        run.step([1.0, 0.0], np.nan)
    with pytest.raises(InputError, match="OnlineRun.step: z"):
        run.step([1.0, 0.0], 0.1, z=[[np.nan, 0.0]], ids=[0], step_index=0)
    run.step([1.0, 0.0], 0.1, z=[[5.0, 0.0]], ids=[0], step_index=0)
    assert np.all(np.isfinite(run.pose_estimate()))


def test_stage_mappings_build_or_raise_config_error():
    cfg = FilterConfig(stages=[{"kind": "ga"}])
    assert isinstance(cfg.stages[0], GAStage)
    for bad in ([{"kind": "nope"}], ["ga"], [{"kind": "ga", "foo": 1}], {"kind": "ga"}, [1],
                "ga", [{}], None, [{"kind": "ga", "placement": "x"}]):
        with pytest.raises(ConfigError):
            FilterConfig(stages=bad)


def test_initial_pose_std_is_checked():
    for bad in ([0.1, 0.1], [-1, 0, 0], [np.nan, 0, 0], "abc", [1e9, 0, 0]):
        with pytest.raises(ConfigError, match="initial_pose_std"):
            FilterConfig(initial_pose_std=bad)


def test_run_filter_on_a_bridged_episode_is_finite(tmp_path):
    ep = _bridged_episode(tmp_path)
    res = run_filter(ep, FilterConfig(particles=8), seed=0)
    assert np.all(np.isfinite(res.pose_mean))


def test_dataset_loader_applies_the_invalid_readings_policy(tmp_path):
    from hybridslam.datasets.victoria_park import load_victoria_park
    from hybridslam.readings import InvalidReadingError

    path = tmp_path / "vp.txt"
    path.write_text("LANDMARK 0 9 3.0 4.0 0.4 0 0.4\n"
                    "ODOMETRY 0 1 1.0 0.0 0.1 0.0001 0 0 4e-06 0 4e-06\n"
                    "ODOMETRY 1 2 1e5 0.0 0.0 0.0001 0 0 4e-06 0 4e-06\n"  # beyond 1e3 m/s
                    "LANDMARK 2 9 1.0 -1.0 0.4 0 0.4\n"
                    "ODOMETRY 2 3 1.0 0.0 0.1 0.0001 0 0 4e-06 0 4e-06\n")
    with pytest.raises(InvalidReadingError, match="odometry"):
        load_victoria_park(path)
    ep = load_victoria_park(path, invalid_readings="drop")
    assert ep.meta["invalid_readings"]["odometry_bridged"] == 1
    assert episode_cov_scale(ep).max() == 2.0
    assert np.all(np.abs(ep.odometry[:, 0]) < 10)
