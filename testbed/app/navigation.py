"""``task=navigate`` in the app: build the :class:`testbed.nav.navigator.Navigator` for a run,
and turn its record into metrics, ``plans.json`` and ``navigation.png``.

Steering by truth, the robot plans on a perfect map of what its sensor has seen
(:class:`testbed.nav.obstacles.SeenTruthMap`); steering by the estimate (closed loop), on the
estimator's current map (:func:`particle_map`), so the estimator's errors become the robot's.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from ..nav.metrics import navigation_metrics, reference_plans
from ..nav.navigator import Navigator
from ..nav.obstacles import EstimateMap, SeenTruthMap, robot_radius

__all__ = ["particle_map", "make_navigator", "navigation_results"]


def particle_map(online):
    """The current map of an :class:`hybridslam.runner.OnlineRun` (None before it starts):
    ``(ids (L,), means (L, 2), covs (L, 2, 2))`` as :func:`hybridslam.estimates.map_estimate`
    (the config's ``map_estimate`` mode; the best particle's confirmed landmarks with unknown
    association)."""
    if online is None:
        return np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2, 2))
    return online.map_estimate()


def make_navigator(s, estimator) -> Navigator:
    """The navigator of the run ``s`` (Settings with ``task`` set)."""
    world = s.world
    if estimator is not None and s.sim.steer_by == "estimate":
        source = EstimateMap(getattr(estimator, "map_estimate", None)
                             or (lambda: particle_map(estimator.online)))
    else:
        source = SeenTruthMap(world.landmark_ids, world.landmarks)
    rr = s.planner.robot_radius if s.planner.robot_radius is not None else robot_radius(s.robot)
    return Navigator(s.task.goal_array(world.goals), s.task, s.planner, s.controller,
                     1.0 / s.sim.control_hz, source, rr, world.landmark_radius, s.seed)


def limited_sim(s):
    """``s.sim`` with ``max_duration_s`` capped by the task's time limit."""
    return dataclasses.replace(s.sim, max_duration_s=min(s.sim.max_duration_s,
                                                         s.task.time_limit_s))


def navigation_results(nav: Navigator, sim, s) -> dict:
    """Navigation metrics (:func:`testbed.nav.metrics.navigation_metrics`) of a finished run,
    with the reference plans on the true map; ``_nav`` holds what the plot needs."""
    w = s.world
    ep = sim.episode
    ref = reference_plans(nav, ep.initial_pose, w.landmarks, w.landmark_radius)
    out = navigation_metrics(nav, ep.initial_pose, ep.truth_pose, sim.contact_log,
                             1.0 / s.sim.control_hz, w.landmarks, w.landmark_radius, s.robot,
                             s.task.goal_tolerance, ref)
    out["robot_radius_m"] = nav.robot_radius
    out["_nav"] = {"navigator": nav, "reference": ref}
    return out


def write_navigation(out: Path, record: dict, episode, world, plots: bool, title: str) -> None:
    """``plans.json`` (every plan: time, reason, goal, exact, wall time, path) and, with
    ``plots``, ``navigation.png``."""
    nav, ref = record["navigator"], record["reference"]
    plans = [{"t": p.t, "reason": p.reason, "goal": p.goal, "exact": p.exact,
              "wall_s": p.wall_s, "iterations": p.iterations, "n_obstacles": p.n_obstacles,
              "path": np.round(p.path, 4).tolist()} for p in nav.plans]
    refs = [{"exact": r.exact, "length_m": r.length, "path": np.round(r.path, 4).tolist()}
            for r in ref]
    (out / "plans.json").write_text(json.dumps({"plans": plans, "reference": refs}) + "\n")
    if plots:
        from .plots_nav import plot_navigation

        plot_navigation(out / "navigation.png", nav, ref, episode, world, title=title)
