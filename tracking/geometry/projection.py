"""Camera models: 3D points -> pixels, with analytic Jacobians for the tracker's 2D EKF update.

Every model takes points in the frame its docstring names and returns ``uv (N, 2)`` pixels and a
validity mask (in front of the camera / not on the cylinder axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import box3d_corners
from tracking.geometry.transforms import FloatArray, RigidTransform

_EPS = 1e-9


@dataclass(frozen=True)
class PinholeCamera:
    """Rectified pinhole camera ``P (3, 4)``; points in the camera frame (x right, y down, z forward).

    ``to_camera`` moves points from the caller's frame (e.g. the KITTI ground frame) into the
    camera frame first; identity by default.
    """

    P: FloatArray
    width: int
    height: int
    to_camera: RigidTransform = field(default_factory=RigidTransform.identity)

    def project(self, points: NDArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """(N, 3) points -> (N, 2) uv pixels, (N,) mask of points with depth > 0."""
        pc = self.to_camera.apply(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        h = pc @ self.P[:, :3].T + self.P[:, 3]
        depth = h[:, 2]
        valid = depth > _EPS
        safe = np.where(valid, depth, 1.0)
        return h[:, :2] / safe[:, None], valid

    def jacobian(self, points: NDArray) -> FloatArray:
        """(N, 2, 3) d(u, v) / d(point) in the caller's frame."""
        pc = self.to_camera.apply(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        h = pc @ self.P[:, :3].T + self.P[:, 3]
        c = h[:, 2:3]
        rows = self.P[:, :3]
        du = (rows[0][None] * c - h[:, 0:1] * rows[2][None]) / c**2
        dv = (rows[1][None] * c - h[:, 1:2] * rows[2][None]) / c**2
        j_cam = np.stack([du, dv], axis=1)
        return j_cam @ self.to_camera.rotation


@dataclass(frozen=True)
class CylindricalCamera:
    """JRDB's stitched 360-degree panorama as a cylinder around a vertical axis.

    Points are in the frame of ``to_cylinder``'s source (JRDB: the base frame, x forward,
    y left, z up). In the cylinder frame, with X = -y, Y = -z, Z = x:
    ``u = width * (atan2(X, Z) + pi) / (2 pi)`` and ``v = focal_v * Y / hypot(X, Z) + v0``.
    Straight ahead lands on column width / 2; columns grow to the right (clockwise from above).
    """

    width: int
    height: int
    focal_v: float
    v0: float
    to_cylinder: RigidTransform = field(default_factory=RigidTransform.identity)

    def _cyl(self, points: NDArray) -> FloatArray:
        p = self.to_cylinder.apply(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        return np.stack([-p[:, 1], -p[:, 2], p[:, 0]], axis=1)

    def project(self, points: NDArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """(N, 3) points -> (N, 2) uv, u in [0, width); mask of points off the cylinder axis."""
        q = self._cyl(points)
        r = np.hypot(q[:, 0], q[:, 2])
        valid = r > _EPS
        safe = np.where(valid, r, 1.0)
        u = self.width * (np.arctan2(q[:, 0], q[:, 2]) + np.pi) / (2.0 * np.pi)
        u = np.mod(u, self.width)
        v = self.focal_v * q[:, 1] / safe + self.v0
        return np.stack([u, v], axis=1), valid

    def jacobian(self, points: NDArray) -> FloatArray:
        """(N, 2, 3) d(u, v) / d(point) in the source frame."""
        q = self._cyl(points)
        X, Y, Z = q[:, 0], q[:, 1], q[:, 2]
        r2 = X**2 + Z**2
        r = np.sqrt(r2)
        k = self.width / (2.0 * np.pi)
        f = self.focal_v
        j_cyl = np.zeros((len(q), 2, 3))
        j_cyl[:, 0, 0] = k * Z / r2
        j_cyl[:, 0, 2] = -k * X / r2
        j_cyl[:, 1, 0] = -f * Y * X / (r2 * r)
        j_cyl[:, 1, 1] = f / r
        j_cyl[:, 1, 2] = -f * Y * Z / (r2 * r)
        # (X, Y, Z) = (-y, -z, x) of the cylinder-centred point
        axes = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
        return j_cyl @ axes @ self.to_cylinder.rotation

    def unwrap_near(self, u: NDArray, u_ref: NDArray | float) -> FloatArray:
        """Shift columns by multiples of ``width`` to lie within width/2 of ``u_ref`` (seam-safe)."""
        d = np.mod(np.asarray(u) - u_ref + self.width / 2.0, self.width) - self.width / 2.0
        return np.asarray(u_ref) + d


def project_boxes3d_pinhole(camera: PinholeCamera, boxes: NDArray) -> tuple[FloatArray, NDArray]:
    """(N, 7) canonical boxes -> (N, 4) [x1, y1, x2, y2] hull of the projected corners (unclipped).

    The mask is False for boxes with any corner behind the camera (their hull is undefined).
    """
    corners = box3d_corners(boxes).reshape(-1, 3)
    uv, ok = camera.project(corners)
    uv = uv.reshape(-1, 8, 2)
    ok = ok.reshape(-1, 8).all(axis=1)
    return np.concatenate([uv.min(axis=1), uv.max(axis=1)], axis=1), ok


def project_boxes3d_cylindrical(camera: CylindricalCamera, boxes: NDArray) -> FloatArray:
    """(N, 7) canonical boxes -> (N, 4) [x1, y1, x2, y2] on the panorama, seam-aware.

    x1 lies in [0, width); a box across the seam has x2 > width (columns continue past the seam).
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    corners = box3d_corners(b)
    n = len(b)
    uv, _ = camera.project(corners.reshape(-1, 3))
    uv = uv.reshape(n, 8, 2)
    uc, _ = camera.project(b[:, :3])
    u = camera.unwrap_near(uv[..., 0], uc[:, :1])
    out = np.stack(
        [u.min(axis=1), uv[..., 1].min(axis=1), u.max(axis=1), uv[..., 1].max(axis=1)], axis=1
    )
    shift = np.floor(out[:, 0] / camera.width) * camera.width
    out[:, 0] -= shift
    out[:, 2] -= shift
    return out
