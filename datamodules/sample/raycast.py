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
from tracking.geometry.transforms import wrap_angle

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


def _bounding_radius(prims: Primitives) -> np.ndarray:
    return np.where(
        prims.kind == KIND_BOX, np.hypot(prims.half[:, 0], prims.half[:, 1]), prims.half.max(axis=1)
    )


def horizontal_intervals(
    prims: Primitives, origin_xy: np.ndarray, azimuth: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(W, P) entry and exit horizontal distances of W rays from ``origin_xy`` (world, azimuth
    about +z from +x) through P footprints; both inf where a ray misses (or the solid is behind).

    Only (ray, solid) pairs within the solid's bounding circle's angular extent are solved.
    """
    az = np.asarray(azimuth, dtype=np.float64)
    w, n = len(az), len(prims)
    t_in = np.full((w, n), np.inf)
    t_out = np.full((w, n), np.inf)
    rel = prims.centre - np.asarray(origin_xy, dtype=np.float64)[None]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    radius = _bounding_radius(prims)
    half_angle = np.where(
        dist > radius, np.arcsin(np.minimum(radius / np.maximum(dist, 1e-12), 1.0)), np.pi
    )
    centre_az = np.arctan2(rel[:, 1], rel[:, 0])
    diff = np.abs(wrap_angle(az[:, None] - centre_az[None]))
    rows, cols = np.nonzero(diff <= half_angle[None] + 1e-9)
    if len(rows) == 0:
        return t_in, t_out
    a = az[rows]
    ca, sa = np.cos(a), np.sin(a)
    dx, dy = -rel[cols, 0], -rel[cols, 1]
    yaw = prims.yaw[cols]
    c, s = np.cos(yaw), np.sin(yaw)
    oa, ob = c * dx + s * dy, -s * dx + c * dy  # origin in each solid's own frame
    da, db = c * ca + s * sa, -s * ca + c * sa  # direction in each solid's own frame
    ha, hb = prims.half[cols, 0], prims.half[cols, 1]
    is_box = prims.kind[cols] == KIND_BOX
    k_in = np.full(len(rows), np.inf)
    k_out = np.full(len(rows), np.inf)

    e = ~is_box  # elliptic cylinders: |(oa + t da) / ha, (ob + t db) / hb| = 1
    ea, eb, fa, fb = oa[e] / ha[e], ob[e] / hb[e], da[e] / ha[e], db[e] / hb[e]
    qa = fa**2 + fb**2
    qb = 2.0 * (ea * fa + eb * fb)
    qc = ea**2 + eb**2 - 1.0
    disc = qb**2 - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    k_in[e] = np.where(disc > 0, (-qb - root) / (2.0 * qa), np.inf)
    k_out[e] = np.where(disc > 0, (-qb + root) / (2.0 * qa), np.inf)

    b = is_box  # yawed boxes: slab intersection in the box frame
    with np.errstate(divide="ignore", invalid="ignore"):
        ia = 1.0 / np.where(np.abs(da[b]) < _TINY, _TINY, da[b])
        ib = 1.0 / np.where(np.abs(db[b]) < _TINY, _TINY, db[b])
        a1, a2 = (-ha[b] - oa[b]) * ia, (ha[b] - oa[b]) * ia
        b1, b2 = (-hb[b] - ob[b]) * ib, (hb[b] - ob[b]) * ib
    b_in = np.maximum(np.minimum(a1, a2), np.minimum(b1, b2))
    b_out = np.minimum(np.maximum(a1, a2), np.maximum(b1, b2))
    k_in[b] = np.where(b_in < b_out, b_in, np.inf)
    k_out[b] = np.where(b_in < b_out, b_out, np.inf)

    hit = np.isfinite(k_in) & (k_out > 0)
    t_in[rows[hit], cols[hit]] = np.maximum(k_in[hit], 0.0)
    t_out[rows[hit], cols[hit]] = k_out[hit]
    return t_in, t_out


def _slab_z(z0, z1, oz: float, slope: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal-distance interval where each slope's ray lies within heights [z0, z1]
    (arrays broadcast: e.g. z0, z1 (1, P) and slope (H, 1) give (H, P))."""
    z0, z1, slope = np.asarray(z0), np.asarray(z1), np.asarray(slope)
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (z0 - oz) / slope, (z1 - oz) / slope
    lo, hi = np.minimum(ta, tb), np.maximum(ta, tb)
    flat = slope == 0
    inside = (z0 <= oz) & (oz <= z1)
    lo = np.where(flat, np.where(inside, -np.inf, np.inf), lo)
    hi = np.where(flat, np.where(inside, np.inf, -np.inf), hi)
    return lo, hi


def room_wall_distance(room: Room, origin: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    """(W,) horizontal distance from ``origin`` to the room's walls along each azimuth."""
    ca, sa = np.cos(azimuth), np.sin(azimuth)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(ca > 0, (room.half_x - origin[0]) / ca, (-room.half_x - origin[0]) / ca)
        ty = np.where(sa > 0, (room.half_y - origin[1]) / sa, (-room.half_y - origin[1]) / sa)
    tx = np.where(np.abs(ca) < _TINY, np.inf, tx)
    ty = np.where(np.abs(sa) < _TINY, np.inf, ty)
    return np.minimum(tx, ty)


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
    cols, ps = np.nonzero(np.isfinite(t_in))  # (col, prim) pairs, sorted by column
    if len(cols) == 0:
        return RayHits(t, index, cap, wall_axis, sil)
    lo, hi = _slab_z(prims.z0[None], prims.z1[None], origin[2], slope[:, None])  # (H, P)
    pair_in = t_in[cols, ps]
    enter = np.maximum(pair_in[None], lo[:, ps])  # (H, K)
    leave = np.minimum(t_out[cols, ps][None], hi[:, ps])
    hit = (enter <= leave) & (leave > 0)
    first = np.where(hit, enter, np.inf)
    ucols, starts = np.unique(cols, return_index=True)
    group = np.repeat(np.arange(len(ucols)), np.diff(np.append(starts, len(cols))))
    best = np.minimum.reduceat(first, starts, axis=1)  # (H, U) nearest solid per pixel
    k = len(cols)
    candidate = np.where(hit & (first == best[:, group]), np.arange(k)[None], k)
    best_pair = np.minimum.reduceat(candidate, starts, axis=1)  # ties: lowest primitive index
    closer = best < t[:, ucols]
    pair = np.where(closer, best_pair, 0)
    rows = np.arange(len(slope))[:, None]
    t[:, ucols] = np.where(closer, best, t[:, ucols])
    index[:, ucols] = np.where(closer, ps[pair], index[:, ucols])
    cap[:, ucols] = closer & (lo[rows, ps[pair]] > pair_in[pair])
    if silhouettes:
        person = prims.owner[ps] > 0
        if person.any():
            owner = prims.owner[ps[person]]
            order = np.lexsort((cols[person], owner))  # by owner, then column
            key_owner, key_col = owner[order], cols[person][order]
            key = key_owner * (len(azimuth) + 1) + key_col
            gstarts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
            masks = np.logical_or.reduceat(hit[:, person][:, order], gstarts, axis=1)
            g_owner, g_col = key_owner[gstarts], key_col[gstarts]
            bounds = np.flatnonzero(np.r_[True, g_owner[1:] != g_owner[:-1], True])
            for a, b in zip(bounds[:-1], bounds[1:], strict=True):
                sil[int(g_owner[a])] = Silhouette(g_col[a:b], masks[:, a:b])
    return RayHits(t, index, cap, wall_axis, sil)
