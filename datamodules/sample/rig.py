"""The robot's sensor rig: JRDB's stitched cylindrical camera and its two Velodynes.

Frames: *world* (the simulated room, floor z = 0), *base* (JRDB's base frame: x forward, y left,
z up, ``cfg.base_height`` above the floor), *sensor* (each LiDAR's own frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datamodules.sample.config import (
    JRDB_LOWER_LIDAR_T,
    JRDB_LOWER_LIDAR_THETA,
    JRDB_UPPER_LIDAR_T,
    JRDB_UPPER_LIDAR_THETA,
    SampleSetConfig,
)
from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import RigidTransform, rot_z


@dataclass(frozen=True)
class LidarMount:
    """JRDB mounting: ``p_base = Rz(theta) (p_sensor - t)``; name is "upper" or "lower"."""

    name: str
    t: tuple[float, float, float]
    theta: float

    def to_base(self) -> RigidTransform:
        r = rot_z(self.theta)
        return RigidTransform(r, -r @ np.asarray(self.t, dtype=np.float64))


JRDB_LIDARS = (
    LidarMount("upper", JRDB_UPPER_LIDAR_T, JRDB_UPPER_LIDAR_THETA),
    LidarMount("lower", JRDB_LOWER_LIDAR_T, JRDB_LOWER_LIDAR_THETA),
)


def stitched_camera(cfg: SampleSetConfig) -> CylindricalCamera:
    """JRDB's panorama model at the configured width (focal_v and v0 scaled with the height)."""
    return CylindricalCamera(width=cfg.width, height=cfg.height, focal_v=cfg.focal_v, v0=cfg.v0)


def base_to_world(robot_pose: np.ndarray, base_height: float) -> RigidTransform:
    """World pose of the base frame from the robot's (x, y, yaw) on the floor."""
    x, y, yaw = (float(v) for v in robot_pose)
    return RigidTransform(rot_z(yaw), np.array([x, y, base_height]))


def _yaw_of(rotation: np.ndarray) -> float:
    """Yaw of a rotation about +z; raises when the rotation tilts the vertical axis."""
    if not np.allclose(rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-9):
        raise ValueError("sample-set rig: sensors must rotate about the vertical axis only")
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def panorama_fan(
    camera: CylindricalCamera, world_from_base: RigidTransform
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray fan through the panorama's pixel centres: origin (3,) world, azimuth (W,) world, slope (H,).

    Inverse of ``CylindricalCamera.project``: pixel (u, v) centre (u + 0.5, v + 0.5) looks along
    base azimuth ``pi - 2 pi (u + 0.5) / W`` with slope ``-(v + 0.5 - v0) / focal_v``.
    """
    cyl_to_base = camera.to_cylinder.inverse()
    world_from_cyl = world_from_base.compose(cyl_to_base)
    yaw = _yaw_of(world_from_cyl.rotation)
    u = np.arange(camera.width) + 0.5
    v = np.arange(camera.height) + 0.5
    azimuth = np.pi - 2.0 * np.pi * u / camera.width + yaw
    slope = -(v - camera.v0) / camera.focal_v
    return world_from_cyl.translation.copy(), azimuth, slope


def lidar_fan(cfg: SampleSetConfig) -> tuple[np.ndarray, np.ndarray]:
    """Sensor-frame azimuths (A,) (radians, from +x about +z) and ring elevations (R,), ring 0 lowest."""
    n = int(round(360.0 / cfg.lidar_azimuth_step_deg))
    azimuth = np.arange(n) * (2.0 * np.pi / n) - np.pi
    elevation = np.radians(np.linspace(*cfg.lidar_elevation_deg, cfg.lidar_rings))
    return azimuth, elevation
