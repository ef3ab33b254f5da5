"""Goal-directed navigation on the map the robot builds: the ``task=navigate`` controller.

:class:`Navigator` stands in for :class:`testbed.sim.controller.WaypointController` in
:func:`testbed.sim.simulate.simulate` (``target``, ``visited``, ``total``, ``done``,
``command(pose)``) and is told of every scan (``observed(ids)``). Each control step, from the
steering pose (truth, or the estimate in closed loop):

- the navigator claims the current goal when the steering pose is within ``claim_radius``
  (success is judged on the true position against ``goal_tolerance``,
  :mod:`testbed.nav.metrics`); it then plans to the next goal;
- it **replans** (reason in brackets) when it has no path (``initial``, ``goal``) and when
  the current path is no longer good: the robot strays ``jump_m`` off the path (``jump``), or
  the *way ahead* (from the pose onto the path and along the rest of it) crosses a disc of
  the current map, checked after every scan (``collision``), after the estimate jumps (moves
  ``jump_m`` more than the commanded motion in one step: ``jump``) and every
  ``replan_period_s`` (``period``). A path that is still free is kept: re-checking it costs
  one polyline test, a plan some thousand OMPL callbacks. A periodic check replans an
  approximate plan (one that stopped short of the goal region) regardless, and so does the
  robot's reaching its end (``approximate``: after 1 s, then 2, 4, 8 s for further
  approximate plans in a row, as for failures). After a failed
  plan it retries (``retry``) after 1 s, then 2, 4, 8 s for further failures in a row,
  standing still;
- obstacles are the map's landmarks as discs of cylinder radius + robot radius + ``k_sigma``
  standard deviations (:mod:`testbed.nav.obstacles`); a disc that holds the robot or the goal
  is shrunk (never below the bare cylinder plus 5 cm) so that a plan can leave it;
- the plan starts at the steering pose, inside the box of the pose, the goal and every mapped
  landmark padded by ``margin_m``; it is followed by pure pursuit (:mod:`testbed.nav.follower`).

Every plan is kept in :attr:`Navigator.plans` (time, reason, path, exactness, wall time) and
each arrival in :attr:`Navigator.arrivals`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from hybridslam.checks import check_number, set_fields
from hybridslam.errors import ConfigError

from .follower import PurePursuit
from .geometry import polyline_free
from .obstacles import Obstacles, inflate
from .planner import OmplPlanner, PlannerConfig, plan_seed

__all__ = ["NavigateConfig", "Navigator", "Plan"]

RETRY_S = 1.0  # first retry after a failed plan [s]; doubles with each failure in a row
RETRY_MAX_S = 8.0
SHRINK_MARGIN = 0.05


@dataclass(frozen=True)
class NavigateConfig:
    """The ``task=navigate`` settings.

    Attributes
    ----------
    goals : list of [x, y] [m] or None
        None: the world's ``goals``.
    goal_tolerance : float [m]
        Success radius: a claimed goal counts as reached (``goals_reached``) when the *true*
        position at the claim is within it.
    claim_radius : float [m]
        Distance of the steering pose (the estimate in closed loop) at which the navigator
        claims the goal and moves on; at most ``goal_tolerance``. Smaller than the tolerance
        so that an estimate within ``claim_radius`` of the goal whose error is below
        ``goal_tolerance - claim_radius`` is a success, not a coin flip on the tolerance circle.
    time_limit_s : float [s]
        Simulated time after which the run stops (and counts the goals left as missed).
    speed : float [m/s]
    lookahead : float [m]
        Pure pursuit's look-ahead distance.
    """

    goals: list | None = None
    goal_tolerance: float = 1.0
    claim_radius: float = 0.5
    time_limit_s: float = 120.0
    speed: float = 1.5
    lookahead: float = 2.0

    def __post_init__(self):
        o = "task"
        pos = dict(lo=0.0, lo_open=True)
        tol = check_number(o, "goal_tolerance", self.goal_tolerance, **pos, unit="m")
        set_fields(
            self,
            goal_tolerance=tol,
            # a goal claimed farther out than the success radius could never count
            claim_radius=check_number(o, "claim_radius", self.claim_radius, **pos, hi=tol,
                                      unit="m"),
            time_limit_s=check_number(o, "time_limit_s", self.time_limit_s, **pos, unit="s"),
            speed=check_number(o, "speed", self.speed, **pos, unit="m/s"),
            lookahead=check_number(o, "lookahead", self.lookahead, **pos, unit="m"),
        )

    def goal_array(self, world_goals) -> np.ndarray:
        """(G, 2) [m]: ``goals`` if given, else the world's."""
        goals = self.goals if self.goals is not None else world_goals
        if goals is None:
            raise ConfigError("task=navigate needs goals: the world has none; give "
                              "task.goals=[[x,y],...] or a world with 'goals' (e.g. forest)")
        try:
            g = np.array(goals, dtype=float)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"task.goals must be a list of [x, y] pairs [m], got "
                              f"{goals!r}") from err
        if g.ndim != 2 or g.shape[1] != 2:  # [[1, 2, 3, 4]] is no pair of goals
            raise ConfigError(f"task.goals must be a list of [x, y] pairs [m], got "
                              f"{goals!r}")
        if g.shape[0] == 0 or not np.all(np.isfinite(g)):
            raise ConfigError(f"task.goals must be a non-empty list of finite [x, y] pairs "
                              f"[m], got {goals!r}")
        return g


@dataclass
class Plan:
    """One planning call: simulated time ``t`` [s], ``reason``, ``goal`` index, ``start``
    (2,), ``path`` (P, 2), ``exact``, ``wall_s`` [s], ``iterations``, ``n_obstacles``."""

    t: float
    reason: str
    goal: int
    start: np.ndarray
    path: np.ndarray
    exact: bool
    wall_s: float
    iterations: int
    n_obstacles: int


@dataclass
class Arrival:
    """Goal ``goal`` counted as reached at ``t`` [s] from steering pose ``at`` (2,)."""

    goal: int
    t: float
    at: np.ndarray = field(default_factory=lambda: np.zeros(2))


class Navigator:
    """See the module docstring.

    Parameters
    ----------
    goals : (G, 2) [m]
    task : NavigateConfig; planner : PlannerConfig; controller : ControllerConfig
    dt : control period [s]
    map_source : ``observed(ids)`` and ``current() -> (ids, means (L, 2), covs (L, 2, 2))``
    robot_radius, landmark_radius : [m]
    seed : run seed (each plan's OMPL seed is ``plan_seed(seed, plan index)``)
    """

    def __init__(self, goals, task: NavigateConfig, planner: PlannerConfig, controller,
                 dt: float, map_source, robot_radius: float, landmark_radius: float, seed: int):
        self.goals = np.asarray(goals, float).reshape(-1, 2)
        self.task, self.cfg, self.dt = task, planner, float(dt)
        self.map_source = map_source
        self.robot_radius, self.landmark_radius = float(robot_radius), float(landmark_radius)
        self.seed = int(seed)
        self.planner = OmplPlanner(planner)
        self.follower = PurePursuit(task.speed, task.lookahead, controller, dt)
        self.visited = 0
        self.plans: list[Plan] = []
        self.arrivals: list[Arrival] = []
        self.planning_wall_s = 0.0
        self._k = 0
        self._have_path = False
        self._map_changed = False
        self._last_check_t = -math.inf  # the last plan or periodic re-check [s]
        self._exact = False  # the current path reaches the goal region
        self._failures = 0  # failed plans in a row
        self._approximate = 0  # approximate plans in a row (each stopped short of the goal)
        self._prev_pose = None
        self._failed_at = None

    # --- the controller interface of simulate() ------------------------------------------
    @property
    def total(self) -> int:
        return int(self.goals.shape[0])

    @property
    def done(self) -> bool:
        return self.visited >= self.total

    @property
    def target(self) -> np.ndarray | None:
        return None if self.done else self.goals[self.visited]

    @property
    def command_(self) -> np.ndarray:
        return self.follower.command_

    def observed(self, ids) -> None:
        """A scan saw landmarks ``ids`` (the map may have changed)."""
        self.map_source.observed(ids)
        self._map_changed = True

    def command(self, pose) -> np.ndarray:
        """``[v, omega]`` (2,) for the next step from the steering ``pose`` (3,)."""
        pose = np.asarray(pose, float)
        t = self._k * self.dt
        self._k += 1
        reason = None
        if not self.done and np.hypot(*(self.target - pose[:2])) < self.task.claim_radius:
            self.arrivals.append(Arrival(self.visited, t, pose[:2].copy()))
            self.visited += 1
            self._have_path = False
            self._failures = 0
            reason = "goal"
        if self.done:
            self.follower.set_path(np.zeros((0, 2)))
            return self.follower.command(pose)
        if not self._have_path:
            if self._failed_at is None or t - self._failed_at >= self._retry_s():
                reason = reason or ("initial" if not self.plans else "retry")
        else:
            reason = self._replan_reason(pose, t)
        self._map_changed = False
        if reason is not None:
            self._replan(pose, t, reason)
        self._prev_pose = pose
        if not self._have_path:
            self.follower.set_path(np.zeros((0, 2)))
        return self.follower.command(pose)

    # --- internals ------------------------------------------------------------------------
    def _retry_s(self) -> float:
        """Wait before the next try after ``_failures`` failed plans in a row [s]."""
        return min(RETRY_S * 2.0 ** max(self._failures - 1, 0), RETRY_MAX_S)

    def _replan_reason(self, pose, t) -> str | None:
        """Why the current path must be replanned now, or None (see the module docstring)."""
        jumped, off = self._jumped(pose)
        if off > self.cfg.jump_m:
            return "jump"  # truly off the path
        if not self._exact and self._at_end() and t - self._last_check_t >= min(
                RETRY_S * 2.0 ** max(self._approximate - 1, 0), RETRY_MAX_S):
            # at the end of a plan that stopped short of the goal: the robot would stand
            # there until the period, or for ever with replan_period_s = 0
            return "approximate"
        due = self.cfg.replan_period_s > 0 and t - self._last_check_t >= self.cfg.replan_period_s
        if not (jumped or due or self._map_changed):
            return None
        if due:
            self._last_check_t = t
            if not self._exact:
                return "period"  # an approximate plan: try again for the goal
        if not self._ahead_free(pose):
            return "jump" if jumped else ("collision" if self._map_changed else "period")
        return None

    def _at_end(self) -> bool:
        """Whether less than ``claim_radius`` of the path is left ahead."""
        ahead = self.follower.remaining()
        return float(np.sum(np.hypot(*np.diff(ahead, axis=0).T))) < self.task.claim_radius

    def _jumped(self, pose) -> tuple[bool, float]:
        """Whether the estimate moved ``jump_m`` more than commanded in the last step, and
        its distance from the path ahead [m]."""
        jumped = False
        if self._prev_pose is not None:
            moved = float(np.hypot(*(pose[:2] - self._prev_pose[:2])))
            expected = abs(float(self.follower.command_[0])) * self.dt
            jumped = moved - expected > self.cfg.jump_m
        return jumped, self.follower.project(pose[:2])[1]

    def _ahead_free(self, pose) -> bool:
        """Whether the way ahead, from the pose onto the path and along the rest of it, misses
        every disc of the current map."""
        ahead = np.vstack([pose[:2], self.follower.remaining()])
        return polyline_free(ahead, *self._planning_discs(pose)[1:])

    def obstacles(self) -> Obstacles:
        """The current map as inflated discs (before any shrinking)."""
        ids, means, covs = self.map_source.current()
        return inflate(ids, means, covs, self.landmark_radius, self.robot_radius,
                       self.cfg.k_sigma)

    def _planning_discs(self, pose):
        obs = self.obstacles().clear_of(np.vstack([pose[:2], self.target]), SHRINK_MARGIN,
                                        self.landmark_radius + SHRINK_MARGIN)
        return obs, obs.centres, obs.radii

    def bounds(self, start, goal, obs: Obstacles):
        pts = np.vstack([start[None], goal[None], obs.centres])
        m = self.cfg.margin_m + self.robot_radius
        return pts.min(axis=0) - m, pts.max(axis=0) + m

    def _replan(self, pose, t, reason) -> None:
        obs = self._planning_discs(pose)[0]
        start, goal = pose[:2].copy(), self.target.copy()
        t0 = time.perf_counter()
        res = self.planner.plan(start, goal, obs, self.bounds(start, goal, obs),
                                plan_seed(self.seed, len(self.plans)))
        wall = time.perf_counter() - t0
        self.planning_wall_s += wall
        self.plans.append(Plan(t, reason, self.visited, start, res.path, res.exact, wall,
                               res.iterations, len(obs)))
        self._last_check_t = t
        usable = res.path.shape[0] >= 2
        self._have_path, self._exact = usable, usable and res.exact
        self._failed_at = None if usable else t
        self._failures = 0 if usable else self._failures + 1
        self._approximate = self._approximate + 1 if usable and not res.exact else 0
        self.follower.set_path(res.path if usable else np.zeros((0, 2)))
