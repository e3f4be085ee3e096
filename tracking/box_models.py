"""2D measurement models: the image box of a 3D track box, and its Jacobian for the EKF update.

The measured 2D box ``[x1, y1, x2, y2]`` (pixels) is the hull of the 8 projected corners of the
track's 3D box (ground frame). Its Jacobian follows the chain rule through the corner that is
extreme in each coordinate: d(u_min)/d(state) = d(u)/d(corner k*) . d(corner k*)/d(state).
The projections themselves come from ``tracking.geometry.projection``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from tracking.geometry.boxes import box3d_corners
from tracking.geometry.projection import (
    CylindricalCamera,
    PinholeCamera,
    project_boxes3d_pinhole,
)
from tracking.geometry.transforms import FloatArray

STATE_DIM = 9
# (8, 3) corners of a unit box at the origin, yaw 0: the signs (+-0.5) of box3d_corners' order
_UNIT = box3d_corners(np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0]]))[0]
_UNIT.setflags(write=False)


class BoxModel(Protocol):
    """What the tracker needs from a camera: hull, its Jacobian and a residual (seam-aware)."""

    @property
    def width(self) -> int: ...

    @property
    def height(self) -> int: ...

    def project(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """(T, 7) ground-frame boxes -> (T, 4) hull [x1, y1, x2, y2], (T,) valid mask."""
        ...

    def jacobian(self, boxes: FloatArray) -> FloatArray:
        """(T, 4, 9) d(hull) / d(state [x, y, z, l, w, h, yaw, vx, vy])."""
        ...

    def hull_and_jacobian(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray, FloatArray]:
        """``project`` and ``jacobian`` together (one pass over the corners where possible)."""
        ...

    def residual(self, z: FloatArray, h: FloatArray) -> FloatArray:
        """(E, 4) measured minus predicted hull."""
        ...

    def inside_image(self, hull: FloatArray) -> np.ndarray:
        """(T,) hull lies fully within the image (not truncated)."""
        ...

    def to_image(self, hull: FloatArray) -> FloatArray:
        """(T, 4) hulls as the camera reports boxes: clipped to the image where it has borders;
        a panorama's wrap across the seam (x2 > width) is kept. May modify ``hull`` in place."""
        ...

    def canonical(self, hull: FloatArray) -> FloatArray:
        """(T, 4) hulls in the model's x convention (a panorama: x1 in [0, width)); in place."""
        ...


def corner_state_jacobian(boxes: FloatArray) -> FloatArray:
    """(T, 8, 3, 9) d(corner) / d(state) for (T, 7) boxes (corner order of ``box3d_corners``)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    T = len(b)
    c, s = np.cos(b[:, 6]), np.sin(b[:, 6])
    u = _UNIT
    J = np.zeros((T, 8, 3, STATE_DIM))
    J[:, :, 0, 0] = 1.0
    J[:, :, 1, 1] = 1.0
    J[:, :, 2, 2] = 1.0
    # corner = centre + Rz(yaw) @ (u * [l, w, h])
    J[:, :, 0, 3] = c[:, None] * u[None, :, 0]
    J[:, :, 1, 3] = s[:, None] * u[None, :, 0]
    J[:, :, 0, 4] = -s[:, None] * u[None, :, 1]
    J[:, :, 1, 4] = c[:, None] * u[None, :, 1]
    J[:, :, 2, 5] = u[None, :, 2]
    lx = u[None, :, 0] * b[:, None, 3]
    wy = u[None, :, 1] * b[:, None, 4]
    J[:, :, 0, 6] = -s[:, None] * lx - c[:, None] * wy
    J[:, :, 1, 6] = c[:, None] * lx - s[:, None] * wy
    return J


def _hull_jacobian(uv: FloatArray, j_point: FloatArray, boxes: FloatArray) -> FloatArray:
    """(T, 4, 9) from corner pixels uv (T, 8, 2) and d(uv)/d(corner) (T, 8, 2, 3)."""
    T = len(uv)
    j_corner = j_point @ corner_state_jacobian(boxes)  # (T, 8, 2, 9)
    rows = np.arange(T)
    k = np.stack(
        [uv[..., 0].argmin(1), uv[..., 1].argmin(1), uv[..., 0].argmax(1), uv[..., 1].argmax(1)],
        axis=1,
    )
    coord = np.array([0, 1, 0, 1])
    return j_corner[rows[:, None], k, coord[None, :]]


@dataclass(frozen=True)
class PinholeBoxModel:
    """KITTI: ``PinholeCamera`` whose ``to_camera`` maps the ground frame into the camera."""

    camera: PinholeCamera

    @property
    def width(self) -> int:
        return self.camera.width

    @property
    def height(self) -> int:
        return self.camera.height

    def project(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        return project_boxes3d_pinhole(self.camera, boxes)

    def jacobian(self, boxes: FloatArray) -> FloatArray:
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
        corners = box3d_corners(b).reshape(-1, 3)
        uv, _ = self.camera.project(corners)
        jp = self.camera.jacobian(corners).reshape(len(b), 8, 2, 3)
        return _hull_jacobian(uv.reshape(-1, 8, 2), jp, b)

    def hull_and_jacobian(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray, FloatArray]:
        """``project`` and ``jacobian`` in one pass over the corners."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
        corners = box3d_corners(b).reshape(-1, 3)
        uv, ok = self.camera.project(corners)
        uv = uv.reshape(-1, 8, 2)
        jp = self.camera.jacobian(corners).reshape(len(b), 8, 2, 3)
        hull = np.concatenate([uv.min(axis=1), uv.max(axis=1)], axis=1)
        valid = np.asarray(np.asarray(ok).reshape(-1, 8).all(axis=1), dtype=bool)
        return hull.astype(np.float64), valid, _hull_jacobian(uv, jp, b)

    def residual(self, z: FloatArray, h: FloatArray) -> FloatArray:
        return z - h

    def inside_image(self, hull: FloatArray) -> np.ndarray:
        return (
            (hull[:, 0] >= 0)
            & (hull[:, 1] >= 0)
            & (hull[:, 2] <= self.width - 1)
            & (hull[:, 3] <= self.height - 1)
        )

    def to_image(self, hull: FloatArray) -> FloatArray:
        hull[:, [0, 2]] = np.clip(hull[:, [0, 2]], 0, self.width - 1)
        hull[:, [1, 3]] = np.clip(hull[:, [1, 3]], 0, self.height - 1)
        return hull

    def canonical(self, hull: FloatArray) -> FloatArray:
        return hull


@dataclass(frozen=True)
class CylindricalBoxModel:
    """JRDB: the stitched 360 panorama; x1 in [0, width), x2 > width across the seam."""

    camera: CylindricalCamera

    @property
    def width(self) -> int:
        return self.camera.width

    @property
    def height(self) -> int:
        return self.camera.height

    def _corners_uv(self, b: FloatArray) -> tuple[FloatArray, np.ndarray]:
        corners = box3d_corners(b)
        uv, _ = self.camera.project(corners.reshape(-1, 3))
        uv = uv.reshape(-1, 8, 2)
        uc, ok = self.camera.project(b[:, :3])
        uv[..., 0] = self.camera.unwrap_near(uv[..., 0], uc[:, :1])
        return uv, ok

    def project(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
        uv, ok = self._corners_uv(b)
        hull = np.concatenate([uv.min(axis=1), uv.max(axis=1)], axis=1)
        return self.canonical(hull), ok

    def jacobian(self, boxes: FloatArray) -> FloatArray:
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
        uv, _ = self._corners_uv(b)
        jp = self.camera.jacobian(box3d_corners(b).reshape(-1, 3)).reshape(len(b), 8, 2, 3)
        return _hull_jacobian(uv, jp, b)

    def hull_and_jacobian(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray, FloatArray]:
        hull, ok = self.project(boxes)
        return hull, ok, self.jacobian(boxes)

    def residual(self, z: FloatArray, h: FloatArray) -> FloatArray:
        r = z - h
        w = self.width
        r[:, [0, 2]] = np.mod(r[:, [0, 2]] + w / 2.0, w) - w / 2.0
        return r

    def inside_image(self, hull: FloatArray) -> np.ndarray:
        return (hull[:, 1] >= 0) & (hull[:, 3] <= self.height - 1)

    def to_image(self, hull: FloatArray) -> FloatArray:
        # the panorama has no left/right border: a box across the seam keeps x2 > width
        return hull

    def canonical(self, hull: FloatArray) -> FloatArray:
        shift = np.floor(hull[:, 0] / self.width) * self.width
        hull[:, 0] -= shift
        hull[:, 2] -= shift
        return hull


def hull_scale_matrix(scale_u: float, scale_v: float) -> FloatArray:
    """(4, 4) map of a hull [x1, y1, x2, y2] to the hull scaled about its centre by (su, sv)."""
    A = np.zeros((4, 4))
    for lo, hi, s in ((0, 2, scale_u), (1, 3, scale_v)):
        A[lo, lo] = A[hi, hi] = 0.5 * (1.0 + s)
        A[lo, hi] = A[hi, lo] = 0.5 * (1.0 - s)
    return A


@dataclass(frozen=True)
class ScaledHullModel:
    """A box model whose measured 2D box is the projected hull scaled about its centre.

    The hull of a 3D box's 8 corners is wider than the silhouette inside it (a person's 2D box
    spans about half the hull's width on the generated JRDB set): ``scale_u`` and ``scale_v``
    (width and height factors) model a detector's box as ``A @ hull`` and its Jacobian as
    ``A @ J``. Residuals, the image checks and the x convention are the inner model's.
    """

    inner: BoxModel
    scale_u: float
    scale_v: float

    def __post_init__(self) -> None:
        if not (self.scale_u > 0 and self.scale_v > 0):
            raise ValueError(
                f"ScaledHullModel: scales must be > 0, got ({self.scale_u}, {self.scale_v})"
            )

    @property
    def _A(self) -> FloatArray:
        return hull_scale_matrix(self.scale_u, self.scale_v)

    @property
    def width(self) -> int:
        return self.inner.width

    @property
    def height(self) -> int:
        return self.inner.height

    def project(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        hull, ok = self.inner.project(boxes)
        return self.inner.canonical(hull @ self._A.T), ok

    def jacobian(self, boxes: FloatArray) -> FloatArray:
        return self._A @ self.inner.jacobian(boxes)

    def hull_and_jacobian(self, boxes: FloatArray) -> tuple[FloatArray, np.ndarray, FloatArray]:
        hull, ok, J = self.inner.hull_and_jacobian(boxes)
        A = self._A
        return self.inner.canonical(hull @ A.T), ok, A @ J

    def residual(self, z: FloatArray, h: FloatArray) -> FloatArray:
        return self.inner.residual(z, h)

    def inside_image(self, hull: FloatArray) -> np.ndarray:
        return self.inner.inside_image(hull)

    def to_image(self, hull: FloatArray) -> FloatArray:
        return self.inner.to_image(hull)

    def canonical(self, hull: FloatArray) -> FloatArray:
        return self.inner.canonical(hull)
