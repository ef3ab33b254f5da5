"""task=navigate end to end in the real pybullet simulation: truth-steered navigation reaches
every forest goal without contact; an estimate-steered short episode completes and its metrics
agree with the contact log; the config groups compose and check their keys."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from hybridslam.errors import ConfigError
from testbed.app.config import build_settings, conf_dir
from testbed.app.run import run
from testbed.nav.metrics import contact_events

CONF = conf_dir()


def compose_cfg(*overrides):
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF), job_name="test_nav"):
        return compose(config_name="config", overrides=list(overrides))


def _run(tmp_path, *overrides):
    cfg = compose_cfg("world=forest", "task=navigate", "plots=false", "progress=false",
                      *overrides)
    return run(cfg, tmp_path, overrides)


@pytest.mark.sim
@pytest.mark.parametrize("seed", [0, 3])
def test_truth_steered_navigation_reaches_every_goal_without_contact(tmp_path, seed):
    m = _run(tmp_path, f"seed={seed}", f"world.seed={seed}", "variant=fastslam1",
             "variant.particles=5")
    assert m["goals_total"] == 3
    assert m["goals_reached"] == 3 and m["goal_share"] == 1.0
    assert m["collision_events"] == 0 and m["contact_time_s"] == 0.0
    assert m["landmark_contacts"] == 0
    assert m["min_clearance_m"] > 0
    assert all(t is not None for t in m["time_to_goal_s"])
    assert np.all(np.diff(m["time_to_goal_s"]) > 0)
    assert m["reference_exact"]
    # a planner on a partly seen map can be shorter than on the full one, never much longer
    assert 0.8 < m["path_length_ratio"] < 1.5
    plans = json.loads((tmp_path / "plans.json").read_text())
    assert len(plans["plans"]) == m["replans"]
    assert sum(m["replans_by_reason"].values()) == m["replans"]


@pytest.mark.sim
@pytest.mark.parametrize("variant", [["variant=fastslam1", "variant.particles=10"],
                                     ["variant=ekf_slam"], ["variant=dead_reckoning"]],
                         ids=lambda v: v[0][8:])
def test_estimate_steered_short_episode_metrics_match_the_contact_log(tmp_path, variant):
    m = _run(tmp_path, "seed=2", "world.seed=2", *variant,
             "sim.steer_by=estimate", "task.time_limit_s=25", "planner.iterations=300")
    assert m["steer_by"] == "estimate" and m["variant"] == variant[0][8:]
    # missed goals and contacts are the run's outcome, not an incomplete run
    assert m["status"] == "complete" and m["incomplete_reasons"] == []
    assert m["sim_time_s"] <= 25.0 + 1e-9
    dt = 1.0 / 40
    # the contact log is the simulator's: steps in contact = landmark_contacts
    assert m["contact_time_s"] == pytest.approx(m["landmark_contacts"] * dt)
    assert m["collision_events"] <= m["landmark_contacts"]
    assert (m["collision_events"] == 0) == (m["landmark_contacts"] == 0)
    if m["collision_events"] == 0:
        assert m["min_clearance_m"] > -1e-3
    else:
        assert m["min_clearance_m"] < 0.05
    assert m["goals_reached"] <= m["goals_declared"] <= 3
    assert m["replans"] >= 1 and m["planning_wall_s"] > 0
    missed = [t is None for t in m["time_to_goal_s"]]
    assert sum(missed) == 3 - m["goals_declared"]


def test_contact_events_count_runs():
    assert contact_events([0, 1, 1, 0, 1, 0, 0, 1]) == 3
    assert contact_events([]) == 0


def test_navigate_config_errors():
    with pytest.raises(ConfigError, match="goals"):
        build_settings(compose_cfg("world=simple", "task=navigate"))
    with pytest.raises(ConfigError, match="goal_tolerance"):
        build_settings(compose_cfg("world=forest", "task=navigate", "task.goal_tolerance=-1"))
    with pytest.raises(ConfigError, match="planner"):
        build_settings(compose_cfg("world=forest", "task=navigate", "planner.planner=astar"))
    # a goal in or next to a tree: the planner would shrink its disc and drive through it
    with pytest.raises(ConfigError, match=r"goal 0 \(8, 4.1\) 0.10 m from landmark"):
        build_settings(compose_cfg("world=simple", "task=navigate", "task.goals=[[8.0,4.1]]"))
    with pytest.raises(ConfigError, match="goal 1 .*needs >= 1.37 m"):
        build_settings(compose_cfg("world=simple", "task=navigate",
                                   "task.goals=[[5,5],[8.0,5.0]]"))
    with pytest.raises(ConfigError, match="pairs"):  # not two goals (1, 2) and (3, 4)
        build_settings(compose_cfg("world=simple", "task=navigate", "task.goals=[[1,2,3,4]]"))
    with pytest.raises(ConfigError, match="world.passage=2.0 m is narrower"):
        build_settings(compose_cfg("world=forest", "task=navigate", "world.passage=2.0"))
    with pytest.raises(ConfigError, match="goal_threshold=0.6 m must be below"):
        build_settings(compose_cfg("world=forest", "task=navigate", "planner.goal_threshold=0.6"))
    s = build_settings(compose_cfg("world=simple", "task=navigate", "task.goals=[[5,5]]"))
    assert np.array_equal(s.task.goal_array(s.world.goals), [[5.0, 5.0]])
    assert build_settings(compose_cfg("world=webmap")).task is None
    assert build_settings(compose_cfg("world=webmap", "task=navigate")).world.goals.shape == (4, 2)


@pytest.mark.parametrize("name", ["rrtstar", "informed_rrtstar", "rrtconnect", "prmstar"])
def test_planner_group_files(name):
    s = build_settings(compose_cfg("world=forest", "task=navigate", f"planner={name}"))
    assert s.planner.planner == name


def test_no_ompl_output_at_interpreter_exit():
    code = ("import numpy as np\n"
            "from testbed.nav.planner import OmplPlanner, PlannerConfig\n"
            "from testbed.nav.obstacles import Obstacles\n"
            "o = Obstacles(np.arange(1), np.array([[5.0, 0.0]]), np.array([1.0]))\n"
            "p = OmplPlanner(PlannerConfig(planner='prmstar', iterations=100))\n"
            "r = p.plan([0, 0], [10, 0], o, ([-5, -5], [15, 5]), 3)\n"
            "assert r.exact\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout == "" and out.stderr == ""


def test_the_animation_draws_the_planner_obstacles_and_plans(tmp_path):
    """plots.animation on a navigation run: the scene carries the inflated discs the planner
    used (wider than the cylinders) and every plan at the step it was made."""
    from testbed.app.scene import load_scene

    overrides = ["world=forest", "task=navigate", "sim.steer_by=estimate", "variant=fastslam1",
                 "variant.particles=20", "task.time_limit_s=15", "progress=false",
                 "plots.animation=true", "plots.format=gif", "plots.duration_s=2",
                 "plots.dpi=40"]
    m = run(compose_cfg(*overrides), tmp_path, overrides)
    scene = load_scene(tmp_path)
    assert scene.obstacles is not None and len(scene.obstacles) > 0
    assert np.all(scene.obstacles[:, 2] > 0.3)  # cylinder radius + robot radius + k sigma
    assert (tmp_path / "animation.gif").stat().st_size > 0
    plans = json.loads((tmp_path / "plans.json").read_text())["plans"]
    assert len(plans) >= 1 and m["replans"] >= 0


def test_the_navigation_preset_composes_for_all_six_estimators():
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        base = compose("config", overrides=["+experiment=navigation"], return_hydra_config=True)
    variants = base.hydra.sweeper.params.variant.split(",")
    assert set(variants) == {"fastslam1", "fastslam2", "ga_pso_fastslam", "ga_pso_fastslam_c",
                             "ekf_slam", "dead_reckoning"}
    for v in variants:
        over = ["+experiment=navigation", f"variant={v}", "seed=100"]
        s = build_settings(compose_cfg(*over), over)
        assert s.sim.steer_by == "estimate" and s.task is not None and s.world.name == "forest"
