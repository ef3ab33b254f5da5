"""The fixed-lag resample-move is exact: on a tiny problem its moves leave the brute-force
posterior of the block invariant (random walk, GA/PSO-centred independence proposals, the
importance-weighted variant); a broken kernel is caught by the same check. Filter level: it
runs from the variant files, is reproducible, keeps history, snapshots and maps consistent
through resampling and moves, and is not overconfident on a kinematic episode."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridslam.config import FilterConfig
from hybridslam.errors import ConfigError
from hybridslam.evaluation import evaluate
from hybridslam.fastslam.epoch import Epoch
from hybridslam.landmarks import ekf_update
from hybridslam.models.motion import block_pose_cov, propagate_block
from hybridslam.models.observation import predict_observation
from hybridslam.runner import run_filter
from hybridslam.soft.lag import BlockTarget, between, compose, rotation3
from hybridslam.soft.resample_move import ResampleMoveOptions, move_step
from hybridslam.synthetic import simulate_episode, square_world
from testbed.app.config import variant_spec

ROOT = Path(__file__).resolve().parents[1]
R_OBS = np.diag([0.15**2, 0.04**2])
N_EXACT = 20_000


def _motion(odometry, dt, odometry_cov):
    """T (3,), C (3, 3) of one epoch's block from the origin."""
    start = np.zeros((1, 3))
    path = propagate_block(start, odometry, dt)
    P = block_pose_cov(start, path, odometry, dt, odometry_cov, np.zeros((1, 3, 3)))[0]
    return path[-1, 0], P


def _tiny(n):
    """Two lag epochs; landmark 0 known before the lag, landmark 1 first seen in epoch 1 and
    seen again in epoch 2 (its re-run depends on the moved first pose)."""
    odo_cov = np.diag([0.4**2, 0.15**2])
    odo, dt = np.array([[2.0, 0.2]] * 4), np.full(4, 0.1)
    T1, C1 = _motion(odo, dt, odo_cov)
    T2, C2 = _motion(odo, dt, odo_cov)
    lm = np.array([[3.0, 1.5], [2.0, -1.0]])
    truth1 = compose(np.zeros(3), T1) + np.array([0.03, -0.02, 0.01])
    truth2 = compose(truth1, T2) + np.array([-0.02, 0.03, -0.01])
    rng = np.random.default_rng(7)
    z1 = predict_observation(truth1, lm) + rng.standard_normal((2, 2)) * np.sqrt(np.diag(R_OBS))
    z2 = predict_observation(truth2, lm) + rng.standard_normal((2, 2)) * np.sqrt(np.diag(R_OBS))

    def epoch(z):
        mu = np.broadcast_to([[3.1, 1.4], [0.0, 0.0]], (n, 2, 2)).copy()
        S = np.broadcast_to(np.array([0.2**2 * np.eye(2), np.eye(2)]), (n, 2, 2, 2)).copy()
        known = np.broadcast_to([True, False], (n, 2)).copy()
        return Epoch(z=z, slots=np.broadcast_to([0, 1], (n, 2)).copy(), mu=mu, S=S,
                     known=known, prior_mean=np.zeros((n, 3)), prior_cov=np.zeros((n, 3, 3)),
                     log_weights_before=np.zeros(n))

    return BlockTarget(np.zeros((n, 3)), [epoch(z1), epoch(z2)], np.array([T1, T2]),
                       np.array([C1, C2]), R_OBS)


def _exact_samples(n, rng):
    """Rejection sampling from the prior chain: accept with p(z | path) / bound, the bound
    being the largest value a Gaussian predictive density can take (det S_z >= det R)."""
    t1 = _tiny(1)
    bound = 3 * (-np.log(2 * np.pi) - 0.5 * np.log(np.linalg.det(R_OBS)))
    out = []
    while sum(len(x) for x in out) < n:
        draws = 400_000
        pid = np.zeros(draws, dtype=int)
        d = np.empty((draws, 2, 3))
        prev_theta = np.zeros(draws)
        block = np.empty_like(d)
        prev = np.zeros((draws, 3))
        for k in range(2):  # the exact motion prior: covariance rotated by the actual heading
            cov = rotation3(prev_theta) @ t1.C[k] @ np.swapaxes(rotation3(prev_theta), -1, -2)
            d[:, k] = (np.linalg.cholesky(cov) @ rng.standard_normal((draws, 3, 1)))[..., 0]
            block[:, k] = compose(prev, t1.T[k]) + d[:, k]
            prev, prev_theta = block[:, k], block[:, k, 2]
        ll = t1.rerun(block, pid)[0]
        assert np.all(ll <= bound)
        out.append(d[np.log(rng.random(draws)) < ll - bound])
    return np.concatenate(out)[:n]


@pytest.fixture(scope="module")
def exact():
    rng = np.random.default_rng(11)
    return _exact_samples(N_EXACT, rng), _exact_samples(N_EXACT, rng)


def _z_scores(target, d_ref, d_test, w=None):
    """|mean difference| / standard error of the block poses' first and second moments."""
    n = len(d_ref)
    pid = np.arange(n)
    ref, test = target.poses(d_ref, pid).reshape(n, -1), target.poses(d_test, pid).reshape(n, -1)
    centre = ref.mean(axis=0)
    f_ref = np.concatenate([ref, (ref - centre) ** 2], axis=1)
    f_test = np.concatenate([test, (test - centre) ** 2], axis=1)
    w = np.full(n, 1.0 / n) if w is None else w / w.sum()
    m_test = w @ f_test
    var_test = w @ (f_test - m_test) ** 2
    ess = 1.0 / np.sum(w * w)
    se = np.sqrt(f_ref.var(axis=0) / n + var_test / ess)
    return np.abs(m_test - f_ref.mean(axis=0)) / se


CASES = [("walk", "metropolis"), ("prior", "metropolis"), ("ga_pso", "metropolis"),
         ("pso", "metropolis"), ("ga", "importance"), ("walk", "importance"),
         ("ga_pso", "importance")]


@pytest.mark.parametrize("kind, correction", CASES)
def test_moves_leave_the_block_posterior_invariant(exact, kind, correction):
    d_ref, d0 = exact
    n = len(d0)
    target, pid = _tiny(n), np.arange(n)
    opts = ResampleMoveOptions(proposals=(kind,), correction=correction, walk_scale=1.0,
                               proposal_scale=1.0, children=4, agents=4, iterations=2)
    rng = np.random.default_rng(3)
    d, lp, log_w = d0.copy(), target.log_pi(d0, pid), np.zeros(n)
    moved = np.zeros(n, dtype=bool)
    for _ in range(3):
        d, lp, log_w, take = move_step(kind, target, d, lp, log_w, pid, rng, opts, d0.copy(),
                                       np.arange(n))
        moved |= take
    assert moved.mean() > 0.2  # the kernel really moves
    w = np.exp(log_w - log_w.max()) if correction == "importance" else None
    z = _z_scores(target, d_ref, d, w)
    assert z.max() < 4.5, (kind, correction, z.round(2))


def test_a_broken_kernel_is_caught(exact):
    """Dropping the proposal's density ratio from a narrow independence proposal biases the
    moved cloud towards the proposal; the same check sees it."""
    d_ref, d0 = exact
    n = len(d0)
    target, pid = _tiny(n), np.arange(n)
    opts = ResampleMoveOptions(proposals=("prior",), proposal_scale=0.4)
    rng = np.random.default_rng(3)
    d, lp = d0.copy(), target.log_pi(d0, pid)
    from hybridslam.soft import resample_move as rm

    for _ in range(3):
        d_new, _ = rm.propose("prior", target, d, pid, rng, opts, d0, np.arange(n))
        lp_new = target.log_pi(d_new, pid)
        take = rm.metropolis_accept(lp_new - lp, 0.0, rng)  # q ratio forgotten
        d, lp = np.where(take[:, None, None], d_new, d), np.where(take, lp_new, lp)
    assert _z_scores(target, d_ref, d).max() > 8.0


def test_epoch_motion_is_se2_equivariant():
    """T and C read off one particle's epoch prior hold for every start pose."""
    rng = np.random.default_rng(0)
    odo, dt = np.column_stack([rng.uniform(1, 3, 8), rng.uniform(-0.5, 0.5, 8)]), np.full(8, .025)
    Q = np.diag([0.3**2, 0.05**2])
    starts = np.array([[0.0, 0.0, 0.0], [5.0, -2.0, 2.5], [-1.0, 3.0, -3.0]])
    path = propagate_block(starts, odo, dt)
    P = block_pose_cov(starts, path, odo, dt, Q, np.zeros((3, 3, 3)))
    T = between(starts, path[-1])
    C = np.swapaxes(rotation3(starts[:, 2]), -1, -2) @ P @ rotation3(starts[:, 2])
    np.testing.assert_allclose(T, T[:1].repeat(3, 0), atol=1e-12)
    np.testing.assert_allclose(C, C[:1].repeat(3, 0), atol=1e-14)


@pytest.fixture(scope="module")
def episode():
    rng = np.random.default_rng(5)
    lm, wp = square_world(30, 60, rng)
    return simulate_episode(lm, wp, rng, loops=1).window(0, 600)


def _variant(name, **over):
    spec = variant_spec(name)
    spec.update(over)
    return FilterConfig.from_mapping(spec)


@pytest.mark.parametrize("name", ["fastslam1_rm", "ga_pso_fastslam_rm", "fastslam1_rm_is"])
def test_variants_run_reproducibly_and_report(episode, name):
    a = run_filter(episode, _variant(name, particles=30), seed=4)
    b = run_filter(episode, _variant(name, particles=30), seed=4)
    np.testing.assert_array_equal(a.pose_mean, b.pose_mean)
    s = a.summary
    assert s["rm_fired_share"] > 0.1 and 0.0 < s["rm_acceptance"] < 1.0
    assert 0.0 < s["rm_lag_ancestors"] <= s["rm_lag_distinct"] <= 1.0
    # copies of one ancestor diverged: more distinct poses L epochs back than ancestors
    assert s["rm_lag_distinct"] > s["rm_lag_ancestors"]


def test_history_snapshots_and_maps_stay_consistent(episode):
    cfg = _variant("fastslam1_rm", particles=25)
    run_filter(episode, cfg, seed=2)
    stage = cfg.stages[0]
    hist = stage._state.history
    target = hist.target(episode.observation_cov)
    pid = np.arange(25)
    block = hist.block()
    _, snaps = target.rerun(block, pid, keep=True)
    for e, (mu, S, known) in zip(hist.epochs, snaps, strict=True):
        np.testing.assert_allclose(e.mu[known], mu[known], atol=1e-9)
        np.testing.assert_allclose(e.S[known], S[known], atol=1e-12)
        np.testing.assert_array_equal(e.known, known)
    assert stage.last["lag_distinct"] > 1 / 25


def test_a_near_zero_walk_leaves_pose_and_map_as_they_were(episode, monkeypatch):
    """In the filter, with walk_scale 1e-9 (acceptance ~1) every move's write-back must give
    back the particle's pose and lag landmarks to round-off: the re-run from the snapshots at
    the unmoved block is the particle's own map, and the lag innovations of the filter's own
    samples are motion-prior draws under the target's covariances (Mahalanobis ~ chi2(3))."""
    from hybridslam.soft import resample_move as rm

    move, seen = rm.ResampleMoveStage._move, {"pose": 0.0, "map": 0.0, "rerun": 0.0, "maha": []}

    def checked(self, ctx, hist):
        p, target = ctx.particles, hist.target(ctx.observation_cov)
        slots = np.repeat(target.slots[None], p.size, axis=0)
        mu0, S0, _ = p.gather(slots)
        pose0, block, pid = p.poses.copy(), hist.block(), np.arange(p.size)
        mu, S, known = target.mu0.copy(), target.S0.copy(), target.known0.copy()
        for k, e in enumerate(target.epochs):
            loc = target.loc[k]
            _, mu[:, loc], S[:, loc] = ekf_update(block[:, k], e.z, mu[:, loc], S[:, loc],
                                                  known[:, loc], target.R)
            known[:, loc] = True
        seen["rerun"] = max(seen["rerun"], np.abs(mu - mu0).max(), np.abs(S - S0).max())
        d = target.innovations(block, pid)
        seen["maha"].append(-2 * (target.log_motion(d, block, pid) - target._const.sum()))
        move(self, ctx, hist)
        mu1, _, _ = p.gather(slots)
        seen["pose"] = max(seen["pose"], np.abs(p.poses - pose0).max())
        seen["map"] = max(seen["map"], np.abs(mu1 - mu0).max())

    monkeypatch.setattr(rm.ResampleMoveStage, "_move", checked)
    spec = variant_spec("fastslam1_rm")
    spec["stages"][0]["walk_scale"] = 1e-9
    cfg = _variant("fastslam1_rm", particles=30, stages=spec["stages"])
    run_filter(episode, cfg, seed=1)
    assert cfg.stages[0].options.walk_scale == 1e-9
    assert len(seen["maha"]) > 10
    assert seen["rerun"] < 1e-9
    assert seen["pose"] < 1e-7 and seen["map"] < 1e-6
    maha = np.concatenate(seen["maha"]) / 2  # per lag epoch
    assert 2.0 < maha.mean() < 4.5


def test_nees_is_sane_on_a_kinematic_episode(episode):
    """Median over seeds of the pose NEES median (3 dof): the moves must not make the cloud
    overconfident (per-seed values scatter widely, for FastSLAM 1.0 as well)."""
    nees = {}
    for name in ("fastslam1", "fastslam1_rm"):
        res = [evaluate(run_filter(episode, _variant(name, particles=40), seed=s), episode)
               for s in range(6)]
        nees[name] = np.median([m["nees_pose_median"] for m in res])
    assert nees["fastslam1_rm"] < 25.0
    assert nees["fastslam1_rm"] < 3.0 * nees["fastslam1"]


def test_bad_options_are_named():
    with pytest.raises(ConfigError, match="stages\\[0\\].lag"):
        _variant("fastslam1_rm", stages=[{"kind": "hybridslam.soft.resample_move:"
                                          "ResampleMoveStage", "lag": 0}])
    with pytest.raises(ConfigError, match="proposals"):
        ResampleMoveOptions(proposals=("simulated_annealing",))
    with pytest.raises(ConfigError, match="association=known"):
        run_filter(simulate_episode(*square_world(10, 30, np.random.default_rng(1)),
                                    np.random.default_rng(1)).window(0, 100),
                   _variant("fastslam1_rm", association="unknown", particles=5), seed=0)


def test_rerun_matches_the_filters_own_updates():
    """One epoch's re-run at the filter's poses gives the filter's EKF update."""
    t = _tiny(3)
    rng = np.random.default_rng(1)
    block = t.poses(rng.normal(0, 0.05, (3, 2, 3)), np.arange(3))
    ll, snaps = t.rerun(block, np.arange(3), keep=True)
    e = t.epochs[0]
    ll1, mu1, _ = ekf_update(block[:, 0], e.z, e.mu, e.S, e.known, R_OBS)
    np.testing.assert_allclose(snaps[1][0], mu1)
    ll2, *_ = ekf_update(block[:, 1], t.epochs[1].z, mu1, snaps[1][1], snaps[1][2], R_OBS)
    np.testing.assert_allclose(ll, ll1 + ll2)


def test_donors_never_descend_from_a_sampler_of_the_particles_block():
    """A GA/PSO centre must not depend on the particle's own block: no donor may descend from
    the particle that sampled any of its lag poses, even where moves have set the copies'
    poses apart. Two lag epochs of 6 particles: 0 and 1 descend from one particle at the first
    lag epoch and drew their own second pose; 2 and 3 from one particle at both; 4 and 5 are
    their own."""
    from hybridslam.soft.block_centres import donor_blocks
    from hybridslam.soft.lag import LagHistory

    hist = LagHistory(2)
    hist.poses.append(np.zeros((6, 3)))
    hist.parents.extend([np.array([0, 0, 1, 1, 2, 3]), np.array([0, 1, 2, 2, 4, 5])])
    hist.poses.extend([np.zeros((6, 3))] * 2)
    lineage = hist.samplers()
    np.testing.assert_array_equal(lineage, [[0, 0, 1, 1, 2, 3], [0, 1, 2, 2, 4, 5]])
    d_frozen = np.broadcast_to(np.arange(6.0)[:, None, None], (6, 2, 3)).copy()
    pid = np.arange(6)
    fallback = np.full((400, 6, 2, 3), -1.0)
    donors = donor_blocks(d_frozen, lineage, pid, np.random.default_rng(0), 400,
                          fallback)[..., 0, 0]
    forbidden = {0: {0, 1}, 1: {0, 1}, 2: {2, 3}, 3: {2, 3}, 4: {4}, 5: {5}}
    for i, bad in forbidden.items():
        used = set(donors[:, i].tolist()) - {-1.0}
        assert used and not used & bad, (i, sorted(used))
        assert used == set(range(6)) - bad  # every other particle is a donor


def relatives_after_a_ga_move(n_pop, copies, labels):
    """``(target, exact reference blocks, moved blocks)``: ``n_pop`` populations of ``copies``
    copies of one exact block sample, each copy one walk step (still exact, no pose shared),
    then one GA-centred Metropolis move of each population's first copy with donors drawn
    inside it under the donor labels ``labels(d)`` (L, copies) (also used by
    ``benchmarks/rm_relatives_check.py``)."""
    rng = np.random.default_rng(11)
    d_ref, s = _exact_samples(n_pop, rng), _exact_samples(n_pop, rng)
    big, pid = _tiny(n_pop * copies), np.arange(n_pop * copies)
    d0 = np.repeat(s, copies, axis=0)
    walk = ResampleMoveOptions(proposals=("walk",), walk_scale=0.5)
    d1, lp1, _, _ = move_step("walk", big, d0, big.log_pi(d0, pid), np.zeros(pid.size), pid,
                              np.random.default_rng(5), walk, d0.copy(), pid)
    ga = ResampleMoveOptions(proposals=("ga",), proposal_scale=1.0)
    small, fp, g = _tiny(copies), np.arange(copies), np.random.default_rng(3)
    out = np.empty((n_pop, 2, 3))
    for r in range(n_pop):
        d, lp = d1[r * copies:(r + 1) * copies], lp1[r * copies:(r + 1) * copies]
        out[r] = move_step("ga", small, d.copy(), lp, np.zeros(copies), fp, g, ga, d.copy(),
                           labels(small, d))[0][0]
    return big, d_ref, out


def test_relatives_a_walk_set_apart_are_no_donors_and_the_move_stays_exact():
    """Copies of one exact block that each took a walk step share no pose, yet their blocks
    are correlated: a GA centre from such a relative broke the independence ratio (second
    moments 5-8 standard errors off: benchmarks/rm_relatives_check.py). Labelled by their
    common sampler they give no donor, and one GA move of each population keeps the block
    posterior."""
    copies = 4
    big, d_ref, out = relatives_after_a_ga_move(
        3000, copies, lambda target, d: np.zeros((2, copies), dtype=np.int64))
    assert _z_scores(big, d_ref, out).max() < 4.5


def test_a_one_step_epoch_keeps_its_motion_noise():
    """One control step's covariance V Q V^T is singular (two noises, three coordinates), but
    the filter's sampled pose carries noise there: the target keeps that epoch free, so a
    block's innovations give back its poses exactly and a move is reversible."""
    odo_cov = np.diag([0.4**2, 0.15**2])
    T1, C1 = _motion(np.array([[2.0, 0.2]]), np.full(1, 0.1), odo_cov)
    T2, C2 = _motion(np.array([[2.0, 0.2]] * 4), np.full(4, 0.1), odo_cov)
    assert abs(np.linalg.det(C1)) < 1e-24 < np.linalg.det(C2)
    ref = _tiny(3)
    t = BlockTarget(np.zeros((3, 3)), ref.epochs, np.array([T1, T2]), np.array([C1, C2]), R_OBS)
    assert t.free.all()
    rng = np.random.default_rng(5)
    pid = np.arange(3)
    # a block sampled as FastSLAM 1.0 does: noisy odometry through the nonlinear motion model
    odo = np.array([[2.0, 0.2]]) + rng.standard_normal((3, 2)) * np.sqrt(np.diag(odo_cov))
    x1 = np.stack([propagate_block(np.zeros((1, 3)), odo[i:i + 1], np.full(1, 0.1))[-1, 0]
                   for i in range(3)])
    block = np.stack([x1, compose(x1, T2) + rng.normal(0, 0.02, (3, 3))], axis=1)
    d = t.innovations(block, pid)
    assert np.all(np.abs(d[:, 0, :2]) > 1e-4)  # the step's noise is not thrown away
    np.testing.assert_allclose(t.poses(d, pid), block, atol=1e-12)
    assert np.all(np.isfinite(t.log_pi(d, pid)))
    # a random walk's proposals there have a proper target density
    opts = ResampleMoveOptions(proposals=("walk",), walk_scale=0.5)
    lp = t.log_pi(d, pid)
    _, lp2, _, _ = move_step("walk", t, d, lp, np.zeros(3), pid, rng, opts, d.copy(), pid)
    assert np.all(np.isfinite(lp2))


def test_a_stage_after_the_resample_move_is_refused():
    # the stage records the epoch's final poses: a later stage's moves would go unseen
    spec = variant_spec("fastslam1_rm")
    spec["stages"] = spec["stages"] + [{"kind": "pso", "placement": "after_resampling",
                                        "topology": "particle", "correction": "metropolis"}]
    with pytest.raises(ConfigError, match="must be the last one placed after resampling"):
        FilterConfig.from_mapping(spec)


def test_a_second_run_on_the_same_generator_starts_a_new_history():
    """One generator for two runs one after the other: the second run's history starts
    empty (it held the first run's epochs and moved the new particles against them)."""
    from hybridslam.fastslam.filter import FastSLAM

    spec = variant_spec("fastslam1_rm")
    spec["particles"] = 10
    spec["stages"][0]["trigger"] = ["always"]
    cfg = FilterConfig.from_mapping(spec)
    rng = np.random.default_rng(0)
    lm = np.array([[3.0, 1.0], [4.0, -1.0]])
    for start, epochs in (([0.0, 0.0, 0.0], 4), ([5.0, 5.0, 1.0], 1)):
        f = FastSLAM(cfg, np.array(start), np.diag([0.3**2, 0.1**2]),
                     np.diag([0.1**2, 0.02**2]), rng)
        for _ in range(epochs):
            f.predict(np.array([[1.0, 0.1]] * 3), np.full(3, 0.1))
            f.update(predict_observation(f.particles.poses[0], lm).reshape(-1, 2),
                     np.array([0, 1]))
    stage = cfg.stages[0]
    assert not stage.last["fired"] and len(stage._state.history.poses) == 1
