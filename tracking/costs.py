"""Pair costs for association, evaluated only on gated (track, detection) pairs.

Every function takes E pairs as aligned rows and returns (E,) values; the tracker scatters them
into its (T, M) cost matrix. Boxes: 3D (E, 7) ground frame; 2D (E, 4) [x1, y1, x2, y2] pixels.
"""

from __future__ import annotations

import numpy as np

from tracking.geometry.iou import iou2d_pairs, iou3d_equal_yaw_pairs
from tracking.geometry.transforms import FloatArray


def iou3d_cost(track_boxes: FloatArray, det_boxes: FloatArray) -> FloatArray:
    """(E,) 1 - equal-yaw 3D IoU of paired boxes (``tracking.geometry.iou.iou3d_equal_yaw``)."""
    return 1.0 - iou3d_equal_yaw_pairs(track_boxes, det_boxes)


def iou2d_cost(track_boxes: FloatArray, det_boxes: FloatArray) -> FloatArray:
    """(E,) 1 - 2D IoU of paired image boxes."""
    return 1.0 - iou2d_pairs(track_boxes, det_boxes)


def appearance_cost(track_features: np.ndarray, det_features: np.ndarray) -> FloatArray:
    """(E,) squared L2 distance of paired feature vectors (E, F)."""
    d = np.asarray(track_features, dtype=np.float64) - np.asarray(det_features, dtype=np.float64)
    return np.einsum("ef,ef->e", d, d)


def unit_rows(f2d: np.ndarray) -> np.ndarray:
    """(N, F) re-id features -> float64 rows of unit length: the 2D-only round compares them by
    L2 distance, as re-id embeds. The one rule for the live block and the saved-detection reader."""
    f = np.asarray(f2d).astype(np.float64)
    return f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-12) if f.ndim == 2 else f
