"""Baselines as variants: dead reckoning, EKF-SLAM and the gtsam smoothing reference."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter

from hybridslam.angles import wrap_angle
from hybridslam.baselines.dead_reckoning import (
    dead_reckoning,
    motion_covariance_path,
    place_landmark,
)
from hybridslam.baselines.ekf_slam import (
    ekf_augment,
    ekf_compatibility,
    ekf_predict,
    ekf_update,
    observation_model,
)
from hybridslam.baselines.smoothing import compose_pose, import_gtsam, relative_pose
from hybridslam.episode import Episode
from hybridslam.errors import ConfigError
from hybridslam.evaluation import evaluate
from hybridslam.metrics import nees_band
from hybridslam.models.motion import motion_jacobians, propagate_block
from hybridslam.models.observation import (
    innovation,
    inverse_observation,
    inverse_observation_jacobian,
    observation_jacobians,
    predict_observation,
)
from hybridslam.synthetic import simulate_episode
from hybridslam.variants import ESTIMATORS, run_variant

HAS_GTSAM = importlib.util.find_spec("gtsam") is not None
OBS_COV = np.diag([0.1**2, np.deg2rad(1.0) ** 2])


def _episode(seed, loops=1, odometry_std=(0.3, 0.05), hide=False):
    rng = np.random.default_rng(seed)
    landmarks = rng.uniform(-25, 25, (20, 2))
    waypoints = np.array([[12.0, -12.0], [12.0, 12.0], [-12.0, 12.0], [-12.0, -12.0]])
    ep = simulate_episode(landmarks, waypoints, rng, loops=loops, max_range=20.0,
                          odometry_std=odometry_std, initial_pose=(-12.0, -12.0, 0.0))
    if hide:
        kw = ep.arrays()
        kw["obs_id"] = np.full(ep.n_observations, -1)
        ep = Episode(**kw, meta=ep.meta)
    return ep


@pytest.fixture(scope="module")
def episode():
    return _episode(3)


# --- dead reckoning -------------------------------------------------------------------------
def test_closed_form_covariance_equals_the_recursion():
    rng = np.random.default_rng(0)
    k = 60
    odometry = np.column_stack([rng.uniform(-1, 3, k), rng.uniform(-1, 1, k)])
    dt = rng.uniform(0.0, 0.2, k)
    x0 = np.array([1.0, -2.0, 0.7])
    path = propagate_block(x0[None], odometry, dt)[:, 0]
    before = np.vstack([x0, path[:-1]])
    Q = np.array([[0.04, 0.003], [0.003, 0.01]])
    P0 = np.array([[0.2, 0.05, 0.01], [0.05, 0.3, -0.02], [0.01, -0.02, 0.05]])
    covs, U = motion_covariance_path(before, odometry, dt, Q, P0)
    P, phi = P0.copy(), np.eye(3)
    for i in range(k):
        G, V = motion_jacobians(before[i], odometry[i, 0], odometry[i, 1], dt[i])
        P = G @ P @ G.T + V @ Q @ V.T
        phi = G @ phi
        np.testing.assert_allclose(covs[i], P, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(phi[:, 2], [U[i, 0], U[i, 1], 1.0], atol=1e-12)


def test_dead_reckoning_covariance_is_consistent_over_runs():
    """With the filters' noise model, the final NEES averaged over runs lies in its band."""
    nees = []
    for seed in range(30):
        ep = _episode(100 + seed)
        poses, covs = dead_reckoning(ep.initial_pose, ep.odometry, ep.control_dt,
                                     ep.odometry_cov)
        e = poses[-1] - ep.truth_pose[-1]
        e[2] = wrap_angle(e[2])
        nees.append(e @ np.linalg.solve(covs[-1], e))
    lo, hi = nees_band(3, len(nees))
    assert lo < np.mean(nees) < hi


def test_dead_reckoning_variant_places_landmarks_from_first_sightings(episode):
    result = run_variant(episode, {"kind": "dead_reckoning"}, seed=0)
    m = evaluate(result, episode)
    poses, _ = dead_reckoning(episode.initial_pose, episode.odometry, episode.control_dt,
                              episode.odometry_cov)
    np.testing.assert_allclose(result.pose_mean, poses)
    for lid, mean in zip(result.landmark_ids, result.landmark_mean, strict=True):
        j = int(np.flatnonzero(episode.obs_id == lid)[0])
        k = episode.obs_step[j]
        x = poses[k]
        phi = x[2] + episode.obs_bearing[j]
        np.testing.assert_allclose(mean, x[:2] + episode.obs_range[j] * np.array(
            [np.cos(phi), np.sin(phi)]))
    assert m["landmarks_mapped"] == len(np.unique(episode.obs_id))
    assert m["rmse_landmarks_m"] is not None and m["nees_pose_median"] is not None
    assert np.all(np.linalg.eigvalsh(result.pose_cov[1:]) > 0)


# --- EKF-SLAM -------------------------------------------------------------------------------
def _state(rng):
    x = np.array([1.0, 2.0, 3.1, 4.0, 2.2, -3.0, 1.5])
    A = rng.normal(size=(7, 7))
    return x, A @ A.T * 0.01 + 0.01 * np.eye(7)


def test_ekf_update_equals_filterpy_with_a_wrapped_residual():
    rng = np.random.default_rng(1)
    x, P = _state(rng)
    # landmark 1 behind the robot (heading 3.1): its bearing is near -pi, and the measured one,
    # 0.1 rad further, wraps to near +pi, where an unwrapped residual would be 2 pi off
    x[5:7] = [5.0, 2.05]
    z_true = predict_observation(x[:3], x[5:7])
    z = np.array([z_true[0] + 0.05, wrap_angle(z_true[1] - 0.1)])
    assert z_true[1] < -3.0 and z[1] > 3.0
    new_x, new_P, nu, S = ekf_update(x, P, z, 1, OBS_COV)

    def H_full(state):
        _, cols, H = observation_model(state.ravel(), 1)
        out = np.zeros((2, 7))
        out[:, cols] = H
        return out

    ref = ExtendedKalmanFilter(dim_x=7, dim_z=2)
    ref.x, ref.P, ref.R = x.reshape(7, 1).copy(), P.copy(), OBS_COV
    ref.update(z.reshape(2, 1), H_full,
               lambda s: predict_observation(s.ravel()[:3], s.ravel()[5:7]).reshape(2, 1),
               residual=lambda a, b: innovation(a.ravel(), b.ravel()).reshape(2, 1))
    np.testing.assert_allclose(new_P, ref.P, rtol=1e-9, atol=1e-12)
    ref_x = ref.x.ravel()
    ref_x[2] = wrap_angle(ref_x[2])
    np.testing.assert_allclose(new_x, ref_x, atol=1e-12)
    np.testing.assert_allclose(S, ref.S)
    assert nu[1] == pytest.approx(-0.1)  # the wrapped bearing innovation, not ~2 pi


def test_ekf_augment_is_the_linearised_transform_of_pose_and_observation():
    rng = np.random.default_rng(2)
    x, P = _state(rng)
    z = np.array([3.0, -0.4])
    x2, P2 = ekf_augment(x, P, z, OBS_COV)
    phi = x[2] + z[1]
    np.testing.assert_allclose(x2[7:], x[:2] + z[0] * np.array([np.cos(phi), np.sin(phi)]))
    J = np.zeros((9, 9))
    J[:7, :7] = np.eye(7)
    J[7:, :3] = [[1, 0, -z[0] * np.sin(phi)], [0, 1, z[0] * np.cos(phi)]]
    J[7:, 7:] = [[np.cos(phi), -z[0] * np.sin(phi)], [np.sin(phi), z[0] * np.cos(phi)]]
    big = np.zeros((9, 9))
    big[:7, :7], big[7:, 7:] = P, OBS_COV
    np.testing.assert_allclose(P2, J @ big @ J.T, atol=1e-12)


def test_ekf_predict_moves_the_pose_rows_only():
    rng = np.random.default_rng(3)
    x, P = _state(rng)
    odo = np.array([[1.0, 0.2], [0.5, -0.3], [1.5, 0.1]])
    dt = np.array([0.1, 0.2, 0.1])
    Q = np.diag([0.01, 0.003])
    x2, P2, path, covs = ekf_predict(x, P, odo, dt, Q)
    np.testing.assert_array_equal(x2[3:], x[3:])
    np.testing.assert_array_equal(P2[3:, 3:], P[3:, 3:])
    Pr, phi = P[:3, :3].copy(), np.eye(3)
    before = np.vstack([x[:3], path[:-1]])
    for i in range(3):
        G, V = motion_jacobians(before[i], odo[i, 0], odo[i, 1], dt[i])
        Pr, phi = G @ Pr @ G.T + V @ Q @ V.T, G @ phi
    np.testing.assert_allclose(P2[:3, :3], Pr, atol=1e-12)
    np.testing.assert_allclose(P2[:3, 3:], phi @ P[:3, 3:], atol=1e-12)
    np.testing.assert_allclose(covs[-1], Pr, atol=1e-12)


def test_ekf_compatibility_uses_the_full_innovation_covariance():
    rng = np.random.default_rng(4)
    x, P = _state(rng)
    z = np.array([[2.0, 0.5], [1.0, -2.0]])
    d2, ll = ekf_compatibility(x, P, z, OBS_COV)
    assert d2.shape == (1, 2, 2)
    for j in range(2):
        for n in range(2):
            z_pred, cols, H = observation_model(x, n)
            S = H @ P[np.ix_(cols, cols)] @ H.T + OBS_COV
            nu = innovation(z[j], z_pred)
            assert d2[0, j, n] == pytest.approx(nu @ np.linalg.solve(S, nu))


def test_ekf_slam_beats_dead_reckoning_and_is_consistent(episode):
    ekf = evaluate(run_variant(episode, {"kind": "ekf_slam"}), episode)
    dr = evaluate(run_variant(episode, {"kind": "dead_reckoning"}), episode)
    assert ekf["rmse_pose_m"] < 0.5 * dr["rmse_pose_m"]
    assert ekf["rmse_landmarks_m"] < 0.5 * dr["rmse_landmarks_m"]
    assert 0.5 < ekf["nees_pose_median"] < 6.0
    assert ekf["landmarks_mapped"] == len(np.unique(episode.obs_id))


def test_ekf_slam_with_unknown_association_maps_each_landmark_once():
    ep = _episode(5, odometry_std=(0.1, np.deg2rad(1.0)), hide=True)
    result = run_variant(ep, {"kind": "ekf_slam", "association": "unknown"})
    m = evaluate(result, ep)
    assert result.extras["ids_are_slots"] is True
    assert m["landmarks_matched"] == len(np.unique(ep.obs_true_id))
    assert m["landmarks_spurious"] == 0 and m["landmarks_duplicated"] == 0
    assert m["association_error_rate"] < 0.01


# --- dispatch and errors --------------------------------------------------------------------
def test_baselines_are_registered_and_unknown_keys_are_named(episode):
    run_variant(episode, {"kind": "dead_reckoning"})  # loads the registry
    assert set(ESTIMATORS) == {"particle_filter", "dead_reckoning", "ekf_slam", "smoothing"}
    with pytest.raises(ConfigError, match="particles"):
        run_variant(episode, {"kind": "ekf_slam", "particles": 10})
    with pytest.raises(ConfigError, match="'kalman'.*dead_reckoning"):
        run_variant(episode, {"kind": "kalman"})
    with pytest.raises(ConfigError, match="association=unknown|association: unknown"):
        run_variant(_episode(3, hide=True), {"kind": "ekf_slam"})
    with pytest.raises(ConfigError, match="observation_cov_scale"):
        run_variant(episode, {"kind": "dead_reckoning", "observation_cov_scale": -1})


def test_missing_gtsam_says_how_to_install_it(monkeypatch, episode):
    monkeypatch.setitem(sys.modules, "gtsam", None)  # import gtsam now raises ImportError
    with pytest.raises(ConfigError, match=r"pip install hybridslam\[smoothing\]"):
        import_gtsam()
    with pytest.raises(ConfigError, match="gtsam"):
        run_variant(episode, {"kind": "smoothing"})


def test_relative_and_compose_pose_are_inverse():
    rng = np.random.default_rng(6)
    a = rng.uniform(-3, 3, (10, 3))
    b = rng.uniform(-3, 3, (10, 3))
    np.testing.assert_allclose(compose_pose(a, relative_pose(a, b)), np.column_stack(
        [b[:, :2], wrap_angle(b[:, 2])]), atol=1e-12)


@pytest.mark.skipif(not HAS_GTSAM, reason="the optional extra gtsam is not installed "
                    "(pip install hybridslam[smoothing]); its absence is tested above")
def test_smoothing_is_at_least_as_good_as_the_filters(episode, monkeypatch):
    sm_result = run_variant(episode, {"kind": "smoothing"})
    sm = evaluate(sm_result, episode)
    ekf = evaluate(run_variant(episode, {"kind": "ekf_slam"}), episode)
    dr = evaluate(run_variant(episode, {"kind": "dead_reckoning"}), episode)
    assert sm["rmse_pose_m"] < 0.5 * dr["rmse_pose_m"]
    assert sm["rmse_pose_m"] < 1.1 * ekf["rmse_pose_m"]
    assert sm["rmse_landmarks_m"] < 1.1 * ekf["rmse_landmarks_m"]
    ex = sm_result.extras
    assert ex["solver"] == "incremental" and ex["graph_error_final"] <= ex["graph_error_initial"]
    assert 0.7 < 2.0 * ex["graph_error_final"] / ex["graph_dof"] < 1.3  # the noise is the model's
    batch = run_variant(episode, {"kind": "smoothing", "solver": "batch", "covariances": "none"})
    assert batch.extras["graph_error_final"] < 0.1 * batch.extras["graph_error_initial"]
    np.testing.assert_allclose(batch.pose_mean, sm_result.pose_mean, atol=1e-4)
    assert 0.3 < sm["nees_pose_median"] < 6.0
    # the pose at a keyframe is the optimised one; between keyframes odometry is composed on it
    k = sm_result.epoch_step[5]
    rel = relative_pose(sm_result.pose_mean[k], sm_result.pose_mean[k + 1])
    x = np.zeros((1, 3))
    step = propagate_block(x, episode.odometry[k + 1 : k + 2], episode.control_dt[k + 1 : k + 2])
    np.testing.assert_allclose(rel, step[0, 0], atol=1e-9)
    none = run_variant(episode, {"kind": "smoothing", "covariances": "none"})
    assert np.all(np.isnan(none.pose_cov)) and evaluate(none, episode)["nees_pose_median"] is None
    np.testing.assert_allclose(none.pose_mean, sm_result.pose_mean)
    # marginals that fail leave the covariances undefined, not the run failed
    import gtsam

    def indeterminate(*args):
        raise RuntimeError("Indeterminate linear system detected")

    monkeypatch.setattr(gtsam, "Marginals", indeterminate)
    failed = run_variant(episode, {"kind": "smoothing"})
    assert failed.extras["covariances"].startswith("failed") and np.all(np.isnan(failed.pose_cov))
    np.testing.assert_allclose(failed.pose_mean, sm_result.pose_mean)


@pytest.mark.skipif(not HAS_GTSAM, reason="the optional extra gtsam is not installed "
                    "(pip install hybridslam[smoothing]); its absence is tested above")
def test_a_huber_kernel_keeps_the_optimum_from_a_few_misread_bearings(episode):
    # MRCLAM robot 3 has four bearings misread by about 2.3 rad: the Gaussian optimum bends to
    # fit them (0.48 m there against 0.19 m with the kernel); here 4 of the episode's
    import dataclasses

    clean = run_variant(episode, {"kind": "smoothing", "covariances": "none"})
    bearing = episode.obs_bearing.copy()
    bad = np.linspace(0, bearing.size - 1, 6).astype(int)[1:-1]
    bearing[bad] = wrap_angle(bearing[bad] + 2.3)
    dirty = dataclasses.replace(episode, obs_bearing=bearing)

    def off(spec):
        r = run_variant(dirty, {"kind": "smoothing", "covariances": "none", **spec})
        return float(np.sqrt(np.mean(np.sum((r.pose_mean[:, :2] - clean.pose_mean[:, :2]) ** 2,
                                            axis=1))))

    gaussian, huber = off({}), off({"robust": "huber"})
    assert huber < 0.5 * gaussian, (huber, gaussian)
    # without outliers the kernel changes nothing that matters
    robust_clean = run_variant(episode, {"kind": "smoothing", "covariances": "none",
                                         "robust": "huber"})
    np.testing.assert_allclose(robust_clean.pose_mean[:, :2], clean.pose_mean[:, :2], atol=0.02)
    with pytest.raises(ConfigError, match="robust"):
        run_variant(episode, {"kind": "smoothing", "robust": "cauchy"})


def test_observation_model_columns_are_the_jacobians():
    x = np.array([0.0, 0.0, 0.2, 3.0, 4.0])
    z_pred, cols, H = observation_model(x, 0)
    Hx, Hm = observation_jacobians(x[:3], x[3:5])
    np.testing.assert_array_equal(cols, [0, 1, 2, 3, 4])
    np.testing.assert_allclose(H, np.hstack([Hx, Hm]))


# --- online (step by step, for closed loop) ---------------------------------------------------
@pytest.mark.parametrize("kind", ["ekf_slam", "dead_reckoning"])
@pytest.mark.parametrize("hide", [False, True])
def test_online_baseline_step_by_step_equals_the_batch_runner(kind, hide):
    from hybridslam.estimators import online_estimator

    ep = _episode(5, hide=hide)
    spec = {"kind": kind, "association": "unknown" if hide else "known"}
    batch = run_variant(ep, spec, seed=0)
    online = online_estimator(spec, ep.initial_pose, ep.odometry_cov, ep.observation_cov)
    z = np.stack([ep.obs_range, ep.obs_bearing], axis=1)
    seen = []
    for k in range(ep.n_steps):
        online.advance(ep.odometry[k : k + 1], ep.control_dt[k : k + 1])
        rows = np.flatnonzero(ep.obs_step == k)
        if len(rows):
            online.observe(k, z[rows], ep.obs_id[rows])
        if k % 50 == 0:
            seen.append(online.pose_estimate())
    res = online.finish(0.0, ep.obs_true_id)
    # step by step the cumulative sums associate differently from the blocks: round-off only
    np.testing.assert_allclose(res.pose_mean, batch.pose_mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.pose_cov, batch.pose_cov, rtol=1e-7, atol=1e-12)
    np.testing.assert_array_equal(res.landmark_ids, batch.landmark_ids)
    np.testing.assert_allclose(res.landmark_mean, batch.landmark_mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.asarray(seen), batch.pose_mean[::50], rtol=1e-9, atol=1e-9)
    ids, mean, cov = online.map_estimate()
    np.testing.assert_array_equal(ids, batch.landmark_ids)
    assert cov.shape == (len(ids), 2, 2) and np.all(np.linalg.eigvalsh(cov) > 0)
    if hide:
        assert res.extras["ids_are_slots"]
        assert res.extras["association_error_rate"] == batch.extras["association_error_rate"]


def test_smoothing_cannot_run_online():
    from hybridslam.estimators import online_estimator

    with pytest.raises(ConfigError, match="step by step"):
        online_estimator({"kind": "smoothing"}, np.zeros(3), np.eye(2), np.eye(2))



# found by test_readings' hypothesis search: one landmark seen once from tens of kilometres;
# gtsam fails when it forms the marginals (first) or only when one is read (second)
INDETERMINATE = [
    dict(control_t=[1.1], control_dt=[0.1], odometry=[[0.98678951, 0.06404227]],
         obs_range=[36514.58531224], obs_bearing=[0.67001234], obs_id=[0],
         initial_pose=[0.94708096, -0.70373524, -1.26542147]),
    dict(control_t=[2.0], control_dt=[1.0], odometry=[[1.12178904, -0.02711194]],
         obs_range=[29227.84932648], obs_bearing=[1.71469844], obs_id=[3],
         initial_pose=[-0.92874361, -1.05282746, 0.23593194]),
]


@pytest.mark.parametrize("case", INDETERMINATE, ids=["marginals", "one marginal"])
def test_smoothing_keeps_its_estimate_when_gtsam_finds_the_graph_indeterminate(case):
    """The estimate stands, the covariances are NaN and extras say why."""
    arrays = {k: np.asarray(v, dtype=np.int64 if k == "obs_id" else float)
              for k, v in case.items()}
    ep = Episode(**arrays, obs_step=np.array([0]), truth_pose=np.zeros((1, 3)),
                 odometry_cov=np.diag([0.05, 0.01]), observation_cov=np.diag([0.1, 0.01]))
    r = run_variant(ep, {"kind": "smoothing"}, seed=0)
    assert r.extras["covariances"].startswith("failed")
    assert np.all(np.isfinite(r.pose_mean)) and np.all(np.isfinite(r.landmark_mean))
    assert np.all(np.isnan(r.pose_cov)) and np.all(np.isnan(r.landmark_cov))
    assert evaluate(r, ep)["nees_pose_mean"] is None


# --- dead reckoning's association: the pose error the landmark and the pose share ----------
def _dr_pair(pose_k, P_k, z_k, pose, W, R):
    from hybridslam.baselines.dead_reckoning import _placement, innovation_covariance

    mean, Gx, sensor = _placement(pose_k, z_k, R)
    Phi = np.eye(3)
    Phi[0, 2], Phi[1, 2] = -(pose[1] - pose_k[1]), pose[0] - pose_k[0]
    P = Phi @ P_k @ Phi.T + W
    zp, S = innovation_covariance(pose, P, mean[None], pose_k[None], P_k[None], Gx[None],
                                  sensor[None], R)
    return mean, zp[0], S[0], P, Phi


def test_dead_reckoning_innovation_covariance_matches_monte_carlo():
    rng = np.random.default_rng(3)
    R = np.diag([0.05**2, 0.01**2])
    pose_k, truth_k = np.array([1.0, 2.0, 0.3]), np.array([1.0, 2.0, 0.3])
    P_k = np.diag([0.04**2, 0.03**2, 0.01**2])
    W = np.diag([0.02**2, 0.02**2, 0.004**2])
    landmark = np.array([6.0, 5.0])
    z_k = predict_observation(truth_k, landmark)
    pose = np.array([4.0, 3.0, 1.1])  # where the robot is when it sees the landmark again
    _, zp, S, P, Phi = _dr_pair(pose_k, P_k, z_k, pose, W, R)
    n = 40000
    e_k = rng.multivariate_normal(np.zeros(3), P_k, n)
    v = rng.multivariate_normal(np.zeros(2), R, n)
    r = rng.multivariate_normal(np.zeros(2), R, n)
    w = rng.multivariate_normal(np.zeros(3), W, n)
    # the estimate's errors: the landmark placed from the erroneous pose, the current pose the
    # same error carried forward plus the odometry's since
    m_hat = inverse_observation(truth_k + e_k, z_k + v)
    x_hat = pose + e_k @ Phi.T + w
    z = predict_observation(pose, landmark) + r
    nu = z - predict_observation(x_hat, m_hat)
    nu[:, 1] = wrap_angle(nu[:, 1])
    sample = np.cov(nu.T)
    np.testing.assert_allclose(sample, S, rtol=0.06, atol=1e-7)
    # what the old gate used, the landmark's whole covariance plus the current pose's, is
    # 1.7x too wide here
    Hx, Hm = observation_jacobians(pose, landmark)
    old = Hm @ (place_landmark(pose_k, P_k, z_k, R)[1]) @ Hm.T + Hx @ P @ Hx.T + R
    assert np.trace(old) > 1.4 * np.trace(sample)


def test_dead_reckoning_sees_the_pose_error_cancel_from_the_placement_pose():
    # the review's case: pose std 1 m / 0.05 rad, a landmark at 10 m, a second one 2.5 m from
    # it seen from the same pose. The double-counted pose error gated it in (d2 = 2.4)
    R = np.diag([0.2**2, 0.02**2])
    pose = np.array([0.0, 0.0, 0.0])
    P = np.diag([1.0, 1.0, 0.05**2])
    mean, zp, S, _, _ = _dr_pair(pose, P, np.array([10.0, 0.0]), pose, np.zeros((3, 3)), R)
    Hx, Hm = observation_jacobians(pose, mean)
    Gz = inverse_observation_jacobian(pose, np.array([10.0, 0.0]))
    np.testing.assert_allclose(S, Hm @ Gz @ R @ Gz.T @ Hm.T + R, atol=1e-12)  # A = 0
    other = np.array([10.0, 2.5])
    nu = predict_observation(pose, other) - zp
    d2 = nu @ np.linalg.solve(S, nu)
    assert d2 > 50.0  # a distinct landmark, not a re-observation


def test_the_smoothing_prior_reads_the_start_std_in_the_world_frame():
    # gtsam's Pose2 prior error is in the body frame; initial_pose_std is the world's, as for
    # every other estimator. At a heading of 0.7 rad an anisotropic std must be turned
    from hybridslam.baselines.smoothing import _prior_noise

    gtsam = import_gtsam()
    x0 = np.array([2.0, -1.0, 0.7])
    world = np.diag([0.5, 0.1, 0.02]) ** 2
    graph = gtsam.NonlinearFactorGraph()
    graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*x0), _prior_noise(gtsam, x0, world)))
    values = gtsam.Values()
    values.insert(0, gtsam.Pose2(*x0))
    body = gtsam.Marginals(graph, values).marginalCovariance(0)
    c, s = np.cos(0.7), np.sin(0.7)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(turn @ body @ turn.T, world, atol=1e-12)
