"""Which LiDAR points fall inside a 2D box's viewing frustum (shared by F-PointNet data and inference)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.projection import CylindricalCamera, PinholeCamera


def pinhole_frustum_mask(
    camera: PinholeCamera, points: NDArray, box_xyxy: NDArray
) -> NDArray[np.bool_]:
    """(P,) mask of points (camera's caller frame) in front of the camera and inside the box."""
    uv, ok = camera.project(points)
    x1, y1, x2, y2 = np.asarray(box_xyxy, dtype=np.float64)
    return ok & (uv[:, 0] >= x1) & (uv[:, 0] <= x2) & (uv[:, 1] >= y1) & (uv[:, 1] <= y2)


def cylindrical_frustum_mask(
    camera: CylindricalCamera, points: NDArray, box_xyxy: NDArray
) -> NDArray[np.bool_]:
    """(P,) mask of points (base frame) inside a panorama box; boxes may run past the seam (x2 > width)."""
    uv, ok = camera.project(points)
    x1, y1, x2, y2 = np.asarray(box_xyxy, dtype=np.float64)
    du = np.mod(uv[:, 0] - x1, camera.width)
    return ok & (du <= (x2 - x1)) & (uv[:, 1] >= y1) & (uv[:, 1] <= y2)
