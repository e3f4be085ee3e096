"""Box overlaps, vectorised over all N x M pairs (no Python loop over pairs).

3D boxes are canonical ``(N, 7) float64 [x, y, z, l, w, h, yaw]`` (z-up ground frame, geometric
centre, see ``boxes.py``); 2D boxes are ``(N, 4) float64 [x1, y1, x2, y2]`` pixels.

The rotated overlap clips each bird's-eye footprint of ``a`` by the four edges of each footprint
of ``b`` (Sutherland-Hodgman; both are convex and counter-clockwise) and takes the shoelace area
of what is left; the 3D intersection is that area times the overlap of the vertical extents.
Touching, nested, identical and zero-size boxes give finite values: an empty union gives 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import BOX2D_FIELDS, BOX3D_FIELDS, BoxError, bev_corners
from tracking.geometry.transforms import FloatArray

# A convex quadrilateral clipped by 4 half-planes keeps at most 4 + 4 vertices.
_MAX_CLIPPED_VERTICES = 8


def _check(boxes: NDArray, width: int, fields: tuple[str, ...], where: str) -> FloatArray:
    """(N, width) float64 with finite values and non-negative sizes, else ``BoxError``."""
    arr = np.asarray(boxes, dtype=np.float64)
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, width)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise BoxError(f"{where}: expected (N, {width}) [{', '.join(fields)}], got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise BoxError(f"{where}: row {row} field '{fields[col]}' is {arr[row, col]}")
    return arr


def _check3d(boxes: NDArray, where: str) -> FloatArray:
    arr = _check(boxes, 7, BOX3D_FIELDS, where)
    neg = arr[:, 3:6] < 0
    if neg.any():
        row, col = np.argwhere(neg)[0]
        raise BoxError(f"{where}: row {row} field '{BOX3D_FIELDS[3 + col]}' is negative")
    return arr


def _check2d(boxes: NDArray, where: str) -> FloatArray:
    # x2 < x1 is not an error: published result files hold boxes clipped to nothing at the image
    # border (x1 = 1242.6 > x2 = 1242); they count as empty boxes, as in trackeval.
    return _check(boxes, 4, BOX2D_FIELDS, where)


def _compact(points: FloatArray, valid: NDArray[np.bool_], width: int):
    """Move the valid vertices of each polygon to the front, keep ``width`` slots."""
    order = np.argsort(~valid, axis=1, kind="stable")[:, :width]
    points = np.take_along_axis(points, order[..., None], axis=1)
    valid = np.take_along_axis(valid, order, axis=1)
    return points, valid


def _clip_by_edge(poly: FloatArray, valid: NDArray[np.bool_], start: FloatArray, end: FloatArray):
    """Clip (P, K, 2) polygons (``valid`` marks used slots) by the half-plane left of start->end."""
    count = valid.sum(axis=1)
    k = poly.shape[1]
    idx = np.arange(k)[None, :]
    prev_idx = np.where(idx == 0, np.maximum(count - 1, 0)[:, None], idx - 1)
    prev = np.take_along_axis(poly, prev_idx[..., None], axis=1)
    edge = (end - start)[:, None, :]

    def side(p: FloatArray) -> FloatArray:
        rel = p - start[:, None, :]
        return edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0]

    d_cur, d_prev = side(poly), side(prev)
    in_cur, in_prev = d_cur >= 0.0, d_prev >= 0.0
    crosses = valid & (in_cur != in_prev)
    # Where exactly one end is inside the two signs differ, so the denominator is non-zero.
    denom = np.where(crosses, d_prev - d_cur, 1.0)
    t = np.where(crosses, d_prev / denom, 0.0)
    crossing = prev + t[..., None] * (poly - prev)
    out = np.stack([crossing, poly], axis=2).reshape(poly.shape[0], 2 * k, 2)
    out_valid = np.stack([crosses, valid & in_cur], axis=2).reshape(poly.shape[0], 2 * k)
    return _compact(out, out_valid, min(2 * k, _MAX_CLIPPED_VERTICES))


def _shoelace(poly: FloatArray, valid: NDArray[np.bool_]) -> FloatArray:
    """Areas of (P, K, 2) polygons whose valid vertices come first, in order."""
    count = valid.sum(axis=1)
    k = poly.shape[1]
    idx = np.arange(k)[None, :]
    nxt_idx = np.where(idx + 1 >= count[:, None], 0, idx + 1)
    nxt = np.take_along_axis(poly, nxt_idx[..., None], axis=1)
    cross = poly[..., 0] * nxt[..., 1] - poly[..., 1] * nxt[..., 0]
    return 0.5 * np.abs(np.where(valid, cross, 0.0).sum(axis=1))


def convex_intersection_area(poly_a: FloatArray, poly_b: FloatArray) -> FloatArray:
    """(P,) areas of the intersections of paired convex CCW polygons (P, Ka, 2) and (P, Kb, 2)."""
    poly = np.asarray(poly_a, dtype=np.float64)
    clip = np.asarray(poly_b, dtype=np.float64)
    valid = np.ones(poly.shape[:2], dtype=bool)
    for e in range(clip.shape[1]):
        poly, valid = _clip_by_edge(poly, valid, clip[:, e], clip[:, (e + 1) % clip.shape[1]])
    return _shoelace(poly, valid)


def bev_intersection(a: NDArray, b: NDArray) -> FloatArray:
    """(N, M) bird's-eye intersection areas (m^2) of rotated boxes ``a`` (N, 7) and ``b`` (M, 7)."""
    a = _check3d(a, "iou: boxes a")
    b = _check3d(b, "iou: boxes b")
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        return np.zeros((n, m))
    ca, cb = bev_corners(a), bev_corners(b)
    # Cheap reject: pairs whose circumscribed circles are apart cannot overlap.
    ra = 0.5 * np.hypot(a[:, 3], a[:, 4])
    rb = 0.5 * np.hypot(b[:, 3], b[:, 4])
    dist = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    reach = ra[:, None] + rb[None, :]
    # A zero-area footprint overlaps nothing (clipping by a degenerate edge pair would leave
    # rounding slivers).
    flat = (a[:, None, 3] * a[:, None, 4] == 0) | (b[None, :, 3] * b[None, :, 4] == 0)
    ii, jj = np.nonzero((dist <= reach * (1 + 1e-9) + 1e-12) & ~flat)
    out = np.zeros((n, m))
    if len(ii):
        out[ii, jj] = convex_intersection_area(ca[ii], cb[jj])
    return out


def _vertical_overlap(a: FloatArray, b: FloatArray) -> FloatArray:
    top = np.minimum(a[:, None, 2] + a[:, None, 5] / 2, b[None, :, 2] + b[None, :, 5] / 2)
    bottom = np.maximum(a[:, None, 2] - a[:, None, 5] / 2, b[None, :, 2] - b[None, :, 5] / 2)
    return np.maximum(top - bottom, 0.0)


def _vertical_union_extent(a: FloatArray, b: FloatArray) -> FloatArray:
    top = np.maximum(a[:, None, 2] + a[:, None, 5] / 2, b[None, :, 2] + b[None, :, 5] / 2)
    bottom = np.minimum(a[:, None, 2] - a[:, None, 5] / 2, b[None, :, 2] - b[None, :, 5] / 2)
    return top - bottom


def _ratio(inter: FloatArray, union: FloatArray) -> FloatArray:
    out = np.zeros_like(inter)
    ok = union > 0
    out[ok] = inter[ok] / union[ok]
    return np.clip(out, 0.0, 1.0)


def iou_bev(a: NDArray, b: NDArray) -> FloatArray:
    """(N, M) bird's-eye IoU of rotated boxes (N, 7) and (M, 7) [x, y, z, l, w, h, yaw]."""
    inter = bev_intersection(a, b)
    a, b = np.asarray(a, np.float64).reshape(-1, 7), np.asarray(b, np.float64).reshape(-1, 7)
    area_a, area_b = a[:, 3] * a[:, 4], b[:, 3] * b[:, 4]
    return _ratio(inter, area_a[:, None] + area_b[None, :] - inter)


def iou3d(a: NDArray, b: NDArray, vertical_union: bool = False) -> FloatArray:
    """(N, M) 3D IoU of rotated boxes (N, 7) and (M, 7) [x, y, z, l, w, h, yaw], same frame.

    ``vertical_union=True`` reproduces the official JRDB toolkit, which multiplies the footprint
    overlap by the union of the vertical extents instead of their intersection (a bug kept only
    for leaderboard comparability; its values are not an IoU: they exceed the true one and
    can leave [0, 1]).
    """
    inter_area = bev_intersection(a, b)
    a, b = np.asarray(a, np.float64).reshape(-1, 7), np.asarray(b, np.float64).reshape(-1, 7)
    vol_a, vol_b = np.prod(a[:, 3:6], axis=1), np.prod(b[:, 3:6], axis=1)
    if vertical_union:
        # As the toolkit: the union extent even for vertically disjoint boxes, and no clipping.
        inter = inter_area * _vertical_union_extent(a, b)
        union = vol_a[:, None] + vol_b[None, :] - inter
        out = np.zeros_like(inter)
        ok = union != 0
        out[ok] = inter[ok] / union[ok]
        return out
    inter = inter_area * _vertical_overlap(a, b)
    return _ratio(inter, vol_a[:, None] + vol_b[None, :] - inter)


def _equal_yaw_overlap(a: FloatArray, b: FloatArray) -> FloatArray:
    """Intersection volumes of box pairs broadcast over leading axes, b turned to a's yaw."""
    d = b[..., :3] - a[..., :3]
    c, s = np.cos(a[..., 6]), np.sin(a[..., 6])
    off = np.stack(
        [
            np.abs(c * d[..., 0] + s * d[..., 1]),
            np.abs(-s * d[..., 0] + c * d[..., 1]),
            np.abs(d[..., 2]),
        ],
        axis=-1,
    )
    overlap = np.clip(0.5 * (a[..., 3:6] + b[..., 3:6]) - off, 0.0, None)
    overlap = np.minimum(overlap, np.minimum(a[..., 3:6], b[..., 3:6]))
    return overlap.prod(axis=-1)


def iou3d_equal_yaw(a: NDArray, b: NDArray) -> FloatArray:
    """(N, M) 3D IoU as if each box of ``b`` had the yaw of the box of ``a`` it is paired with.

    The cheap overlap the tracker's cost matrix uses (the JRMOT paper's equal-theta IoU): the
    centre offset is measured along and across a's heading, sizes are compared axis by axis.
    Exact (equal to ``iou3d``) when the two yaws agree up to pi.
    """
    a = _check3d(a, "iou3d_equal_yaw: boxes a")
    b = _check3d(b, "iou3d_equal_yaw: boxes b")
    inter = _equal_yaw_overlap(a[:, None, :], b[None, :, :])
    vol_a, vol_b = np.prod(a[:, 3:6], axis=1), np.prod(b[:, 3:6], axis=1)
    return _ratio(inter, vol_a[:, None] + vol_b[None, :] - inter)


def _intersection2d(a: FloatArray, b: FloatArray) -> FloatArray:
    w = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    h = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    return np.maximum(w, 0.0) * np.maximum(h, 0.0)


def _area2d(a: FloatArray) -> FloatArray:
    return np.maximum(a[:, 2] - a[:, 0], 0.0) * np.maximum(a[:, 3] - a[:, 1], 0.0)


def iou2d(a: NDArray, b: NDArray) -> FloatArray:
    """(N, M) IoU of image boxes (N, 4) and (M, 4) [x1, y1, x2, y2] (continuous, no +1 pixel).

    A box with x2 < x1 or y2 < y1 is empty (IoU 0 with everything).
    """
    a = _check2d(a, "iou2d: boxes a")
    b = _check2d(b, "iou2d: boxes b")
    inter = _intersection2d(a, b)
    return _ratio(inter, _area2d(a)[:, None] + _area2d(b)[None, :] - inter)


def panorama_iou2d(a: NDArray, b: NDArray, width: float) -> FloatArray:
    """(N, M) IoU of 2D boxes on a 360-degree panorama ``width`` pixels wide, seam-aware.

    Columns are periodic: the best of comparing ``b`` shifted by -width, 0 and +width, so a box
    across the seam (x2 > width) matches its twin written near column 0 or near ``width``.
    """
    a = _check2d(a, "panorama_iou2d: boxes a")
    b = _check2d(b, "panorama_iou2d: boxes b")
    area = _area2d(a)[:, None] + _area2d(b)[None, :]
    out = np.zeros((len(a), len(b)))
    for shift in (-width, 0.0, width):
        inter = _intersection2d(a, b + np.array([shift, 0.0, shift, 0.0]))
        out = np.maximum(out, _ratio(inter, area - inter))
    return out


def ioa2d(a: NDArray, regions: NDArray) -> FloatArray:
    """(N, M) share of each box's area (N, 4) inside each region (M, 4), xyxy; 0 for empty boxes."""
    a = _check2d(a, "ioa2d: boxes")
    regions = _check2d(regions, "ioa2d: regions")
    inter = _intersection2d(a, regions)
    return _ratio(inter, np.broadcast_to(_area2d(a)[:, None], inter.shape))


def giou2d(a: NDArray, b: NDArray) -> FloatArray:
    """(N, M) generalised IoU of xyxy boxes: IoU - (hull - union) / hull, in [-1, 1]."""
    a = _check2d(a, "giou2d: boxes a")
    b = _check2d(b, "giou2d: boxes b")
    inter = _intersection2d(a, b)
    union = _area2d(a)[:, None] + _area2d(b)[None, :] - inter
    hull_w = np.maximum(a[:, None, 2], b[None, :, 2]) - np.minimum(a[:, None, 0], b[None, :, 0])
    hull_h = np.maximum(a[:, None, 3], b[None, :, 3]) - np.minimum(a[:, None, 1], b[None, :, 1])
    hull = hull_w * hull_h
    penalty = np.zeros_like(hull)
    ok = hull > 0
    penalty[ok] = (hull[ok] - union[ok]) / hull[ok]
    return _ratio(inter, union) - penalty


def iou3d_equal_yaw_pairs(a: NDArray, b: NDArray) -> FloatArray:
    """(E,) ``iou3d_equal_yaw`` of aligned rows a[e], b[e] (E, 7), b taken at a's yaw, in O(E).

    For the tracker's sparse cost on gated pairs; no input checks (the caller holds valid boxes).
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 7)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 7)
    inter = _equal_yaw_overlap(a, b)
    return _ratio(inter, np.prod(a[:, 3:6], axis=1) + np.prod(b[:, 3:6], axis=1) - inter)


def iou3d_equal_yaw_paired(a: NDArray, b: NDArray) -> FloatArray:
    """(P,) ``iou3d_equal_yaw_pairs`` with inputs checked."""
    return iou3d_equal_yaw_pairs(
        _check3d(a, "iou3d_equal_yaw_paired: boxes a"),
        _check3d(b, "iou3d_equal_yaw_paired: boxes b"),
    )


def iou2d_pairs(a: NDArray, b: NDArray) -> FloatArray:
    """(E,) ``iou2d`` of aligned rows a[e], b[e] (E, 4) [x1, y1, x2, y2], in O(E); no input checks."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    w = np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0])
    h = np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1])
    inter = np.maximum(w, 0.0) * np.maximum(h, 0.0)
    return _ratio(inter, _area2d(a) + _area2d(b) - inter)


def iou2d_paired(a: NDArray, b: NDArray) -> FloatArray:
    """(P,) IoU of row-paired xyxy boxes ``a[p]``, ``b[p]``, inputs checked (same rules as ``iou2d``)."""
    return iou2d_pairs(_check2d(a, "iou2d_paired: boxes a"), _check2d(b, "iou2d_paired: boxes b"))


def iou3d_paired(a: NDArray, b: NDArray) -> FloatArray:
    """(P,) rotated 3D IoU of row-paired boxes ``a[p]``, ``b[p]`` (same rules as ``iou3d``)."""
    a = _check3d(a, "iou3d_paired: boxes a")
    b = _check3d(b, "iou3d_paired: boxes b")
    if len(a) != len(b):
        raise BoxError(f"iou3d_paired: {len(a)} boxes a but {len(b)} boxes b")
    area = np.zeros(len(a))
    ok = (a[:, 3] * a[:, 4] > 0) & (b[:, 3] * b[:, 4] > 0)
    if ok.any():
        area[ok] = convex_intersection_area(bev_corners(a[ok]), bev_corners(b[ok]))
    top = np.minimum(a[:, 2] + a[:, 5] / 2, b[:, 2] + b[:, 5] / 2)
    bottom = np.maximum(a[:, 2] - a[:, 5] / 2, b[:, 2] - b[:, 5] / 2)
    inter = area * np.maximum(top - bottom, 0.0)
    return _ratio(inter, np.prod(a[:, 3:6], axis=1) + np.prod(b[:, 3:6], axis=1) - inter)


def ioa2d_paired(a: NDArray, regions: NDArray) -> FloatArray:
    """(P,) share of box ``a[p]`` inside ``regions[p]`` (xyxy; 0 for empty boxes)."""
    a = _check2d(a, "ioa2d_paired: boxes")
    regions = _check2d(regions, "ioa2d_paired: regions")
    w = np.minimum(a[:, 2], regions[:, 2]) - np.maximum(a[:, 0], regions[:, 0])
    h = np.minimum(a[:, 3], regions[:, 3]) - np.maximum(a[:, 1], regions[:, 1])
    return _ratio(np.maximum(w, 0.0) * np.maximum(h, 0.0), _area2d(a))


def convex_hull_area(points: FloatArray) -> FloatArray:
    """(P,) areas of the convex hulls of P point sets (P, K, 2), by vectorised gift wrapping."""
    pts = np.asarray(points, dtype=np.float64)
    n, k = pts.shape[:2]
    if n == 0:
        return np.zeros(0)
    rows = np.arange(n)
    start = np.lexsort((pts[..., 1], pts[..., 0]))[:, 0]  # the lowest-leftmost point is on it
    first = pts[rows, start]
    cur = start.copy()
    area2 = np.zeros(n)
    done = np.zeros(n, dtype=bool)
    for _ in range(k):
        p = pts[rows, cur]
        v = pts - p[:, None, :]  # (P, K, 2): from the current hull point to every point
        length = np.hypot(v[..., 0], v[..., 1])
        cross = v[:, :, None, 0] * v[:, None, :, 1] - v[:, :, None, 1] * v[:, None, :, 0]
        # j is the next hull point when no point lies right of cur -> j (relative tolerance,
        # so tiny boxes next to big ones keep their own edges)
        slack = 1e-12 * length[:, :, None] * length[:, None, :]
        valid = (cross >= -slack).all(axis=2) & (length > 0)
        nxt = np.argmax(np.where(valid, length, -1.0), axis=1)  # farthest of collinear ones
        stuck = ~valid.any(axis=1)  # all points coincide
        q = pts[rows, nxt]
        area2 += np.where(done | stuck, 0.0, p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0])
        done |= stuck | (q == first).all(axis=1)
        cur = np.where(done, cur, nxt)
        if done.all():
            break
    return 0.5 * np.abs(area2)


def giou3d(a: NDArray, b: NDArray) -> FloatArray:
    """(N, M) generalised 3D IoU of rotated boxes: IoU - (C - U) / C, C the volume of the convex
    hull of both footprints times the joint vertical extent (as AB3DMOT's association), in [-1, 1]."""
    iou = iou3d(a, b)
    a, b = np.asarray(a, np.float64).reshape(-1, 7), np.asarray(b, np.float64).reshape(-1, 7)
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        return iou
    ca, cb = bev_corners(a), bev_corners(b)
    corners = np.concatenate(
        [np.repeat(ca, m, axis=0), np.tile(cb, (n, 1, 1))], axis=1
    )  # (N*M, 8, 2), pair (i, j) at row i*M + j
    hull = convex_hull_area(corners).reshape(n, m) * _vertical_union_extent(a, b)
    inter = bev_intersection(a, b) * _vertical_overlap(a, b)
    union = np.prod(a[:, 3:6], axis=1)[:, None] + np.prod(b[:, 3:6], axis=1)[None, :] - inter
    penalty = np.zeros_like(hull)
    ok = hull > 0
    penalty[ok] = (hull[ok] - union[ok]) / hull[ok]
    return iou - penalty
