"""Impossible worlds, refused before any simulation: ``check_world(world, robot) -> warnings``.

A world can be well-formed (see :func:`testbed.sim.worlds.load_world`) and still be one the robot
cannot drive. The robot is treated as a disk of radius ``r_robot = track_width / 2 +
wheel_width / 2`` (its half width, what it sweeps sideways along a straight route); landmarks are
cylinders of radius ``r_lm``. The route is the polyline the waypoint follower aims along: the
start position, then the waypoints, ``loops`` times.

==========================================  ===============================================
check                                       outcome
==========================================  ===============================================
start within ``r_lm + r_robot`` of a        :class:`WorldError` (the robot starts inside or
landmark centre                             touching a cylinder)
waypoint within ``r_lm + r_robot`` of a     :class:`WorldError` (it cannot be reached without
landmark centre                             a collision)
two landmark centres closer than            :class:`WorldError` (the cylinders overlap)
``2 r_lm``
a landmark centre within ``r_lm + r_robot``  :class:`WorldError` (the landmark stands on the
of the route                                route)
... within ``r_lm + r_robot + margin_m``    a warning (the robot cuts corners and overshoots;
of the route                                it may touch it)
==========================================  ===============================================

Distances use KD trees and chunked point-to-segment distances, so 100 000 landmarks check in
well under a second.
"""

from __future__ import annotations

import numpy as np

from hybridslam.errors import ConfigError

from .robot import RobotConfig
from .worlds import WorldSpec, _segment_distance

__all__ = ["WorldError", "check_goals", "check_world", "footprint_distance", "route_polyline",
           "robot_radius"]

_SHOW = 3  # problems named per message


class WorldError(ConfigError):
    """A world the robot cannot drive (names the landmark, waypoint and file)."""


def robot_radius(robot: RobotConfig | None = None) -> float:
    """The robot's half width [m]: ``track_width / 2 + wheel_width / 2``."""
    robot = robot or RobotConfig()
    return robot.track_width / 2 + robot.wheel_width / 2


def footprint_distance(robot: RobotConfig, pose, points) -> np.ndarray:
    """(P,) distance [m] from ``points`` (P, 2) to the robot's top-down footprint at ``pose``
    (3,): the chassis box and the two wheels (0 inside). The chassis reaches
    ``chassis_rear`` behind the axle, farther than the half width, so a disc of half-width
    radius misses a landmark behind the start."""
    pose = np.asarray(pose, float)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rel = np.asarray(points, float).reshape(-1, 2) - pose[:2]
    x, y = c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]  # body frame
    half_w, t, w, r = robot.chassis_width / 2, robot.track_width / 2, robot.wheel_width / 2, \
        robot.wheel_radius
    boxes = [(-robot.chassis_rear, robot.chassis_length - robot.chassis_rear, -half_w, half_w),
             (-r, r, t - w, t + w), (-r, r, -t - w, -t + w)]  # x0, x1, y0, y1
    out = np.full(x.shape, np.inf)
    for x0, x1, y0, y1 in boxes:
        dx = np.maximum.reduce([x0 - x, np.zeros_like(x), x - x1])
        dy = np.maximum.reduce([y0 - y, np.zeros_like(y), y - y1])
        out = np.minimum(out, np.hypot(dx, dy))
    return out


def route_polyline(world: WorldSpec) -> np.ndarray:
    """(1 + W * loops, 2) [m]: the start position, then the waypoints ``loops`` times."""
    return np.vstack([world.start_pose[None, :2], np.tile(world.waypoints, (world.loops, 1))])


def _route_distance(points: np.ndarray, route: np.ndarray, chunk: int = 20000) -> np.ndarray:
    if route.shape[0] < 2:
        return np.linalg.norm(points - route[0], axis=1)
    # unique segments only (later loops repeat the first), in chunks to bound memory
    seg = np.concatenate([route[:-1], route[1:]], axis=1)
    seg = np.unique(seg, axis=0)
    a, b = seg[:, :2], seg[:, 2:]
    out = np.empty(points.shape[0])
    for i in range(0, points.shape[0], chunk):
        p = points[i:i + chunk]
        out[i:i + chunk] = np.min(np.stack([_segment_distance(p, np.stack([a[s], b[s]]))
                                            for s in range(a.shape[0])]), axis=0)
    return out


def _name(world: WorldSpec) -> str:
    return f"world '{world.name}'" + (f" ({world.source})" if world.source != "<mapping>" else "")


def _list(items) -> str:
    items = list(items)
    more = f" and {len(items) - _SHOW} more" if len(items) > _SHOW else ""
    return ", ".join(items[:_SHOW]) + more


def check_goals(world: WorldSpec, goals: np.ndarray, robot_r: float) -> None:
    """Refuse navigation goals (G, 2) [m] whose disc of the planner's robot (``robot_r`` [m])
    touches a landmark: the planner shrinks (or drops) a disc that holds the goal and would
    plan the robot through the trunk. A forest must also guarantee a passage the robot fits
    through (its ``passage`` >= ``2 robot_r``).

    Raises
    ------
    WorldError
        Naming the first few goals (by index) and their nearest landmarks.
    """
    gen = world.generator or {}
    if gen.get("kind") == "forest" and gen["passage"] < 2 * robot_r:
        raise WorldError(f"{_name(world)}: world.passage={gen['passage']} m is narrower than "
                         f"the planner's robot ({2 * robot_r:.2f} m across): a way to the goals "
                         "is not guaranteed; widen the passage or lower planner.robot_radius")
    if world.n_landmarks == 0:
        return
    clear = world.landmark_radius + robot_r
    d = np.linalg.norm(world.landmarks[None, :, :] - goals[:, None, :], axis=2)
    bad = [(g, int(np.argmin(d[g]))) for g in np.flatnonzero(d.min(axis=1) < clear)]
    if bad:
        raise WorldError(
            f"{_name(world)}: task goal(s) inside or touching a landmark's disc: "
            + _list(f"goal {g} ({goals[g][0]:g}, {goals[g][1]:g}) {d[g, i]:.2f} m from "
                    f"landmark {world.landmark_ids[i]}" for g, i in bad)
            + f" (needs >= {clear:.2f} m = landmark_radius + the planner's robot radius); "
            "move the goal")


def check_world(world: WorldSpec, robot: RobotConfig | None = None, *,
                margin_m: float = 0.5, route: bool = True) -> list[str]:
    """Refuse a world the robot cannot drive; return warnings for landmarks near the route.

    Parameters
    ----------
    world : the world to check
    robot : sets the robot's radius (see :func:`robot_radius`); the default robot if None
    margin_m : [m] a landmark within ``r_lm + r_robot + margin_m`` of the route is warned about
    route : check the straight route between the waypoints (False where a planner finds the
        way, ``task=navigate``: then only the start, the waypoints (goals) and overlaps)

    Returns
    -------
    list of str
        One warning per kind (landmarks near the route), empty if none.

    Raises
    ------
    WorldError
        Naming the first few offending landmarks (by id) and waypoints (by index).
    """
    from scipy.spatial import cKDTree

    r_lm, r_rob = world.landmark_radius, robot_radius(robot)
    clear = r_lm + r_rob
    lm, ids, where = world.landmarks, world.landmark_ids, _name(world)
    if world.n_landmarks == 0:
        return []
    start = world.start_pose[:2]
    d_start = np.linalg.norm(lm - start, axis=1)
    bad = np.flatnonzero(d_start < clear)
    if bad.size:
        raise WorldError(
            f"{where}: the robot starts at ({start[0]:g}, {start[1]:g}) inside or touching "
            f"landmark(s) " + _list(f"{ids[i]} at {d_start[i]:.2f} m" for i in bad)
            + f" (needs > {clear:.2f} m = landmark_radius + robot half width); move start_pose")
    gap = footprint_distance(robot or RobotConfig(), world.start_pose, lm) - r_lm
    bad = np.flatnonzero(gap <= 0.0)
    if bad.size:  # behind the axle the chassis reaches beyond the half width
        raise WorldError(
            f"{where}: the robot's chassis at start_pose ({start[0]:g}, {start[1]:g}, "
            f"{world.start_pose[2]:g} rad) overlaps landmark(s) "
            + _list(f"{ids[i]} at {d_start[i]:.2f} m from the axle" for i in bad)
            + f" (the chassis reaches {(robot or RobotConfig()).chassis_rear:.2f} m behind the "
            "axle); move start_pose or the landmark")
    tree = cKDTree(lm)
    hits = tree.query_ball_point(world.waypoints, clear)
    bad_wp = [(w, i) for w, near in enumerate(hits) for i in sorted(near)
              if np.linalg.norm(lm[i] - world.waypoints[w]) < clear]
    if bad_wp:
        raise WorldError(
            f"{where}: waypoint(s) inside or touching a landmark: "
            + _list(f"waypoint {w} ({world.waypoints[w][0]:g}, {world.waypoints[w][1]:g}) "
                    f"{np.linalg.norm(lm[i] - world.waypoints[w]):.2f} m from landmark {ids[i]}"
                    for w, i in bad_wp)
            + f" (needs > {clear:.2f} m)")
    pairs = tree.query_pairs(2 * r_lm, output_type="ndarray")
    if pairs.size:
        d = np.linalg.norm(lm[pairs[:, 0]] - lm[pairs[:, 1]], axis=1)
        pairs = pairs[d < 2 * r_lm]
        if pairs.size:
            raise WorldError(
                f"{where}: overlapping landmarks (centres closer than 2 x landmark_radius = "
                f"{2 * r_lm:g} m): "
                + _list(f"{ids[i]} and {ids[j]}" for i, j in pairs))
    if not route:
        return []
    d_route = _route_distance(lm, route_polyline(world))
    on = np.flatnonzero(d_route < clear)
    if on.size:
        raise WorldError(
            f"{where}: landmark(s) on the route (closer than {clear:.2f} m to the line "
            f"between waypoints): " + _list(f"{ids[i]} at {d_route[i]:.2f} m" for i in on)
            + "; move them or the waypoints (or plan around them: task=navigate)")
    near = np.flatnonzero(d_route < clear + margin_m)
    if near.size:
        return [f"{where}: {near.size} landmark(s) within {clear + margin_m:.2f} m of the "
                f"route, which the robot may touch when it cuts a corner: "
                + _list(f"{ids[i]} at {d_route[i]:.2f} m" for i in near)]
    return []
