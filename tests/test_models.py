"""Pure model functions: angle wrapping, unicycle motion, range-bearing observation, Gaussians.

Jacobians are checked against central finite differences (bearing differences wrapped, so the
check also holds where the bearing crosses +-pi); block propagation against chained single steps.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from hybridslam.angles import circular_mean, wrap_angle
from hybridslam.gaussian import (
    det2,
    inv2,
    log_gaussian,
    log_gaussian_2d,
    mahalanobis2_2d,
    sandwich,
)
from hybridslam.models.motion import (
    motion_jacobians,
    propagate,
    propagate_block,
    unicycle_step,
)
from hybridslam.models.observation import (
    innovation,
    inverse_observation,
    inverse_observation_jacobian,
    observation_jacobians,
    predict_observation,
)

HEADINGS = np.deg2rad([-179.9, -135.0, -90.0, -30.0, 0.0, 45.0, 90.0, 170.0, 179.9])
EPS = 1e-6


def _fd(fun, x, wrap_rows=(), eps=EPS):
    """Central-difference Jacobian of ``fun`` at ``x`` (n,); rows in ``wrap_rows`` are angles."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = eps
        diff = np.asarray(fun(x + dx)) - np.asarray(fun(x - dx))
        for r in wrap_rows:
            diff[r] = wrap_angle(diff[r])
        cols.append(diff / (2 * eps))
    return np.stack(cols, axis=-1)


# --- angles ---------------------------------------------------------------------------------
def _edge_angles():
    pi = np.pi
    edges = [pi, -pi, 3 * pi, -3 * pi, 2 * pi, 0.0, 1e-300, -1e-300]
    edges += [np.nextafter(pi, 0), np.nextafter(pi, 4), np.nextafter(-pi, 0)]
    edges += [np.nextafter(-pi, -4), -pi - 1e-16, -pi - 4e-16, pi - 1e-16, 1e6 + 0.3, -1e6]
    rng = np.random.default_rng(0)
    return np.concatenate([edges, rng.uniform(-50, 50, 2000), np.linspace(-7, 7, 1001)])


def test_wrap_angle_range_and_equivalence():
    a = _edge_angles()
    w = wrap_angle(a)
    assert w.shape == a.shape
    assert np.all(w >= -np.pi), a[w < -np.pi]
    assert np.all(w < np.pi), a[w >= np.pi]
    # the same direction: differs from the input by a multiple of 2 pi
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-9)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-9)
    assert wrap_angle(np.pi) == pytest.approx(-np.pi)
    assert wrap_angle(0.5) == pytest.approx(0.5)
    assert np.ndim(wrap_angle(0.5)) == 0


def test_wrap_angle_idempotent():
    w = wrap_angle(_edge_angles())
    np.testing.assert_array_equal(wrap_angle(w) >= -np.pi, True)
    np.testing.assert_allclose(wrap_angle(w), w, atol=4 * np.finfo(float).eps * np.pi)


def test_circular_mean_across_the_wrap():
    a = np.array([np.pi - 0.1, -np.pi + 0.1])
    m = circular_mean(a, np.array([0.5, 0.5]))
    assert abs(wrap_angle(m - np.pi)) < 1e-12
    m = circular_mean(a, np.array([0.75, 0.25]))
    assert wrap_angle(m - (np.pi - 0.1)) == pytest.approx(0.0, abs=0.06)
    assert m > 0


def test_circular_mean_weights_follow_the_axis():
    # 1-D weights weigh the elements along `axis`, whichever axis it is
    a = np.array([[0.1, 3.0], [0.3, -3.0]])
    w = np.array([0.9, 0.1])
    m0 = circular_mean(a, w, axis=0)
    np.testing.assert_allclose(m0, [np.arctan2(0.9 * np.sin(0.1) + 0.1 * np.sin(0.3),
                                               0.9 * np.cos(0.1) + 0.1 * np.cos(0.3)),
                                    np.arctan2(0.9 * np.sin(3.0) + 0.1 * np.sin(-3.0),
                                               0.9 * np.cos(3.0) + 0.1 * np.cos(-3.0))])
    np.testing.assert_allclose(m0, circular_mean(a.T, w, axis=-1))
    np.testing.assert_allclose(circular_mean(a, np.broadcast_to(w[:, None], a.shape), axis=0),
                               m0)


# --- observation ----------------------------------------------------------------------------
def _pose_landmark_cases():
    rng = np.random.default_rng(1)
    cases = []
    for th in HEADINGS:
        pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), th])
        for ang in np.deg2rad([0.0, 60.0, 150.0, 179.99, -179.99, -100.0]):
            r = rng.uniform(0.5, 40.0)
            lm = pose[:2] + r * np.array([np.cos(th + ang), np.sin(th + ang)])
            cases.append((pose, lm))
    return cases


def test_predict_observation_values():
    pose = np.array([1.0, 2.0, np.pi / 2])
    z = predict_observation(pose, np.array([1.0, 5.0]))
    np.testing.assert_allclose(z, [3.0, 0.0], atol=1e-15)
    z = predict_observation(pose, np.array([0.0, 2.0]))  # behind-left: bearing +pi/2
    np.testing.assert_allclose(z, [1.0, np.pi / 2], atol=1e-15)


def test_observation_jacobians_match_finite_differences():
    for pose, lm in _pose_landmark_cases():
        H_pose, H_lm = observation_jacobians(pose, lm)
        fd_pose = _fd(lambda x, lm=lm: predict_observation(x, lm), pose, wrap_rows=(1,))
        fd_lm = _fd(lambda m, pose=pose: predict_observation(pose, m), lm, wrap_rows=(1,))
        np.testing.assert_allclose(H_pose, fd_pose, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(H_lm, fd_lm, rtol=1e-6, atol=1e-8)


def test_observation_jacobians_batched_equal_single():
    cases = _pose_landmark_cases()
    poses = np.array([c[0] for c in cases])
    lms = np.array([c[1] for c in cases])
    H_pose, H_lm = observation_jacobians(poses, lms)
    assert H_pose.shape == (len(cases), 2, 3) and H_lm.shape == (len(cases), 2, 2)
    for i, (pose, lm) in enumerate(cases):
        hp, hl = observation_jacobians(pose, lm)
        np.testing.assert_allclose(H_pose[i], hp, rtol=1e-14)
        np.testing.assert_allclose(H_lm[i], hl, rtol=1e-14)


def test_bearing_stays_wrapped_near_pi():
    pose = np.array([0.0, 0.0, 0.0])
    lms = np.array([[-10.0, 1e-9], [-10.0, -1e-9], [-10.0, 0.0]])
    z = predict_observation(np.broadcast_to(pose, (3, 3)), lms)
    assert np.all(z[:, 1] >= -np.pi) and np.all(z[:, 1] < np.pi)
    assert abs(wrap_angle(z[0, 1] - z[1, 1])) < 1e-9


def test_inverse_observation_inverts_prediction():
    for pose, lm in _pose_landmark_cases():
        z = predict_observation(pose, lm)
        np.testing.assert_allclose(inverse_observation(pose, z), lm, atol=1e-9)


def test_inverse_observation_jacobian_matches_finite_differences():
    rng = np.random.default_rng(2)
    for th in HEADINGS:
        pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), th])
        for b in np.deg2rad([-179.99, -45.0, 0.0, 90.0, 179.99]):
            z = np.array([rng.uniform(0.5, 30.0), b])
            J = inverse_observation_jacobian(pose, z)
            fd = _fd(lambda zz, pose=pose: inverse_observation(pose, zz), z)
            np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-8)


def test_innovation_wraps_bearing_and_keeps_inputs():
    z = np.array([[5.0, np.pi - 0.01], [5.0, -np.pi + 0.01], [2.0, 0.3]])
    z_pred = np.array([[4.0, -np.pi + 0.01], [5.5, np.pi - 0.01], [2.5, 0.1]])
    z0, p0 = z.copy(), z_pred.copy()
    nu = innovation(z, z_pred)
    np.testing.assert_allclose(nu, [[1.0, -0.02], [-0.5, 0.02], [-0.5, 0.2]], atol=1e-12)
    np.testing.assert_array_equal(z, z0)
    np.testing.assert_array_equal(z_pred, p0)


# --- motion ---------------------------------------------------------------------------------
def test_unicycle_step_values():
    pose = np.array([1.0, 2.0, 0.0])
    np.testing.assert_allclose(unicycle_step(pose, 2.0, 0.0, 0.5), [2.0, 2.0, 0.0])
    # midpoint rule: a quarter turn of omega dt = pi/2 moves along heading pi/4
    out = unicycle_step(pose, 1.0, np.pi / 2, 1.0)
    np.testing.assert_allclose(out, [1.0 + np.sqrt(0.5), 2.0 + np.sqrt(0.5), np.pi / 2])
    out = unicycle_step(np.array([0.0, 0.0, np.pi - 0.01]), 1.0, 1.0, 0.1)
    assert -np.pi <= out[2] < 0  # wrapped past +pi


def test_motion_jacobians_match_finite_differences():
    rng = np.random.default_rng(3)
    for th in HEADINGS:
        pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), th])
        controls = [(3.0, 0.3, 0.025), (-1.0, -2.0, 0.5), (0.0, 1.0, 1.0), (2.0, 0.0, 2.0)]
        for v, omega, dt in controls:
            G, V = motion_jacobians(pose, v, omega, dt)
            fd_G = _fd(lambda x, v=v, o=omega, dt=dt: unicycle_step(x, v, o, dt), pose, (2,))
            u = np.array([v, omega])
            fd_V = _fd(lambda uu, pose=pose, dt=dt: unicycle_step(pose, uu[0], uu[1], dt), u, (2,))
            np.testing.assert_allclose(G, fd_G, rtol=1e-6, atol=1e-8)
            np.testing.assert_allclose(V, fd_V, rtol=1e-6, atol=1e-8)


def test_motion_jacobians_batched_shapes():
    poses = np.zeros((7, 3))
    poses[:, 2] = np.linspace(-3, 3, 7)
    G, V = motion_jacobians(poses, 1.5, 0.2, 0.1)
    assert G.shape == (7, 3, 3) and V.shape == (7, 3, 2)
    g3, v3 = motion_jacobians(poses[3], 1.5, 0.2, 0.1)
    np.testing.assert_allclose(G[3], g3)
    np.testing.assert_allclose(V[3], v3)


def _controls(rng, b, zero_every=0):
    odo = np.column_stack([rng.uniform(-1, 4, b), rng.uniform(-2, 2, b)])
    dt = rng.uniform(0.01, 0.3, b)
    if zero_every:
        dt[::zero_every] = 0.0
    return odo, dt


def _chain(poses, odo, dt, noise=None):
    out, cur = [], poses
    for b in range(odo.shape[0]):
        v, om = odo[b, 0], odo[b, 1]
        if noise is not None:
            v, om = v + noise[b, :, 0], om + noise[b, :, 1]
        cur = unicycle_step(cur, v, om, dt[b])
        out.append(cur)
    return np.stack(out)


def test_propagate_block_equals_chained_steps():
    rng = np.random.default_rng(4)
    poses = np.column_stack([rng.normal(size=(5, 2)), rng.uniform(-np.pi, np.pi, 5)])
    odo, dt = _controls(rng, 60)
    block = propagate_block(poses, odo, dt)
    chain = _chain(poses, odo, dt)
    assert block.shape == (60, 5, 3)
    np.testing.assert_allclose(block[..., :2], chain[..., :2], atol=1e-11)
    np.testing.assert_allclose(wrap_angle(block[..., 2] - chain[..., 2]), 0.0, atol=1e-11)
    assert np.all(block[..., 2] >= -np.pi) and np.all(block[..., 2] < np.pi)


def test_propagate_block_with_noise_equals_chained_steps():
    rng = np.random.default_rng(5)
    poses = np.column_stack([rng.normal(size=(4, 2)), rng.uniform(-np.pi, np.pi, 4)])
    odo, dt = _controls(rng, 40)
    noise = rng.normal(size=(40, 4, 2))
    block = propagate_block(poses, odo, dt, noise)
    chain = _chain(poses, odo, dt, noise)
    np.testing.assert_allclose(block[..., :2], chain[..., :2], atol=1e-11)
    np.testing.assert_allclose(wrap_angle(block[..., 2] - chain[..., 2]), 0.0, atol=1e-11)
    # the noise matters: without it the result differs
    assert np.max(np.abs(block - propagate_block(poses, odo, dt))) > 0.1


def test_zero_length_steps_change_nothing():
    rng = np.random.default_rng(6)
    poses = np.column_stack([rng.normal(size=(3, 2)), rng.uniform(-3, 3, 3)])
    odo, dt = _controls(rng, 30, zero_every=3)  # steps 0, 3, 6, ... last zero seconds
    noise = rng.normal(size=(30, 3, 2))
    for nz in (None, noise):
        block = propagate_block(poses, odo, dt, nz)
        before = np.concatenate([poses[None], block[:-1]])
        zero = dt == 0
        np.testing.assert_array_equal(block[zero, :, :2], before[zero, :, :2])
        np.testing.assert_allclose(wrap_angle(block[zero, :, 2] - before[zero, :, 2]), 0.0,
                                   atol=1e-15)
        # dropping the zero-length steps gives the same poses after the others
        kept = propagate_block(poses, odo[~zero], dt[~zero], None if nz is None else nz[~zero])
        np.testing.assert_allclose(kept, block[~zero], atol=1e-12)
    G, V = motion_jacobians(poses, 2.0, 1.0, 0.0)
    np.testing.assert_array_equal(G, np.broadcast_to(np.eye(3), G.shape))
    np.testing.assert_array_equal(V, 0.0)
    np.testing.assert_array_equal(unicycle_step(poses, 5.0, 3.0, 0.0)[:, :2], poses[:, :2])


def test_propagate_block_draws_equal_step_by_step_draws():
    odometry_cov = np.array([[0.09, 0.004], [0.004, 0.003]])
    rng0 = np.random.default_rng(7)
    poses = np.column_stack([rng0.normal(size=(6, 2)), rng0.uniform(-3, 3, 6)])
    odo, dt = _controls(rng0, 25)
    block = propagate(poses, odo, dt, odometry_cov, np.random.default_rng(42))
    # the documented draw: one (B, M, 2) standard normal array through the Cholesky factor
    z = np.random.default_rng(42).standard_normal((25, 6, 2))
    expected = propagate_block(poses, odo, dt, z @ np.linalg.cholesky(odometry_cov).T)
    np.testing.assert_array_equal(block, expected)
    # step by step with one generator: same draws, the same poses, the same generator state
    rng_a, rng_b = np.random.default_rng(42), np.random.default_rng(42)
    propagate(poses, odo, dt, odometry_cov, rng_a)
    cur, steps = poses, []
    for b in range(25):
        cur = propagate(cur, odo[b : b + 1], dt[b : b + 1], odometry_cov, rng_b)[0]
        steps.append(cur)
    np.testing.assert_allclose(np.stack(steps)[..., :2], block[..., :2], atol=1e-11)
    np.testing.assert_allclose(wrap_angle(np.stack(steps)[..., 2] - block[..., 2]), 0, atol=1e-11)
    assert rng_a.bit_generator.state == rng_b.bit_generator.state


def test_propagate_noise_has_the_odometry_covariance():
    # one step from the origin at theta = 0 with v = omega = 0: to first order in dt the pose
    # change is V [e_v, e_omega] with V = [[dt, 0], [0, 0], [0, dt]]
    odometry_cov = np.array([[0.09, 0.006], [0.006, 0.0025]])
    m, dt = 200_000, 0.1
    poses = np.zeros((m, 3))
    out = propagate(poses, np.zeros((1, 2)), np.array([dt]), odometry_cov,
                    np.random.default_rng(8))[0]
    e = np.column_stack([out[:, 0], out[:, 2]]) / dt
    np.testing.assert_allclose(np.cov(e.T), odometry_cov, rtol=0.03, atol=1e-5)
    np.testing.assert_allclose(e.mean(axis=0), 0.0, atol=3e-3)


# --- Gaussian helpers -----------------------------------------------------------------------
def _spd_stack(rng, shape, dim=2):
    A = rng.normal(size=shape + (dim, dim))
    return A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(dim)


def test_det2_and_inv2_match_numpy():
    rng = np.random.default_rng(9)
    A = rng.normal(size=(4, 5, 2, 2))
    np.testing.assert_allclose(det2(A), np.linalg.det(A), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(inv2(A), np.linalg.inv(A), rtol=1e-9, atol=1e-12)
    S = _spd_stack(rng, (10,))
    np.testing.assert_allclose(inv2(S) @ S, np.broadcast_to(np.eye(2), S.shape), atol=1e-10)


def test_sandwich_matches_explicit_product():
    rng = np.random.default_rng(10)
    A = rng.normal(size=(6, 3, 2))
    S = _spd_stack(rng, (6,))
    np.testing.assert_allclose(sandwich(A, S), np.einsum("kij,kjl,kml->kim", A, S, A))


def test_log_gaussian_2d_matches_scipy():
    rng = np.random.default_rng(11)
    S = _spd_stack(rng, (3, 4))
    nu = rng.normal(size=(3, 4, 2)) * 2
    got = log_gaussian_2d(nu, S)
    assert got.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            want = multivariate_normal(np.zeros(2), S[i, j]).logpdf(nu[i, j])
            assert got[i, j] == pytest.approx(want, rel=1e-10, abs=1e-10)
            maha = nu[i, j] @ np.linalg.solve(S[i, j], nu[i, j])
            assert mahalanobis2_2d(nu[i, j], S[i, j]) == pytest.approx(maha, rel=1e-10)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_log_gaussian_matches_scipy(dim):
    rng = np.random.default_rng(12 + dim)
    cov = _spd_stack(rng, (7,), dim)
    mean = rng.normal(size=(7, dim))
    x = rng.normal(size=(7, dim)) * 3
    got = log_gaussian(x, mean, cov)
    assert got.shape == (7,)
    for k in range(7):
        want = multivariate_normal(mean[k], cov[k]).logpdf(x[k])
        assert got[k] == pytest.approx(want, rel=1e-10, abs=1e-10)
    # a shared covariance broadcasts over the batch
    got1 = log_gaussian(x, mean, cov[0])
    want1 = [multivariate_normal(mean[k], cov[0]).logpdf(x[k]) for k in range(7)]
    np.testing.assert_allclose(got1, want1, rtol=1e-10)
