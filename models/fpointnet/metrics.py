"""Box-quality metrics for F-PointNet: paired 3D / bird's-eye IoU, AP at IoU thresholds, and
segmentation accuracy. Numpy only; boxes ``(N, 7) [x, y, z, l, w, h, yaw]`` in one z-up frame.

Each prediction belongs to the frustum of one ground-truth box (the 2D box it came from), so AP
ranks predictions by score and counts one a true positive when its IoU with *its own* box reaches
the threshold; the ground-truth count is every frustum evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.iou import iou3d, iou_bev


def paired_iou(pred: NDArray, gt: NDArray, block: int = 256) -> tuple[NDArray, NDArray]:
    """(N,) bird's-eye IoU and (N,) 3D IoU of pred[i] with gt[i] (the shared
    ``tracking.geometry.iou``, taken blockwise along the diagonal)."""
    p = np.asarray(pred, dtype=np.float64).reshape(-1, 7)
    g = np.asarray(gt, dtype=np.float64).reshape(-1, 7)
    if len(p) != len(g):
        raise ValueError(f"paired_iou: {len(p)} predictions for {len(g)} ground-truth boxes")
    bev, iou3 = np.zeros(len(p)), np.zeros(len(p))
    for s in range(0, len(p), block):
        a, b = p[s : s + block], g[s : s + block]
        bev[s : s + block] = np.diagonal(iou_bev(a, b))
        iou3[s : s + block] = np.diagonal(iou3d(a, b))
    return bev, iou3


def average_precision(scores: NDArray, is_tp: NDArray, num_gt: int) -> float:
    """Area under the interpolated precision-recall curve (all-points, as PASCAL VOC 2010+)."""
    if num_gt <= 0:
        raise ValueError("average_precision: need at least one ground-truth box")
    order = np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")
    tp = np.asarray(is_tp, dtype=bool)[order].astype(np.float64)
    if len(tp) == 0:
        return 0.0
    ctp = np.cumsum(tp)
    recall = ctp / num_gt
    precision = ctp / np.arange(1, len(tp) + 1)
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    recall_prev = np.concatenate([[0.0], recall[:-1]])
    return float(np.sum((recall - recall_prev) * precision))


@dataclass(frozen=True)
class BoxMetrics:
    """Summary over N frustums. IoU quantiles are over the 3D IoU."""

    num: int
    mean_iou3d: float
    mean_iou_bev: float
    iou3d_quantiles: dict[str, float]
    ap: dict[str, float]
    seg_accuracy: float

    def as_dict(self) -> dict:
        return {
            "num_frustums": self.num,
            "mean_iou3d": self.mean_iou3d,
            "mean_iou_bev": self.mean_iou_bev,
            "iou3d_quantiles": self.iou3d_quantiles,
            **{f"ap_{k}": v for k, v in self.ap.items()},
            "seg_accuracy": self.seg_accuracy,
        }


def box_metrics(
    pred: NDArray,
    gt: NDArray,
    scores: NDArray,
    seg_correct: int,
    seg_total: int,
    thresholds: tuple[float, ...] = (0.3, 0.5),
    num_gt: int | None = None,
) -> BoxMetrics:
    """Metrics for paired predictions; ``num_gt`` defaults to len(gt) (pass more to count
    frustums that produced no prediction as misses)."""
    bev, iou3 = paired_iou(pred, gt)
    n_gt = len(gt) if num_gt is None else num_gt
    ap = {}
    for t in thresholds:
        ap[f"3d@{t}"] = average_precision(scores, iou3 >= t, n_gt)
        ap[f"bev@{t}"] = average_precision(scores, bev >= t, n_gt)
    q = np.quantile(iou3, [0.1, 0.25, 0.5, 0.75, 0.9]) if len(iou3) else np.zeros(5)
    return BoxMetrics(
        num=len(iou3),
        mean_iou3d=float(iou3.mean()) if len(iou3) else 0.0,
        mean_iou_bev=float(bev.mean()) if len(bev) else 0.0,
        iou3d_quantiles={
            k: float(v) for k, v in zip(("p10", "p25", "p50", "p75", "p90"), q, strict=True)
        },
        ap=ap,
        seg_accuracy=seg_correct / max(seg_total, 1),
    )
