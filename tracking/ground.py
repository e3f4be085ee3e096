"""3D detections stood on a flat ground of known height (``GroundConfig``; not in the paper).

A LiDAR box estimator sees a person's near surface and regresses a height and a centre height
that are close to noise on people (the benchmark's F-PointNet: height error std 0.13 m against
the labels' own spread of 0.14 m; bottom off by 0.12 m std). Two facts fix both: the person stands
on the ground, and the highest LiDAR return in the box's column lies a beam spacing below the top
of the head. Boxes are ``(N, 7) [x, y, z, l, w, h, yaw]`` in the tracker's z-up ground frame
(JRDB: the base frame), metres.
"""

from __future__ import annotations

import numpy as np

from tracking.config import GroundConfig
from tracking.geometry.transforms import FloatArray


def stand_on_ground(
    boxes: FloatArray, top_z: FloatArray, cfg: GroundConfig
) -> tuple[FloatArray, np.ndarray]:
    """(boxes on the ground (N, 7), (N,) bool: the height came from the column's top).

    ``top_z`` (N,): ground-frame z of the highest LiDAR point in each box's column
    (``tracking.geometry.boxes.box_top_z``), NaN where none. Where ``top_z + top_offset_m - z_m``
    lies in [min_height_m, max_height_m] it is the height; elsewhere the box keeps its own. Every
    box's centre becomes ``z_m + h / 2``; x, y, l, w and yaw are kept. ``cfg.z_m`` must be set.
    """
    if cfg.z_m is None:
        raise ValueError("stand_on_ground: ground.z_m is None (the rule is off)")
    out = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    top = np.asarray(top_z, dtype=np.float64).reshape(len(out))
    with np.errstate(invalid="ignore"):
        h_top = top + cfg.top_offset_m - cfg.z_m
        used = (h_top >= cfg.min_height_m) & (h_top <= cfg.max_height_m)
    out[used, 5] = h_top[used]
    out[:, 2] = cfg.z_m + out[:, 5] / 2.0
    return out, used
