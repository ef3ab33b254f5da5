"""Unknown data association: the pure rules, the particle bookkeeping, and whole runs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2, multivariate_normal

from hybridslam.association import (
    AssociationOptions,
    UnknownAssociation,
    allocate_slots,
    association_options,
    compatibility,
    greedy_assign,
    in_view,
    new_landmark_log_likelihood,
    range_candidates,
)
from hybridslam.config import FilterConfig
from hybridslam.episode import Episode
from hybridslam.errors import ConfigError
from hybridslam.evaluation import evaluate
from hybridslam.fastslam import FastSLAM
from hybridslam.gaussian import sandwich
from hybridslam.models.observation import innovation, observation_jacobians, predict_observation
from hybridslam.particles import ParticleSet
from hybridslam.runner import run_filter
from hybridslam.synthetic import simulate_episode

OBS_COV = np.diag([0.1**2, np.deg2rad(1.0) ** 2])


# --- pure functions -------------------------------------------------------------------------
def test_options_thresholds_and_errors():
    o = AssociationOptions(gate_probability=0.95, new_landmark_probability=0.999)
    assert o.gate_d2 == pytest.approx(chi2.ppf(0.95, 2))
    assert o.new_landmark_d2 == pytest.approx(-2 * np.log(0.001))  # chi2(2) is exponential
    with pytest.raises(ConfigError, match="gate_probabilty"):
        association_options({"gate_probabilty": 0.9})
    with pytest.raises(ConfigError, match="new_landmark_probability"):
        association_options({"gate_probability": 0.99, "new_landmark_probability": 0.9})
    with pytest.raises(ConfigError, match="max_misses"):
        association_options({"max_misses": 0})
    with pytest.raises(ConfigError, match="sensor_fov"):
        association_options({"sensor_fov": -1.0})


def test_compatibility_matches_a_direct_computation_and_masks_unknown_slots():
    rng = np.random.default_rng(0)
    poses = np.array([[0.0, 0.0, 0.3], [1.0, -1.0, -2.0]])
    means = rng.uniform(-5, 5, (2, 3, 2))
    covs = np.broadcast_to(np.diag([0.04, 0.09]), (2, 3, 2, 2)).copy()
    known = np.array([[True, True, False], [True, False, True]])
    pose_covs = np.broadcast_to(np.diag([0.01, 0.02, 0.003]), (2, 3, 3)).copy()
    z = np.array([[3.0, 0.5], [2.0, -3.1]])
    d2, ll = compatibility(poses, z, means, covs, known, OBS_COV, pose_covs)
    assert d2.shape == ll.shape == (2, 2, 3)
    assert np.all(np.isinf(d2[~np.broadcast_to(known[:, None], d2.shape)]))
    for m, j, n in [(0, 0, 1), (1, 1, 2), (1, 0, 0)]:
        Hx, Hm = observation_jacobians(poses[m], means[m, n])
        S = sandwich(Hm, covs[m, n]) + sandwich(Hx, pose_covs[m]) + OBS_COV
        nu = innovation(z[j], predict_observation(poses[m], means[m, n]))
        assert d2[m, j, n] == pytest.approx(nu @ np.linalg.solve(S, nu))
        assert ll[m, j, n] == pytest.approx(multivariate_normal(np.zeros(2), S).logpdf(nu))


def test_range_pregate_keeps_every_pair_the_gates_could_accept():
    # random dense maps, poses near them, pose uncertainty: every (particle, obs, landmark)
    # with d2 <= the threshold over the full map is among the pre-gate's candidates, and the
    # greedy assignment over candidates equals the one over all slots
    rng = np.random.default_rng(3)
    m, n, j = 40, 300, 12
    poses = np.column_stack([rng.uniform(-5, 5, (m, 2)), rng.uniform(-np.pi, np.pi, m)])
    means = rng.uniform(-30, 30, (m, n, 2))
    covs = np.broadcast_to(np.diag([0.3, 0.5]), (m, n, 2, 2)) * rng.uniform(0.1, 3, (m, n, 1, 1))
    known = rng.random((m, n)) < 0.8
    pose_covs = np.broadcast_to(np.diag([0.05, 0.05, 0.01]), (m, 3, 3)).copy()
    # observations of landmarks of particle 0, with noise, plus clutter
    pick = rng.choice(np.flatnonzero(known[0]), j, replace=False)
    z = predict_observation(poses[0], means[0, pick]) + rng.normal(0, [0.3, 0.05], (j, 2))
    z[: j // 3] = np.column_stack([rng.uniform(1, 20, j // 3), rng.uniform(-3, 3, j // 3)])
    big_cov = OBS_COV * 100
    d2_max = chi2.ppf(0.9999, 2)
    for pc in (None, pose_covs):
        d2, ll = compatibility(poses, z, means, covs, known, big_cov, pc)
        cand, valid = range_candidates(poses, z, means, covs, known, big_cov, d2_max, pc)
        assert cand.shape[1] < n  # it prunes
        hit = np.zeros((m, n), dtype=bool)
        hit[np.nonzero(valid)[0], cand[valid]] = True
        need = (d2 <= d2_max).any(axis=1)
        assert need.any() and not (need & ~hit).any()
        full = greedy_assign(ll, d2 <= chi2.ppf(0.99, 2))
        rows = np.arange(m)[:, None]
        d2c, llc = compatibility(poses, z, means[rows, cand], covs[rows, cand], valid,
                                 big_cov, pc)
        local = greedy_assign(llc, d2c <= chi2.ppf(0.99, 2))
        mapped = np.where(local >= 0, np.take_along_axis(cand, np.maximum(local, 0), 1), -1)
        assert (full >= 0).any()
        np.testing.assert_array_equal(mapped, full)
        least_full = d2.min(axis=2) > d2_max
        np.testing.assert_array_equal(least_full, d2c.min(axis=2) > d2_max)


def test_greedy_takes_pairs_by_likelihood_one_per_landmark_and_per_particle():
    ll = np.array(
        [
            # particle 0: both observations prefer landmark 0; obs 1 wins it, obs 0 gets 1
            [[-1.0, -3.0, -9.0], [-0.5, -8.0, -9.0]],
            # particle 1: only obs 0 is gated anywhere
            [[-2.0, -1.0, -4.0], [-0.1, -0.2, -0.3]],
        ]
    )
    gated = np.ones_like(ll, dtype=bool)
    gated[1, 1] = False
    gated[0, 0, 1] = True
    out = greedy_assign(ll, gated)
    np.testing.assert_array_equal(out, [[1, 0], [1, -1]])
    # nothing gated: nothing assigned; no landmarks at all: the same
    np.testing.assert_array_equal(greedy_assign(ll, np.zeros_like(gated)), -np.ones((2, 2)))
    np.testing.assert_array_equal(greedy_assign(np.zeros((2, 2, 0)), np.zeros((2, 2, 0), bool)),
                                  -np.ones((2, 2)))


def test_allocate_slots_takes_the_lowest_free_slots_of_each_particle():
    known = np.array([[True, False, True, False, False], [False, False, True, True, True]])
    new = np.array([[True, False, True], [False, True, True]])
    np.testing.assert_array_equal(allocate_slots(known, new), [[1, 0, 3], [0, 0, 1]])
    with pytest.raises(ConfigError, match="free slots"):
        allocate_slots(np.ones((1, 2), bool), np.array([[True]]))


def test_in_view_uses_range_and_half_field_of_view():
    poses = np.array([[0.0, 0.0, 0.0]])
    means = np.array([[[5.0, 0.0], [5.0, 5.0], [20.0, 0.0], [-5.0, 0.0]]])
    known = np.array([[True, True, True, False]])
    np.testing.assert_array_equal(in_view(poses, means, known, 10.0, np.pi / 3),
                                  [[True, True, False, False]])
    np.testing.assert_array_equal(in_view(poses, means, known, 10.0, np.pi / 8),
                                  [[True, False, False, False]])


def test_new_landmark_weight_is_the_density_at_the_threshold():
    d2 = chi2.ppf(0.9999, 2)
    nu = np.array([np.sqrt(d2 * OBS_COV[0, 0]), 0.0])  # at Mahalanobis distance sqrt(d2)
    expected = multivariate_normal(np.zeros(2), OBS_COV).logpdf(nu)
    assert new_landmark_log_likelihood(OBS_COV, d2) == pytest.approx(expected)


# --- bookkeeping ----------------------------------------------------------------------------
def test_take_copies_the_association_arrays():
    p = ParticleSet.at_pose([0, 0, 0], 3, capacity=2)
    p.ensure_association_arrays()
    p.hits[:] = [[1, 0], [2, 0], [3, 0]]
    q = p.take([2, 2, 0])
    q.hits[0, 0] = 99
    q.misses[1, 1] = 5
    np.testing.assert_array_equal(q.hits[:, 0], [99, 3, 1])
    assert p.hits[2, 0] == 3 and p.misses.sum() == 0
    np.testing.assert_array_equal(q.lineage, [2, 2, 0])
    p.ensure_capacity(5)
    assert p.hits.shape == p.misses.shape == (3, 5) and p.hits[1, 0] == 2


def _filter(proposal="fastslam1", particles=5, **options):
    config = FilterConfig(proposal=proposal, particles=particles, association="unknown",
                          association_options=options)
    odo_cov = np.diag([0.01**2, 0.001**2])
    return FastSLAM(config, [0.0, 0.0, 0.0], odo_cov, OBS_COV, np.random.default_rng(0))


def test_a_scan_starts_landmarks_then_associates_ignores_and_never_doubles():
    f = _filter()
    f.predict(np.array([[1.0, 0.0]]), np.array([0.1]))
    z0 = np.array([[5.0, 0.5], [8.0, -0.4]])
    f.update_unknown(z0)
    p = f.particles
    assert p.known.sum(axis=1).tolist() == [2] * 5
    cov_before = p.covs[:, :2].copy()
    # the same two landmarks again, a third observation of landmark 0 in the same scan
    # (taken by the better one: the other is ignored, not a new landmark), and a far one
    z1 = np.array([[5.0, 0.5], [8.0, -0.4], [5.05, 0.5], [20.0, 2.0]])
    f.update_unknown(z1)
    p = f.particles
    assert p.known.sum(axis=1).tolist() == [3] * 5
    assert f.associator.counts == {"new": 2 * 5 + 5, "assigned": 2 * 5, "ignored": 5, "pruned": 0}
    # updated, not restarted: the covariance shrank
    assert np.all(np.linalg.det(p.covs[:, :2]) < 0.6 * np.linalg.det(cov_before))
    np.testing.assert_array_equal(p.hits[:, :3], [[2, 2, 1]] * 5)
    # between the gate and the new-landmark threshold: ignored
    gate, new = AssociationOptions().gate_d2, AssociationOptions().new_landmark_d2
    S = f.particles.covs[0, 0]
    Hx, Hm = observation_jacobians(f.particles.poses[0], f.particles.means[0, 0])
    S_z = sandwich(Hm, S) + OBS_COV
    d = np.sqrt(0.5 * (gate + new) * S_z[1, 1])  # a bearing offset between the thresholds
    zp = predict_observation(f.particles.poses[0], f.particles.means[0, 0])
    f2 = _filter(particles=1)
    f2.particles, f2.associator = f.particles.take([0]), None
    f2.update_unknown(np.array([[zp[0], zp[1] + d]]))
    assert f2.associator.counts["ignored"] == 1 and f2.particles.known.sum() == 3


def test_a_landmark_seen_once_and_never_again_is_pruned():
    f = _filter(max_misses=3, sensor_range=10.0, sensor_fov=np.pi)
    f.predict(np.array([[1.0, 0.0]]), np.array([0.1]))
    f.update_unknown(np.array([[5.0, 0.2], [6.0, -0.3]]))  # landmark A and a ghost
    for _ in range(3):
        f.predict(np.array([[0.0, 0.0]]), np.array([0.1]))
        f.update_unknown(np.array([[5.0, 0.2]]))  # A again; the ghost is in view but unseen
    p = f.particles
    assert p.known.sum(axis=1).tolist() == [1] * 5
    assert f.associator.counts["pruned"] == 5
    # a confirmed landmark is never pruned; pruning can be switched off
    for _ in range(6):
        f.update_unknown(np.array([[6.0, -0.3]]))
    assert f.particles.known.sum(axis=1).tolist() == [2] * 5
    g = _filter(prune=False)
    g.update_unknown(np.array([[5.0, 0.2], [6.0, -0.3]]))
    for _ in range(6):
        g.update_unknown(np.array([[5.0, 0.2]]))
    assert g.particles.known.sum(axis=1).tolist() == [2] * 5


def test_statistics_follow_the_definition():
    """Scan 1 starts slots 0 and 1; scan 2 assigns 0, 1 (the second observation of true
    landmark 7 lands on slot 1) and ignores one; scan 3 restarts slot 1 (pruned and reused)."""
    ua = UnknownAssociation(AssociationOptions())
    one = np.zeros(1, dtype=np.int64)
    ua.records = [
        (np.array([[0, 1]]), np.array([[True, True]]), np.array([[True, True]]), one),
        (np.array([[0, 1, 0]]), np.array([[True, True, False]]), np.array([[False] * 3]), one),
        (np.array([[1]]), np.array([[True]]), np.array([[True]]), one),
    ]
    rows = [np.array([0, 1]), np.array([2, 3, 4]), np.array([5])]
    true_id = np.array([7, 8, 7, 7, 9, 7])
    out = ua.statistics(0, rows, true_id, np.array([True, True]))
    # instances: slot 0 {7, 7}, slot 1 first {8, 7} (majority 8 by first count), slot 1 {7}
    assert out["association_error_rate"] == pytest.approx(1 / 5)
    assert out["association_ignored_rate"] == pytest.approx(1 / 6)
    assert out["landmarks_duplicated"] == 1  # slots 0 and 1 both hold true landmark 7


# --- whole runs -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def grid_episode():
    """25 landmarks 10 m apart, one loop at 3 m/s, ids hidden (obs_true_id kept)."""
    rng = np.random.default_rng(4)
    g = np.arange(-20.0, 21.0, 10.0)
    landmarks = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + rng.normal(0, 1.0, (25, 2))
    waypoints = np.array([[12.0, -12.0], [12.0, 12.0], [-12.0, 12.0], [-12.0, -12.0]])
    ep = simulate_episode(landmarks, waypoints, rng, loops=1, max_range=15.0,
                          odometry_std=(0.1, np.deg2rad(1.0)), initial_pose=(-12.0, -12.0, 0.0))
    kw = ep.arrays()
    kw["obs_id"] = np.full(ep.n_observations, -1)
    return Episode(**kw, meta=ep.meta)


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_unknown_association_maps_each_landmark_once(grid_episode, proposal):
    ep = grid_episode
    config = FilterConfig(proposal=proposal, particles=30, association="unknown")
    result = run_filter(ep, config, seed=1)
    m = evaluate(result, ep)
    seen = len(np.unique(ep.obs_true_id))
    assert result.extras["ids_are_slots"] is True
    assert m["landmarks_matched"] == seen
    assert m["landmarks_spurious"] == 0 and m["landmarks_duplicated"] == 0
    assert m["association_error_rate"] < 0.01
    assert m["rmse_landmarks_m"] < 0.5
    # the same run with the ids known maps the same landmarks as well
    known = run_filter(ep.__class__(**{**ep.arrays(), "obs_id": ep.obs_true_id}),
                       FilterConfig(proposal=proposal, particles=30), seed=1)
    assert m["rmse_pose_m"] < 2.0 * evaluate(known, ep)["rmse_pose_m"] + 0.1


def test_association_in_the_id_path_is_not_used(grid_episode):
    """With association=unknown the ids are never read: shuffled ids give the same run."""
    ep = grid_episode
    kw = ep.arrays()
    kw["obs_id"] = np.random.default_rng(0).integers(0, 5, ep.n_observations)
    shuffled = Episode(**kw)
    config = FilterConfig(particles=10, association="unknown")
    a, b = run_filter(ep, config, seed=2), run_filter(shuffled, config, seed=2)
    np.testing.assert_array_equal(a.pose_mean, b.pose_mean)
    np.testing.assert_array_equal(a.landmark_mean, b.landmark_mean)
