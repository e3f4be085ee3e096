"""3D detections centred on their LiDAR points (``CentroidConfig``; not in the paper).

A LiDAR box estimator's centre on a person is noisier than the plain mean of the points inside
its box once that mean is pushed back along the sensor ray by half the body's depth (the points
lie on the near surface). The benchmark's F-PointNet on val: radial error std 0.059 m, lateral
0.051 m; the shifted centroid of its box's points 0.042 / 0.038 m. Boxes are ``(N, 7) [x, y, z,
l, w, h, yaw]`` in the tracker's z-up ground frame (JRDB: the base frame, whose origin the
LiDARs sit above), metres.
"""

from __future__ import annotations

import numpy as np

from tracking.config import CentroidConfig
from tracking.geometry.transforms import FloatArray


def move_to_centroid(
    boxes: FloatArray, centroid: FloatArray, cfg: CentroidConfig
) -> tuple[FloatArray, np.ndarray]:
    """(boxes with their ground centre moved (N, 7), (N,) bool: moved).

    ``centroid`` (N, 2): mean [x, y] of the LiDAR points inside each box
    (``tracking.geometry.boxes.box_centroid_xy``), NaN rows where none; those boxes and any whose
    centroid sits on the sensor (no ray) are kept. The new centre is ``weight * (centroid +
    radial_offset_m * ray) + (1 - weight) * (x, y)``, ``ray`` the unit direction from the frame's
    origin to the centroid; z, sizes and yaw are kept. ``cfg.radial_offset_m`` must be set.
    """
    if cfg.radial_offset_m is None:
        raise ValueError("move_to_centroid: centroid.radial_offset_m is None (the rule is off)")
    out = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    c = np.asarray(centroid, dtype=np.float64).reshape(len(out), 2)
    r = np.hypot(c[:, 0], c[:, 1])
    moved = np.isfinite(r) & (r > 0)
    ray = c[moved] / r[moved, None]
    target = c[moved] + cfg.radial_offset_m * ray
    out[moved, :2] = cfg.weight * target + (1.0 - cfg.weight) * out[moved, :2]
    return out, moved
