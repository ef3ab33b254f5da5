"""Threaded kernels give the serial kernels' bits: each kernel on random inputs, and whole
filters run with every threaded kernel forced on (any work size) against the serial forms.

With one thread allowed the threaded forms still compile and run (a one-thread parallel loop):
the check then covers the compiled parallel code but not a race, which needs two threads.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from hybridslam import compiled
from hybridslam.config import FilterConfig
from hybridslam.estimates import pose_estimate
from hybridslam.landmarks import ekf_update, measurement_loglik
from hybridslam.models.motion import propagate_block
from hybridslam.particles import ParticleSet
from hybridslam.runner import run_filter
from hybridslam.synthetic import simulate_episode, square_world
from hybridslam.variants import filter_config_from_mapping
from testbed.app.config import variant_spec

FIELDS = ("pose_mean", "pose_cov", "best_pose", "neff", "ancestors", "landmark_ids",
          "landmark_mean", "landmark_cov")


@pytest.fixture
def threads(monkeypatch):
    """Call ``threads(True)`` to run every threaded kernel threaded, ``threads(False)`` serial."""
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)

    def force(on: bool):
        monkeypatch.setattr(compiled, "_forced", on)
    return force


def _both(threads, fn):
    threads(False)
    serial = fn()
    threads(True)
    return serial, fn()


def _assert_same_bits(a, b):
    for x, y in zip(a, b, strict=True):
        assert np.asarray(x).dtype == np.asarray(y).dtype
        np.testing.assert_array_equal(x, y)


def test_work_threshold_and_thread_count_choose_the_form(monkeypatch):
    monkeypatch.setattr(numba, "get_num_threads", lambda: 2)
    assert compiled.use_threads(compiled.PARALLEL_WORK)
    assert not compiled.use_threads(compiled.PARALLEL_WORK - 1)
    monkeypatch.setattr(numba, "get_num_threads", lambda: 1)
    assert not compiled.use_threads(10 * compiled.PARALLEL_WORK)


@pytest.mark.parametrize("m", [257, 3 * 1024 + 5])  # one slice of the second moments, four
@pytest.mark.parametrize("lead", [(), (5,)])
def test_pose_estimate(threads, lead, m):
    rng = np.random.default_rng(1)
    poses = rng.normal(size=lead + (m, 3)) * [3.0, 3.0, 2.5]
    w = rng.random(m)
    w /= w.sum()
    a, b = _both(threads, lambda: pose_estimate(poses, w))
    _assert_same_bits(a, b)


def test_propagate_block(threads):
    rng = np.random.default_rng(2)
    poses, odo = rng.normal(size=(300, 3)), rng.normal(size=(9, 2))
    noise = rng.normal(size=(9, 300, 2))
    a, b = _both(threads, lambda: propagate_block(poses, odo, 0.025, noise))
    _assert_same_bits(np.atleast_1d(a), np.atleast_1d(b))


def _landmark_inputs(rng, lead=(), m=200, j=7):
    poses = rng.normal(size=lead + (m, 3))
    mu = rng.normal(size=(m, j, 2)) * 10
    S = np.eye(2) * rng.uniform(0.05, 1.0, (m, j, 1, 1))
    known = rng.random((m, j)) < 0.6
    z = np.column_stack([rng.uniform(1, 20, j), rng.uniform(-1.5, 1.5, j)])
    R = np.diag([0.1, 0.01])
    return poses, z, mu, S, known, R


@pytest.mark.parametrize("lead", [(), (3,)])
def test_measurement_loglik(threads, lead):
    args = _landmark_inputs(np.random.default_rng(3), lead)
    a, b = _both(threads, lambda: measurement_loglik(*args))
    _assert_same_bits([a], [b])


def test_ekf_update(threads):
    args = _landmark_inputs(np.random.default_rng(4))
    a, b = _both(threads, lambda: ekf_update(*args))
    _assert_same_bits(a, b)


def test_copy_on_write_gather_and_scatter(threads):
    def run():
        rng = np.random.default_rng(5)
        m, n = 40, 300
        p = ParticleSet.at_pose([0.0, 0.0, 0.0], m, capacity=n)
        p.set_maps(rng.normal(size=(m, n, 2)), np.eye(2) * rng.uniform(0.1, 1, (m, n, 1, 1)),
                   rng.random((m, n)) < 0.7)
        for _ in range(5):  # shared pages after resampling, written by several particles
            p = p.take(np.sort(rng.integers(0, m, m)))
            rows = np.repeat(np.arange(m), 4)
            slots = np.concatenate([rng.choice(n, 4, replace=False) for _ in range(m)])
            p.scatter(rows, slots, rng.normal(size=(rows.size, 2)),
                      np.eye(2) * rng.uniform(0.1, 1, (rows.size, 1, 1)))
            p.forget(rows[::7], slots[::7])
        gathered = p.gather(np.tile(np.arange(0, n, 3), (m, 1)))
        return (p.means, p.covs, p.known, p.page_table, *gathered)
    a, b = _both(threads, run)
    _assert_same_bits(a, b)


@pytest.fixture(scope="module")
def episode():
    rng = np.random.default_rng(7)
    lm, wp = square_world(40, 60, rng)
    return simulate_episode(lm, wp, rng, loops=1).window(0, 240)


@pytest.mark.parametrize("config", [
    FilterConfig(proposal="fastslam1", particles=60),
    FilterConfig(proposal="fastslam2", particles=60),
    FilterConfig(proposal="fastslam1", particles=60, association="unknown"),
    "ga_pso_fastslam",
], ids=["fastslam1", "fastslam2", "fastslam1-unknown", "ga_pso_fastslam"])
def test_whole_filter(threads, episode, config):
    if isinstance(config, str):
        spec = variant_spec(config)
        spec["particles"] = 40
        config = filter_config_from_mapping(spec)
    a, b = _both(threads, lambda: run_filter(episode, config, seed=4))
    _assert_same_bits([getattr(a, f) for f in FIELDS], [getattr(b, f) for f in FIELDS])
