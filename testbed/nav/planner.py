"""Sampling-based planning over disc obstacles with OMPL (``ompl`` on PyPI, its nanobind
bindings).

The robot is a point in ``R^2`` (its radius is in the discs, :mod:`testbed.nav.obstacles`).
States are checked by ``|p - c_i| > r_i``; motions by the exact segment-disc distance (an
:class:`ompl.base.MotionValidator` subclass), so no thin obstacle is tunnelled through between
two sampled states. Both go through a :class:`testbed.nav.disc_grid.DiscGrid` built once per
plan (a uniform grid that lists the discs near each cell, scalar tests on those only): OMPL
calls back into Python for every check, so a check's cost is its per-call overhead, and the
grid's is a few microseconds against ~30 for a numpy pass over every disc. The objective is
path length.

Planners (``PlannerConfig.planner``): ``rrtstar`` (RRT*, Karaman and Frazzoli 2011),
``informed_rrtstar`` (Informed RRT*, Gammell et al. 2014), ``rrtconnect`` (RRT-Connect, Kuffner
and LaValle 2000; stops at its first solution), ``prmstar`` (PRM*, the roadmap of Kavraki et
al. 1996 with the k-nearest rule of Karaman and Frazzoli). After an exact solution the path is
shortened by deterministic string pulling (:func:`testbed.nav.geometry.shortcut`).

Determinism
-----------
OMPL's random numbers come from one process-wide seed generator: each plan calls
``ompl.util.RNG.setSeed(s)`` before it builds its space, space information and planner, with
``s`` drawn from ``SeedSequence([seed, plan_index])``, so every RNG those objects create gets
the same seed in every run. The budget is a number of planner iterations (``iterations``:
calls of the termination condition, one per sample for the trees and the roadmap), which is
deterministic; a wall-clock budget (``time_limit_s``) stops a plan after a varying number of
iterations and so gives a different path on a busier machine: it is off by default and only a
safety cap when set. PRM*: OMPL's ``PRM::solve`` searches the roadmap in a second thread that
would have to take the Python GIL the calling thread holds (it deadlocks) and whose result
depends on thread timing; and its ``constructRoadmap`` alternates growing and expanding on wall
clock slices. So the roadmap is grown in this thread by ``growRoadmap`` (uniform valid samples,
each joined to its PRM* neighbours) under
the iteration budget and the query is answered here: start and goal are joined to their
those of their ``k = e (1 + 1/2) log n`` nearest milestones they see (PRM*'s rule; a milestone
farther away is not tried) and Dijkstra (``scipy.sparse.csgraph``)
finds the shortest route.

Console output
--------------
OMPL's log level is set to ``LOG_NONE`` for every plan unless ``verbose`` is true; even then
the seed is set silently (OMPL reports a reseed after the first RNG as breaking determinism,
which it does not do here: every RNG of a plan is made after its seed). The OMPL
objects of a plan live inside :meth:`OmplPlanner.plan` and are freed when it returns, so
nanobind's leak report at interpreter exit has nothing to report.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from hybridslam.checks import check_choice, check_int, check_number, set_fields
from hybridslam.errors import ConfigError

from .disc_grid import DiscGrid
from .geometry import polyline_length, shortcut
from .obstacles import Obstacles

__all__ = ["PLANNERS", "PlannerConfig", "PlanResult", "OmplPlanner", "plan_seed"]

PLANNERS = ("rrtstar", "informed_rrtstar", "rrtconnect", "prmstar")
_OMPL_CLASS = {"rrtstar": "RRTstar", "informed_rrtstar": "InformedRRTstar",
               "rrtconnect": "RRTConnect", "prmstar": "PRMstar"}


@dataclass(frozen=True)
class PlannerConfig:
    """The ``planner`` config group.

    Attributes
    ----------
    planner : str
        One of :data:`PLANNERS`.
    iterations : int
        Deterministic budget per plan: planner iterations (samples).
    time_limit_s : float or None [s]
        Optional wall-clock cap per plan (not reproducible when it binds); None: none.
    range : float [m]
        Longest edge a tree adds (RRT*, Informed RRT*, RRT-Connect); 0: OMPL's default.
    goal_bias : float
        Probability of sampling the goal (RRT*, Informed RRT*).
    k_sigma : float
        Standard deviations of each landmark estimate added to its disc.
    robot_radius : float or None [m]
        None: the bounding circle of the robot's footprint.
    replan_period_s : float [s]
        Replan at least this often (0: never by period).
    jump_m : float [m]
        Replan when the pose estimate moves this much more than the commanded motion in one
        step, or is this far off the path.
    margin_m : float [m]
        The sampling box: start, goal and every mapped landmark, padded by this.
    goal_threshold : float [m]
        Distance at which the planner counts the goal as reached.
    simplify : bool
        Shorten the path by string pulling.
    verbose : bool
        Let OMPL log to the console.
    """

    planner: str = "rrtstar"
    iterations: int = 800
    time_limit_s: float | None = None
    range: float = 4.0
    goal_bias: float = 0.05
    k_sigma: float = 2.0
    robot_radius: float | None = None
    replan_period_s: float = 8.0
    jump_m: float = 1.0
    margin_m: float = 10.0
    goal_threshold: float = 0.25
    simplify: bool = True
    verbose: bool = False

    def __post_init__(self):
        o = "planner"
        tl = self.time_limit_s
        rr = self.robot_radius
        set_fields(
            self,
            planner=check_choice(o, "planner", self.planner, PLANNERS),
            iterations=check_int(o, "iterations", self.iterations, lo=1),
            time_limit_s=None if tl is None else check_number(o, "time_limit_s", tl, lo=0.0,
                                                              lo_open=True, unit="s"),
            range=check_number(o, "range", self.range, lo=0.0, unit="m"),
            goal_bias=check_number(o, "goal_bias", self.goal_bias, lo=0.0, hi=1.0),
            k_sigma=check_number(o, "k_sigma", self.k_sigma, lo=0.0),
            robot_radius=None if rr is None else check_number(o, "robot_radius", rr, lo=0.0,
                                                              unit="m"),
            replan_period_s=check_number(o, "replan_period_s", self.replan_period_s, lo=0.0,
                                         unit="s"),
            jump_m=check_number(o, "jump_m", self.jump_m, lo=0.0, lo_open=True, unit="m"),
            margin_m=check_number(o, "margin_m", self.margin_m, lo=0.0, unit="m"),
            goal_threshold=check_number(o, "goal_threshold", self.goal_threshold, lo=0.0,
                                        lo_open=True, unit="m"),
            simplify=bool(self.simplify),
            verbose=bool(self.verbose),
        )


@dataclass
class PlanResult:
    """One plan: ``path`` (P, 2) [m] from start towards the goal (empty if none), ``exact``
    (reaches the goal region), ``iterations`` used, ``wall_s`` [s], ``length`` [m]."""

    path: np.ndarray
    exact: bool
    iterations: int
    wall_s: float
    length: float = field(init=False)

    def __post_init__(self):
        self.length = polyline_length(self.path)


def plan_seed(seed: int, index: int) -> int:
    """OMPL seed (1 .. 2^31 - 1; OMPL ignores 0) of plan ``index`` of a run with ``seed``."""
    s = int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])
    return s % (2**31 - 1) + 1


def _ompl():
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as err:  # pragma: no cover - ompl is a dependency
        raise ConfigError(f"task=navigate needs OMPL (pip install ompl): {err}") from err
    return ob, og, ou


def _motion_validator_class(ob):
    class DiscMotionValidator(ob.MotionValidator):
        """Exact: a motion is valid when its segment misses every disc."""

        def __init__(self, si, grid: DiscGrid):
            super().__init__(si)
            self.free = grid.segment_free

        def checkMotion(self, s1, s2, *last_valid):  # noqa: N802 - OMPL's name
            return self.free(s1[0], s1[1], s2[0], s2[1])

    return DiscMotionValidator


class OmplPlanner:
    """Plans with the OMPL planner of ``cfg`` (see the module docstring)."""

    def __init__(self, cfg: PlannerConfig):
        self.cfg = cfg
        self._ob, self._og, self._ou = _ompl()
        self._validator = _motion_validator_class(self._ob)

    def plan(self, start, goal, obstacles: Obstacles, bounds, seed: int) -> PlanResult:
        """A path from ``start`` (2,) to ``goal`` (2,) [m] around ``obstacles`` inside
        ``bounds = (lo (2,), hi (2,))`` [m]; ``seed`` as from :func:`plan_seed`."""
        ob, og, ou = self._ob, self._og, self._ou
        cfg = self.cfg
        # OMPL logs an error at every setSeed after the first RNG was made ("will not lead to
        # deterministic sampling"); it is wrong here, where each plan's objects are made after
        # the call and so draw their seeds from the new one (the determinism tests show it)
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(int(seed))
        ou.setLogLevel(ou.LOG_INFO if cfg.verbose else ou.LOG_NONE)
        t0 = time.perf_counter()
        centres = np.ascontiguousarray(obstacles.centres, float).reshape(-1, 2)
        radii = np.ascontiguousarray(obstacles.radii, float).reshape(-1)
        grid = DiscGrid(centres, radii)

        space = ob.RealVectorStateSpace(2)
        b = ob.RealVectorBounds(2)
        lo, hi = (np.asarray(v, float) for v in bounds)
        for i in range(2):
            b.setLow(i, float(lo[i]))
            b.setHigh(i, float(hi[i]))
        space.setBounds(b)
        si = ob.SpaceInformation(space)

        point_free = grid.point_free

        def valid(s) -> bool:
            return point_free(s[0], s[1])

        si.setStateValidityChecker(valid)
        si.setMotionValidator(self._validator(si, grid))
        si.setup()
        ss = og.SimpleSetup(si)
        s_state, g_state = space.allocState(), space.allocState()
        for i in range(2):
            s_state[i], g_state[i] = float(start[i]), float(goal[i])
        ss.setStartAndGoalStates(s_state, g_state, cfg.goal_threshold)
        objective = ob.PathLengthOptimizationObjective(si)
        ss.setOptimizationObjective(objective)
        planner = getattr(og, _OMPL_CLASS[cfg.planner])(si)
        if cfg.range > 0 and hasattr(planner, "setRange"):
            planner.setRange(cfg.range)
        if hasattr(planner, "setGoalBias"):
            planner.setGoalBias(cfg.goal_bias)
        ss.setPlanner(planner)
        ss.setup()

        count = [0]

        def stop() -> bool:
            count[0] += 1
            return count[0] > cfg.iterations

        ptc = ob.PlannerTerminationCondition(stop)
        if cfg.time_limit_s is not None:
            ptc = ob.plannerOrTerminationCondition(
                ptc, ob.timedPlannerTerminationCondition(cfg.time_limit_s))
        if cfg.planner == "prmstar":
            planner.growRoadmapPtc(ptc)
            path, exact = self._roadmap_query(planner, np.asarray(start, float)[:2],
                                              np.asarray(goal, float)[:2], grid)
        else:
            ss.solve(ptc)
            exact = bool(ss.haveExactSolutionPath())
            if ss.haveSolutionPath():
                states = ss.getSolutionPath().getStates()
                path = np.array([(s[0], s[1]) for s in states], float).reshape(-1, 2)
            else:
                path = np.zeros((0, 2))
        if exact and cfg.simplify and path.shape[0] > 2:
            path = shortcut(path, centres, radii, grid.segment_free)
        iterations = min(count[0], cfg.iterations)
        del ss, planner, si, space  # free the OMPL objects now (see the module docstring)
        return PlanResult(path, exact, iterations, time.perf_counter() - t0)

    def _roadmap_query(self, planner, start, goal, grid: DiscGrid):
        """Shortest route through the PRM* roadmap from ``start`` to ``goal``."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        data = self._ob.PlannerData(planner.getSpaceInformation())
        planner.getPlannerData(data)
        n = data.numVertices()
        xy = np.array([(data.getVertex(i).getState()[0], data.getVertex(i).getState()[1])
                       for i in range(n)], float).reshape(-1, 2)
        rows, cols = [], []
        for i in range(n):
            for j in data.getEdges(i):
                rows.append(i)
                cols.append(j)
        # start = n, goal = n + 1, each joined to those of its k nearest milestones it sees
        pts = np.vstack([xy, start, goal])
        k = max(1, int(math.ceil(math.e * 1.5 * math.log(max(n, 2)))))
        for q in (n, n + 1):
            d = np.hypot(*(xy - pts[q]).T) if n else np.zeros(0)
            for j in np.argsort(d, kind="stable")[:k]:
                if grid.segment_free(*pts[q], *xy[j]):
                    rows.append(q)
                    cols.append(int(j))
        if grid.segment_free(*start, *goal):
            rows.append(n)
            cols.append(n + 1)
        rows, cols = np.asarray(rows, int), np.asarray(cols, int)
        w = np.hypot(*(pts[rows] - pts[cols]).T) + 1e-12
        graph = coo_matrix((w, (rows, cols)), shape=(n + 2, n + 2)).tocsr()
        dist, pred = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
        if not np.isfinite(dist[n + 1]):
            return np.zeros((0, 2)), False
        route, v = [n + 1], n + 1
        while v != n:
            v = int(pred[v])
            route.append(v)
        return pts[route[::-1]], True
