"""Cutting a 360-degree panorama into overlapping, wrap-around tiles and merging detections back.

Panorama boxes are ``(N, 4) float64 [x1, y1, x2, y2]`` pixels with x1 in [0, width) and x2 > width
for a box across the seam. A tile is ``tile_width`` columns starting at column ``start`` and taken
modulo the panorama width, so tiles wrap past the seam and every person is seen whole in some tile
when the overlap between neighbouring tiles is at least the person's width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.iou import panorama_iou2d


@dataclass(frozen=True)
class TilingConfig:
    """How the panorama is shown to the detector.

    tile_width: tile width in panorama pixels; 0 or >= the panorama width means one tile of the
        whole panorama plus ``overlap`` wrapped columns (the "resize" mode: the detector then
        letterboxes the whole strip).
    overlap: minimum columns shared by neighbouring tiles; make it at least the widest person.
    edge_margin: a detection within this many pixels of a tile's left/right edge is cut by the
        tile; it is kept only where no whole detection of the same person exists.
    min_visible: training labels cut by a tile are kept when this fraction of their width is
        inside (clipped to the tile), else dropped.
    nms_iou: IoU above which the lower-scored of two merged detections is dropped.
    """

    tile_width: int = 0
    overlap: int = 64
    edge_margin: int = 2
    min_visible: float = 0.6
    nms_iou: float = 0.5

    def __post_init__(self) -> None:
        if self.overlap < 0 or self.tile_width < 0:
            raise ValueError(f"tiling: tile_width and overlap must be >= 0, got {self}")
        if 0 < self.tile_width <= self.overlap:
            raise ValueError(f"tiling: tile_width {self.tile_width} must exceed overlap")


def tile_layout(pano_width: int, config: TilingConfig) -> tuple[NDArray[np.int64], int]:
    """Start columns (K,) and the common tile width covering the full 360 degrees."""
    if config.tile_width == 0 or config.tile_width >= pano_width:
        return np.zeros(1, dtype=np.int64), pano_width + config.overlap
    count = math.ceil(pano_width / (config.tile_width - config.overlap))
    starts = np.floor(np.arange(count) * pano_width / count).astype(np.int64)
    return starts, config.tile_width


def cut_tile(image: NDArray, start: int, width: int) -> NDArray:
    """(H, width, C) columns ``start .. start + width - 1`` of an (H, W, C) panorama, wrapped."""
    cols = np.mod(np.arange(start, start + width), image.shape[1])
    return image[:, cols]


def boxes_to_tile(
    boxes: NDArray, start: int, width: int, pano_width: int, min_visible: float
) -> tuple[NDArray, NDArray[np.int64]]:
    """Panorama boxes -> (M, 4) boxes in tile pixels (clipped) and the (M,) source row of each.

    A box is tried at its own columns and shifted by +-pano_width (a tile may wrap the seam, and a
    box may cross it); the copy with the largest visible width is used.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    best_vis = np.zeros(len(b))
    best = np.zeros_like(b)
    for shift in (-pano_width, 0, pano_width):
        x1 = b[:, 0] + shift - start
        x2 = b[:, 2] + shift - start
        vis = np.clip(np.minimum(x2, width) - np.maximum(x1, 0.0), 0.0, None)
        better = vis > best_vis
        best_vis = np.where(better, vis, best_vis)
        best[better] = np.stack([x1, b[:, 1], x2, b[:, 3]], axis=1)[better]
    full = np.clip(b[:, 2] - b[:, 0], 1e-9, None)
    keep = np.flatnonzero((best_vis > 0) & (best_vis / full >= min_visible))
    out = best[keep]
    out[:, 0] = np.clip(out[:, 0], 0.0, width)
    out[:, 2] = np.clip(out[:, 2], 0.0, width)
    return out, keep


def normalise_panorama_boxes(boxes: NDArray, pano_width: int) -> NDArray:
    """Shift boxes by whole turns so that x1 lies in [0, pano_width) (x2 may exceed it)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).copy()
    shift = np.floor(b[:, 0] / pano_width) * pano_width
    b[:, 0] -= shift
    b[:, 2] -= shift
    return b


def panorama_nms(boxes: NDArray, scores: NDArray, pano_width: int, iou: float) -> NDArray[np.int64]:
    """Greedy NMS with the seam-aware IoU; indices of kept boxes, best score first."""
    order = np.argsort(-np.asarray(scores), kind="stable")
    ious = panorama_iou2d(boxes, boxes, pano_width)
    suppressed = np.zeros(len(order), dtype=bool)
    keep = []
    for i in order:
        if suppressed[i]:
            continue
        keep.append(i)
        suppressed |= ious[i] > iou
    return np.asarray(keep, dtype=np.int64)


def merge_tile_detections(
    tile_boxes: list[NDArray],
    tile_scores: list[NDArray],
    starts: NDArray,
    width: int,
    pano_width: int,
    config: TilingConfig,
) -> tuple[NDArray, NDArray]:
    """Per-tile detections (tile pixels) -> panorama boxes (x1 in [0, W)) and scores.

    Whole detections are merged by seam-aware NMS first; a detection touching a tile edge is
    added afterwards only if it covers no kept detection's person (less than half of it inside a
    kept box), so people wider than the overlap are still found.
    """
    boxes, scores, edge = [], [], []
    for tb, ts, start in zip(tile_boxes, tile_scores, starts, strict=True):
        tb = np.asarray(tb, dtype=np.float64).reshape(-1, 4)
        touches = (tb[:, 0] <= config.edge_margin) | (tb[:, 2] >= width - config.edge_margin)
        shifted = tb + np.array([start, 0, start, 0], dtype=np.float64)
        boxes.append(normalise_panorama_boxes(shifted, pano_width))
        scores.append(np.asarray(ts, dtype=np.float64).reshape(-1))
        edge.append(touches)
    if not boxes:
        return np.zeros((0, 4)), np.zeros(0)
    all_boxes = np.concatenate(boxes)
    all_scores = np.concatenate(scores)
    all_edge = np.concatenate(edge)
    whole = np.flatnonzero(~all_edge)
    kept = list(
        whole[panorama_nms(all_boxes[whole], all_scores[whole], pano_width, config.nms_iou)]
    )
    cut = np.flatnonzero(all_edge)
    for i in cut[np.argsort(-all_scores[cut], kind="stable")]:
        if kept:
            k = np.asarray(kept)
            ious = panorama_iou2d(all_boxes[i : i + 1], all_boxes[k], pano_width)[0]
            inside = _fraction_inside(all_boxes[i], all_boxes[k], pano_width)
            if (ious > config.nms_iou).any() or (inside >= 0.5).any():
                continue
        kept.append(i)
    kept_arr = np.asarray(kept, dtype=np.int64)
    order = np.argsort(-all_scores[kept_arr], kind="stable")
    kept_arr = kept_arr[order]
    return all_boxes[kept_arr], all_scores[kept_arr]


def _fraction_inside(box: NDArray, others: NDArray, pano_width: int) -> NDArray:
    """(M,) fraction of ``box``'s area inside each of ``others`` (seam-aware)."""
    area = max((box[2] - box[0]) * (box[3] - box[1]), 1e-9)
    best = np.zeros(len(others))
    for s in (-pano_width, 0, pano_width):
        shifted = box + np.array([s, 0, s, 0])
        iw = np.minimum(shifted[2], others[:, 2]) - np.maximum(shifted[0], others[:, 0])
        ih = np.minimum(shifted[3], others[:, 3]) - np.maximum(shifted[1], others[:, 1])
        best = np.maximum(best, np.clip(iw, 0, None) * np.clip(ih, 0, None) / area)
    return best


__all__ = [
    "TilingConfig",
    "boxes_to_tile",
    "cut_tile",
    "merge_tile_detections",
    "normalise_panorama_boxes",
    "panorama_nms",
    "tile_layout",
]
