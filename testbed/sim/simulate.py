"""One simulated episode: ``simulate(world, robot, sensor, noise, sim, seed) -> SimResult``.

Each control step (``1 / control_hz`` s):

1. the controller turns the steering pose (truth, or ``estimator.pose_estimate()`` in closed
   loop) into ``[v, omega]`` and wheel velocity targets;
2. the world runs ``physics_hz / control_hz`` physics steps;
3. the true pose and the wheel angles are read; the encoders give the odometry row of this
   step, which a closed-loop estimator ``predict``-s with;
4. every ``control_hz / sensor.rate_hz`` steps a scan is taken after the step (its
   ``obs_step`` is this step's index) and, if it saw anything, passed to ``estimator.update``.

The episode ends after the last waypoint of the last loop, or at ``sim.max_duration_s``. The
random streams of odometry noise and sensor noise are independent children of
``SeedSequence(seed)``, so one seed gives the same episode bit for bit, and changing the sensor
does not change the odometry noise.

The config dataclasses are plain and flat, so the Hydra app can pass e.g.
``RobotConfig(**cfg.robot)`` (or :func:`hybridslam.checks.from_mapping` for unknown-key errors).
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hybridslam.checks import check_choice, check_int, check_number, set_fields
from hybridslam.episode import Episode
from hybridslam.errors import ConfigError

from .controller import ControllerConfig, WaypointController, wheel_speeds
from .estimator import Estimator
from .faults import FAULT_STREAM, FaultConfig, FaultInjector
from .odometry import NoiseConfig, WheelOdometry
from .robot import RobotConfig
from .sensor import SensorConfig, scan
from .worlds import WorldSpec

__all__ = [
    "ControllerConfig",
    "NoiseConfig",
    "RobotConfig",
    "SensorConfig",
    "SimConfig",
    "SimResult",
    "simulate",
]

STEER_BY = ("truth", "estimate")


@dataclass(frozen=True)
class SimConfig:
    """Simulation rates and limits.

    Attributes
    ----------
    physics_hz : int [Hz]
        Must be an integer multiple of ``control_hz``.
    control_hz : int [Hz]
        40 Hz is the reference's DT_CONTROLS = 0.025 s.
    max_duration_s : float [s]
        Safety cap on simulated time (the webmap's two loops take about 450 s).
    settle_s : float [s]
        Physics time with the wheels held before step 0, so that the robot rests on the ground.
    gui : bool
        Open the pybullet GUI.
    steer_by : str
        ``truth`` or ``estimate`` (closed loop; needs an estimator).
    """

    physics_hz: int = 240
    control_hz: int = 40
    max_duration_s: float = 1200.0
    settle_s: float = 0.5
    gui: bool = False
    steer_by: str = "truth"

    def __post_init__(self):
        o = "sim"
        physics_hz = check_int(o, "physics_hz", self.physics_hz, lo=1)
        control_hz = check_int(o, "control_hz", self.control_hz, lo=1)
        if physics_hz % control_hz:
            raise ConfigError(f"sim.physics_hz {physics_hz} Hz must be an integer multiple of "
                              f"sim.control_hz {control_hz} Hz")
        set_fields(
            self, physics_hz=physics_hz, control_hz=control_hz,
            max_duration_s=check_number(o, "max_duration_s", self.max_duration_s, lo=0.0,
                                        lo_open=True, unit="s"),
            settle_s=check_number(o, "settle_s", self.settle_s, lo=0.0, unit="s"),
            gui=bool(self.gui),
            steer_by=check_choice(o, "steer_by", self.steer_by, STEER_BY),
        )


@dataclass
class SimResult:
    """What :func:`simulate` returns.

    Attributes
    ----------
    episode : Episode
    waypoints_reached : bool
        Every waypoint of every loop was reached before ``max_duration_s``.
    waypoints_visited, waypoints_total : int
    landmark_contacts : int
        Control steps that ended with the robot touching a landmark.
    landmarks_touched : list of int
        Ids of the landmarks touched.
    arrival_errors_m : (waypoints_visited,) [m]
        True distance to each waypoint when the controller counted it as reached (below
        ``at_waypoint`` when steering by truth; the estimate's error shows here in closed loop).
    physics_wall_s, sensing_wall_s, control_wall_s, estimator_wall_s : float [s]
        Wall time in ``stepSimulation``; in ray casting and observation building; in state
        reads, odometry, controller and motor commands; in the estimator's methods.
    """

    episode: Episode
    waypoints_reached: bool
    waypoints_visited: int
    waypoints_total: int
    landmark_contacts: int
    landmarks_touched: list = field(default_factory=list)
    arrival_errors_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    physics_wall_s: float = 0.0
    sensing_wall_s: float = 0.0
    control_wall_s: float = 0.0
    estimator_wall_s: float = 0.0
    faults: dict | None = None
    contact_log: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def sim_time_s(self) -> float:
        """Simulated time [s]."""
        t = self.episode.control_t
        return float(t[-1]) if t.size else 0.0


def _observe_every(sensor: SensorConfig, sim: SimConfig) -> int:
    ratio = sim.control_hz / sensor.rate_hz
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-9:
        raise ConfigError(f"sensor.rate_hz {sensor.rate_hz} Hz must divide sim.control_hz "
                          f"{sim.control_hz} Hz (an observation every whole number of steps)")
    return every


def simulate(
    world: WorldSpec,
    robot: RobotConfig,
    sensor: SensorConfig,
    noise: NoiseConfig,
    sim: SimConfig,
    seed: int,
    estimator: Estimator | None = None,
    progress: Callable[[int, int], None] | None = None,
    *,
    controller: ControllerConfig | None = None,
    urdf_dir: str | os.PathLike | None = None,
    faults: FaultConfig | None = None,
    navigator=None,
) -> SimResult:
    """Drive ``world``'s waypoints with the robot and record an :class:`Episode`.

    Parameters
    ----------
    world, robot, sensor, noise, sim
        Config dataclasses (see each).
    seed : int
        Root of the odometry and sensor noise streams.
    estimator : :class:`testbed.sim.estimator.Estimator`, optional
        Closed loop: ``predict(odometry_row (2,), dt)`` every step, ``update(obs_range (J,),
        obs_bearing (J,), obs_id (J,))`` after every non-empty scan, ``pose_estimate() -> (3,)``
        to steer by when ``sim.steer_by == "estimate"``; ``start(pose)``, if it has one, with
        the settled pose before step 0 (else it must start at ``world.start_pose``).
    progress : callable(step, total), optional
        Called after every control step; ``total`` is the step cap until the final call,
        which passes ``(K, K)``.
    controller : ControllerConfig, optional
        Waypoint follower settings (defaults: 3 m/s, 1 m at-waypoint radius).
    urdf_dir : path, optional
        Where the generated URDF is written (a temporary directory if None).
    faults : FaultConfig, optional
        Injected faults (:mod:`testbed.sim.faults`); None or all off: none, and the episode is
        bit for bit the one without this argument. What they did is in ``SimResult.faults``
        and ``episode.meta["faults"]``.
    navigator : object, optional
        Drives instead of the waypoint controller (``task=navigate``,
        :class:`testbed.nav.navigator.Navigator`): the same ``command(pose)``, ``target``,
        ``visited``, ``total`` and ``done``, and ``observed(ids)`` after every scan (the true
        ids of what it saw).
    """
    from .world import World  # pybullet is imported only when a simulation runs

    controller = controller or ControllerConfig()
    seed = check_int("simulate", "seed", seed, lo=0)
    if sim.steer_by == "estimate" and estimator is None:
        raise ConfigError("sim.steer_by 'estimate' needs an estimator (got estimator=None)")
    every = _observe_every(sensor, sim)
    dt = 1.0 / sim.control_hz
    max_steps = int(math.ceil(sim.max_duration_s * sim.control_hz - 1e-9))
    odo_seq, sensor_seq = np.random.SeedSequence(seed).spawn(2)
    sensor_rng = np.random.default_rng(sensor_seq)
    injector = None
    if faults is not None and faults.active:
        injector = FaultInjector(faults, sensor, world.landmark_ids, 1.0 / sim.control_hz,
                                 np.random.default_rng(np.random.SeedSequence(
                                     seed, spawn_key=(FAULT_STREAM,))))

    tmp = None
    if urdf_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="hybridslam-urdf-")
        urdf_dir = tmp.name
    timers = dict(physics=0.0, sensing=0.0, control=0.0, estimator=0.0)
    truth, odometry = [], []
    obs = {"step": [], "range": [], "bearing": [], "id": [], "shown": []}
    contact_steps, touched, arrivals, contact_log = 0, set(), [], []
    try:
        with World(sim.physics_hz, sim.control_hz, gui=sim.gui) as w:
            w.build(world, robot, urdf_dir)
            w.settle(sim.settle_s)
            initial_pose = w.robot_pose()
            if estimator is not None and hasattr(estimator, "start"):
                # the episode starts at the settled pose: so must the closed-loop filter, or a
                # replay of its recording would not reproduce its numbers
                estimator.start(initial_pose)
            odo = WheelOdometry(robot.wheel_radius, robot.track_width,
                                robot.encoder_ticks_per_rev, noise.v_std, noise.omega_std,
                                np.random.default_rng(odo_seq))
            odo.reset(w.wheel_angles())
            ctrl = navigator if navigator is not None else WaypointController(
                world.waypoints, world.loops, controller, dt)
            steer = pose = initial_pose
            for k in range(max_steps):
                t0 = time.perf_counter()
                target, visited = ctrl.target, ctrl.visited
                v, omega = ctrl.command(steer)
                if ctrl.visited > visited:
                    arrivals.append(float(np.hypot(*(target - pose[:2]))))
                w.set_wheel_speeds(*wheel_speeds(v, omega, robot.wheel_radius, robot.track_width))
                t1 = time.perf_counter()
                w.step_control()
                if injector is not None:
                    injector.after_physics(k, w)
                t2 = time.perf_counter()
                pose = w.robot_pose()
                row = odo.step(w.wheel_angles(), dt)
                if injector is not None:
                    row = injector.odometry(k, row)
                    injector.step()
                hit = w.landmark_contacts()
                contact_log.append(bool(hit.size))
                if hit.size:
                    contact_steps += 1
                    touched.update(int(i) for i in hit)
                truth.append(pose)
                odometry.append(row)
                t3 = time.perf_counter()
                timers["control"] += (t1 - t0) + (t3 - t2)
                timers["physics"] += t2 - t1
                if estimator is not None:
                    estimator.predict(row, dt)
                t4 = time.perf_counter()
                timers["estimator"] += t4 - t3
                if (k + 1) % every == 0:
                    ranges, bearings, ids = scan(w, pose, sensor, noise.range_std,
                                                 noise.bearing_std, sensor_rng)
                    reported = ids
                    if injector is not None:
                        ranges, bearings, reported, ids = injector.scan(k, ranges, bearings, ids)
                    shown = reported if sensor.association == "known" else np.full_like(ids, -1)
                    obs["step"].append(np.full(ids.size, k, dtype=np.int64))
                    obs["range"].append(ranges)
                    obs["bearing"].append(bearings)
                    obs["id"].append(ids)
                    obs["shown"].append(reported)
                    t5 = time.perf_counter()
                    timers["sensing"] += t5 - t4
                    if navigator is not None:
                        navigator.observed(ids)
                    if estimator is not None and ids.size:
                        estimator.update(ranges.copy(), bearings.copy(), shown.copy())
                    t4 = t5
                if estimator is not None:
                    if sim.steer_by == "estimate":
                        steer = np.asarray(estimator.pose_estimate(), dtype=float)
                    timers["estimator"] += time.perf_counter() - t4
                if sim.steer_by == "truth":
                    steer = pose
                if progress is not None:
                    progress(k + 1, max_steps)
                if ctrl.done:
                    break
    finally:
        if tmp is not None:
            tmp.cleanup()

    k_steps = len(truth)
    if progress is not None:
        progress(k_steps, k_steps)
    cat = {
        key: np.concatenate(v) if v else np.zeros(
            0, dtype=np.int64 if key in ("step", "id", "shown") else float)
        for key, v in obs.items()
    }
    obs_id = cat["shown"] if sensor.association == "known" else np.full_like(cat["id"], -1)
    meta = {
        "source": "testbed.sim.simulate",
        "world": world.describe(),
        "seed": seed,
        "config": {
            "robot": dataclasses.asdict(robot), "sensor": dataclasses.asdict(sensor),
            "noise": dataclasses.asdict(noise), "sim": dataclasses.asdict(sim),
            "controller": dataclasses.asdict(controller),
        },
        "waypoints_reached": ctrl.done,
        "waypoints_visited": ctrl.visited,
        "landmark_contacts": contact_steps,
    }
    fault_report = injector.report() if injector is not None else None
    if fault_report is not None:
        meta["faults"] = fault_report
    episode = Episode(
        control_t=dt * np.arange(1, k_steps + 1),
        control_dt=np.full(k_steps, dt),
        odometry=np.asarray(odometry, dtype=float).reshape(-1, 2),
        obs_step=cat["step"],
        obs_range=cat["range"],
        obs_bearing=cat["bearing"],
        obs_id=obs_id,
        initial_pose=initial_pose,
        truth_pose=np.asarray(truth, dtype=float).reshape(-1, 3),
        landmark_ids=world.landmark_ids,
        landmarks=world.landmarks,
        odometry_cov=noise.odometry_cov,
        observation_cov=noise.observation_cov,
        obs_true_id=cat["id"],
        meta=meta,
    )
    return SimResult(
        episode=episode,
        waypoints_reached=ctrl.done,
        waypoints_visited=ctrl.visited,
        waypoints_total=ctrl.total,
        landmark_contacts=contact_steps,
        landmarks_touched=sorted(touched),
        arrival_errors_m=np.asarray(arrivals, dtype=float),
        physics_wall_s=timers["physics"],
        sensing_wall_s=timers["sensing"],
        control_wall_s=timers["control"],
        estimator_wall_s=timers["estimator"],
        faults=fault_report,
        contact_log=np.asarray(contact_log, dtype=bool),
    )
