"""The OMPL planner over disc obstacles: collision-free around a row of cylinders, shorter
than a fixed detour, reproducible for a seed; obstacles inflated by k sigma; the forest world
is valid by construction."""

import numpy as np
import pytest

from hybridslam.errors import ConfigError
from testbed.app.paths import world_path
from testbed.nav.geometry import polyline_free, polyline_length, shortcut
from testbed.nav.obstacles import Obstacles, inflate
from testbed.nav.planner import PLANNERS, OmplPlanner, PlannerConfig, plan_seed
from testbed.sim.forest import free_space_connected
from testbed.sim.worlds import load_world

ROW = np.array([[5.0, y] for y in np.arange(-4.0, 4.01, 1.0)])  # a wall of 9 cylinders
CYL_R, ROBOT_R = 0.3, 0.5
BOUNDS = (np.array([-5.0, -10.0]), np.array([15.0, 10.0]))
# the fixed detour: out to y = 6 beyond the row's end, across, and back
DETOUR = np.array([[0.0, 0.0], [0.0, 6.0], [10.0, 6.0], [10.0, 0.0]])


def _row_obstacles():
    return inflate(np.arange(len(ROW)), ROW, None, CYL_R, ROBOT_R, 0.0)


@pytest.mark.parametrize("name", PLANNERS)
def test_plan_around_a_row_is_free_and_shorter_than_the_detour(name):
    obs = _row_obstacles()
    assert not polyline_free([[0, 0], [10, 0]], obs.centres, obs.radii)  # straight is blocked
    res = OmplPlanner(PlannerConfig(planner=name, iterations=600)).plan(
        [0, 0], [10, 0], obs, BOUNDS, plan_seed(0, 0))
    assert res.exact
    assert np.allclose(res.path[0], [0, 0])
    assert np.hypot(*(res.path[-1] - [10, 0])) <= 0.25
    # against the true discs (cylinder + robot radius), checked exactly segment by segment
    assert polyline_free(res.path, ROW, np.full(len(ROW), CYL_R + ROBOT_R))
    assert res.length < polyline_length(DETOUR)
    # no shorter than the lower bound: around the row's end at y = +-(4 + 0.8)
    assert res.length >= 2 * np.hypot(5.0, 4.8) - 1e-9


@pytest.mark.parametrize("name", PLANNERS)
def test_planner_reproducible_for_a_seed(name):
    planner = OmplPlanner(PlannerConfig(planner=name, iterations=300))
    obs = _row_obstacles()
    a = planner.plan([0, 0], [10, 0], obs, BOUNDS, plan_seed(7, 3))
    OmplPlanner(PlannerConfig(planner=name, iterations=50)).plan(
        [0, 0], [10, 1], obs, BOUNDS, plan_seed(1, 1))  # other RNG use in between
    b = planner.plan([0, 0], [10, 0], obs, BOUNDS, plan_seed(7, 3))
    assert np.array_equal(a.path, b.path)
    assert a.iterations == b.iterations


def test_verbose_plans_log_ompl_but_not_its_false_reseed_error(capfd):
    planner = OmplPlanner(PlannerConfig(planner="rrtstar", iterations=100, verbose=True))
    obs = _row_obstacles()
    for index in range(2):  # the second setSeed comes after RNGs were made
        planner.plan([0, 0], [10, 0], obs, BOUNDS, plan_seed(0, index))
    err = "".join(capfd.readouterr())
    assert "RRTstar" in err  # verbose: OMPL's own log reaches the console
    assert "Random number generation already started" not in err


def test_other_seed_other_tree():
    planner = OmplPlanner(PlannerConfig(planner="rrtstar", iterations=300, simplify=False))
    obs = _row_obstacles()
    a = planner.plan([0, 0], [10, 0], obs, BOUNDS, plan_seed(0, 0))
    b = planner.plan([0, 0], [10, 0], obs, BOUNDS, plan_seed(0, 1))
    assert not np.array_equal(a.path, b.path)


def test_ompl_is_silent_on_failure(capfd):
    # goal walled in: OMPL would log warnings; nothing may reach stdout or stderr
    ring = np.column_stack([10 + 1.2 * np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False)),
                            1.2 * np.sin(np.linspace(0, 2 * np.pi, 24, endpoint=False))])
    obs = Obstacles(np.arange(24), ring, np.full(24, 0.5))
    res = OmplPlanner(PlannerConfig(iterations=200)).plan([0, 0], [10, 0], obs, BOUNDS, 5)
    assert not res.exact
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_inflation_is_k_sigma_of_the_major_axis():
    covs = np.array([[[0.04, 0.0], [0.0, 0.01]], [[0.0, 0.0], [0.0, 0.0]]])
    obs = inflate([3, 4], [[0, 0], [1, 1]], covs, 0.3, 1.0, 2.0)
    assert np.allclose(obs.radii, [1.3 + 2 * 0.2, 1.3])
    rot = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    turned = inflate([3], [[0, 0]], rot @ covs[0] @ rot.T, 0.3, 1.0, 2.0)
    assert np.isclose(turned.radii[0], obs.radii[0])


def test_clear_of_shrinks_a_disc_holding_the_robot():
    obs = Obstacles(np.arange(2), np.array([[0.0, 0.0], [5.0, 0.0]]), np.array([2.0, 2.0]))
    out = obs.clear_of([[1.0, 0.0]], 0.05, 0.35)
    assert np.isclose(out.radii[0], 0.95) and out.radii[1] == 2.0
    dropped = obs.clear_of([[0.1, 0.0]], 0.05, 0.35)
    assert len(dropped) == 1 and dropped.centres[0, 0] == 5.0


def test_shortcut_never_longer_and_free():
    obs = _row_obstacles()
    zig = np.array([[0, 0], [1, 3], [2, 6], [5, 6.5], [8, 6], [9, 3], [10, 0]], float)
    assert polyline_free(zig, obs.centres, obs.radii)
    short = shortcut(zig, obs.centres, obs.radii)
    assert polyline_length(short) <= polyline_length(zig)
    assert polyline_free(short, obs.centres, obs.radii)


def test_planner_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="planner.planner"):
        PlannerConfig(planner="astar")
    with pytest.raises(ConfigError, match="iterations"):
        PlannerConfig(iterations=0)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_forest_valid_by_construction(seed):
    w = load_world(world_path("forest"), seed=seed)
    g = w.generator
    clear = np.vstack([w.start_pose[:2], w.goals])
    d = np.linalg.norm(clear[:, None] - w.landmarks[None], axis=2)
    assert d.min() >= g["clearance"]
    assert free_space_connected(w.landmarks, w.landmark_radius, clear, g["area"],
                                g["passage"], 0.25)
    assert np.array_equal(load_world(world_path("forest"), seed=seed).landmarks, w.landmarks)


def test_forest_too_dense_is_a_clear_error():
    with pytest.raises(ConfigError, match="n_trees"):
        # a small field (the same path as a large one: every draw fails the passage check)
        load_world(world_path("forest"), area=[24.0, 16.0], n_trees=300, min_separation=0.5,
                   passage=3.0, edge=2.0)
