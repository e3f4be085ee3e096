"""3D and 2D box conventions and conversions.

Canonical 3D box: ``(N, 7) float64 [x, y, z, l, w, h, yaw]`` in a z-up ground frame, (x, y, z)
the geometric centre in metres, yaw about +z from +x in radians (see ``tracking.geometry``).

KITTI stores boxes in the rectified camera-0 frame C (x right, y down, z forward) as
``[h, w, l, x, y, z, rotation_y]`` with (x, y, z) the bottom-face centre and rotation_y about
+y_C, zero when the box's length runs along +x_C. The KITTI ground frame G used by this project is
C rotated to z-up: ``x_G = z_C, y_G = -x_C, z_G = -y_C`` (x forward, y left, z up, as JRDB's base).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.transforms import FloatArray, wrap_angle

BOX3D_FIELDS = ("x", "y", "z", "l", "w", "h", "yaw")
BOX2D_FIELDS = ("x1", "y1", "x2", "y2")

# p_G = KITTI_CAM_TO_GROUND @ p_C
KITTI_CAM_TO_GROUND = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

# Unit corners in the box frame: bottom face counter-clockwise seen from above, then the top face.
UNIT_CORNERS = np.array(
    [
        [0.5, 0.5, -0.5],
        [-0.5, 0.5, -0.5],
        [-0.5, -0.5, -0.5],
        [0.5, -0.5, -0.5],
        [0.5, 0.5, 0.5],
        [-0.5, 0.5, 0.5],
        [-0.5, -0.5, 0.5],
        [0.5, -0.5, 0.5],
    ]
)


class BoxError(ValueError):
    """A box with a non-finite value or a non-positive size."""


def as_boxes3d(boxes: NDArray, where: str = "boxes") -> FloatArray:
    """Check and return (N, 7) float64 boxes; raise ``BoxError`` naming ``where``, row and field."""
    arr = np.asarray(boxes, dtype=np.float64)
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 7)
    if arr.ndim != 2 or arr.shape[1] != 7:
        raise BoxError(f"{where}: expected (N, 7) [x, y, z, l, w, h, yaw], got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise BoxError(f"{where}: row {row} field '{BOX3D_FIELDS[col]}' is {arr[row, col]}")
    small = arr[:, 3:6] <= 0
    if small.any():
        row, col = np.argwhere(small)[0]
        raise BoxError(
            f"{where}: row {row} field '{BOX3D_FIELDS[3 + col]}' must be > 0, got {arr[row, 3 + col]}"
        )
    return arr


def box3d_corners(boxes: NDArray) -> FloatArray:
    """(N, 8, 3) corners of (N, 7) boxes, in the boxes' frame (order: see ``UNIT_CORNERS``)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    local = UNIT_CORNERS[None] * b[:, None, 3:6]
    c, s = np.cos(b[:, 6]), np.sin(b[:, 6])
    x = c[:, None] * local[..., 0] - s[:, None] * local[..., 1]
    y = s[:, None] * local[..., 0] + c[:, None] * local[..., 1]
    return np.stack([x, y, local[..., 2]], axis=-1) + b[:, None, :3]


def bev_corners(boxes: NDArray) -> FloatArray:
    """(N, 4, 2) bird's-eye footprints (x, y), counter-clockwise."""
    return box3d_corners(boxes)[:, :4, :2]


def points_in_boxes3d(points: NDArray, boxes: NDArray) -> NDArray[np.bool_]:
    """(N, P) mask: point p lies inside box n (boundary included). Points and boxes share a frame."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    d = pts[None, :, :] - b[:, None, :3]
    c, s = np.cos(b[:, 6])[:, None], np.sin(b[:, 6])[:, None]
    along = c * d[..., 0] + s * d[..., 1]
    across = -s * d[..., 0] + c * d[..., 1]
    half = b[:, None, 3:6] / 2.0
    return (
        (np.abs(along) <= half[..., 0])
        & (np.abs(across) <= half[..., 1])
        & (np.abs(d[..., 2]) <= half[..., 2])
    )


def _xyz(points: NDArray) -> FloatArray:
    """(P, 3) float64 xyz of ``points`` (P, >= 3; xyz first)."""
    pts = np.asarray(points, dtype=np.float64)
    return pts.reshape(len(pts), -1)[:, :3] if len(pts) else np.zeros((0, 3))


def _x_order(pts: FloatArray) -> NDArray[np.intp]:
    """Indices that sort ``pts`` (P, 3) by x: what ``_inside_each`` searches."""
    return np.argsort(pts[:, 0], kind="stable")


def _inside_each(
    pts: FloatArray, boxes: FloatArray, order: NDArray[np.intp]
) -> list[NDArray[np.intp]]:
    """Per box of ``boxes`` (N, 7), the indices of ``pts`` (P, 3) inside it (boundary included;
    the same test as ``points_in_boxes3d``). ``order``: ``_x_order(pts)``. Only the points
    within the box's bounding circle on the ground are tested: a frame's ~50,000 points against
    each box, not all N x P pairs."""
    xs = pts[order, 0]
    reach = 0.5 * np.hypot(boxes[:, 3], boxes[:, 4])  # the footprint's half diagonal
    lo = np.searchsorted(xs, boxes[:, 0] - reach, side="left")
    hi = np.searchsorted(xs, boxes[:, 0] + reach, side="right")
    out = []
    for i in range(len(boxes)):
        near = order[lo[i] : hi[i]]
        near = near[np.abs(pts[near, 1] - boxes[i, 1]) <= reach[i]]
        out.append(near[points_in_boxes3d(pts[near], boxes[i])[0]])
    return out


def _boxes(boxes: NDArray) -> FloatArray:
    return np.asarray(boxes, dtype=np.float64).reshape(-1, 7)


def _counts(inside: list[NDArray[np.intp]]) -> NDArray[np.int64]:
    return np.array([len(i) for i in inside], dtype=np.int64)


def _centroids(pts: FloatArray, inside: list[NDArray[np.intp]]) -> FloatArray:
    out = np.full((len(inside), 2), np.nan)
    for k, idx in enumerate(inside):
        if len(idx):
            out[k] = pts[idx, :2].mean(axis=0)
    return out


def _tops(pts: FloatArray, inside: list[NDArray[np.intp]]) -> FloatArray:
    out = np.full(len(inside), np.nan)
    for k, idx in enumerate(inside):
        if len(idx):
            out[k] = pts[idx, 2].max()
    return out


# the column ``box_top_z`` searches: the box's footprint grown by this much on every side (m),
# from the box's bottom to this far above its top (m). The margin keeps the top of a head that
# the box's centre misses by a few centimetres (the benchmark's F-PointNet: 6 cm std); the
# headroom lets a box that is too short still reach its person's head (height error std 13 cm)
TOP_MARGIN_M = 0.05
TOP_HEADROOM_M = 0.5


def _columns(boxes: FloatArray, margin: float, headroom: float) -> FloatArray:
    """(N, 7) the columns ``box_top_z`` searches: footprints grown by ``margin``, the bottom
    kept, the top raised by ``headroom``."""
    col = boxes.copy()
    col[:, 3:5] += 2.0 * margin
    col[:, 2] += headroom / 2.0
    col[:, 5] += headroom
    return col


def box_point_counts(points: NDArray, boxes: NDArray) -> NDArray[np.int64]:
    """(N,) int64 number of ``points`` (P, >= 3; xyz first) inside each of ``boxes`` (N, 7),
    boundary included; both in one frame."""
    pts, b = _xyz(points), _boxes(boxes)
    return _counts(_inside_each(pts, b, _x_order(pts)))


def box_centroid_xy(points: NDArray, boxes: NDArray) -> FloatArray:
    """(N, 2) float64 mean [x, y] of the ``points`` (P, >= 3; xyz first) inside each of
    ``boxes`` (N, 7), boundary included; NaN rows where a box holds no point. One frame, one
    z-up frame for both (JRDB: the base frame), metres."""
    pts, b = _xyz(points), _boxes(boxes)
    return _centroids(pts, _inside_each(pts, b, _x_order(pts)))


def box_top_z(
    points: NDArray,
    boxes: NDArray,
    margin: float = TOP_MARGIN_M,
    headroom: float = TOP_HEADROOM_M,
) -> FloatArray:
    """(N,) float64 z of the highest of ``points`` (P, >= 3; xyz first) in each box's column:
    the footprint of ``boxes`` (N, 7) grown by ``margin`` on every side, from the box's bottom
    to ``headroom`` above its top. NaN where the column holds no point. One frame, one z-up
    frame for both (JRDB: the base frame), metres."""
    pts = _xyz(points)
    col = _columns(_boxes(boxes), margin, headroom)
    return _tops(pts, _inside_each(pts, col, _x_order(pts)))


class BoxPointStats(NamedTuple):
    """What the LiDAR points say about N boxes of one frame (``box_point_stats``)."""

    counts: NDArray[np.int64]  # (N,) points inside each box (``box_point_counts``)
    top_z: FloatArray  # (N,) highest point of each box's column (``box_top_z``), NaN: none
    centroid: FloatArray  # (N, 2) mean [x, y] of the points inside (``box_centroid_xy``)


def box_point_stats(points: NDArray, boxes: NDArray) -> BoxPointStats:
    """``box_point_counts``, ``box_top_z`` (default column) and ``box_centroid_xy`` of the same
    points and boxes at once: the points are sorted once, and each box is tested once for its
    count and centroid."""
    pts, b = _xyz(points), _boxes(boxes)
    order = _x_order(pts)
    inside = _inside_each(pts, b, order)
    col = _columns(b, TOP_MARGIN_M, TOP_HEADROOM_M)
    return BoxPointStats(
        _counts(inside), _tops(pts, _inside_each(pts, col, order)), _centroids(pts, inside)
    )


def kitti_camera_to_ground(hwl_xyz_ry: NDArray) -> FloatArray:
    """KITTI label boxes (N, 7) [h, w, l, x, y, z, ry] (camera, bottom centre) -> canonical (N, 7)."""
    k = np.asarray(hwl_xyz_ry, dtype=np.float64).reshape(-1, 7)
    h, w, l = k[:, 0], k[:, 1], k[:, 2]
    xc, yc, zc, ry = k[:, 3], k[:, 4], k[:, 5], k[:, 6]
    yaw = wrap_angle(-ry - np.pi / 2.0)
    return np.stack([zc, -xc, h / 2.0 - yc, l, w, h, yaw], axis=1)


def ground_to_kitti_camera(boxes: NDArray) -> FloatArray:
    """Canonical (N, 7) boxes in the KITTI ground frame -> KITTI (N, 7) [h, w, l, x, y, z, ry]."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    l, w, h = b[:, 3], b[:, 4], b[:, 5]
    ry = wrap_angle(-b[:, 6] - np.pi / 2.0)
    return np.stack([h, w, l, -b[:, 1], h / 2.0 - b[:, 2], b[:, 0], ry], axis=1)


def observation_angle(kitti_boxes: NDArray) -> FloatArray:
    """KITTI's observation angle alpha = ry - atan2(x, z), wrapped to [-pi, pi), of (N, 7)
    camera-frame boxes [h, w, l, x, y, z, ry] (as ``ground_to_kitti_camera`` gives)."""
    k = np.asarray(kitti_boxes, dtype=np.float64).reshape(-1, 7)
    return np.asarray(wrap_angle(k[:, 6] - np.arctan2(k[:, 3], k[:, 5])), dtype=np.float64)


def xywh_to_xyxy(boxes: NDArray) -> FloatArray:
    """(N, 4) [x, y, w, h] (top-left corner) -> (N, 4) [x1, y1, x2, y2]."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.concatenate([b[:, :2], b[:, :2] + b[:, 2:]], axis=1)


def xyxy_to_xywh(boxes: NDArray) -> FloatArray:
    """(N, 4) [x1, y1, x2, y2] -> (N, 4) [x, y, w, h]."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.concatenate([b[:, :2], b[:, 2:] - b[:, :2]], axis=1)
