"""Model-free stages: a yardstick for the learned ones and a pipeline that runs before any training.

``FrustumCentroidEstimator`` places a fixed-size upright box at the robust centre of the nearest
depth cluster in a 2D box's frustum; ``ColourHistogramEncoder`` describes a crop by stripe colour
histograms; ``ConcatFusion`` joins two L2-normalised features; ``LabelDetector`` returns a sequence's 2D
labels (an oracle, to separate detection errors from the rest). None of them learns anything.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.frustum import cylindrical_frustum_mask, project_cloud
from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import FloatArray


def _l2n(x: np.ndarray) -> NDArray[np.float32]:
    n = np.linalg.norm(x, axis=1, keepdims=True)
    return (x / np.maximum(n, 1e-12)).astype(np.float32)


@dataclass
class FrustumCentroidEstimator:
    """3D box = median xy of the nearest depth cluster in the frustum, vertical extent of its points.

    size_lw: fixed footprint (metres) — a person's; depth_window: half-width (m) of the cluster
    kept around the nearest dense range; min_points: fewer frustum points -> 2D-only.
    """

    size_lw: tuple[float, float] = (0.6, 0.6)
    depth_window: float = 0.6
    min_points: int = 5

    feature_dim: int = 6

    def __call__(self, points: FloatArray, boxes2d: FloatArray, camera: CylindricalCamera):
        n = len(boxes2d)
        boxes = np.full((n, 7), np.nan)
        feats = np.zeros((n, self.feature_dim), np.float32)
        valid = np.zeros(n, bool)
        pts = np.asarray(points, dtype=np.float64)
        pts = pts[:, :3] if pts.ndim == 2 else pts.reshape(-1, 3)
        projected = project_cloud(camera, pts)  # once per frame, not per box
        for i, box in enumerate(np.asarray(boxes2d, dtype=np.float64).reshape(-1, 4)):
            p = pts[cylindrical_frustum_mask(camera, pts, box, projected)]
            if len(p) < self.min_points:
                continue
            rng = np.hypot(p[:, 0], p[:, 1])
            # the person is the nearest cluster holding a quarter of the frustum's points
            near = np.quantile(rng, 0.25)
            fg = p[np.abs(rng - near) <= self.depth_window]
            if len(fg) < self.min_points:
                continue
            zmin, zmax = fg[:, 2].min(), fg[:, 2].max()
            h = float(np.clip(zmax - zmin, 0.3, 2.5))
            cx, cy = np.median(fg[:, 0]), np.median(fg[:, 1])
            boxes[i] = [cx, cy, (zmin + zmax) / 2.0, self.size_lw[0], self.size_lw[1], h, 0.0]
            spread = fg[:, :2].std(axis=0)
            feats[i] = [np.log1p(len(fg)), h, spread[0], spread[1], fg[:, 2].std(), near / 10.0]
            valid[i] = True
        return boxes, feats, valid


@dataclass
class ColourHistogramEncoder:
    """Per-stripe RGB histograms of a crop (``stripes`` horizontal bands x 3 channels x ``bins``)."""

    bins: int = 8
    stripes: int = 2
    input_hw: tuple[int, int] = (64, 32)

    def __call__(self, crops: NDArray[np.uint8]) -> NDArray[np.float32]:
        c = np.asarray(crops)
        n, h = c.shape[0], c.shape[1]
        q = (c.astype(np.int64) * self.bins) // 256  # (N, h, w, 3) bin index per channel
        stripe = np.minimum(np.arange(h) * self.stripes // h, self.stripes - 1)
        idx = (stripe[None, :, None, None] * 3 + np.arange(3)[None, None, None, :]) * self.bins + q
        flat = idx.reshape(n, -1) + (np.arange(n) * self.stripes * 3 * self.bins)[:, None]
        hist = np.bincount(flat.ravel(), minlength=n * self.stripes * 3 * self.bins)
        return _l2n(hist.reshape(n, -1).astype(np.float64))


@dataclass
class ConcatFusion:
    """[f2d / |f2d|, f3d / |f3d|] renormalised: the model-free stand-in for the fusion MLP."""

    def __call__(self, f2d: NDArray[np.float32], f3d: NDArray[np.float32]) -> NDArray[np.float32]:
        return _l2n(np.concatenate([_l2n(f2d), _l2n(f3d)], axis=1).astype(np.float64))


@dataclass
class LabelDetector:
    """The ground-truth 2D boxes of each frame as detections (score 1): an oracle detector.

    labels: {frame: object with ``boxes (N, 4)`` xyxy panorama pixels} (``JRDBSequence.labels_2d()``).
    """

    labels: dict
    needs_frame: bool = True

    def __call__(
        self, image: NDArray[np.uint8], frame: int | None = None
    ) -> tuple[FloatArray, FloatArray]:
        lab = self.labels.get(frame)
        if lab is None or len(lab.boxes) == 0:
            return np.zeros((0, 4)), np.zeros(0)
        boxes = np.asarray(lab.boxes, dtype=np.float64).reshape(-1, 4)
        return boxes, np.ones(len(boxes))
