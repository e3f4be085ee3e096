"""Which LiDAR points fall inside a 2D box's viewing frustum (shared by F-PointNet data and inference)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.projection import CylindricalCamera, DistortedPinholeCamera, PinholeCamera
from tracking.geometry.transforms import FloatArray, wrap_angle


@dataclass(frozen=True)
class ProjectedCloud:
    """A cloud's image coordinates, computed once per frame and shared by all its boxes' masks.

    uv: (P, 2) float64 pixels of each point (``camera.project``); ok: (P,) bool, the point has
    an image position (in front of a pinhole camera / off the cylinder axis).
    """

    uv: FloatArray
    ok: NDArray[np.bool_]


def project_cloud(camera: Camera, points: NDArray) -> ProjectedCloud:
    """(P, 3+) points in the camera's caller frame -> their ``ProjectedCloud``."""
    uv, ok = camera.project(np.asarray(points)[:, :3])
    return ProjectedCloud(uv, ok)


def pinhole_frustum_mask(
    camera: PinholeCamera | DistortedPinholeCamera,
    points: NDArray,
    box_xyxy: NDArray,
    projected: ProjectedCloud | None = None,
) -> NDArray[np.bool_]:
    """(P,) mask of points (camera's caller frame) in front of the camera and inside the box;
    ``projected`` (``project_cloud`` of the same points) skips the projection."""
    uv, ok = camera.project(points) if projected is None else (projected.uv, projected.ok)
    x1, y1, x2, y2 = np.asarray(box_xyxy, dtype=np.float64)
    return ok & (uv[:, 0] >= x1) & (uv[:, 0] <= x2) & (uv[:, 1] >= y1) & (uv[:, 1] <= y2)


def cylindrical_frustum_mask(
    camera: CylindricalCamera,
    points: NDArray,
    box_xyxy: NDArray,
    projected: ProjectedCloud | None = None,
) -> NDArray[np.bool_]:
    """(P,) mask of points (base frame) inside a panorama box; boxes may run past the seam
    (x2 > width); ``projected`` (``project_cloud`` of the same points) skips the projection."""
    uv, ok = camera.project(points) if projected is None else (projected.uv, projected.ok)
    x1, y1, x2, y2 = np.asarray(box_xyxy, dtype=np.float64)
    du = np.mod(uv[:, 0] - x1, camera.width)
    return ok & (du <= (x2 - x1)) & (uv[:, 1] >= y1) & (uv[:, 1] <= y2)


class FrustumError(ValueError):
    """A frustum that cannot be built (bad 2D box, no points where some are required)."""


Camera = PinholeCamera | DistortedPinholeCamera | CylindricalCamera


@dataclass(frozen=True)
class Frustum:
    """The LiDAR points seen through one 2D box, rotated to the frustum's centre view.

    points: (num_points, C) float64, xyz (+ extra channels) in the *frustum frame*: the caller's
        z-up frame rotated about +z by ``-angle`` so that the box's centre ray points along +x.
    indices: (num_points,) int64 rows of the input cloud (repeats when it held fewer points).
    angle: radians, azimuth of the box's centre ray about +z in the caller's frame.
    num_in_box: how many distinct points the 2D box saw before sampling.
    """

    points: FloatArray
    indices: NDArray[np.int64]
    angle: float
    num_in_box: int


def frustum_mask(
    camera: Camera, points: NDArray, box_xyxy: NDArray, projected: ProjectedCloud | None = None
) -> NDArray[np.bool_]:
    """(P,) mask of the points (camera's caller frame) inside a pinhole or panorama box.
    Several boxes of one frame: pass ``projected=project_cloud(camera, points)`` (same result,
    one projection instead of one per box)."""
    if projected is not None and len(projected.ok) != len(points):
        raise ValueError(f"projected cloud has {len(projected.ok)} points, points {len(points)}")
    if isinstance(camera, CylindricalCamera):
        return cylindrical_frustum_mask(camera, points, box_xyxy, projected)
    return pinhole_frustum_mask(camera, points, box_xyxy, projected)


def frustum_angle(camera: Camera, box_xyxy: NDArray) -> float:
    """Azimuth (radians about +z, from +x, in the camera's z-up caller frame) of the ray through
    the 2D box's centre pixel. Panorama boxes across the seam (x2 > width) are handled."""
    x1, y1, x2, y2 = _check_box(box_xyxy)
    u, v = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    if isinstance(camera, CylindricalCamera):
        # u = W (atan2(-y, x) + pi) / (2 pi) in the cylinder frame, inverted for the azimuth
        phi = np.pi - 2.0 * np.pi * u / camera.width
        d_cyl = np.array([np.cos(phi), np.sin(phi), 0.0])
        d = camera.to_cylinder.rotation.T @ d_cyl
    elif isinstance(camera, DistortedPinholeCamera):
        d = camera.rays(np.array([[u, v]]))[0]
        if not np.isfinite(d).all():
            raise FrustumError(f"box centre ({u}, {v}) is outside the camera's distortion model")
    else:
        # two points on the pixel's ray at depths 10 m and 30 m; their difference is the ray
        m_inv = np.linalg.inv(camera.P[:, :3])
        to_caller = camera.to_camera.inverse()
        near, far = (
            to_caller.apply(m_inv @ (depth * np.array([u, v, 1.0]) - camera.P[:, 3]))
            for depth in (10.0, 30.0)
        )
        d = far - near
    return float(np.arctan2(d[1], d[0]))


def rotate_points_z(points: NDArray, angle: float) -> FloatArray:
    """Rotate (N, C) points (xyz first, extra channels kept) by ``angle`` radians about +z."""
    p = np.array(points, dtype=np.float64, copy=True)
    c, s = np.cos(angle), np.sin(angle)
    x, y = p[:, 0].copy(), p[:, 1].copy()
    p[:, 0] = c * x - s * y
    p[:, 1] = s * x + c * y
    return p


def rotate_boxes_z(boxes: NDArray, angle: float) -> FloatArray:
    """Rotate (N, 7) canonical boxes by ``angle`` radians about the frame's +z axis."""
    b = np.array(boxes, dtype=np.float64, copy=True).reshape(-1, 7)
    b[:, :3] = rotate_points_z(b[:, :3], angle)
    b[:, 6] = wrap_angle(b[:, 6] + angle)
    return b


def sample_fixed_count(num: int, count: int, rng: np.random.Generator) -> NDArray[np.int64]:
    """``count`` row indices into ``num`` rows: without repeats when ``num >= count``, otherwise
    every row once plus ``count - num`` drawn with repeats. Raises on ``num == 0``."""
    if num <= 0:
        raise FrustumError("cannot sample a fixed point count from an empty frustum")
    if num >= count:
        return np.sort(rng.choice(num, size=count, replace=False)).astype(np.int64)
    extra = rng.choice(num, size=count - num, replace=True)
    return np.concatenate([np.arange(num), np.sort(extra)]).astype(np.int64)


def extract_frustum(
    camera: Camera,
    points: NDArray,
    box_xyxy: NDArray,
    num_points: int,
    rng: np.random.Generator,
    min_points: int = 1,
    projected: ProjectedCloud | None = None,
) -> Frustum | None:
    """The frustum of one 2D box: mask, rotate to the centre view, sample ``num_points`` rows.

    points: (P, C) float64 in the camera's caller frame (JRDB base / KITTI ground), xyz first.
    projected: ``project_cloud(camera, points)`` when several boxes share the frame.
    Returns None when the box sees fewer than ``min_points`` points (the caller counts it).
    """
    _check_box(box_xyxy)
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise FrustumError(f"points: expected (P, C>=3) xyz first, got shape {pts.shape}")
    inside = np.flatnonzero(frustum_mask(camera, pts[:, :3], box_xyxy, projected))
    if len(inside) < max(min_points, 1):
        return None
    angle = frustum_angle(camera, box_xyxy)
    rows = inside[sample_fixed_count(len(inside), num_points, rng)]
    return Frustum(rotate_points_z(pts[rows], -angle), rows, angle, len(inside))


def _check_box(box_xyxy: NDArray) -> tuple[float, float, float, float]:
    b = np.asarray(box_xyxy, dtype=np.float64).reshape(-1)
    if b.shape != (4,) or not np.isfinite(b).all() or b[2] <= b[0] or b[3] <= b[1]:
        raise FrustumError(f"2D box: expected finite [x1, y1, x2, y2] with x2>x1, y2>y1, got {b}")
    return float(b[0]), float(b[1]), float(b[2]), float(b[3])
