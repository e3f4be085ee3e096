"""Pair costs for association, evaluated only on gated (track, detection) pairs.

Every function takes E pairs as aligned rows and returns (E,) values; the tracker scatters them
into its (T, M) cost matrix. Boxes: 3D (E, 7) ground frame; 2D (E, 4) [x1, y1, x2, y2] pixels.
"""

from __future__ import annotations

import numpy as np

from tracking.geometry.transforms import FloatArray


def _iou3d_equal_yaw_pairs(a: FloatArray, b: FloatArray) -> FloatArray:
    """(E,) 3D IoU of paired boxes as if b had a's yaw (exact when the yaws agree up to pi).

    Private stand-in until ``tracking.geometry.iou.iou3d_equal_yaw`` lands.
    """
    d = b[:, :3] - a[:, :3]
    c, s = np.cos(a[:, 6]), np.sin(a[:, 6])
    along = np.abs(c * d[:, 0] + s * d[:, 1])
    across = np.abs(-s * d[:, 0] + c * d[:, 1])
    off = np.stack([along, across, np.abs(d[:, 2])], axis=1)
    half = 0.5 * (a[:, 3:6] + b[:, 3:6])
    overlap = np.clip(half - off, 0.0, None)
    overlap = np.minimum(overlap, np.minimum(a[:, 3:6], b[:, 3:6]))
    inter = overlap.prod(axis=1)
    union = a[:, 3:6].prod(axis=1) + b[:, 3:6].prod(axis=1) - inter
    return inter / np.maximum(union, 1e-12)


def _iou2d_pairs(a: FloatArray, b: FloatArray) -> FloatArray:
    """(E,) IoU of paired [x1, y1, x2, y2] boxes."""
    w = np.clip(np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0]), 0.0, None)
    h = np.clip(np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1]), 0.0, None)
    inter = w * h
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / np.maximum(area_a + area_b - inter, 1e-12)


def iou3d_cost(track_boxes: FloatArray, det_boxes: FloatArray) -> FloatArray:
    """(E,) 1 - equal-yaw 3D IoU of paired boxes."""
    return 1.0 - _iou3d_equal_yaw_pairs(track_boxes, det_boxes)


def iou2d_cost(track_boxes: FloatArray, det_boxes: FloatArray) -> FloatArray:
    """(E,) 1 - 2D IoU of paired image boxes."""
    return 1.0 - _iou2d_pairs(track_boxes, det_boxes)


def appearance_cost(track_features: np.ndarray, det_features: np.ndarray) -> FloatArray:
    """(E,) squared L2 distance of paired feature vectors (E, F)."""
    d = np.asarray(track_features, dtype=np.float64) - np.asarray(det_features, dtype=np.float64)
    return np.einsum("ef,ef->e", d, d)
