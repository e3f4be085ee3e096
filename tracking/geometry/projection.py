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


def _plumb_bob_fold_radius2(D: NDArray) -> float:
    """Largest squared undistorted radius up to which the radial map r -> r (1 + k1 r^2 + k2 r^4 +
    k3 r^6) still grows; beyond it the polynomial folds points back into the image."""
    k1, k2, k3 = float(D[0]), float(D[1]), float(D[4])
    # d/dr of r * radial(r) = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 with s = r^2
    roots = np.roots([7.0 * k3, 5.0 * k2, 3.0 * k1, 1.0])
    s = [r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0.0]
    return min(s) if s else np.inf


@dataclass(frozen=True)
class DistortedPinholeCamera:
    """Pinhole camera ``K (3, 3)`` with OpenCV plumb-bob distortion ``D = (k1, k2, p1, p2, k3)``,
    as ``cv2.projectPoints`` applies it; output pixels are in the *distorted* (raw) image.

    ``to_camera`` moves points from the caller's frame (JRDB: the base frame) into the camera frame
    (x right, y down, z forward, metres). Points behind the camera, or so far off-axis that the
    distortion polynomial folds them back (squared normalised radius > ``fold_radius2``), are
    invalid: without that limit points at ~90 degrees from the axis land inside the image.
    """

    K: FloatArray
    D: FloatArray
    width: int
    height: int
    to_camera: RigidTransform = field(default_factory=RigidTransform.identity)

    @property
    def fold_radius2(self) -> float:
        return _plumb_bob_fold_radius2(self.D)

    def _normalised(self, points: NDArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        pc = self.to_camera.apply(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        depth = pc[:, 2]
        front = depth > _EPS
        safe = np.where(front, depth, 1.0)
        return pc, pc[:, :2] / safe[:, None], front

    def distort(self, xy: NDArray) -> tuple[FloatArray, FloatArray]:
        """(N, 2) normalised camera coordinates (X/Z, Y/Z) -> (N, 2) distorted ones and the
        (N, 2, 2) Jacobian d(distorted) / d(xy)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        x, y = xy[:, 0], xy[:, 1]
        k1, k2, p1, p2, k3 = (float(v) for v in self.D)
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        cross = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y
        jac = np.empty((len(xy), 2, 2))
        jac[:, 0, 0] = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x
        jac[:, 0, 1] = cross
        jac[:, 1, 0] = cross
        jac[:, 1, 1] = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x
        return np.stack([xd, yd], axis=1), jac

    def _pixels(self, xy_distorted: FloatArray) -> FloatArray:
        K = self.K
        xd, yd = xy_distorted[:, 0], xy_distorted[:, 1]
        return np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)

    def project(self, points: NDArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """(N, 3) points -> (N, 2) distorted uv pixels, (N,) mask (in front, before the fold)."""
        _, xy, front = self._normalised(points)
        xy_d, _ = self.distort(xy)
        r2 = (xy**2).sum(axis=1)
        return self._pixels(xy_d), front & (r2 <= self.fold_radius2)

    def jacobian(self, points: NDArray) -> FloatArray:
        """(N, 2, 3) d(u, v) / d(point) in the caller's frame."""
        pc, xy, _ = self._normalised(points)
        x, y, z = xy[:, 0], xy[:, 1], pc[:, 2]
        _, d_dist = self.distort(xy)
        K = self.K
        d_pix = np.array([[K[0, 0], K[0, 1]], [0.0, K[1, 1]]]) @ d_dist
        d_norm = np.zeros((len(pc), 2, 3))  # d(x, y) / d(camera point)
        d_norm[:, 0, 0] = 1.0 / z
        d_norm[:, 0, 2] = -x / z
        d_norm[:, 1, 1] = 1.0 / z
        d_norm[:, 1, 2] = -y / z
        return d_pix @ d_norm @ self.to_camera.rotation

    def _radial_map(self, r: NDArray) -> FloatArray:
        """r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6): the distorted radius without tangential terms."""
        k1, k2, k3 = float(self.D[0]), float(self.D[1]), float(self.D[4])
        r2 = r * r
        return r * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)))

    def undistort(self, uv: NDArray) -> FloatArray:
        """(N, 2) raw pixels -> (N, 2) normalised undistorted (X/Z, Y/Z); NaN for pixels that no
        point before the fold reaches (e.g. the extreme corners of a strongly distorted image).

        The radius comes from bisection on the monotonic radial map, then Newton steps on the
        full model (tangential terms included) polish it.
        """
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        K = self.K
        yd = (uv[:, 1] - K[1, 2]) / K[1, 1]
        xd = (uv[:, 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        target = np.stack([xd, yd], axis=1)
        rd = np.hypot(xd, yd)
        hi = np.sqrt(self.fold_radius2)
        if not np.isfinite(hi):
            hi = 1.0
            while hi < 1e6 and (self._radial_map(np.array([hi]))[0] < rd).any():
                hi *= 2.0
        reachable = rd <= self._radial_map(np.array([hi]))[0] * (1.0 + 1e-9)
        lo_r, hi_r = np.zeros_like(rd), np.full_like(rd, hi)
        for _ in range(60):
            mid = 0.5 * (lo_r + hi_r)
            below = self._radial_map(mid) < rd
            lo_r, hi_r = np.where(below, mid, lo_r), np.where(below, hi_r, mid)
        r = 0.5 * (lo_r + hi_r)
        scale = np.divide(r, rd, out=np.ones_like(rd), where=rd > 0)
        xy = target * scale[:, None]
        for _ in range(5):
            value, jac = self.distort(xy)
            xy = xy - np.linalg.solve(jac, (value - target)[:, :, None])[:, :, 0]
        xy[~reachable] = np.nan
        return xy

    def rays(self, uv: NDArray) -> FloatArray:
        """(N, 2) raw pixels -> (N, 3) unit directions of their viewing rays in the caller's frame."""
        xy = self.undistort(uv)
        d = np.column_stack([xy, np.ones(len(xy))])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return d @ self.to_camera.rotation  # = R^T d for each row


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


def project_boxes3d_pinhole(
    camera: PinholeCamera | DistortedPinholeCamera, boxes: NDArray
) -> tuple[FloatArray, NDArray]:
    """(N, 7) canonical boxes -> (N, 4) [x1, y1, x2, y2] hull of the projected corners (unclipped).

    The mask is False for boxes with any corner behind the camera (their hull is undefined) or,
    for a distorted camera, past its distortion fold. With distortion the hull of the corners is
    an approximation: the box's edges bow outward near the image border.
    """
    corners = box3d_corners(boxes).reshape(-1, 3)
    uv, ok = camera.project(corners)
    uv = uv.reshape(-1, 8, 2)
    all_ok = np.asarray(ok.reshape(-1, 8).all(axis=1))
    return np.concatenate([uv.min(axis=1), uv.max(axis=1)], axis=1), all_ok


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
