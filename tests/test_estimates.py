"""Point estimates of a particle set: weighted pose mean and covariance, weighted and best maps."""

from __future__ import annotations

import numpy as np
import pytest

from hybridslam.estimates import map_estimate, pose_estimate


def test_pose_estimate_mean_and_covariance():
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.normal(3, 0.5, 400), rng.normal(-1, 0.2, 400),
                             rng.normal(0.4, 0.05, 400)])
    w = rng.uniform(0.5, 1.5, 400)
    w /= w.sum()
    mean, cov = pose_estimate(poses, w)
    np.testing.assert_allclose(mean[:2], w @ poses[:, :2], rtol=1e-12)
    # away from the wrap the circular mean is close to the arithmetic one
    assert mean[2] == pytest.approx(w @ poses[:, 2], abs=1e-3)
    np.testing.assert_allclose(cov, np.cov(poses.T, aweights=w, bias=True), rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(cov, cov.T)


def test_pose_estimate_across_the_heading_wrap():
    poses = np.array([[0.0, 0.0, np.pi - 0.1], [2.0, 0.0, -np.pi + 0.1]])
    w = np.array([0.5, 0.5])
    mean, cov = pose_estimate(poses, w)
    assert abs(abs(mean[2]) - np.pi) < 1e-12  # heading pi, not 0
    assert cov[2, 2] == pytest.approx(0.01, rel=1e-9)  # spread of +-0.1 rad, not +-(pi - 0.1)
    assert cov[0, 0] == pytest.approx(1.0)
    assert cov[0, 2] == pytest.approx(0.1, rel=1e-9)  # x and heading grow together


def test_pose_estimate_adds_particle_covariances():
    poses = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    pc = np.array([np.diag([1.0, 2.0, 3.0]), np.diag([3.0, 2.0, 1.0])])
    mean, cov = pose_estimate(poses, np.array([0.25, 0.75]), pc)
    np.testing.assert_allclose(cov, np.diag([2.5, 2.0, 1.5]))
    np.testing.assert_allclose(mean, [1.0, 0.0, 0.0])


def test_pose_estimate_batched_over_a_path():
    rng = np.random.default_rng(1)
    path = rng.normal(size=(5, 20, 3))
    w = rng.dirichlet(np.ones(20))
    mean, cov = pose_estimate(path, w)
    assert mean.shape == (5, 3) and cov.shape == (5, 3, 3)
    for b in range(5):
        m, c = pose_estimate(path[b], w)
        np.testing.assert_allclose(mean[b], m, rtol=1e-12)
        np.testing.assert_allclose(cov[b], c, rtol=1e-10, atol=1e-14)


def _hand_built():
    """Three particles, four slots. Slot 3 is known only to particle 2 (weight 0.2)."""
    means = np.zeros((3, 4, 2))
    covs = np.broadcast_to(np.eye(2), (3, 4, 2, 2)).copy()
    known = np.zeros((3, 4), dtype=bool)
    means[:, 0] = [[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]]
    covs[:, 0] = [np.eye(2) * 0.1, np.eye(2) * 0.2, np.eye(2) * 0.3]
    known[:, 0] = True
    means[:, 1] = [[5.0, 5.0], [7.0, 5.0], [99.0, 99.0]]  # particle 2 does not know slot 1
    known[:2, 1] = True
    means[2, 3] = [-4.0, 4.0]
    known[2, 3] = True
    weights = np.array([0.5, 0.3, 0.2])
    return means, covs, known, weights


def test_map_estimate_weighted():
    means, covs, known, w = _hand_built()
    slots, mu, cov = map_estimate(means, covs, known, w, "weighted")
    # slot 2 is known to no one, slot 3 to a minority of the weight (0.2)
    np.testing.assert_array_equal(slots, [0, 1])
    np.testing.assert_allclose(mu[0], [0.3, 0.4])
    # moment matching: sum w (P_m + d d^T)
    d = means[:, 0] - mu[0]
    want0 = sum(w[m] * (covs[m, 0] + np.outer(d[m], d[m])) for m in range(3))
    np.testing.assert_allclose(cov[0], want0)
    # slot 1: renormalised over the particles that know it (0.5, 0.3 -> 5/8, 3/8)
    np.testing.assert_allclose(mu[1], [5.0 * 5 / 8 + 7.0 * 3 / 8, 5.0])
    assert cov[1][0, 0] == pytest.approx(1.0 + (5 / 8) * (3 / 8) * 4.0)
    assert 99.0 not in mu  # a slot's content where it is not known never enters


def test_map_estimate_best():
    means, covs, known, w = _hand_built()
    slots, mu, cov = map_estimate(means, covs, known, w, "best")
    np.testing.assert_array_equal(slots, [0, 1])
    np.testing.assert_array_equal(mu, means[0, [0, 1]])
    np.testing.assert_array_equal(cov, covs[0, [0, 1]])
    w2 = np.array([0.1, 0.2, 0.7])
    slots, mu, _ = map_estimate(means, covs, known, w2, "best")
    np.testing.assert_array_equal(slots, [0, 3])  # particle 2's own map
    np.testing.assert_array_equal(mu, [[0.0, 2.0], [-4.0, 4.0]])
    # the weighted map now includes slot 3 (0.7 of the weight knows it), not slot 1 (0.3)
    slots, mu, _ = map_estimate(means, covs, known, w2, "weighted")
    np.testing.assert_array_equal(slots, [0, 3])
    np.testing.assert_allclose(mu[1], [-4.0, 4.0])


def test_map_estimate_returns_copies():
    means, covs, known, w = _hand_built()
    _, mu, cov = map_estimate(means, covs, known, w, "best")
    mu[:] = -1.0
    cov[:] = -1.0
    assert means[0, 0, 0] == 0.0 and covs[0, 0, 0, 0] == 0.1


def test_map_estimate_empty_map():
    means = np.zeros((4, 3, 2))
    covs = np.broadcast_to(np.eye(2), (4, 3, 2, 2)).copy()
    known = np.zeros((4, 3), dtype=bool)
    for mode in ("weighted", "best"):
        slots, mu, cov = map_estimate(means, covs, known, np.full(4, 0.25), mode)
        assert slots.shape == (0,) and mu.shape == (0, 2) and cov.shape == (0, 2, 2)


def test_pose_estimate_over_many_slices_against_extended_precision():
    # the second moments are summed over slices of estimates.SLICE particles: the result is
    # the mixture covariance to round-off (against long-double sums)
    from hybridslam.angles import wrap_angle
    from hybridslam.estimates import SLICE

    rng = np.random.default_rng(4)
    m = 5 * SLICE + 17
    poses = rng.normal(size=(3, m, 3)) * [2.0, 1.0, 0.8] + [10.0, -4.0, 3.0]
    w = rng.dirichlet(np.ones(m))
    mean, cov = pose_estimate(poses, w)
    for b in range(3):
        p = poses[b].astype(np.longdouble)
        wl = w.astype(np.longdouble)
        mx, my = (wl * p[:, 0]).sum(), (wl * p[:, 1]).sum()
        mt = np.arctan2(float((wl * np.sin(p[:, 2])).sum()), float((wl * np.cos(p[:, 2])).sum()))
        d = np.stack([p[:, 0] - mx, p[:, 1] - my,
                      wrap_angle(poses[b, :, 2] - mt).astype(np.longdouble)], axis=1)
        ref = np.einsum("m,mi,mj->ij", wl, d, d).astype(float)
        np.testing.assert_allclose(mean[b], [float(mx), float(my), mt], rtol=1e-13)
        np.testing.assert_allclose(cov[b], ref, rtol=1e-11, atol=1e-14)


def test_pose_estimate_refuses_no_particles_and_accepts_no_sets():
    with pytest.raises(ValueError, match="no particles"):
        pose_estimate(np.zeros((4, 0, 3)), np.zeros(0))
    with pytest.raises(ValueError, match="weights of shape"):
        pose_estimate(np.zeros((5, 3)), np.ones(4) / 4)
    mean, cov = pose_estimate(np.zeros((0, 5, 3)), np.ones(5) / 5)
    assert mean.shape == (0, 3) and cov.shape == (0, 3, 3)


def test_the_slice_length_is_read_at_every_call(monkeypatch):
    # the kernel takes it as an argument: a compiled-in global would drop the particles
    # beyond the first slices once SLICE is raised
    from hybridslam import estimates

    rng = np.random.default_rng(5)
    poses = rng.normal(size=(3077, 3))
    w = np.full(3077, 1 / 3077)
    _, before = pose_estimate(poses, w)
    monkeypatch.setattr(estimates, "SLICE", 4096)
    _, after = pose_estimate(poses, w)
    np.testing.assert_allclose(after, before, rtol=1e-12)
