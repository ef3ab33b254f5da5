"""Injected faults: sensor dropouts, clutter, range outliers, wheel slip, odometry bias, kidnapping.

All faults are off by default (:class:`FaultConfig` ``()``); the Hydra group ``faults``
(``conf/faults/*.yaml``) sets them. :func:`testbed.sim.simulate.simulate` calls a
:class:`FaultInjector` at three points of each control step, and only when a fault is on, so
that a run without faults is bit for bit the run before faults existed:

1. ``after_physics(k, world)``: the **kidnapped robot** is moved once, at ``kidnap_at_s``, by
   ``(kidnap_dx, kidnap_dy)`` [m] and turned by ``kidnap_dtheta`` [rad] (``resetBasePosition
   AndOrientation``; the wheel encoders do not see it, the truth does);
2. ``odometry(k, row)``: during a **wheel slip burst** (bursts start at ``slip_rate_hz`` and last
   ``slip_s``) the encoders report ``(1 + slip_excess)`` times the measured speed ``v`` (the
   wheels spin faster than the robot moves); an **odometry bias** ``[odometry_bias_v,
   odometry_bias_omega]`` [m/s, rad/s] is added to every row;
3. ``scan(k, ranges, bearings, ids)``: during a **sensor dropout** (dropouts start at
   ``dropout_rate_hz`` and last ``dropout_s``) a scan returns nothing; otherwise a share
   ``outlier_share`` of its observations become **range outliers** (range + N(0,
   ``outlier_range_std``^2), bearing + N(0, ``outlier_bearing_std``^2)), and **clutter**, a
   Poisson number (mean ``clutter_per_scan``) of false detections uniform in range (1 m to the
   sensor's ``max_range``) and bearing (the field of view), is added. Clutter has true id
   ``-1`` (``obs_true_id``); with known association it reports the id of a random landmark
   (a detector that mislabels), with unknown association ``-1`` like every observation.
   Observations stay ordered by bearing; ranges stay >= ``MIN_RANGE``.

The faults draw from their own random stream (child 2 of ``SeedSequence(seed)``; odometry and
sensor noise are children 0 and 1), so switching a fault on leaves the other noise unchanged.
:meth:`FaultInjector.report` counts the damage for ``metrics.json``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from hybridslam.angles import wrap_angle
from hybridslam.checks import check_number, set_fields

from .sensor import MIN_RANGE  # an outlier never reaches the sensor itself either

__all__ = ["FaultConfig", "FaultInjector", "MIN_RANGE", "FAULT_STREAM"]

FAULT_STREAM = 2  # spawn key of the faults' random stream under SeedSequence(seed)


@dataclass(frozen=True)
class FaultConfig:
    """Faults to inject (all off by default); see the module docstring for what each does.

    Attributes
    ----------
    dropout_rate_hz, dropout_s : sensor dropouts start at this rate [1/s] while none runs (so
        one every ``1 / rate + dropout_s`` s on average) and last [s]
    clutter_per_scan : mean number of false detections per scan (Poisson)
    outlier_share : share of observations with a large error, in [0, 1]
    outlier_range_std, outlier_bearing_std : their error [m], [rad]
    slip_rate_hz, slip_s, slip_excess : wheel slip bursts: rate [1/s], length [s], the excess
        speed the encoders report (0.5: 50 % too fast)
    odometry_bias_v, odometry_bias_omega : constant bias on the odometry [m/s], [rad/s]
    kidnap_at_s : time of the kidnapping [s], or None
    kidnap_dx, kidnap_dy, kidnap_dtheta : the displacement [m], [m], [rad]
    """

    dropout_rate_hz: float = 0.0
    dropout_s: float = 2.0
    clutter_per_scan: float = 0.0
    outlier_share: float = 0.0
    outlier_range_std: float = 5.0
    outlier_bearing_std: float = 0.5
    slip_rate_hz: float = 0.0
    slip_s: float = 1.0
    slip_excess: float = 0.5
    odometry_bias_v: float = 0.0
    odometry_bias_omega: float = 0.0
    kidnap_at_s: float | None = None
    kidnap_dx: float = 3.0
    kidnap_dy: float = 2.0
    kidnap_dtheta: float = 0.5

    def __post_init__(self):
        o = "faults"
        nonneg = dict(lo=0.0)
        units = {"dropout_rate_hz": "1/s", "dropout_s": "s", "clutter_per_scan": "",
                 "outlier_range_std": "m", "outlier_bearing_std": "rad", "slip_rate_hz": "1/s",
                 "slip_s": "s", "slip_excess": ""}
        vals = {k: check_number(o, k, getattr(self, k), **nonneg, unit=u)
                for k, u in units.items()}
        vals["outlier_share"] = check_number(o, "outlier_share", self.outlier_share, lo=0.0,
                                             hi=1.0)
        for k, u in (("odometry_bias_v", "m/s"), ("odometry_bias_omega", "rad/s"),
                     ("kidnap_dx", "m"), ("kidnap_dy", "m"), ("kidnap_dtheta", "rad")):
            vals[k] = check_number(o, k, getattr(self, k), unit=u)
        if self.kidnap_at_s is not None:
            vals["kidnap_at_s"] = check_number(o, "kidnap_at_s", self.kidnap_at_s, lo=0.0,
                                               unit="s")
        set_fields(self, **vals)

    @property
    def active(self) -> bool:
        """Whether any fault is on."""
        return bool(self.dropout_rate_hz or self.clutter_per_scan or self.outlier_share
                    or self.slip_rate_hz or self.odometry_bias_v or self.odometry_bias_omega
                    or self.kidnap_at_s is not None)

    def as_dict(self) -> dict:
        return asdict(self)


class _Bursts:
    """Intervals that start at ``rate`` [1/s] (one Bernoulli draw per step) and last ``length``
    [s]; ``on(rng)`` advances one control step of ``dt`` and says whether one is running."""

    def __init__(self, rate: float, length: float, dt: float):
        self.p_start = 1.0 - math.exp(-rate * dt)
        self.steps = max(1, int(round(length / dt)))
        self.left = 0
        self.count = 0

    def on(self, rng: np.random.Generator) -> bool:
        if self.left == 0 and self.p_start > 0 and rng.random() < self.p_start:
            self.left = self.steps
            self.count += 1
        if self.left:
            self.left -= 1
            return True
        return False


class FaultInjector:
    """Applies a :class:`FaultConfig` inside :func:`testbed.sim.simulate.simulate`.

    Parameters
    ----------
    config : FaultConfig
    sensor : the :class:`testbed.sim.sensor.SensorConfig` (field of view, max range)
    landmark_ids : (N,) ids clutter may be mislabelled with (known association)
    dt : control period [s]
    rng : numpy Generator (the faults' own stream)
    """

    def __init__(self, config: FaultConfig, sensor, landmark_ids, dt: float,
                 rng: np.random.Generator):
        self.config, self.sensor, self.dt, self.rng = config, sensor, float(dt), rng
        self.landmark_ids = np.asarray(landmark_ids, dtype=np.int64)
        self._dropout = _Bursts(config.dropout_rate_hz, config.dropout_s, dt)
        self._slip = _Bursts(config.slip_rate_hz, config.slip_s, dt)
        self._in_dropout = False
        self.counts = dict(scans_dropped=0, observations_dropped=0, clutter_added=0,
                           outliers=0, slip_steps=0, kidnapped_at_step=None)

    # 1. physics ---------------------------------------------------------------------------
    def after_physics(self, k: int, world) -> None:
        """Kidnap the robot at the end of the step that crosses ``kidnap_at_s``."""
        c = self.config
        if c.kidnap_at_s is None or self.counts["kidnapped_at_step"] is not None:
            return
        if (k + 1) * self.dt + 1e-12 < c.kidnap_at_s:
            return
        import pybullet as pb

        cid = world.client
        axle = world.robot_position_3d()
        _, orn = pb.getBasePositionAndOrientation(world.robot_id, physicsClientId=cid)
        turn = pb.getQuaternionFromEuler([0.0, 0.0, c.kidnap_dtheta], physicsClientId=cid)
        _, new_orn = pb.multiplyTransforms([0, 0, 0], turn, [0, 0, 0], orn, physicsClientId=cid)
        # the pose is the axle midpoint's, but pybullet places the base's centre of mass: move
        # the axle by (dx, dy) and turn about it, then put the centre of mass where that puts it
        rot = np.array(pb.getMatrixFromQuaternion(new_orn, physicsClientId=cid)).reshape(3, 3)
        new_pos = axle + np.array([c.kidnap_dx, c.kidnap_dy, 0.0]) + rot @ world.base_com
        lin, ang = pb.getBaseVelocity(world.robot_id, physicsClientId=cid)
        pb.resetBasePositionAndOrientation(world.robot_id, new_pos.tolist(), new_orn,
                                           physicsClientId=cid)
        # turn the velocity with the robot: left in the old heading's direction, it would skid
        # the robot sideways and brake it, which the encoders would see
        spin = np.array(pb.getMatrixFromQuaternion(turn, physicsClientId=cid)).reshape(3, 3)
        pb.resetBaseVelocity(world.robot_id, (spin @ np.asarray(lin)).tolist(),
                             (spin @ np.asarray(ang)).tolist(), physicsClientId=cid)
        self.counts["kidnapped_at_step"] = int(k)

    # 2. odometry --------------------------------------------------------------------------
    def odometry(self, k: int, row: np.ndarray) -> np.ndarray:
        """The odometry row (2,) [m/s, rad/s] as the faulty encoders report it."""
        c = self.config
        row = np.array(row, dtype=float)
        if self._slip.on(self.rng):
            row[0] *= 1.0 + c.slip_excess
            self.counts["slip_steps"] += 1
        row[0] += c.odometry_bias_v
        row[1] += c.odometry_bias_omega
        return row

    # 3. observations ----------------------------------------------------------------------
    def step(self) -> None:
        """Advance the dropout state by one control step (called every step, scan or not)."""
        self._in_dropout = self._dropout.on(self.rng)

    def scan(self, k: int, ranges, bearings, ids):
        """Faulty scan: ``(ranges, bearings, reported_ids, true_ids)``, all (J',)."""
        c, s = self.config, self.sensor
        ranges = np.asarray(ranges, dtype=float)
        bearings = np.asarray(bearings, dtype=float)
        ids = np.asarray(ids, dtype=np.int64)
        if self._in_dropout:
            self.counts["scans_dropped"] += 1
            self.counts["observations_dropped"] += int(ids.size)
            empty = np.zeros(0)
            return empty, empty, np.zeros(0, np.int64), np.zeros(0, np.int64)
        shown = ids.copy()
        if c.outlier_share and ids.size:
            hit = self.rng.random(ids.size) < c.outlier_share
            n = int(hit.sum())
            ranges = ranges.copy()
            bearings = bearings.copy()
            ranges[hit] = np.maximum(ranges[hit] + c.outlier_range_std
                                     * self.rng.standard_normal(n), MIN_RANGE)
            bearings[hit] = wrap_angle(bearings[hit] + c.outlier_bearing_std
                                       * self.rng.standard_normal(n))
            self.counts["outliers"] += n
        if c.clutter_per_scan:
            n = int(self.rng.poisson(c.clutter_per_scan))
            if n:
                half = math.radians(s.fov_deg) / 2
                ranges = np.concatenate([ranges, self.rng.uniform(1.0, s.max_range, n)])
                bearings = np.concatenate([bearings, self.rng.uniform(-half, half, n)])
                label = (self.rng.choice(self.landmark_ids, n) if self.landmark_ids.size
                         else np.full(n, -1))
                shown = np.concatenate([shown, label.astype(np.int64)])
                ids = np.concatenate([ids, np.full(n, -1, dtype=np.int64)])
                order = np.argsort(bearings, kind="stable")
                ranges, bearings, shown, ids = (ranges[order], bearings[order], shown[order],
                                                ids[order])
                self.counts["clutter_added"] += n
        return ranges, bearings, shown, ids

    def report(self) -> dict:
        """The damage done, JSON-ready: counts and the configuration."""
        out = dict(self.counts)
        out["dropouts"] = self._dropout.count
        out["slip_bursts"] = self._slip.count
        out["config"] = {f.name: getattr(self.config, f.name) for f in fields(self.config)}
        return out
