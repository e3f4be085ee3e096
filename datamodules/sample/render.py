"""Panorama rendering: textures and shading of the ray-cast fan, then the camera's look
(exposure, colour cast, blur, sensor noise). Fully vectorised over pixels."""

from __future__ import annotations

import cv2
import numpy as np

from datamodules.sample.raycast import BG_CEILING, BG_FLOOR, BG_SKY, RayHits, room_wall_distance
from datamodules.sample.scene import (
    KIND_BOX,
    PART_LEG,
    PATTERN_CHECKER,
    PATTERN_HEAD,
    PATTERN_HSTRIPES,
    PATTERN_TWOTONE,
    PATTERN_VSTRIPES,
    Lighting,
    Primitives,
    Room,
)

SHOE_HEIGHT = 0.07  # metres of dark shoe at the bottom of each leg
DOOR_HEIGHT = 2.1


def _primitive_colour(
    prims: Primitives, idx: np.ndarray, cap: np.ndarray, pts: np.ndarray, fan_dir: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(K, 3) albedo and (K, 3) world normals of K hit points on primitives ``idx``."""
    c, s = np.cos(prims.yaw[idx]), np.sin(prims.yaw[idx])
    d = pts[:, :2] - prims.centre[idx]
    la, lb = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    ha, hb = prims.half[idx, 0], prims.half[idx, 1]
    theta = np.arctan2(lb / hb, la / ha)  # angle around the solid, 0 = its front
    z = pts[:, 2]
    pattern = prims.pattern[idx]
    # each pattern's test runs on its own pixels only (same arithmetic, a fraction of the work)
    second = np.zeros(len(idx), dtype=bool)
    m = pattern == PATTERN_HSTRIPES
    second[m] = np.sin(2 * np.pi * prims.freq[idx[m]] * z[m]) > 0
    m = pattern == PATTERN_VSTRIPES
    second[m] = np.sin(np.round(prims.freq[idx[m]]) * theta[m]) > 0
    m = pattern == PATTERN_CHECKER
    zm, fm, tm = z[m], prims.freq[idx[m]], theta[m]
    checker = (np.floor(zm * fm) + np.floor((tm + np.pi) / (2 * np.pi) * 2 * np.round(fm))) % 2
    second[m] = checker > 0
    m = (pattern == PATTERN_TWOTONE) | (pattern == PATTERN_HEAD)
    im = idx[m]
    z0, z1 = prims.z0[im], prims.z1[im]
    frac = (z[m] - z0) / np.maximum(z1 - z0, 1e-6)
    head = pattern[m] == PATTERN_HEAD
    second[m] = np.where(
        head, cap[m] | (frac > 0.62) | (np.abs(theta[m]) > 1.9), ~cap[m] & (frac < 0.6)
    )
    albedo = prims.colour[idx]
    albedo[second] = prims.colour2[idx[second]]
    shoe = (prims.part[idx] == PART_LEG) & (z < SHOE_HEIGHT)
    albedo[shoe] = 0.12

    # normals: caps are horizontal faces, sides follow the ellipse / the box face
    is_box = prims.kind[idx] == KIND_BOX
    ga, gb = la / ha**2, lb / hb**2
    box_a = np.abs(la) / ha >= np.abs(lb) / hb
    ga = np.where(is_box, np.where(box_a, np.sign(la), 0.0), ga)
    gb = np.where(is_box, np.where(box_a, 0.0, np.sign(lb)), gb)
    nx, ny = c * ga - s * gb, s * ga + c * gb
    norm = np.maximum(np.hypot(nx, ny), 1e-9)
    normal = np.stack([nx / norm, ny / norm, np.zeros_like(nx)], axis=1)
    up = np.where(fan_dir[:, 2] < 0, 1.0, -1.0)
    normal = np.where(cap[:, None], np.stack([0 * up, 0 * up, up], axis=1), normal)
    return albedo, normal


def _room_albedo(
    room: Room,
    code: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    axis: np.ndarray,
    wall_xy: np.ndarray,
) -> np.ndarray:
    """(H, W, 3) float32 albedo of the floor, walls, ceiling and sky at hit points (x, y, z).

    wall_xy: (W, 2) where each column's plane meets the walls. Each pixel gets an index into a
    small palette (one gather instead of per-surface blends); walls are solved per column.
    """
    palette = np.stack(
        [
            room.floor_colours[0],
            room.floor_colours[1],
            room.wall_colour,
            0.65 * room.wall_colour + 0.35 * room.wall_colour2,
            0.5 * room.wall_colour2,
            np.array([0.3, 0.2, 0.12]),  # doors
            room.ceiling_colour,
            np.ones(3),  # ceiling lamps
            room.sky_colour,
        ]
    ).astype(np.float32)
    u8 = np.uint8
    inv_tile = np.float32(1.0 / room.tile)
    tile = (np.floor(x * inv_tile).astype(np.int32) + np.floor(y * inv_tile).astype(np.int32)) & 1
    wx, wy = wall_xy[:, 0], wall_xy[:, 1]
    along = np.where(axis == 0, wy, wx)
    wall_col = (2 + (np.floor(along / room.wall_panel).astype(np.int64) & 1)).astype(u8)
    door_col = np.zeros(len(axis), dtype=bool)
    for dx, dy, width in room.doors:
        if abs(abs(dx) - room.half_x) < 1e-6:
            door_col |= (axis == 0) & (np.sign(wx) == np.sign(dx)) & (np.abs(wy - dy) < width / 2)
        else:
            door_col |= (axis == 1) & (np.sign(wy) == np.sign(dy)) & (np.abs(wx - dx) < width / 2)
    label = np.where(door_col[None] & (z < DOOR_HEIGHT), u8(5), wall_col[None])
    label[z < 0.15] = 4
    floor = code == BG_FLOOR
    label[floor] = tile[floor]
    ce = code == BG_CEILING
    if ce.any():
        xc, yc = x[ce], y[ce]
        lx = xc - np.float32(3.0) * np.floor(xc * np.float32(1 / 3.0))
        ly = yc - np.float32(3.0) * np.floor(yc * np.float32(1 / 3.0))
        lamp = (np.abs(lx - np.float32(1.5)) < 0.3) & (np.abs(ly - np.float32(1.5)) < 0.6)
        label[ce] = 6 + lamp
    label[code == BG_SKY] = 8
    return palette[label]


def shade_fan(
    room: Room,
    prims: Primitives,
    hits: RayHits,
    origin: np.ndarray,
    azimuth: np.ndarray,
    slope: np.ndarray,
    lighting: Lighting,
) -> np.ndarray:
    """(H, W, 3) float32 RGB radiance in [0, ~1] of the fan's first surfaces."""
    h, w = hits.t.shape
    ca, sa = np.cos(azimuth).astype(np.float32), np.sin(azimuth).astype(np.float32)
    t = np.where(np.isfinite(hits.t), hits.t, 0.0).astype(np.float32)
    x = np.float32(origin[0]) + t * ca[None]
    y = np.float32(origin[1]) + t * sa[None]
    z = np.float32(origin[2]) + t * slope.astype(np.float32)[:, None]
    index = hits.index
    t_wall = room_wall_distance(room, origin, azimuth)
    wall_xy = origin[None, :2] + t_wall[:, None] * np.stack([np.cos(azimuth), np.sin(azimuth)], 1)
    albedo = _room_albedo(room, index, x, y, z, hits.wall_axis, wall_xy)

    # room normals are constant per surface: light per column (walls) or per surface
    lx, ly, lz = lighting.light_dir
    wall_n = np.where(hits.wall_axis == 0, -np.sign(wall_xy[:, 0]) * lx, 0.0) + np.where(
        hits.wall_axis == 1, -np.sign(wall_xy[:, 1]) * ly, 0.0
    )
    lambert = np.broadcast_to(np.clip(wall_n, 0, 1)[None], (h, w)).astype(np.float32)
    lambert = np.where(index == BG_FLOOR, max(lz, 0.0), lambert)
    lambert = np.where(index == BG_CEILING, max(-lz, 0.0) + 0.3, lambert)

    on_prim = index >= 0
    if on_prim.any():
        rows, cols = np.nonzero(on_prim)
        # a boolean mask visits pixels in the same (row-major) order as nonzero, much faster
        pts = np.stack([x[on_prim], y[on_prim], z[on_prim]], axis=1).astype(np.float64)
        fan_dir = np.stack([ca[cols], sa[cols], slope[rows]], axis=1)
        a, n = _primitive_colour(prims, index[on_prim], hits.cap[on_prim], pts, fan_dir)
        albedo[on_prim] = a
        lambert[on_prim] = np.clip(n @ lighting.light_dir, 0.0, 1.0)
    light = lighting.ambient + (1.0 - lighting.ambient) * lambert
    light = np.where(index == BG_SKY, np.float32(1.0), light)
    # gentle fall-off with distance keeps depth cues in the image
    light = light / (1.0 + 0.015 * t)
    return albedo * light[..., None].astype(np.float32)


class NoiseBank:
    """Sensor noise for a sequence: one (2H, W, 3) Gaussian field; each frame reads a random
    window of it (rolled by a random column shift), which costs far less than fresh noise."""

    def __init__(self, rng: np.random.Generator, shape: tuple[int, int, int], sigma: float):
        h, w, c = shape
        self.shape = shape
        self.field = (sigma * rng.standard_normal((2 * h, w, c), dtype=np.float32)).astype(
            np.float32
        )

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        h, w, _ = self.shape
        r0 = int(rng.integers(0, h + 1))
        shift = int(rng.integers(0, w))
        window = self.field[r0 : r0 + h]
        return np.concatenate([window[:, shift:], window[:, :shift]], axis=1)


def finish_image(
    radiance: np.ndarray,
    lighting: Lighting,
    rng: np.random.Generator,
    noise: NoiseBank | None = None,
) -> np.ndarray:
    """Camera look: exposure (with a small per-frame flicker), colour cast, blur, sensor noise.

    Returns (H, W, 3) uint8 BGR (OpenCV order, as written to the JPEG).
    """
    gain = lighting.gain * (1.0 + rng.normal(0.0, 0.015))
    # BGR from here on (OpenCV's order), so the channel swap costs nothing
    img = radiance[..., ::-1] * (gain * lighting.cast[::-1] * 255.0).astype(np.float32)
    if lighting.blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), lighting.blur_sigma)
    if noise is None:
        img += lighting.noise_sigma * rng.standard_normal(img.shape, dtype=np.float32)
    else:
        img += noise.sample(rng)[..., ::-1]
    img += np.float32(0.5)
    np.clip(img, 0, 255, out=img)
    return img.astype(np.uint8)
