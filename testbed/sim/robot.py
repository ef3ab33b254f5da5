"""The differential-drive robot: its config and the URDF generated from it.

The URDF is never a hand-edited file: :func:`diffbot_urdf` writes it from a :class:`RobotConfig`,
so a sweep over ``track_width`` is a config override. ``urdf/diffbot.urdf`` is the default
output, kept only as documentation.

Geometry (robot frame: x forward, y left, z up; the base frame sits at the axle midpoint, at
wheel-centre height, so the base pose *is* the kinematic centre the estimators model)::

        y
        ^        left wheel (cylinder, axis y) at (0, +track_width/2, 0)
        |   +-----------------+
  caster o   |     chassis     |==> x      caster: sphere on a free spherical joint
        |   +-----------------+            at (-caster_offset, 0, caster_radius - wheel_radius)
                 right wheel at (0, -track_width/2, 0)

The chassis box spans ``x in [-(caster_offset + 0.1), -(caster_offset + 0.1) + chassis_length]``
and is carried at ``ground_clearance`` above the floor. Inertias are written explicitly (solid
box, solid cylinders, solid sphere) and loaded with ``URDF_USE_INERTIA_FROM_FILE``; the wheels'
collision shapes are ``<cylinder>`` loaded with ``URDF_USE_IMPLICIT_CYLINDER``, so they are true
cylinders rather than convex hulls.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from hybridslam.checks import check_int, check_number, set_fields
from hybridslam.errors import ConfigError

__all__ = ["RobotConfig", "diffbot_urdf", "write_diffbot_urdf", "WHEEL_JOINTS", "CASTER_JOINT"]

# Joint names: the world looks joints up by name, never by position in the file.
WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")
CASTER_JOINT = "caster_joint"
# Gap between the chassis side and each wheel [m].
_WHEEL_GAP = 0.05
# Chassis overhang behind the caster axis [m].
_REAR_OVERHANG = 0.1


@dataclass(frozen=True)
class RobotConfig:
    """Differential-drive robot. Lengths [m], masses [kg], torque [N m].

    Defaults suit the webmap scale (230 m x 190 m, 3 m/s): a 1.2 m track and 0.3 m wheels give
    10 rad/s wheel speed at 3 m/s; 80 kg of chassis with 40 N m per wheel allow about
    2 m/s^2 of acceleration, more than the controller asks for, so the wheels do not spin.

    ``encoder_ticks_per_rev`` is the encoder resolution (``None``: ideal encoders).
    ``wheel_friction`` is the lateral friction coefficient of the tyres (the ground has 1.0;
    Bullet multiplies the two).
    """

    track_width: float = 1.2
    wheel_radius: float = 0.3
    wheel_width: float = 0.12
    wheel_mass: float = 5.0
    chassis_mass: float = 80.0
    chassis_length: float = 1.4
    chassis_height: float = 0.3
    ground_clearance: float = 0.1
    caster_radius: float = 0.15
    caster_mass: float = 2.0
    caster_offset: float = 0.85
    wheel_max_torque: float = 40.0
    wheel_friction: float = 1.0
    encoder_ticks_per_rev: int | None = 4096

    def __post_init__(self):
        o = "robot"
        pos = dict(lo=0.0, lo_open=True)
        vals = {
            "track_width": check_number(o, "track_width", self.track_width, **pos, unit="m"),
            "wheel_radius": check_number(o, "wheel_radius", self.wheel_radius, **pos, unit="m"),
            "wheel_width": check_number(o, "wheel_width", self.wheel_width, **pos, unit="m"),
            "wheel_mass": check_number(o, "wheel_mass", self.wheel_mass, **pos, unit="kg"),
            "chassis_mass": check_number(o, "chassis_mass", self.chassis_mass, **pos, unit="kg"),
            "chassis_length": check_number(
                o, "chassis_length", self.chassis_length, **pos, unit="m"
            ),
            "chassis_height": check_number(
                o, "chassis_height", self.chassis_height, **pos, unit="m"
            ),
            "ground_clearance": check_number(
                o, "ground_clearance", self.ground_clearance, lo=0.0, lo_open=True, unit="m"
            ),
            "caster_radius": check_number(o, "caster_radius", self.caster_radius, **pos, unit="m"),
            "caster_mass": check_number(o, "caster_mass", self.caster_mass, **pos, unit="kg"),
            "caster_offset": check_number(o, "caster_offset", self.caster_offset, **pos, unit="m"),
            "wheel_max_torque": check_number(
                o, "wheel_max_torque", self.wheel_max_torque, **pos, unit="N m"
            ),
            "wheel_friction": check_number(o, "wheel_friction", self.wheel_friction, **pos),
        }
        if self.encoder_ticks_per_rev is not None:
            vals["encoder_ticks_per_rev"] = check_int(
                o, "encoder_ticks_per_rev", self.encoder_ticks_per_rev, lo=1
            )
        set_fields(self, **vals)
        if self.chassis_width < 0.05:
            raise ConfigError(
                f"robot.track_width {self.track_width} m leaves no room for the chassis between "
                f"wheels of width {self.wheel_width} m (needs track_width > wheel_width + "
                f"{2 * _WHEEL_GAP + 0.05:.2f} m)"
            )
        if self.chassis_length <= self.caster_offset + _REAR_OVERHANG:
            raise ConfigError(
                f"robot.chassis_length {self.chassis_length} m must exceed caster_offset + "
                f"{_REAR_OVERHANG} m = {self.caster_offset + _REAR_OVERHANG} m, so that the "
                f"chassis reaches past the axle"
            )
        if self.caster_radius > self.wheel_radius:
            raise ConfigError(
                f"robot.caster_radius {self.caster_radius} m must not exceed wheel_radius "
                f"{self.wheel_radius} m (the caster hangs below the axle)"
            )

    @property
    def chassis_width(self) -> float:
        """Chassis width between the wheels [m]."""
        return self.track_width - self.wheel_width - 2 * _WHEEL_GAP

    @property
    def chassis_rear(self) -> float:
        """How far the chassis reaches behind the axle [m]: the caster plus its overhang."""
        return self.caster_offset + _REAR_OVERHANG

    @property
    def total_mass(self) -> float:
        """Chassis, wheels and caster [kg]."""
        return self.chassis_mass + 2 * self.wheel_mass + self.caster_mass


def _inertia(ixx: float, iyy: float, izz: float) -> str:
    return (
        f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" '
        f'ixy="0" ixz="0" iyz="0"/>'
    )


def _wheel(name: str, y: float, cfg: RobotConfig) -> str:
    r, w, m = cfg.wheel_radius, cfg.wheel_width, cfg.wheel_mass
    # Solid cylinder about its own axis (here y): m r^2 / 2; about a diameter: m (3 r^2 + w^2) / 12.
    axial, diam = m * r * r / 2, m * (3 * r * r + w * w) / 12
    # rpy rotates the cylinder's z axis onto the robot's y axis.
    geom = (
        f'<origin rpy="1.5707963268 0 0"/>'
        f'<geometry><cylinder radius="{r}" length="{w}"/></geometry>'
    )
    return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 0"/><mass value="{m}"/>{_inertia(diam, axial, diam)}</inertial>
    <visual>{geom}<material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material></visual>
    <collision>{geom}</collision>
  </link>
  <joint name="{name}_joint" type="continuous">
    <parent link="base_link"/><child link="{name}"/>
    <origin xyz="0 {y:.6g} 0"/><axis xyz="0 1 0"/>
    <limit effort="{cfg.wheel_max_torque}" velocity="100"/>
    <dynamics damping="0" friction="0"/>
  </joint>"""


def diffbot_urdf(cfg: RobotConfig) -> str:
    """The URDF text of the robot described by ``cfg`` (see the module docstring)."""
    r = cfg.wheel_radius
    length, width, height = cfg.chassis_length, cfg.chassis_width, cfg.chassis_height
    x0 = -cfg.chassis_rear
    cx = x0 + length / 2
    cz = cfg.ground_clearance + height / 2 - r  # chassis centre relative to the axle
    m = cfg.chassis_mass
    box_i = _inertia(
        m * (width**2 + height**2) / 12, m * (length**2 + height**2) / 12,
        m * (length**2 + width**2) / 12,
    )
    rc, mc = cfg.caster_radius, cfg.caster_mass
    ball_i = _inertia(*(2.0 / 5.0 * mc * rc * rc,) * 3)
    chassis_geom = (
        f'<origin xyz="{cx:.6g} 0 {cz:.6g}"/>'
        f'<geometry><box size="{length:.6g} {width:.6g} {height:.6g}"/></geometry>'
    )
    wheels = _wheel("left_wheel", cfg.track_width / 2, cfg) + _wheel(
        "right_wheel", -cfg.track_width / 2, cfg
    )
    return f"""<?xml version="1.0"?>
<!-- Generated by testbed.sim.robot.diffbot_urdf from {cfg!r} -->
<robot name="diffbot">
  <link name="base_link">
    <inertial><origin xyz="{cx:.6g} 0 {cz:.6g}"/><mass value="{m}"/>{box_i}</inertial>
    <visual>{chassis_geom}<material name="body"><color rgba="0.2 0.4 0.8 1"/></material></visual>
    <collision>{chassis_geom}</collision>
  </link>{wheels}
  <link name="caster">
    <inertial><origin xyz="0 0 0"/><mass value="{mc}"/>{ball_i}</inertial>
    <visual><geometry><sphere radius="{rc}"/></geometry>
      <material name="caster"><color rgba="0.6 0.6 0.6 1"/></material></visual>
    <collision><geometry><sphere radius="{rc}"/></geometry></collision>
  </link>
  <joint name="{CASTER_JOINT}" type="spherical">
    <parent link="base_link"/><child link="caster"/>
    <origin xyz="{-cfg.caster_offset:.6g} 0 {rc - r:.6g}"/><axis xyz="0 0 1"/>
  </joint>
</robot>
"""


def write_diffbot_urdf(cfg: RobotConfig, directory: str | os.PathLike) -> Path:
    """Write :func:`diffbot_urdf` to ``directory/diffbot.urdf`` and return the path."""
    path = Path(directory) / "diffbot.urdf"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(diffbot_urdf(cfg))
    return path
