"""Navigation outcomes of one run, from the true path, the contact log and the navigator.

- ``goals_reached``: goals the navigator claimed (steering pose within ``task.claim_radius``)
  whose *true* distance at that moment was within ``task.goal_tolerance`` (the success
  radius, larger than the claim radius); ``goals_declared`` counts the navigator's claims;
  ``goal_share`` = reached / goals; ``time_to_goal_s`` [s] the simulated time of each claim
  (null for goals never claimed);
  ``goal_errors_m`` the true distance at each claim.
- ``collision_events``: maximal runs of control steps in contact with a landmark (pybullet
  contact points); ``contact_time_s`` = steps in contact x dt.
- ``min_clearance_m``: the smallest true distance between a cylinder's surface and the
  robot's footprint rectangle (chassis and wheels) over the run; <= 0 is a touch.
- ``path_length_m``: the true driven length; ``reference_path_length_m``: the same planner,
  same budget, on the *true* map (every cylinder, no uncertainty) leg by leg from the start
  through the goals; ``path_length_ratio`` = driven / reference over the legs completed.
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


def footprint_clearance(poses, centres, radius, robot) -> np.ndarray:
    """Per pose (K, 3): the smallest distance from a cylinder of ``radius`` at ``centres``
    (N, 2) to the robot's footprint rectangle (x in [-rear, front], |y| <= half width incl.
    wheels, robot frame) [m], (K,). ``inf`` without cylinders."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    c = np.asarray(centres, float).reshape(-1, 2)
    if c.shape[0] == 0:
        return np.full(poses.shape[0], np.inf)
    rear = robot.caster_offset + 0.1
    front = robot.chassis_length - rear
    half = robot.track_width / 2 + robot.wheel_width / 2
    out = np.empty(poses.shape[0])
    for lo in range(0, poses.shape[0], 2048):  # chunks bound the (B, N) temporaries
        p = poses[lo:lo + 2048]
        cs, sn = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
        dx, dy = c[None, :, 0] - p[:, None, 0], c[None, :, 1] - p[:, None, 1]
        lx, ly = cs * dx + sn * dy, -sn * dx + cs * dy  # centres in the robot frame
        ex = np.maximum(np.maximum(-rear - lx, lx - front), 0.0)
        ey = np.maximum(np.abs(ly) - half, 0.0)
        out[lo:lo + 2048] = (np.hypot(ex, ey) - radius).min(axis=1)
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


def navigation_metrics(navigator, truth_pose, contact_log, dt, landmarks, landmark_radius,
                       robot, tolerance, reference=None) -> dict:
    """The metrics of the module docstring (JSON-friendly)."""
    truth = np.asarray(truth_pose, float).reshape(-1, 3)
    goals = navigator.goals
    times = [None] * navigator.total
    errors = [None] * navigator.total
    reached = 0
    step_of = []
    for a in navigator.arrivals:
        k = min(int(round(a.t / dt)), truth.shape[0] - 1) if truth.shape[0] else 0
        err = float(np.hypot(*(truth[k, :2] - goals[a.goal]))) if truth.shape[0] else None
        times[a.goal], errors[a.goal] = float(a.t), err
        reached += int(err is not None and err <= tolerance)
        step_of.append(k)
    clearance = footprint_clearance(truth, landmarks, landmark_radius, robot)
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
        "path_length_m": polyline_length(truth[:, :2]),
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
        if legs:
            done_len = polyline_length(truth[: step_of[-1] + 1, :2])
            ref_done = float(sum(r.length for r in reference[:legs]))
            out["path_length_ratio"] = done_len / ref_done if ref_done > 0 else None
        else:
            out["path_length_ratio"] = None
    return out
