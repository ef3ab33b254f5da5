"""Copy-on-write landmark pages: sharing after resampling, copies only of written pages, reclaim."""

from __future__ import annotations

import numpy as np

from hybridslam.pages import PAGE, PagePool
from hybridslam.particles import ParticleSet


def _set(m=6, n=3 * PAGE, seed=0):
    rng = np.random.default_rng(seed)
    p = ParticleSet.at_pose([0.0, 0.0, 0.0], m, capacity=n)
    p.set_maps(rng.normal(size=(m, n, 2)), np.eye(2) * rng.uniform(0.1, 1, (m, n, 1, 1)),
               rng.random((m, n)) < 0.7)
    return p, rng


def test_resampling_shares_pages_and_a_write_copies_only_its_page():
    p, rng = _set()
    dense = p.means.copy(), p.covs.copy(), p.known.copy()
    q = p.take([2, 2, 2, 5, 0, 2])
    assert set(np.unique(q.page_table)) <= set(np.unique(p.page_table))  # nothing copied
    used = p.pool.size - p.pool._free.size
    q.scatter([1], [PAGE + 3], [[7.0, 7.0]], [np.eye(2)])
    assert p.pool.size - p.pool._free.size == used + 1  # one page, not a map
    # the written page differs, the others are still shared with the siblings and the parent
    assert q.page_table[1, 1] != q.page_table[0, 1]
    np.testing.assert_array_equal(q.page_table[1, [0, 2]], q.page_table[0, [0, 2]])
    np.testing.assert_array_equal(q.means[1, PAGE + 3], [7.0, 7.0])
    np.testing.assert_array_equal(np.delete(q.means[1], PAGE + 3, 0),
                                  np.delete(dense[0][2], PAGE + 3, 0))
    for a, b in zip((p.means, p.covs, p.known), dense, strict=True):
        np.testing.assert_array_equal(a, b)  # the parent never changed
    np.testing.assert_array_equal(q.means[0], dense[0][2])
    # a second write to the now-owned page copies nothing more
    q.scatter([1], [PAGE + 4], [[8.0, 8.0]], [np.eye(2)])
    assert p.pool.size - p.pool._free.size == used + 1


def test_growing_points_new_slots_at_the_blank_page():
    p, _ = _set(n=PAGE)
    p.ensure_capacity(PAGE + 1)
    assert p.capacity == 2 * PAGE and np.all(p.page_table[:, 1] == 0)
    assert not p.known[:, PAGE:].any()
    np.testing.assert_array_equal(p.covs[:, PAGE:], np.broadcast_to(np.eye(2), (6, PAGE, 2, 2)))
    p.scatter([0], [PAGE], [[1.0, 2.0]], [np.eye(2) * 3])
    assert p.known[0, PAGE] and not p.known[1:, PAGE].any()
    assert not p.pool.known[0].any()  # the blank page is never written


def test_pages_of_dead_sets_are_reclaimed_so_memory_stays_bounded():
    rng = np.random.default_rng(1)
    m, n = 50, 8 * PAGE
    p = ParticleSet.at_pose([0.0, 0.0, 0.0], m, capacity=n)
    sizes = []
    for _ in range(200):  # resample, then every particle writes a few landmarks
        p = p.take(np.sort(rng.integers(0, m, m)))
        rows = np.repeat(np.arange(m), 3)
        slots = rng.choice(n, (m, 3)).ravel()
        key = np.unique(rows * n + slots)
        rows, slots = np.divmod(key, n)
        p.scatter(rows, slots, rng.normal(size=(rows.size, 2)),
                  np.broadcast_to(np.eye(2), (rows.size, 2, 2)))
        sizes.append(p.pool.size)
    # a dense copy per resample would hold 200 maps; the pool stays within a few live sets
    assert sizes[-1] <= 4 * m * (n // PAGE)
    assert sizes[-1] == sizes[100]  # no growth once reclaim keeps up


def test_pool_alloc_hands_out_distinct_unused_pages():
    pool = PagePool(4)
    a = pool.alloc(3)
    assert sorted(a.tolist()) == [1, 2, 3] and 0 not in a
    b = pool.alloc(5)  # nobody registered: everything but the blank page is reclaimable
    assert len(set(b.tolist())) == 5 and 0 not in b


def test_max_trace_from_pages_equals_the_dense_maps():
    p, _ = _set()
    q = p.take([1, 1, 4, 0, 3, 3])
    q.forget([0, 2], [0, 5])
    want = np.max(np.where(q.known, q.covs[..., 0, 0] + q.covs[..., 1, 1], 0.0), axis=1)
    np.testing.assert_array_equal(q.max_trace(), want)
    assert ParticleSet.at_pose([0, 0, 0], 3).max_trace().tolist() == [0.0, 0.0, 0.0]


def test_forget_after_the_pool_grows_writes_the_grown_pool():
    """Regression: forgetting shared slots copies pages, which may reallocate the pool; the
    write must land in the new arrays (it once indexed the old, smaller one: IndexError)."""
    from hybridslam.particles import PAGE, ParticleSet

    m = 300
    p = ParticleSet.at_pose(np.zeros(3), m, capacity=2 * PAGE)
    rows = np.arange(m)
    p = p.take(np.zeros(m, dtype=int))  # every particle shares particle 0's pages
    size = p.pool.size
    # no free page and nothing to reclaim: the copies of this forget must grow the pool
    p.pool._free = p.pool._free[:0]
    p.pool._reclaim = lambda: None
    p.forget(rows, np.full(m, PAGE + 1))
    assert p.pool.size > size, "the scenario must make the pool grow"
    assert not p.known[:, PAGE + 1].any()
    p.scatter(rows, np.full(m, 1), np.ones((m, 2)), np.tile(np.eye(2), (m, 1, 1)))
    assert p.known[:, 1].all() and not p.known[:, PAGE + 1].any()
