"""Navigation outcomes (testbed/nav/metrics.py) on hand-made paths: the true pose a claim was
made on, the driven length from the start, a path ratio only against exact reference plans,
and the clearance to the robot's real footprint (chassis, wheels, caster)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from testbed.nav.metrics import footprint_clearance, navigation_metrics
from testbed.nav.navigator import Arrival
from testbed.sim.robot import RobotConfig

ROBOT = RobotConfig()
DT = 0.025


def _navigator(goals, arrivals):
    return SimpleNamespace(goals=np.asarray(goals, float), total=len(goals), arrivals=arrivals,
                           plans=[], planning_wall_s=0.0)


def _straight(n, speed=1.5):
    """The pose after each of n steps driving along +x from the origin at ``speed``."""
    x = speed * DT * np.arange(1, n + 1)
    return np.column_stack([x, np.zeros(n), np.zeros(n)])


def _metrics(nav, truth, reference=None, tolerance=1.0):
    return navigation_metrics(nav, np.zeros(3), truth, np.zeros(len(truth), bool), DT,
                              np.array([[50.0, 50.0]]), 0.3, ROBOT, tolerance, reference)


def test_a_claim_is_scored_on_the_pose_it_was_made_on():
    # a claim at t = k dt steers by the pose after step k - 1 (truth[k - 1]); truth[k] is one
    # step further on, 3.75 cm closer at 1.5 m/s and 40 Hz
    truth = _straight(40)
    k = 20
    goal = [truth[k - 1, 0] + 0.475, 0.0]
    m = _metrics(_navigator([goal], [Arrival(0, k * DT)]), truth)
    assert m["goal_errors_m"][0] == pytest.approx(0.475)
    # a claim before the first step is made on the start pose
    m0 = _metrics(_navigator([[0.3, 0.4]], [Arrival(0, 0.0)]), truth)
    assert m0["goal_errors_m"][0] == pytest.approx(0.5)
    # on the tolerance's edge: reached on the claimed pose's distance, not the next step's
    edge = [truth[k - 1, 0] + 1.02, 0.0]
    assert _metrics(_navigator([edge], [Arrival(0, k * DT)]), truth)["goals_reached"] == 0


def test_the_driven_length_starts_at_the_start_pose():
    truth = _straight(400)
    m = _metrics(_navigator([[99.0, 0.0]], []), truth)
    assert m["path_length_m"] == pytest.approx(1.5 * DT * 400)


def test_the_path_ratio_needs_exact_reference_plans():
    truth = _straight(400)
    k = 200
    nav = _navigator([[truth[k - 1, 0], 0.0], [99.0, 0.0]], [Arrival(0, k * DT)])
    exact = [SimpleNamespace(length=5.0, exact=True), SimpleNamespace(length=4.0, exact=True)]
    m = _metrics(nav, truth, exact)
    assert m["path_length_ratio"] == pytest.approx(1.5 * DT * k / 5.0)  # the legs completed
    failed = [SimpleNamespace(length=3.0, exact=False), exact[1]]  # an approximate plan
    assert _metrics(nav, truth, failed)["path_length_ratio"] is None
    # an inexact reference leg not yet driven does not matter
    later = [exact[0], SimpleNamespace(length=1.0, exact=False)]
    assert _metrics(nav, truth, later)["path_length_ratio"] == pytest.approx(m["path_length_ratio"])


def _brute_force_clearance(centre, radius):
    """Distance from a cylinder to a dense sampling of the footprint's parts (robot at the
    origin facing +x)."""
    rear = ROBOT.chassis_rear
    front = ROBOT.chassis_length - rear
    g = np.linspace(0.0, 1.0, 401)
    parts = []
    cx, cy = np.meshgrid(-rear + (front + rear) * g, ROBOT.chassis_width * (g - 0.5))
    parts.append(np.column_stack([cx.ravel(), cy.ravel()]))
    for sign in (-1, 1):
        wx, wy = np.meshgrid(ROBOT.wheel_radius * (2 * g - 1),
                             sign * (ROBOT.track_width / 2 + ROBOT.wheel_width * (g - 0.5)))
        parts.append(np.column_stack([wx.ravel(), wy.ravel()]))
    a, r = np.meshgrid(2 * np.pi * g, ROBOT.caster_radius * g)
    parts.append(np.column_stack([-ROBOT.caster_offset + (r * np.cos(a)).ravel(),
                                  (r * np.sin(a)).ravel()]))
    pts = np.vstack(parts)
    return np.hypot(*(pts - centre).T).min() - radius


def test_clearance_is_to_the_footprint_not_a_box_at_the_wheels_width():
    side = ROBOT.chassis_width / 2
    # beside the rear overhang, 10 cm off the chassis side: the wheels' width along the whole
    # chassis made this a touch (-0.07 m)
    beside_rear = footprint_clearance(np.zeros((1, 3)), [[-0.9, side + 0.4]], 0.3, ROBOT)
    assert beside_rear[0] == pytest.approx(0.1)
    beside_wheel = footprint_clearance(np.zeros((1, 3)), [[0.0, -(ROBOT.track_width / 2
                                       + ROBOT.wheel_width / 2 + 0.4)]], 0.3, ROBOT)
    assert beside_wheel[0] == pytest.approx(0.1)
    # the caster's disc reaches 5 cm behind the chassis box
    behind = footprint_clearance(np.zeros((1, 3)), [[-ROBOT.caster_offset - 0.15 - 0.4, 0.0]],
                                 0.3, ROBOT)
    assert behind[0] == pytest.approx(0.1)
    rng = np.random.default_rng(0)
    for centre in rng.uniform([-2.5, -2.0], [2.0, 2.0], size=(40, 2)):
        got = footprint_clearance(np.zeros((1, 3)), [centre], 0.3, ROBOT)[0]
        if got > 0:  # inside, the brute force measures to the nearest sample, not 0
            assert got == pytest.approx(_brute_force_clearance(centre, 0.3), abs=4e-3)
    # and it turns with the robot: the same cylinder relative to a rotated, moved pose
    pose = np.array([[3.0, -1.0, 0.7]])
    c, s = np.cos(0.7), np.sin(0.7)
    world = pose[0, :2] + np.array([[c, -s], [s, c]]) @ np.array([-0.9, side + 0.4])
    assert footprint_clearance(pose, [world], 0.3, ROBOT)[0] == pytest.approx(0.1)
