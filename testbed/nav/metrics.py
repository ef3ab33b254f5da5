"""Navigation outcomes of one run, from the true path, the contact log and the navigator.

- ``goals_reached``: goals the navigator claimed (steering pose within ``task.claim_radius``)
  whose *true* distance at that moment was within ``task.goal_tolerance`` (the success
  radius, larger than the claim radius); ``goals_declared`` counts the navigator's claims;
  ``goal_share`` = reached / goals; ``time_to_goal_s`` [s] the simulated time of each claim
  (null for goals never claimed);
  ``goal_errors_m`` the true distance at each claim. A claim at ``t = k dt`` is made before
  step ``k`` moves the robot, on the pose after step ``k - 1``: ``truth_pose[k - 1]``, or the
  start pose when ``k = 0`` (``truth_pose[k]`` is the pose after step ``k``).
- ``collision_events``: maximal runs of control steps in contact with a landmark (pybullet
  contact points); ``contact_time_s`` = steps in contact x dt.
- ``min_clearance_m``: the smallest true distance between a cylinder's surface and the
  robot's footprint over the run (:func:`footprint_clearance`: chassis box, wheels, caster);
  <= 0 is a touch.
- ``path_length_m``: the true driven length from the start pose; ``reference_path_length_m``:
  the same planner, same budget, on the *true* map (every cylinder, no uncertainty) leg by leg
  from the start through the goals; ``path_length_ratio`` = driven / reference over the legs
  completed (null when a completed leg's reference plan is not exact: its length would not be
  a shortest path's). The driven legs end at the claims, within ``claim_radius`` of the goals,
  the reference legs at the goals: a perfect run scores up to ``claim_radius`` per leg short
  of 1 (0.99 for FastSLAM 1.0 in the study), so compare ratios between estimators.
- ``replans``, ``replans_by_reason``, ``planning_wall_s``, ``planning_wall_per_plan_s``.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from .geometry import polyline_length
from .obstacles import inflate
from .planner import plan_seed

__all__ = ["footprint_clearance", "contact_events", "reference_plans", "navigation_metrics"]

REFERENCE_SEED_OFFSET = 1_000_003  # the reference plans draw from their own seed stream


def _box_distance(lx, ly, x0, x1, y0, y1):
    """Distance from points (robot frame) to the axis-aligned box [x0, x1] x [y0, y1]."""
    ex = np.maximum(np.maximum(x0 - lx, lx - x1), 0.0)
    ey = np.maximum(np.maximum(y0 - ly, ly - y1), 0.0)
    return np.hypot(ex, ey)


def footprint_clearance(poses, centres, radius, robot) -> np.ndarray:
    """Per pose (K, 3): the smallest distance from a cylinder of ``radius`` at ``centres``
    (N, 2) to the robot's footprint seen from above [m], (K,). ``inf`` without cylinders.

    The footprint (robot frame, base at the axle midpoint; :mod:`testbed.sim.robot`) is the
    union of the chassis box (``x in [-rear, front]``, ``|y| <= chassis_width / 2``), the two
    wheels (``|x| <= wheel_radius``, ``|y|`` within ``wheel_width / 2`` of ``track_width /
    2``) and the caster sphere's disc (``caster_radius`` at ``x = -caster_offset``). The wheels
    are wider than the chassis only over their own length, so one rectangle at the wheels'
    width along the whole chassis would report a touch beside the rear overhang that is not
    one.
    """
    poses = np.asarray(poses, float).reshape(-1, 3)
    c = np.asarray(centres, float).reshape(-1, 2)
    if c.shape[0] == 0:
        return np.full(poses.shape[0], np.inf)
    rear = robot.chassis_rear
    front = robot.chassis_length - rear
    side = robot.chassis_width / 2
    w_in = robot.track_width / 2 - robot.wheel_width / 2
    w_out = robot.track_width / 2 + robot.wheel_width / 2
    wr = robot.wheel_radius
    out = np.empty(poses.shape[0])
    for lo in range(0, poses.shape[0], 2048):  # chunks bound the (B, N) temporaries
        p = poses[lo:lo + 2048]
        cs, sn = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
        dx, dy = c[None, :, 0] - p[:, None, 0], c[None, :, 1] - p[:, None, 1]
        lx, ly = cs * dx + sn * dy, -sn * dx + cs * dy  # centres in the robot frame
        d = np.minimum.reduce([
            _box_distance(lx, ly, -rear, front, -side, side),
            _box_distance(lx, np.abs(ly), -wr, wr, w_in, w_out),  # both wheels, by symmetry
            np.maximum(np.hypot(lx + robot.caster_offset, ly) - robot.caster_radius, 0.0),
        ])
        out[lo:lo + 2048] = (d - radius).min(axis=1)
    return out


def contact_events(log) -> int:
    """Number of maximal runs of True in the contact log (K,)."""
    log = np.asarray(log, bool).astype(np.int8)
    return int(np.sum(np.diff(np.concatenate([[0], log])) == 1))


def reference_plans(navigator, start, landmarks, landmark_radius):
    """The navigator's planner on the true map: one plan per leg (start -> goal 0 -> goal 1
    ...). Returns a list of :class:`testbed.nav.planner.PlanResult`."""
    obs = inflate(np.arange(len(landmarks)), landmarks, None, landmark_radius,
                  navigator.robot_radius, 0.0)
    points = np.vstack([np.asarray(start, float)[:2], navigator.goals])
    out = []
    for i in range(navigator.total):
        a, b = points[i], points[i + 1]
        out.append(navigator.planner.plan(
            a, b, obs, navigator.bounds(a, b, obs),
            plan_seed(navigator.seed + REFERENCE_SEED_OFFSET, i)))
    return out


def navigation_metrics(navigator, start, truth_pose, contact_log, dt, landmarks,
                       landmark_radius, robot, tolerance, reference=None) -> dict:
    """The metrics of the module docstring (JSON-friendly); ``start`` (3,) the pose before
    the first step, ``truth_pose`` (K, 3) the true pose after each step."""
    truth = np.asarray(truth_pose, float).reshape(-1, 3)
    # driven[k] is the true pose a claim at step k was made on
    driven = np.vstack([np.asarray(start, float).reshape(1, 3), truth])
    goals = navigator.goals
    times = [None] * navigator.total
    errors = [None] * navigator.total
    reached = 0
    step_of = []
    for a in navigator.arrivals:
        k = min(int(round(a.t / dt)), driven.shape[0] - 1)
        err = float(np.hypot(*(driven[k, :2] - goals[a.goal])))
        times[a.goal], errors[a.goal] = float(a.t), err
        reached += int(err <= tolerance)
        step_of.append(k)
    clearance = footprint_clearance(driven, landmarks, landmark_radius, robot)
    log = np.asarray(contact_log, bool)
    reasons = Counter(p.reason for p in navigator.plans)
    out = {
        "task": "navigate",
        "goals_total": navigator.total,
        "goals_declared": len(navigator.arrivals),
        "goals_reached": reached,
        "goal_share": reached / navigator.total,
        "time_to_goal_s": times,
        "goal_errors_m": errors,
        "collision_events": contact_events(log),
        "contact_time_s": float(log.sum() * dt),
        "min_clearance_m": float(clearance.min()) if clearance.size else None,
        "path_length_m": polyline_length(driven[:, :2]),
        "replans": len(navigator.plans),
        "replans_by_reason": dict(sorted(reasons.items())),
        "plans_exact_share": (float(np.mean([p.exact for p in navigator.plans]))
                              if navigator.plans else None),
        "planning_wall_s": float(navigator.planning_wall_s),
        "planning_wall_per_plan_s": (float(navigator.planning_wall_s / len(navigator.plans))
                                     if navigator.plans else None),
    }
    if reference is not None:
        legs = len(navigator.arrivals)
        ref_len = float(sum(r.length for r in reference))
        out["reference_path_length_m"] = ref_len
        out["reference_exact"] = bool(all(r.exact for r in reference))
        out["path_length_ratio"] = None
        if legs and all(r.exact for r in reference[:legs]):
            done_len = polyline_length(driven[: step_of[-1] + 1, :2])
            ref_done = float(sum(r.length for r in reference[:legs]))
            out["path_length_ratio"] = done_len / ref_done if ref_done > 0 else None
    return out
