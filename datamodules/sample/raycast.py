"""Vectorised ray casting of vertical ray fans against the scene's vertical primitives and room.

Both sensors of the robot sit on the base frame's vertical axis and cast rays in vertical planes
through it: a panorama column or a LiDAR azimuth is one plane, a panorama row or a LiDAR ring is
one slope (dz per metre of horizontal travel). Every primitive is a vertical solid, so each
(plane, primitive) pair is solved once in the ground plane (entry/exit horizontal distance) and
the slopes only clip that interval by the primitive's height range. Distances ``t`` are horizontal
metres along the plane; a ray's 3D point is ``origin + t * (cos a, sin a, slope)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datamodules.sample.scene import KIND_BOX, Primitives, Room

BG_FLOOR, BG_WALL, BG_CEILING, BG_SKY = -1, -2, -3, -4
_TINY = 1e-12


@dataclass
class Silhouette:
    """Where one person's body covers the fan when nothing else is in the way.

    cols: (C,) sorted column indices; mask: (H, C) bool over all rows.
    """

    cols: np.ndarray
    mask: np.ndarray


@dataclass
class RayHits:
    """First surface along each ray of an (H slopes) x (W planes) fan, world frame.

    t: (H, W) horizontal distance (inf where nothing is hit); index: (H, W) primitive index, or a
    negative BG_* code for the room; cap: (H, W) True where a primitive was hit on its top/bottom;
    wall_axis: (W,) 0 when the plane meets an x-wall (|x| = half_x), 1 for a y-wall;
    silhouettes: person id -> Silhouette (only when asked for).
    """

    t: np.ndarray
    index: np.ndarray
    cap: np.ndarray
    wall_axis: np.ndarray
    silhouettes: dict[int, Silhouette]


def horizontal_intervals(
    prims: Primitives, origin_xy: np.ndarray, azimuth: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(W, P) entry and exit horizontal distances of W rays from ``origin_xy`` (world, azimuth
    about +z from +x) through P footprints; both inf where a ray misses (or the solid is behind)."""
    az = np.asarray(azimuth, dtype=np.float64)
    ca, sa = np.cos(az)[:, None], np.sin(az)[:, None]
    dx = origin_xy[0] - prims.centre[:, 0]
    dy = origin_xy[1] - prims.centre[:, 1]
    c, s = np.cos(prims.yaw), np.sin(prims.yaw)
    oa, ob = c * dx + s * dy, -s * dx + c * dy  # (P,) origin in each solid's own frame
    da, db = c * ca + s * sa, -s * ca + c * sa  # (W, P) direction in each solid's own frame
    ha, hb = prims.half[:, 0], prims.half[:, 1]

    # elliptic cylinders: |(oa + t da) / ha, (ob + t db) / hb| = 1
    ea, eb, fa, fb = oa / ha, ob / hb, da / ha, db / hb
    qa = fa**2 + fb**2
    qb = 2.0 * (ea * fa + eb * fb)
    qc = ea**2 + eb**2 - 1.0
    disc = qb**2 - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    e_in, e_out = (-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)
    e_hit = disc > 0

    # yawed boxes: slab intersection in the box frame
    with np.errstate(divide="ignore", invalid="ignore"):
        ia = 1.0 / np.where(np.abs(da) < _TINY, _TINY, da)
        ib = 1.0 / np.where(np.abs(db) < _TINY, _TINY, db)
        a1, a2 = (-ha - oa) * ia, (ha - oa) * ia
        b1, b2 = (-hb - ob) * ib, (hb - ob) * ib
    b_in = np.maximum(np.minimum(a1, a2), np.minimum(b1, b2))
    b_out = np.minimum(np.maximum(a1, a2), np.maximum(b1, b2))
    b_hit = b_in < b_out

    is_box = prims.kind == KIND_BOX
    t_in = np.where(is_box, b_in, e_in)
    t_out = np.where(is_box, b_out, e_out)
    hit = np.where(is_box, b_hit, e_hit) & (t_out > 0)
    t_in = np.where(hit, np.maximum(t_in, 0.0), np.inf)
    t_out = np.where(hit, t_out, np.inf)
    return t_in, t_out


def _slab_z(z0: float, z1: float, oz: float, slope: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(H,) horizontal-distance interval where each slope's ray lies within heights [z0, z1]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (z0 - oz) / slope, (z1 - oz) / slope
    lo, hi = np.minimum(ta, tb), np.maximum(ta, tb)
    flat = slope == 0
    inside = z0 <= oz <= z1
    lo = np.where(flat, -np.inf if inside else np.inf, lo)
    hi = np.where(flat, np.inf if inside else -np.inf, hi)
    return lo, hi


def room_hits(
    room: Room, origin: np.ndarray, azimuth: np.ndarray, slope: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H, W) distance and BG_* code of the room's floor / walls / ceiling / sky; (W,) wall axis."""
    ca, sa = np.cos(azimuth), np.sin(azimuth)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(ca > 0, (room.half_x - origin[0]) / ca, (-room.half_x - origin[0]) / ca)
        ty = np.where(sa > 0, (room.half_y - origin[1]) / sa, (-room.half_y - origin[1]) / sa)
    tx = np.where(np.abs(ca) < _TINY, np.inf, tx)
    ty = np.where(np.abs(sa) < _TINY, np.inf, ty)
    t_wall = np.minimum(tx, ty)
    wall_axis = (ty < tx).astype(np.int64)
    oz = origin[2]
    with np.errstate(divide="ignore"):
        t_floor = np.where(slope < 0, -oz / np.where(slope < 0, slope, -1.0), np.inf)
        t_ceil = np.where(slope > 0, (room.height - oz) / np.where(slope > 0, slope, 1.0), np.inf)
    h, w = len(slope), len(azimuth)
    t = np.broadcast_to(t_wall[None], (h, w)).copy()
    code = np.full((h, w), BG_WALL, dtype=np.int64)
    floor = t_floor[:, None] < t
    t[floor] = np.broadcast_to(t_floor[:, None], (h, w))[floor]
    code[floor] = BG_FLOOR
    up = t_ceil[:, None] < t
    if room.ceiling:
        t[up] = np.broadcast_to(t_ceil[:, None], (h, w))[up]
        code[up] = BG_CEILING
    else:
        t[up] = np.inf
        code[up] = BG_SKY
    return t, code, wall_axis


def cast_fan(
    prims: Primitives,
    room: Room,
    origin: np.ndarray,
    azimuth: np.ndarray,
    slope: np.ndarray,
    silhouettes: bool = False,
) -> RayHits:
    """Cast the (H slopes) x (W azimuths) fan from ``origin`` (world, (3,)) and z-buffer it."""
    origin = np.asarray(origin, dtype=np.float64)
    azimuth = np.asarray(azimuth, dtype=np.float64)
    slope = np.asarray(slope, dtype=np.float64)
    t, index, wall_axis = room_hits(room, origin, azimuth, slope)
    cap = np.zeros(t.shape, dtype=bool)
    sil: dict[int, Silhouette] = {}
    if len(prims) == 0:
        return RayHits(t, index, cap, wall_axis, sil)
    t_in, t_out = horizontal_intervals(prims, origin[:2], azimuth)
    own: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
    for p in range(len(prims)):
        cols = np.flatnonzero(np.isfinite(t_in[:, p]))
        if len(cols) == 0:
            continue
        lo, hi = _slab_z(prims.z0[p], prims.z1[p], origin[2], slope)
        enter = np.maximum(t_in[cols, p][None], lo[:, None])
        leave = np.minimum(t_out[cols, p][None], hi[:, None])
        hit = (enter <= leave) & (leave > 0)
        if silhouettes and prims.owner[p] > 0:
            own.setdefault(int(prims.owner[p]), []).append((cols, hit))
        closer = hit & (enter < t[:, cols])
        if not closer.any():
            continue
        sub_t, sub_i, sub_c = t[:, cols], index[:, cols], cap[:, cols]
        sub_t[closer] = enter[closer]
        sub_i[closer] = p
        sub_c[closer] = np.broadcast_to(lo[:, None] > t_in[cols, p][None], closer.shape)[closer]
        t[:, cols], index[:, cols], cap[:, cols] = sub_t, sub_i, sub_c
    for pid, parts in own.items():
        cols = np.unique(np.concatenate([c for c, _ in parts]))
        mask = np.zeros((len(slope), len(cols)), dtype=bool)
        for c, m in parts:
            mask[:, np.searchsorted(cols, c)] |= m
        sil[pid] = Silhouette(cols, mask)
    return RayHits(t, index, cap, wall_axis, sil)
