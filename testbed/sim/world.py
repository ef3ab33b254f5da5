"""The one object that owns a pybullet client.

:class:`World` connects (``DIRECT`` unless ``gui=True``), passes ``physicsClientId=`` on every
pybullet call, rebuilds the scene per episode with :meth:`World.build`, and disconnects in
:meth:`World.close` / ``__exit__``. Nothing else in the project calls pybullet, so two worlds
can run side by side in one process.

Rates are in Hz: ``physics_hz`` must be an integer multiple of ``control_hz``; each control
step runs ``physics_hz // control_hz`` physics steps with the wheel targets held.
"""

from __future__ import annotations

import os
from operator import itemgetter
from pathlib import Path

import numpy as np
import pybullet as pb

from hybridslam.checks import check_int
from hybridslam.errors import ConfigError

from .display import require_display
from .robot import CASTER_JOINT, WHEEL_JOINTS, RobotConfig, write_diffbot_urdf
from .worlds import WorldSpec

__all__ = ["World", "MAX_RAYS_PER_BATCH"]

# pybullet refuses larger batches (MAX_RAY_INTERSECTION_BATCH_SIZE).
MAX_RAYS_PER_BATCH = 16384
# The robot's collision group: rays use a mask without this bit, so the sensor never sees its
# own robot, while the robot still collides with the ground and landmarks (their masks keep it).
ROBOT_GROUP = 1 << 8
GROUND_FRICTION = 1.0
_first = itemgetter(0)


class World:
    """A pybullet scene: flat ground, static cylinder landmarks, one differential-drive robot.

    Parameters
    ----------
    physics_hz : int
        Physics rate [Hz]; ``setTimeStep(1 / physics_hz)``.
    control_hz : int
        Control rate [Hz]; must divide ``physics_hz``.
    gui : bool
        Open the pybullet GUI instead of a ``DIRECT`` client.
    """

    def __init__(self, physics_hz: int = 240, control_hz: int = 40, gui: bool = False):
        self.physics_hz = check_int("sim", "physics_hz", physics_hz, lo=1)
        self.control_hz = check_int("sim", "control_hz", control_hz, lo=1)
        if self.physics_hz % self.control_hz:
            raise ConfigError(
                f"sim.physics_hz {physics_hz} Hz must be an integer multiple of "
                f"sim.control_hz {control_hz} Hz"
            )
        self.substeps = self.physics_hz // self.control_hz
        if gui:
            require_display()
        self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self.client < 0:
            raise ConfigError("pybullet could not open its GUI (sim.gui=true; one process can "
                              "hold only one GUI connection)" if gui
                              else "pybullet could not connect a DIRECT physics client")
        self.robot_id = -1
        self.robot: RobotConfig | None = None
        self.spec: WorldSpec | None = None
        self.landmark_bodies = np.zeros(0, dtype=np.int64)
        self._body_to_landmark = np.full(1, -1, dtype=np.int64)

    # --- lifetime ------------------------------------------------------------------------
    def close(self) -> None:
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown may have unloaded pybullet
            pass

    # --- building ------------------------------------------------------------------------
    def build(self, spec: WorldSpec, robot: RobotConfig, urdf_dir: str | os.PathLike) -> None:
        """Reset the simulation and build ``spec`` with ``robot`` at ``spec.start_pose``.

        The robot's URDF is generated from ``robot`` into ``urdf_dir``.
        """
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(1.0 / self.physics_hz, physicsClientId=c)
        pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
        self.spec, self.robot = spec, robot
        self._build_ground(spec)
        self._build_landmarks(spec)
        self._build_robot(robot, Path(urdf_dir), spec.start_pose)

    def _build_ground(self, spec: WorldSpec) -> None:
        c = self.client
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        # A flat box stands in for the plane's visual so that the tiny renderer draws it.
        pts = np.vstack([spec.landmarks, spec.waypoints, spec.start_pose[None, :2]])
        lo, hi = pts.min(axis=0) - 20.0, pts.max(axis=0) + 20.0
        centre, half = (lo + hi) / 2, (hi - lo) / 2
        visual = pb.createVisualShape(
            pb.GEOM_BOX, halfExtents=[half[0], half[1], 0.005],
            visualFramePosition=[centre[0], centre[1], -0.005],
            rgbaColor=[0.75, 0.78, 0.72, 1], physicsClientId=c,
        )
        self.ground_id = pb.createMultiBody(0, plane, visual, physicsClientId=c)
        pb.changeDynamics(self.ground_id, -1, lateralFriction=GROUND_FRICTION, physicsClientId=c)

    def _build_landmarks(self, spec: WorldSpec) -> None:
        c = self.client
        n = spec.n_landmarks
        if n == 0:
            self.landmark_bodies = np.zeros(0, dtype=np.int64)
            self._body_to_landmark = np.full(self.ground_id + 1, -1, dtype=np.int64)
            return
        r, h = spec.landmark_radius, spec.landmark_height
        # One collision and one visual shape, shared by every landmark.
        col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=h, physicsClientId=c)
        vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=h,
                                   rgbaColor=[0.8, 0.25, 0.15, 1], physicsClientId=c)
        bodies = []
        # batchPositions creates many bodies in one call; chunks keep each command small.
        for start in range(0, n, 256):
            chunk = [[float(x), float(y), h / 2] for x, y in spec.landmarks[start:start + 256]]
            ids = pb.createMultiBody(0, col, vis, batchPositions=chunk, physicsClientId=c)
            bodies.extend([ids] if isinstance(ids, int) else list(ids))
        self.landmark_bodies = np.asarray(bodies, dtype=np.int64)
        if self.landmark_bodies.shape != (n,) or np.any(self.landmark_bodies < 0):
            raise ConfigError(f"pybullet created {len(bodies)} landmark bodies, expected {n}")
        table = np.full(int(self.landmark_bodies.max()) + 1, -1, dtype=np.int64)
        table[self.landmark_bodies] = spec.landmark_ids
        self._body_to_landmark = table

    def _build_robot(self, cfg: RobotConfig, urdf_dir: Path, start_pose: np.ndarray) -> None:
        c = self.client
        path = write_diffbot_urdf(cfg, urdf_dir)
        x, y, theta = (float(v) for v in start_pose)
        orn = pb.getQuaternionFromEuler([0, 0, theta], physicsClientId=c)
        # 1 mm above the ground, so that the first contact is resolved gently.
        self.robot_id = pb.loadURDF(
            str(path), [x, y, cfg.wheel_radius + 0.001], orn,
            flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_IMPLICIT_CYLINDER,
            physicsClientId=c,
        )
        names = {
            pb.getJointInfo(self.robot_id, j, physicsClientId=c)[1].decode(): j
            for j in range(pb.getNumJoints(self.robot_id, physicsClientId=c))
        }
        missing = [n for n in (*WHEEL_JOINTS, CASTER_JOINT) if n not in names]
        if missing:
            raise ConfigError(f"robot URDF '{path}' lacks joint(s) {', '.join(missing)}")
        self.wheel_joints = [names[n] for n in WHEEL_JOINTS]
        self.caster_joint = names[CASTER_JOINT]
        for link in (-1, *names.values()):
            pb.setCollisionFilterGroupMask(self.robot_id, link, ROBOT_GROUP, -1, physicsClientId=c)
        for j in self.wheel_joints:
            pb.changeDynamics(self.robot_id, j, lateralFriction=cfg.wheel_friction,
                              physicsClientId=c)
        # Free the caster: pybullet gives every joint a default motor that would lock the ball.
        pb.setJointMotorControlMultiDof(
            self.robot_id, self.caster_joint, pb.POSITION_CONTROL, targetPosition=[0, 0, 0, 1],
            positionGain=0, velocityGain=0, force=[0, 0, 0], physicsClientId=c,
        )
        # getBasePositionAndOrientation reports the base's centre of mass; keep the offset to
        # recover the link frame (the axle midpoint).
        self._base_com = np.asarray(
            pb.getDynamicsInfo(self.robot_id, -1, physicsClientId=c)[3], dtype=float
        )
        self.set_wheel_speeds(0.0, 0.0)

    def add_markers(self, points: np.ndarray, radius: float = 0.8, rgba=(0.1, 0.6, 0.1, 1)):
        """Visual-only spheres at ``points`` (P, 2) [m] on the ground (for pictures)."""
        c = self.client
        vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=radius, rgbaColor=list(rgba),
                                   physicsClientId=c)
        for x, y in np.asarray(points, dtype=float):
            pb.createMultiBody(0, -1, vis, basePosition=[x, y, radius], physicsClientId=c)

    # --- stepping and state --------------------------------------------------------------
    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Wheel velocity targets [rad/s], driven with the robot's torque limit."""
        torque = self.robot.wheel_max_torque
        pb.setJointMotorControlArray(
            self.robot_id, self.wheel_joints, pb.VELOCITY_CONTROL,
            targetVelocities=[float(left), float(right)], forces=[torque, torque],
            physicsClientId=self.client,
        )

    def step_control(self) -> None:
        """Advance one control step: ``substeps`` physics steps."""
        for _ in range(self.substeps):
            pb.stepSimulation(physicsClientId=self.client)

    def settle(self, seconds: float) -> None:
        """Run ``seconds`` of physics with the current wheel targets (before an episode)."""
        for _ in range(int(round(seconds * self.physics_hz))):
            pb.stepSimulation(physicsClientId=self.client)

    def robot_pose(self) -> np.ndarray:
        """True planar pose of the base frame (the axle midpoint): (3,) [m, m, rad]."""
        pos, q = pb.getBasePositionAndOrientation(self.robot_id, physicsClientId=self.client)
        qx, qy, qz, qw = q
        rot = np.array([
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ])
        origin = np.asarray(pos) - rot @ self._base_com
        return np.array([origin[0], origin[1], np.arctan2(rot[1, 0], rot[0, 0])])

    @property
    def base_com(self) -> np.ndarray:
        """The base's centre of mass in its link frame (3,) [m] (pybullet places bodies by it)."""
        return self._base_com.copy()

    def robot_position_3d(self) -> np.ndarray:
        """Base-frame origin in the world (3,) [m] (the axle midpoint, at axle height)."""
        pos, q = pb.getBasePositionAndOrientation(self.robot_id, physicsClientId=self.client)
        rot = np.array(pb.getMatrixFromQuaternion(q, physicsClientId=self.client)).reshape(3, 3)
        return np.asarray(pos) - rot @ self._base_com

    def wheel_angles(self) -> np.ndarray:
        """Joint angles of the left and right wheels (2,) [rad], unwrapped."""
        states = pb.getJointStates(self.robot_id, self.wheel_joints, physicsClientId=self.client)
        return np.array([states[0][0], states[1][0]])

    def caster_speed(self) -> float:
        """Angular speed of the caster ball [rad/s] (to check that it rolls freely)."""
        state = pb.getJointStateMultiDof(self.robot_id, self.caster_joint,
                                         physicsClientId=self.client)
        return float(np.linalg.norm(state[1]))

    def link_positions(self) -> dict[str, np.ndarray]:
        """World positions (3,) [m] of the wheel link frames, by joint name."""
        out = {}
        for name, j in zip(WHEEL_JOINTS, self.wheel_joints, strict=True):
            # forward kinematics of the current state (else the frame of the last step)
            state = pb.getLinkState(self.robot_id, j, computeForwardKinematics=1,
                                    physicsClientId=self.client)
            out[name] = np.asarray(state[4])
        return out

    def landmark_contacts(self) -> np.ndarray:
        """Ids of the landmarks the robot touches now (sorted, unique)."""
        points = pb.getContactPoints(bodyA=self.robot_id, physicsClientId=self.client)
        # the manifold also holds points up to the contact breaking threshold (about 2 cm)
        # apart: a near miss, not a touch (index 8 is the signed contact distance)
        others = [cp[2] for cp in points if cp[2] != self.ground_id and cp[8] <= 0.0]
        if not others:
            return np.zeros(0, dtype=np.int64)
        ids = self.landmark_ids_of(np.asarray(others, dtype=np.int64))
        return np.unique(ids[ids >= 0])

    def landmark_ids_of(self, bodies: np.ndarray) -> np.ndarray:
        """Landmark id of each pybullet body id, ``-1`` for bodies that are not landmarks."""
        bodies = np.asarray(bodies, dtype=np.int64)
        inside = (bodies >= 0) & (bodies < self._body_to_landmark.shape[0])
        out = np.full(bodies.shape, -1, dtype=np.int64)
        out[inside] = self._body_to_landmark[bodies[inside]]
        return out

    # --- sensing -------------------------------------------------------------------------
    def cast_rays(self, ray_from: np.ndarray, ray_to: np.ndarray):
        """Cast rays (R, 3) -> (R, 3) [m], ignoring the robot's own links.

        Returns
        -------
        bodies : (H,) int
            pybullet body id of each ray that hit something.
        positions, normals : (H, 3)
            Hit points [m] and unit surface normals there.
        rays : (H,) int
            Index of the ray of each hit.
        """
        n = ray_from.shape[0]
        bodies, positions, normals, rays = [], [], [], []
        # every ray of a scan starts at the sensor: one shared list row instead of R copies
        same_origin = n > 0 and bool(np.all(ray_from == ray_from[0]))
        for start in range(0, n, MAX_RAYS_PER_BATCH):
            stop = min(n, start + MAX_RAYS_PER_BATCH)
            froms = ([ray_from[0].tolist()] * (stop - start) if same_origin
                     else ray_from[start:stop].tolist())
            results = pb.rayTestBatch(
                froms, ray_to[start:stop].tolist(),
                collisionFilterMask=~ROBOT_GROUP, physicsClientId=self.client,
            )
            # most rays miss: find the hits at C speed, then touch only those
            ids = np.fromiter(map(_first, results), dtype=np.int64, count=stop - start)
            for i in np.flatnonzero(ids >= 0).tolist():
                hit = results[i]
                bodies.append(hit[0])
                positions.append(hit[3])
                normals.append(hit[4])
                rays.append(start + i)
        return (
            np.asarray(bodies, dtype=np.int64),
            np.asarray(positions, dtype=float).reshape(-1, 3),
            np.asarray(normals, dtype=float).reshape(-1, 3),
            np.asarray(rays, dtype=np.int64),
        )

    def camera_image(self, width: int, height: int, eye, target, up=(0, 0, 1),
                     fov_deg: float = 50.0, far: float = 2000.0) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from the tiny (CPU) renderer."""
        c = self.client
        view = pb.computeViewMatrix(list(eye), list(target), list(up), physicsClientId=c)
        proj = pb.computeProjectionMatrixFOV(fov_deg, width / height, 0.5, far,
                                             physicsClientId=c)
        _, _, rgba, _, _ = pb.getCameraImage(
            width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=c,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3]
