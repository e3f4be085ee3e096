"""JRDB's KITTI-like text files (what JRDB's toolkit converts its labels to and what its 3D
detection/tracking evaluation reads), to and from canonical base-frame boxes.

The JRDB toolkit writes a base-frame box ``{cx, cy, cz, l, w, h, rot_z}`` as KITTI columns
``h w l x y z rotation_y`` with ``x = -cy``, ``y = -cz + h/2``, ``z = cx``, ``rotation_y =
-rot_z``. Positions follow KITTI's camera convention (y down, bottom-face centre) but the angle
does not: KITTI proper has ``rotation_y = -yaw - pi/2`` (see ``tracking.geometry.boxes``). Files
meant for JRDB's tools must use this module, not the KITTI box conversion.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import as_boxes3d
from tracking.geometry.transforms import FloatArray, wrap_angle


def boxes_to_jrdb_kitti_like(boxes: NDArray) -> FloatArray:
    """(N, 7) base-frame [x, y, z, l, w, h, yaw] -> (N, 7) JRDB KITTI-like [h, w, l, x, y, z, ry]."""
    b = as_boxes3d(boxes, "JRDB boxes")
    l, w, h = b[:, 3], b[:, 4], b[:, 5]
    ry = wrap_angle(-b[:, 6])
    return np.stack([h, w, l, -b[:, 1], -b[:, 2] + h / 2.0, b[:, 0], ry], axis=1)


def jrdb_kitti_like_to_boxes(hwl_xyz_ry: NDArray) -> FloatArray:
    """Inverse of ``boxes_to_jrdb_kitti_like``: (N, 7) [h, w, l, x, y, z, ry] -> base-frame boxes."""
    k = np.asarray(hwl_xyz_ry, dtype=np.float64).reshape(-1, 7)
    h, w, l = k[:, 0], k[:, 1], k[:, 2]
    return np.stack([k[:, 5], -k[:, 3], h / 2.0 - k[:, 4], l, w, h, wrap_angle(-k[:, 6])], axis=1)
