"""Rigid transforms between sensor frames."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def rot_z(theta: float) -> FloatArray:
    """(3, 3) rotation by ``theta`` radians about +z (counter-clockwise seen from above)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_angle(angle: NDArray | float) -> NDArray | float:
    """Wrap radians to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class RigidTransform:
    """``p_dst = R @ p_src + t`` for points given in the source frame.

    rotation: (3, 3) float64, translation: (3,) float64, metres.
    """

    rotation: FloatArray
    translation: FloatArray

    @staticmethod
    def identity() -> RigidTransform:
        return RigidTransform(np.eye(3), np.zeros(3))

    @staticmethod
    def from_matrix(matrix: NDArray) -> RigidTransform:
        """From a (3, 4) or (4, 4) homogeneous matrix."""
        m = np.asarray(matrix, dtype=np.float64)
        return RigidTransform(m[:3, :3].copy(), m[:3, 3].copy())

    def matrix(self) -> FloatArray:
        """(4, 4) homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = self.translation
        return m

    def apply(self, points: NDArray) -> FloatArray:
        """Move (N, 3) points from the source frame to the destination frame."""
        pts = np.asarray(points, dtype=np.float64)
        return pts @ self.rotation.T + self.translation

    def inverse(self) -> RigidTransform:
        r_inv = self.rotation.T
        return RigidTransform(r_inv, -r_inv @ self.translation)

    def compose(self, first: RigidTransform) -> RigidTransform:
        """The transform that applies ``first`` and then ``self``."""
        return RigidTransform(
            self.rotation @ first.rotation, self.rotation @ first.translation + self.translation
        )
