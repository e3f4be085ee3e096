"""F-PointNet on one frame's 2D boxes: the detection block's 3D half (and the fusion cache's).

Frustums come from ``tracking.geometry.frustum.extract_frustum`` (the same code as training);
boxes are rotated back from each frustum frame into the camera's caller frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from models.fpointnet.model import FPointNet
from tracking.geometry.frustum import Camera, extract_frustum, project_cloud, rotate_boxes_z


@dataclass
class Frustum3DResult:
    """For N 2D boxes. boxes3d: (N, 7) [x, y, z, l, w, h, yaw] in the camera's caller frame
    (JRDB base / KITTI ground), zeros where ``valid`` is False; scores: (N,) in [0, 1];
    features: (N, F) float32 3D shape features (zeros where not valid); valid: (N,) bool, False
    when the frustum held fewer than ``min_points`` points."""

    boxes3d: NDArray
    scores: NDArray
    features: NDArray
    valid: NDArray


@torch.no_grad()
def fpointnet_on_boxes(
    model: FPointNet,
    camera: Camera,
    points: NDArray,
    boxes2d: NDArray,
    class_ids: NDArray,
    num_points: int,
    rng: np.random.Generator,
    min_points: int = 5,
) -> Frustum3DResult:
    """Run ``model`` (eval mode) on the frustum of every 2D box (N, 4) of one frame.

    points: (P, C >= model.in_channels) xyz + channels in the caller frame, as in training.
    The batch goes to the device of the model's parameters (CPU or GPU); the result is numpy
    on the CPU.
    """
    boxes2d = np.asarray(boxes2d, dtype=np.float64).reshape(-1, 4)
    class_ids = np.asarray(class_ids, dtype=np.int64).reshape(-1)
    n, c = len(boxes2d), model.in_channels
    out = Frustum3DResult(
        np.zeros((n, 7)), np.zeros(n), np.zeros((n, model.feature_dim), np.float32),
        np.zeros(n, dtype=bool),
    )  # fmt: skip
    pts = np.asarray(points, dtype=np.float64)[:, :c]
    batch, hot, angles, rows = [], [], [], []
    projected = project_cloud(camera, pts) if n > 1 else None  # once per frame, not per box
    for k in range(n):
        fr = extract_frustum(camera, pts, boxes2d[k], num_points, rng, min_points, projected)
        if fr is None:
            continue
        batch.append(fr.points.astype(np.float32))
        one_hot = np.zeros(model.num_classes, dtype=np.float32)
        one_hot[class_ids[k]] = 1.0
        hot.append(one_hot)
        angles.append(fr.angle)
        rows.append(k)
    if not rows:
        return out
    device = next(model.parameters()).device
    res = model(
        torch.from_numpy(np.stack(batch)).to(device), torch.from_numpy(np.stack(hot)).to(device)
    )
    boxes, scores = model.decode(res)
    boxes_np = boxes.double().cpu().numpy()
    for j, k in enumerate(rows):
        out.boxes3d[k] = rotate_boxes_z(boxes_np[j : j + 1], angles[j])[0]
    out.scores[rows] = scores.double().cpu().numpy()
    out.features[rows] = res.feature.float().cpu().numpy()
    out.valid[rows] = True
    return out
