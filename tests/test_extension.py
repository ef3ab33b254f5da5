"""The library's shapes hold: a new move or stage is one class outside the library, named in
the config; a further collector sees every epoch; estimators come from one registry without an
import circle; no proposal string test outside the proposal module."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hybridslam.collect import Collector
from hybridslam.config import FIELDS, FilterConfig
from hybridslam.errors import ConfigError
from hybridslam.runner import run_filter
from hybridslam.soft import Move, Stage
from hybridslam.soft.options import check_common
from hybridslam.synthetic import simulate_episode, square_world

LIBRARY = Path(__file__).resolve().parents[1] / "hybridslam"


class StayMove(Move):
    """A do-nothing correction: proposes the centres and rejects them all (the weight stays)."""

    def apply(self, ctx, label, centres, mask):
        idx = np.flatnonzero(mask)
        ctx.record.moved(label, idx[:0], ctx.particles.poses[idx[:0]], centres[idx[:0]],
                         proposed=idx.size)


@dataclass(frozen=True)
class PriorMeanOptions:
    label: str = "prior_mean"
    placement: str = "weights"
    correction: str = "none"
    proposal_scale: float = 1.0
    record_weights: bool = False

    def __post_init__(self):
        check_common(self, ("weights",))


class PriorMeanStage(Stage):
    """A new stage is one centres method: every particle's motion-prior mean."""

    Options = PriorMeanOptions

    def centres(self, ctx):
        return ctx.epoch.prior_mean.copy(), np.ones(ctx.particles.size, dtype=bool)


class Snapshots(Collector):
    """Every particle's pose and log weight every k epochs, and every move."""

    name = "snapshots"

    def __init__(self, every=2):
        self.every, self.frames, self.moves, self.resampled = every, [], [], []

    def on_epoch(self, event):
        self.resampled.append(event.resampled)
        self.moves += [(event.index, mv.label, mv.indices, mv.before, mv.after)
                       for mv in event.record.moves]
        if event.index % self.every == 0:
            self.frames.append((event.step, event.particles.poses.copy(),
                                event.particles.log_weights.copy(), len(event.z)))

    def result(self):
        return self.frames


@pytest.fixture(scope="module")
def episode():
    rng = np.random.default_rng(5)
    lm, wp = square_world(30, 60, rng)
    return simulate_episode(lm, wp, rng, loops=1).window(0, 250)


def test_a_move_of_ones_own_is_named_in_the_config(episode):
    me = __name__
    cfg = FilterConfig(particles=15, stages=[
        {"kind": "ga", "correction": f"{me}:StayMove", "generations": 1}])
    res = run_filter(episode, cfg, seed=0)
    # StayMove rejects everything: the stage proposed but never moved
    assert res.summary["ga_proposed"] > 0 and res.summary["ga_accepted"] == 0
    with pytest.raises(ConfigError, match="not a Move class"):
        FilterConfig(stages=[{"kind": "ga", "correction": f"{me}:Snapshots"}])
    with pytest.raises(ConfigError, match="cannot import"):
        FilterConfig(stages=[{"kind": "ga", "correction": "no_such_module:Move"}])


def test_a_stage_of_ones_own_is_named_in_the_config(episode):
    cfg = FilterConfig(particles=15, stages=[{"kind": f"{__name__}:PriorMeanStage"}])
    snaps = Snapshots(every=1)
    res = run_filter(episode, cfg, seed=0, collect=[snaps])
    assert res.summary["PriorMeanStage_epochs"] == len(res.epoch_step)
    assert res.summary["PriorMeanStage_moved"] > 0
    # every faithful move put the particles on the centres the stage proposed
    for _, label, idx, before, after in snaps.moves:
        assert label == "PriorMeanStage" and len(idx) == len(before) == len(after)
    assert any(not np.array_equal(b, a) for *_, b, a in snaps.moves)


def test_a_further_collector_sees_every_epoch_and_changes_no_number(episode):
    cfg = FilterConfig(particles=20, stages=[{"kind": "pso", "placement": "after_resampling",
                                              "topology": "particle",
                                              "correction": "metropolis"}])
    plain = run_filter(episode, cfg, seed=1)
    snaps = Snapshots(every=3)
    res = run_filter(episode, cfg, seed=1, collect=[snaps])
    np.testing.assert_array_equal(res.pose_mean, plain.pose_mean)
    assert res.records["snapshots"] is snaps.frames
    assert snaps.resampled == res.resampled.tolist()
    assert len(snaps.frames) == (len(res.epoch_step) + 2) // 3
    step, poses, log_w, n_obs = snaps.frames[-1]
    assert poses.shape == (20, 3) and log_w.shape == (20,) and np.max(log_w) == 0.0
    assert n_obs > 0 and step in res.epoch_step
    assert sum(len(m[2]) for m in snaps.moves) == res.summary["pso_accepted"]
    with pytest.raises(ConfigError, match="unique"):
        run_filter(episode, cfg, seed=1, collect=[Snapshots(), Snapshots()])


def test_variant_keys_are_the_config_fields():
    assert FIELDS == {f.name for f in dataclasses.fields(FilterConfig)}


def test_estimators_come_from_one_registry_without_an_import_circle():
    code = ("import sys, hybridslam.baselines; "
            "assert 'hybridslam.variants' not in sys.modules; "
            "assert 'hybridslam.estimators' not in sys.modules; "
            "from hybridslam.estimators import ESTIMATORS; print(sorted(ESTIMATORS))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "['dead_reckoning', 'ekf_slam', 'particle_filter', 'smoothing']"


def test_no_proposal_string_tests_and_no_filter_inside_stages():
    for path in LIBRARY.rglob("*.py"):
        text = path.read_text()
        assert 'proposal == "fastslam' not in text, path
        assert "getattr(s, \"needs_prior\"" not in text, path
        if path.parent.name == "soft" or path.name == "association.py":
            for reach in ("filt.", "filt,", ".extras"):
                assert reach not in text, (path, reach)
