"""GA and PSO operators on hand-built particle sets (hybridslam.soft.ga, hybridslam.soft.pso)."""

from __future__ import annotations

import numpy as np

from hybridslam.angles import wrap_angle
from hybridslam.soft.ga import (
    blend_crossover,
    elite_mask,
    gaussian_mutation,
    replace_where_fitter,
    tournament,
    weakest_mask,
)
from hybridslam.soft.posegauss import PoseGaussian, pose_difference, sym3_inverse
from hybridslam.soft.pso import pso_optimise


# --- GA -------------------------------------------------------------------------------------
def test_crossover_blends_positions_and_takes_the_short_arc_for_headings():
    weak = np.array([[0.0, 0.0, 3.0], [1.0, 2.0, -3.0], [5.0, 5.0, 0.2]])
    strong = np.array([[2.0, -4.0, -3.0], [3.0, 2.0, 3.0], [7.0, 1.0, -0.2]])
    child = blend_crossover(weak, strong, np.array([0.5, 0.25, 1.0]))
    np.testing.assert_allclose(child[:, :2], [[1.0, -2.0], [1.5, 2.0], [7.0, 1.0]])
    # 3.0 and -3.0 rad are 0.283 rad apart across +-pi, not 6 rad apart through 0
    assert np.all((child[:, 2] >= -np.pi) & (child[:, 2] < np.pi))
    assert abs(wrap_angle(child[0, 2] - np.pi)) < 1e-12
    gap = 2 * np.pi - 6.0
    assert abs(wrap_angle(child[1, 2] - (-3.0 - 0.25 * gap))) < 1e-12
    assert abs(child[2, 2] - (-0.2)) < 1e-12
    # lam = 0 is the weak parent itself
    np.testing.assert_allclose(blend_crossover(weak, strong, np.zeros(3)), weak)


def test_mutation_rate_and_scale():
    rng = np.random.default_rng(0)
    n = 4000
    poses = np.tile([1.0, 2.0, np.pi - 1e-3], (n, 1))
    chol = np.broadcast_to(np.diag([0.1, 0.2, 0.05]), (n, 3, 3))
    same = gaussian_mutation(poses, chol, 1.0, 0.0, rng)
    np.testing.assert_array_equal(same, poses)
    moved = gaussian_mutation(poses, chol, 2.0, 1.0, rng)
    d = pose_difference(moved, poses)
    np.testing.assert_allclose(d.std(axis=0), [0.2, 0.4, 0.1], rtol=0.05)
    assert np.all((moved[:, 2] >= -np.pi) & (moved[:, 2] < np.pi))
    half = gaussian_mutation(poses, chol, 1.0, 0.5, rng)
    frac = np.mean(np.any(half != poses, axis=1))
    assert 0.45 < frac < 0.55


def test_elitism_keeps_the_best_and_the_weakest_exclude_them():
    fitness = np.array([-5.0, 0.0, -1.0, -9.0, -0.5, -7.0, -2.0, -3.0, -4.0, -8.0])
    elites = elite_mask(fitness, 0.2)
    np.testing.assert_array_equal(np.flatnonzero(elites), [1, 4])
    assert elite_mask(fitness, 0.01).sum() == 1 and elite_mask(fitness, 0.0).sum() == 0
    weak = weakest_mask(fitness, 3, exclude=elites)
    np.testing.assert_array_equal(np.flatnonzero(weak), [3, 5, 9])
    # excluded particles are never among the weakest, however weak
    weak = weakest_mask(fitness, 3, exclude=fitness < -6.0)
    np.testing.assert_array_equal(np.flatnonzero(weak), [0, 7, 8])


def test_replacement_only_where_strictly_fitter():
    genes = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
    children = genes + 10.0
    g, f, better = replace_where_fitter(genes, np.array([1.0, 2.0, 3.0]), children,
                                        np.array([0.5, 2.0, 4.0]))
    np.testing.assert_array_equal(better, [False, False, True])
    np.testing.assert_array_equal(g, [genes[0], genes[1], children[2]])
    np.testing.assert_array_equal(f, [1.0, 2.0, 4.0])


def test_tournament_draws_from_the_pool_and_favours_the_fitter():
    rng = np.random.default_rng(1)
    fitness = np.array([5.0, -1.0, 3.0, 10.0, 0.0])
    pool = np.array([1, 2, 4])
    won = tournament(fitness, pool, 2000, 2, rng)
    assert set(np.unique(won)) <= set(pool.tolist())
    counts = np.array([np.mean(won == i) for i in pool])
    # size 2 from 3: the best wins 5/9, the middle 3/9, the worst 1/9
    np.testing.assert_allclose(counts, [1 / 9, 5 / 9, 3 / 9], atol=0.04)


# --- PSO ------------------------------------------------------------------------------------
def _quadratic(optimum, sd):
    def fitness(poses):
        d = pose_difference(poses, optimum)
        return -0.5 * np.sum((d / sd) ** 2, axis=-1)

    return fitness


def test_pso_finds_the_optimum_of_a_quadratic_log_likelihood_per_particle():
    rng = np.random.default_rng(2)
    m, a = 5, 8
    optimum = rng.uniform(-3, 3, size=(m, 3))
    optimum[0, 2] = np.pi - 0.01  # an optimum just below +pi, approached across the wrap
    start = optimum[None] + rng.normal(0.0, 1.0, size=(a, m, 3))
    start[:, 0, 2] = wrap_angle(-np.pi + 0.05 + rng.uniform(0, 0.1, a))
    sd = np.array([1.0, 0.5, 0.2])
    res = pso_optimise(start, _quadratic(optimum, sd), np.array([0.5, 0.5, 0.2]), rng,
                       iterations=60, topology="particle")
    err = pose_difference(res.best, optimum) / sd
    assert np.max(np.abs(err)) < 5e-3, err
    assert np.all(res.best_fitness > -1e-5)
    assert np.all((res.best[:, 2] >= -np.pi) & (res.best[:, 2] < np.pi))


def test_swarm_topology_pulls_every_agent_towards_the_best_of_all():
    rng = np.random.default_rng(3)
    target = np.array([1.0, -2.0, 0.5])
    start = target + rng.normal(0.0, 2.0, size=(1, 30, 3))
    res = pso_optimise(start, _quadratic(target[None], 1.0), np.full(3, 1.0), rng,
                       iterations=80, topology="swarm")
    # one common optimum: every particle's best ends up at it
    assert np.max(np.abs(pose_difference(res.best, target[None]))) < 0.05


def test_velocity_clamp_is_respected():
    rng = np.random.default_rng(4)
    m, a = 6, 5
    v_max = np.array([0.01, 0.02, 0.001])
    start = rng.normal(0.0, 0.1, size=(a, m, 3))
    far = np.tile([10.0, -10.0, 1.0], (m, 1))  # every step runs towards it at full speed
    iters = 7
    res = pso_optimise(start, _quadratic(far, 1.0), v_max, rng, iterations=iters,
                       topology="particle")
    assert np.all(np.abs(res.velocity) <= v_max + 1e-15)
    travelled = np.abs(pose_difference(res.personal_best, start))
    assert np.all(travelled <= iters * v_max + 1e-12)
    # the clamp binds: the agents moved as far as it allows in x
    assert np.max(travelled[..., 0]) > 0.9 * iters * v_max[0]


def test_inactive_particles_never_become_the_social_best():
    rng = np.random.default_rng(5)
    start = np.zeros((1, 3, 3))
    start[0, 1] = [5.0, 5.0, 0.0]  # particle 1 sits at the optimum but is inactive
    res = pso_optimise(start, _quadratic(np.array([[5.0, 5.0, 0.0]] * 3), 1.0), np.ones(3),
                       rng, iterations=3, topology="swarm",
                       active=np.array([True, False, True]))
    assert np.isneginf(res.best_fitness[1])
    assert np.all(np.isfinite(res.best_fitness[[0, 2]]))


# --- pose Gaussians -------------------------------------------------------------------------
def test_sym3_inverse_and_pose_density_match_numpy():
    rng = np.random.default_rng(6)
    A = rng.normal(size=(7, 3, 3))
    cov = A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(3)
    inv, logdet = sym3_inverse(cov)
    np.testing.assert_allclose(inv, np.linalg.inv(cov), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(logdet, np.linalg.slogdet(cov)[1], rtol=1e-10)
    mean = rng.normal(size=(7, 3))
    x = rng.normal(size=(2, 7, 3))
    from scipy.stats import multivariate_normal

    d = pose_difference(x, mean)
    ref = np.array([[multivariate_normal(np.zeros(3), cov[m]).logpdf(d[k, m]) for m in range(7)]
                    for k in range(2)])
    np.testing.assert_allclose(PoseGaussian(mean, cov).logpdf(x), ref, rtol=1e-9)
    np.testing.assert_allclose(PoseGaussian(mean, precision=inv).logpdf(x), ref, rtol=1e-9)
