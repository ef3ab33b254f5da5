"""The hybrid on a real pybullet episode (testbed.sim.simulate, world "simple", a few seconds).

Measured while writing (seed 7, M = 50): dead reckoning 0.21 m RMSE, FastSLAM 1.0 0.13 m,
ga_pso_fastslam 0.11 m with median pose NEES ~170, ga_pso_fastslam_c 0.10 m with NEES ~6.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridslam.evaluation import evaluate
from hybridslam.variants import run_variant
from testbed.app.config import variant_spec
from testbed.app.paths import world_path
from testbed.sim.simulate import NoiseConfig, RobotConfig, SensorConfig, SimConfig, simulate
from testbed.sim.worlds import load_world

pytestmark = pytest.mark.sim

VARIANT_DIR = Path(__file__).resolve().parents[1] / "conf" / "variant"


@pytest.fixture(scope="module")
def episode():
    return simulate(world=load_world(world_path("simple")), robot=RobotConfig(),
                    sensor=SensorConfig(), noise=NoiseConfig(), sim=SimConfig(), seed=7).episode


def _run(episode, name, seed=0):
    spec = variant_spec(name)
    spec["particles"] = 50
    return evaluate(run_variant(episode, spec, seed), episode)


def test_the_hybrids_localise_on_a_physics_episode(episode):
    dr = evaluate(run_variant(episode, {"name": "dr", "kind": "dead_reckoning"}, 0), episode)
    fs1 = _run(episode, "fastslam1")
    faithful = _run(episode, "ga_pso_fastslam")
    corrected = _run(episode, "ga_pso_fastslam_c")
    for m in (faithful, corrected):
        assert m["rmse_pose_m"] < 0.8 * dr["rmse_pose_m"], (m["rmse_pose_m"], dr["rmse_pose_m"])
        assert m["rmse_pose_m"] < 1.5 * fs1["rmse_pose_m"]
        assert m["landmarks_mapped"] == len(episode.landmark_ids)
    assert 0.0 < corrected["ga_acceptance"] < 1.0 and 0.0 < corrected["pso_acceptance"] < 1.0
    # the GA postpones resampling: the hybrid keeps more distinct ancestors than FastSLAM 1.0
    # at the same particle count (measured: about 14 against 4-5 on average over the epochs)
    assert faithful["ancestors_mean"] > 2.0 * fs1["ancestors_mean"]
    assert faithful["ancestors_final"] > fs1["ancestors_final"]
    # the faithful hybrid is overconfident, the corrected one far less
    assert faithful["nees_pose_median"] > 5.0 * corrected["nees_pose_median"]
    assert np.isfinite(corrected["nees_pose_median"])
