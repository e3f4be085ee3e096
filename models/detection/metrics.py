"""COCO-style average precision for one class (person), written from the COCO protocol.

For each IoU threshold (0.50:0.05:0.95): detections of an image, best score first (at most
``max_detections``), are matched greedily to the unmatched ground truth of highest IoU (>= the
threshold); a detection matched to an *ignored* ground truth counts neither way. Over all images,
precision is made monotone and read at the 101 recall points 0, 0.01, ..., 1; AP is the mean of
those, and the reported AP the mean over thresholds. ``pano_width`` switches to the seam-aware IoU
of a 360-degree panorama.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.iou import iou2d, panorama_iou2d

COCO_IOU_THRESHOLDS = np.linspace(0.5, 0.95, 10)
RECALL_POINTS = np.linspace(0.0, 1.0, 101)


@dataclass
class ImageEval:
    """One image: ``det_boxes (D, 4)``, ``det_scores (D,)``, ``gt_boxes (G, 4)`` xyxy pixels and
    ``gt_ignore (G,) bool`` (regions where a detection is neither right nor wrong)."""

    det_boxes: NDArray
    det_scores: NDArray
    gt_boxes: NDArray
    gt_ignore: NDArray | None = None


def _match_image(
    img: ImageEval, thresholds: NDArray, max_detections: int, pano_width: float | None
) -> tuple[NDArray, NDArray, NDArray, int]:
    """Scores (D,), matched (T, D) bool, ignored (T, D) bool, count of non-ignored ground truth."""
    det = np.asarray(img.det_boxes, dtype=np.float64).reshape(-1, 4)
    scores = np.asarray(img.det_scores, dtype=np.float64).reshape(-1)
    gt = np.asarray(img.gt_boxes, dtype=np.float64).reshape(-1, 4)
    if len(det) != len(scores):
        raise ValueError(f"{len(det)} detection boxes but {len(scores)} scores")
    ign = np.zeros(len(gt), bool) if img.gt_ignore is None else np.asarray(img.gt_ignore, bool)
    gt_order = np.argsort(ign, kind="stable")  # ground truth to count first, ignored last
    gt, ign = gt[gt_order], ign[gt_order]
    order = np.argsort(-scores, kind="stable")[:max_detections]
    det, scores = det[order], scores[order]
    ious = iou2d(det, gt) if pano_width is None else panorama_iou2d(det, gt, pano_width)
    matched = np.zeros((len(thresholds), len(det)), bool)
    ignored = np.zeros((len(thresholds), len(det)), bool)
    for t, thr in enumerate(thresholds):
        taken = np.zeros(len(gt), bool)
        for d in range(len(det)):
            best, best_iou = -1, min(thr, 1 - 1e-10)
            for g in range(len(gt)):
                if taken[g]:
                    continue
                if best > -1 and not ign[best] and ign[g]:
                    break  # a counted match beats any ignored one
                if ious[d, g] < best_iou:
                    continue
                best, best_iou = g, ious[d, g]
            if best > -1:
                taken[best] = True
                matched[t, d] = True
                ignored[t, d] = ign[best]
    return scores, matched, ignored, int((~ign).sum())


def average_precision(
    images: Sequence[ImageEval],
    iou_thresholds: NDArray = COCO_IOU_THRESHOLDS,
    max_detections: int = 100,
    pano_width: float | None = None,
) -> dict[str, float]:
    """COCO AP (mean over ``iou_thresholds``), AP50, AP75 and counts; AP is NaN without any
    ground truth (COCO reports -1 there)."""
    thresholds = np.asarray(iou_thresholds, dtype=np.float64)
    all_scores, all_matched, all_ignored, num_gt = [], [], [], 0
    for img in images:
        s, m, i, n = _match_image(img, thresholds, max_detections, pano_width)
        all_scores.append(s)
        all_matched.append(m)
        all_ignored.append(i)
        num_gt += n
    scores = np.concatenate(all_scores) if all_scores else np.zeros(0)
    matched = np.concatenate(all_matched, axis=1) if all_matched else np.zeros((len(thresholds), 0))
    ignored = np.concatenate(all_ignored, axis=1) if all_ignored else np.zeros((len(thresholds), 0))
    order = np.argsort(-scores, kind="mergesort")
    per_threshold = np.full(len(thresholds), np.nan)
    if num_gt > 0:
        for t in range(len(thresholds)):
            keep = ~ignored[t, order]
            tp = np.cumsum(matched[t, order][keep])
            fp = np.cumsum(~matched[t, order][keep])
            recall = tp / num_gt
            precision = tp / np.maximum(tp + fp, np.finfo(np.float64).eps)
            if len(precision) == 0:
                per_threshold[t] = 0.0
                continue
            precision = np.maximum.accumulate(precision[::-1])[::-1]
            idx = np.searchsorted(recall, RECALL_POINTS, side="left")
            sampled = np.zeros(len(RECALL_POINTS))
            ok = idx < len(precision)
            sampled[ok] = precision[idx[ok]]
            per_threshold[t] = float(np.mean(sampled))

    def at(value: float) -> float:
        hit = np.flatnonzero(np.isclose(thresholds, value))
        return float(per_threshold[hit[0]]) if len(hit) else float("nan")

    return {
        "AP": float(np.mean(per_threshold)),
        "AP50": at(0.5),
        "AP75": at(0.75),
        "num_gt": float(num_gt),
        "num_det": float(len(scores)),
    }
