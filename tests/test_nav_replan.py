"""The navigator's replanning policy and goal claims, on a kinematic robot (no pybullet): a
path still free is kept at the period and after an on-path estimate jump; a blocked or
strayed-from path is replanned; failed plans back off; a goal is claimed inside
``claim_radius`` only; the disc grid answers exactly as the numpy geometry; deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from hybridslam.errors import ConfigError
from testbed.nav.disc_grid import DiscGrid
from testbed.nav.geometry import point_clearance, segment_free
from testbed.nav.navigator import NavigateConfig, Navigator
from testbed.nav.planner import PlannerConfig, PlanResult
from testbed.sim.controller import ControllerConfig

DT = 1.0 / 40
CYL_R, ROBOT_R = 0.3, 0.5


class FixedMap:
    """A map source whose landmarks the test sets: ``(ids, means, zero covs)``."""

    def __init__(self, xy=()):
        self.xy = np.asarray(xy, float).reshape(-1, 2)

    def observed(self, ids):
        pass

    def current(self):
        n = self.xy.shape[0]
        return np.arange(n), self.xy.copy(), np.zeros((n, 2, 2))


def navigator(goals, world=None, seed=0, **task):
    return Navigator(goals, NavigateConfig(**task), PlannerConfig(iterations=300),
                     ControllerConfig(), DT, world or FixedMap(), ROBOT_R, CYL_R, seed)


def drive(nav, pose, seconds, shift=None):
    """Unicycle steps from ``pose`` (3,) for ``seconds``; ``shift(k, pose)`` may move the
    pose handed to the navigator (an estimate error). Returns the last pose."""
    pose = np.asarray(pose, float).copy()
    for k in range(int(round(seconds / DT))):
        seen = pose if shift is None else shift(k, pose)
        v, w = nav.command(seen)
        pose = pose + DT * np.array([v * np.cos(pose[2]), v * np.sin(pose[2]), w])
        if nav.done:
            break
    return pose


def reasons(nav):
    return [p.reason for p in nav.plans]


def test_a_free_path_is_not_replanned_at_the_period():
    nav = navigator([[40.0, 0.0]])
    drive(nav, [0, 0, 0], 20.0)  # 2.5 periods of 8 s
    assert reasons(nav) == ["initial"]
    assert not nav.done


def test_a_path_blocked_by_a_new_landmark_is_replanned():
    world = FixedMap()
    nav = navigator([[40.0, 0.0]], world)
    pose = drive(nav, [0, 0, 0], 2.0)
    world.xy = np.array([[20.0, 0.0]])  # a tree mapped on the straight path
    nav.observed([0])
    drive(nav, pose, 1.0)
    assert reasons(nav) == ["initial", "collision"]
    new = nav.plans[-1]
    assert segment_free(new.path[0], new.path[1], world.xy, [CYL_R + ROBOT_R]) or \
        len(new.path) > 2


def test_an_approximate_plan_is_retried_at_the_period():
    ring = 20 + 1.6 * np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 16, endpoint=False)),
                                       np.sin(np.linspace(0, 2 * np.pi, 16, endpoint=False))])
    nav = navigator([[20.0, 0.0]], FixedMap(ring - [0, 20]))  # the goal walled in
    drive(nav, [0, 0, 0], 9.0)
    assert not nav.plans[0].exact
    assert reasons(nav) == ["initial", "period"]
    assert nav.plans[1].t == pytest.approx(8.0)


def test_the_end_of_an_approximate_plan_is_replanned_without_a_period():
    # replan_period_s = 0 ("never by period"): a plan that stopped 15 m short left the robot
    # standing at its end for the rest of the run
    # (at 1 m/s the robot stops within jump_m past a path's end: no jump replans it)
    nav = Navigator([[20.0, 0.0]], NavigateConfig(speed=1.0),
                    PlannerConfig(iterations=300, replan_period_s=0.0),
                    ControllerConfig(), DT, FixedMap(), ROBOT_R, CYL_R, 0)
    calls = []

    def plan(start, goal, obs, bounds, seed):
        calls.append(round(nav._k * DT - DT, 6))
        if len(calls) < 3:  # two approximate plans, each ending 1 m further
            return PlanResult(np.array([start, [4.0 + len(calls), 0.0]]), False, 1, 0.0)
        return PlanResult(np.array([start, goal]), True, 1, 0.0)

    nav.planner.plan = plan
    drive(nav, [0, 0, 0], 30.0)
    assert reasons(nav)[:3] == ["initial", "approximate", "approximate"]
    assert nav.done and nav.visited == 1
    # the second retry waits 2 s after the second approximate plan, not 1
    assert calls[2] - calls[1] >= 2.0 - 1e-9 and calls[1] - calls[0] >= 1.0


def test_an_estimate_jump_along_the_path_keeps_it_a_jump_off_it_replans():
    nav = navigator([[40.0, 0.0]])
    pose = drive(nav, [0, 0, 0], 2.0)
    ahead = pose + [1.5, 0, 0]  # jumps 1.5 m > jump_m, still on the (straight) path
    pose = drive(nav, ahead, 0.5)
    assert reasons(nav) == ["initial"]
    drive(nav, pose + [0, 1.5, 0], 0.1)  # now 1.5 m off the path
    assert reasons(nav) == ["initial", "jump"]


def test_failed_plans_back_off():
    nav = navigator([[40.0, 0.0]])
    tries = []

    def fail(start, goal, obs, bounds, seed):
        tries.append(round(nav._k * DT - DT, 6))
        return PlanResult(np.zeros((0, 2)), False, 1, 0.0)

    nav.planner.plan = fail
    drive(nav, [0, 0, 0], 32.0)
    assert tries == [0.0, 1.0, 3.0, 7.0, 15.0, 23.0, 31.0]  # 1, 2, 4, 8, 8, 8 s apart
    assert reasons(nav) == ["initial"] + ["retry"] * 6


def test_a_goal_is_claimed_inside_claim_radius_only():
    nav = navigator([[10.0, 0.0], [20.0, 0.0]], goal_tolerance=1.0, claim_radius=0.4)
    nav.command(np.array([9.3, 0.0, 0.0]))  # within the tolerance, outside the claim radius
    assert nav.visited == 0 and not nav.arrivals
    nav.command(np.array([9.65, 0.0, 0.0]))
    assert nav.visited == 1 and nav.arrivals[0].goal == 0
    assert np.hypot(*(nav.arrivals[0].at - [10.0, 0.0])) < 0.4


def test_claim_radius_default_and_check():
    assert NavigateConfig().claim_radius == 0.5 < NavigateConfig().goal_tolerance
    with pytest.raises(ConfigError, match="claim_radius"):
        NavigateConfig(goal_tolerance=0.4)  # the default claim radius 0.5 is outside it
    with pytest.raises(ConfigError, match="claim_radius"):
        NavigateConfig(claim_radius=0.0)


def test_reached_goals_are_claimed_within_claim_radius_by_a_driving_robot():
    trees = FixedMap([[8.0, 0.4], [14.0, -3.0], [17.0, 3.0]])
    nav = navigator([[20.0, 0.0], [20.0, 10.0]], trees)
    drive(nav, [0, 0, 0], 60.0)
    assert nav.done
    for a in nav.arrivals:
        assert np.hypot(*(a.at - nav.goals[a.goal])) < nav.task.claim_radius


def test_navigation_is_deterministic_for_a_seed():
    trees = [[8.0, 0.4], [14.0, -3.0], [17.0, 3.0], [12.0, 2.0]]
    runs = []
    for _ in range(2):
        nav = navigator([[20.0, 0.0]], FixedMap(trees), seed=5)
        # an estimate with a deterministic wobble, so the policy is exercised
        drive(nav, [0, 0, 0], 20.0, shift=lambda k, p: p + [0, 0.3 * np.sin(0.05 * k), 0])
        runs.append(nav)
    a, b = runs
    assert reasons(a) == reasons(b)
    assert all(np.array_equal(p.path, q.path) for p, q in zip(a.plans, b.plans, strict=True))
    assert [x.t for x in a.arrivals] == [x.t for x in b.arrivals]


def test_disc_grid_agrees_with_the_numpy_geometry():
    rng = np.random.default_rng(3)
    c = rng.uniform([0, 0], [60, 40], (60, 2))
    r = rng.uniform(1.0, 2.2, 60)
    grid = DiscGrid(c, r)
    a = rng.uniform([-5, -5], [65, 45], (3000, 2))
    b = a + rng.normal(0, 4, (3000, 2))
    b[:300] = rng.uniform([-5, -5], [65, 45], (300, 2))  # long segments: the numpy path
    # nearly tangent segments: a horizontal line passing a disc at its radius +- 1e-9
    y = c[:50, 1] + r[:50] + rng.choice([-1e-9, 1e-9], 50)
    a[-50:], b[-50:] = np.column_stack([c[:50, 0] - 3, y]), np.column_stack([c[:50, 0] + 3, y])
    for p, q in zip(a, b, strict=True):
        assert grid.segment_free(*p, *q) == segment_free(p, q, c, r)
        assert grid.point_free(*p) == bool(point_clearance(p, c, r)[0] > 0)
    assert DiscGrid(np.zeros((0, 2)), np.zeros(0)).segment_free(0, 0, 1, 1)


def test_a_robot_a_hair_behind_its_progress_is_on_the_path():
    from testbed.nav.follower import PurePursuit

    f = PurePursuit(1.5, 2.0, ControllerConfig(), DT)
    f.set_path(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))
    f.s = 3.0
    s, off = f.project(np.array([2.999, 0.01]))  # 1 mm behind progress, 1 cm aside
    assert s == 3.0 and off == pytest.approx(np.hypot(0.001, 0.01))
    s, off = f.project(np.array([9.0, 4.0]))  # nearer the second leg
    assert s == pytest.approx(14.0) and off == pytest.approx(1.0)
