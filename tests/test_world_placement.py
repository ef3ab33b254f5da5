"""Random world placement (issue 9, section 2): the KD-tree placement accepts exactly the
landmarks the former pairwise loop accepted (digests recorded from it), and an impossible
density fails at once."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from hybridslam.errors import ConfigError
from testbed.app.paths import world_path
from testbed.sim.worlds import load_world, random_landmarks

GOLDEN = Path(__file__).resolve().parent / "golden" / "world_placements.json"
CASES = json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_placements_match_the_pairwise_loop(name):
    case = CASES[name]
    w = load_world(world_path("random"), **case["overrides"])
    digest = hashlib.sha256(np.ascontiguousarray(w.landmarks).tobytes()
                            + np.ascontiguousarray(w.waypoints).tobytes()).hexdigest()
    assert w.n_landmarks == case["n"]
    assert digest == case["sha256"]


def _pairwise(n, area, rng, path, clearance, min_separation):
    """The former placement loop, kept here as the reference."""
    from testbed.sim.worlds import _segment_distance

    half = np.asarray(area, dtype=float) / 2
    accepted = np.zeros((0, 2))
    for _ in range(50):
        if accepted.shape[0] >= n:
            break
        cand = rng.uniform(-half, half, size=(max(2 * (n - accepted.shape[0]), 16), 2))
        cand = cand[_segment_distance(cand, path) >= clearance]
        keep = list(accepted)
        for c in cand:
            if len(keep) >= n:
                break
            if not keep or np.min(np.sum((np.asarray(keep) - c) ** 2, axis=1)) >= min_separation**2:
                keep.append(c)
        accepted = np.asarray(keep, dtype=float).reshape(-1, 2)
    return accepted[:n]


@pytest.mark.parametrize("n, area, sep, seed", [(200, (60, 40), 2.0, 1), (500, (50, 50), 1.5, 2),
                                                (30, (10, 10), 1.0, 3)])
def test_same_as_the_pairwise_loop_in_crowded_areas(n, area, sep, seed):
    path = np.array([[0.0, 0.0], [10.0, 5.0], [-5.0, 8.0]])
    a = random_landmarks(n, area, np.random.default_rng(seed), path=path, clearance=1.0,
                         min_separation=sep)
    b = _pairwise(n, area, np.random.default_rng(seed), path, 1.0, sep)
    np.testing.assert_array_equal(a, b)


def test_impossible_density_fails_at_once():
    with pytest.raises(ConfigError, match="cannot place 100000 landmarks.*disks alone cover"):
        load_world(world_path("random"), n_landmarks=100000)


def test_progress_is_reported():
    calls = []
    random_landmarks(50, (100, 100), np.random.default_rng(0), progress=lambda a, b: calls.append(
        (a, b)))
    assert calls and calls[-1] == (50, 50)
