"""LiDAR scans of the simulated scene (one VLP-16-like scanner with JRDB's mounting)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.raycast import BG_CEILING, BG_FLOOR, BG_SKY, BG_WALL, cast_fan
from datamodules.sample.rig import LidarMount, _yaw_of, lidar_fan
from datamodules.sample.scene import Primitives, Scene
from tracking.geometry.transforms import RigidTransform


def _room_reflect(code: np.ndarray) -> np.ndarray:
    """LiDAR reflectivity of the room's surfaces by BG_* code."""
    table = np.zeros(5)
    table[[-BG_FLOOR, -BG_WALL, -BG_CEILING, -BG_SKY]] = [0.15, 0.3, 0.25, 0.0]
    return table[np.clip(-code, 0, 4)]


@dataclass
class Scan:
    """One sweep. points: (N, 3) float64 in the scanner's own frame; intensity: (N,) float32 in
    [0, 255]; ring: (N,) uint16 (0 = lowest beam); owner: (N,) int64 person id (0 = not a person)."""

    points: np.ndarray
    intensity: np.ndarray
    ring: np.ndarray
    owner: np.ndarray


def scan(
    rng: np.random.Generator,
    cfg: SampleSetConfig,
    scene: Scene,
    prims: Primitives,
    mount: LidarMount,
    world_from_base: RigidTransform,
) -> Scan:
    """Ray-cast every beam, add range noise and dropouts, return sensor-frame points."""
    world_from_sensor = world_from_base.compose(mount.to_base())
    yaw = _yaw_of(world_from_sensor.rotation)
    az, elev = lidar_fan(cfg)
    slope = np.tan(elev)
    hits = cast_fan(prims, scene.room, world_from_sensor.translation, az + yaw, slope)
    rng_3d = hits.t * np.sqrt(1.0 + slope**2)[:, None]  # (R, A) metres
    noisy = rng_3d + rng.normal(0.0, cfg.lidar_range_noise, rng_3d.shape)
    keep = (
        np.isfinite(rng_3d)
        & (noisy >= cfg.lidar_min_range)
        & (noisy <= cfg.lidar_max_range)
        & (rng.random(rng_3d.shape) >= cfg.lidar_dropout)
    )
    ring_idx, az_idx = np.nonzero(keep.T)[1], np.nonzero(keep.T)[0]  # azimuth-major, as a spin
    r = noisy[ring_idx, az_idx]
    e, a = elev[ring_idx], az[az_idx]
    points = np.stack([r * np.cos(e) * np.cos(a), r * np.cos(e) * np.sin(a), r * np.sin(e)], axis=1)
    idx = hits.index[ring_idx, az_idx]
    is_prim = idx >= 0
    safe = np.where(is_prim, idx, 0)
    reflect = np.where(
        is_prim,
        prims.reflect[safe] if len(prims) else 0.0,
        _room_reflect(idx),
    )
    owner = np.where(is_prim, prims.owner[safe] if len(prims) else 0, 0)
    intensity = 255.0 * reflect * np.exp(-r / 40.0) + rng.normal(0.0, 2.0, len(r))
    return Scan(
        points=points,
        intensity=np.clip(np.round(intensity), 0, 255).astype(np.float32),
        ring=ring_idx.astype(np.uint16),
        owner=owner.astype(np.int64),
    )
