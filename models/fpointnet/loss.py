"""F-PointNet v1's multi-task loss: segmentation, two centre stages, heading and size
(classification + residual), and the corner loss that ties them together."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from models.fpointnet.box_coder import box_corners, encode_heading
from models.fpointnet.model import FPointNetOutput


@dataclass
class FPointNetTargets:
    """Ground truth for B frustums with N points, frustum frame.

    seg: (B, N) int64, 1 for points inside the 3D box. box: (B, 7) float32
    [x, y, z, l, w, h, yaw]. size_class: (B,) int64 (the object's class = its size cluster).
    """

    seg: Tensor
    box: Tensor
    size_class: Tensor


@dataclass(frozen=True)
class FPointNetLossWeights:
    """F-PointNet v1's weights: total = seg + box * (centre + stage1 + heading/size classification
    + 20 * residuals + corner * corner loss)."""

    box: float = 1.0
    residual: float = 20.0
    corner: float = 10.0


def fpointnet_loss(
    out: FPointNetOutput,
    target: FPointNetTargets,
    size_clusters: Tensor,
    num_heading_bins: int,
    weights: FPointNetLossWeights = FPointNetLossWeights(),  # noqa: B008 (frozen dataclass)
) -> dict[str, Tensor]:
    """Dict of named loss terms plus ``loss`` (their weighted sum)."""
    b = torch.arange(target.box.shape[0], device=target.box.device)
    seg = F.cross_entropy(out.seg_logits.reshape(-1, 2), target.seg.reshape(-1))
    center_gt = target.box[:, :3]
    center = F.huber_loss(out.center, center_gt, delta=2.0, reduction="none").sum(1).mean()
    stage1 = F.huber_loss(out.stage1_center, center_gt, delta=1.0, reduction="none").sum(1).mean()

    h_cls, h_res = encode_heading(target.box[:, 6], num_heading_bins)
    heading_cls = F.cross_entropy(out.heading_scores, h_cls)
    h_res_norm = h_res / (math.pi / num_heading_bins)
    heading_res = F.huber_loss(out.heading_residuals_normalized[b, h_cls], h_res_norm, delta=1.0)

    s_cls = target.size_class
    size_cls = F.cross_entropy(out.size_scores, s_cls)
    mean = size_clusters[s_cls]
    s_res_norm = (target.box[:, 3:6] - mean) / mean
    size_res = (
        F.huber_loss(
            out.size_residuals_normalized[b, s_cls], s_res_norm, delta=1.0, reduction="none"
        )
        .sum(1)
        .mean()
    )

    # corners of the predicted box read in the ground-truth bins, against the true box and its
    # heading-flipped twin (a box and its 180-degree turn have the same corner set)
    yaw = h_cls.to(h_res.dtype) * (2 * math.pi / num_heading_bins) + out.heading_residuals[b, h_cls]
    size = mean + out.size_residuals[b, s_cls]
    pred_c = box_corners(out.center, size, yaw)
    gt_c = box_corners(center_gt, target.box[:, 3:6], target.box[:, 6])
    flip_c = box_corners(center_gt, target.box[:, 3:6], target.box[:, 6] + math.pi)
    dist = torch.minimum((pred_c - gt_c).norm(dim=2).sum(1), (pred_c - flip_c).norm(dim=2).sum(1))
    corner = F.huber_loss(dist, torch.zeros_like(dist), delta=1.0)

    w = weights
    box_total = (
        center
        + stage1
        + heading_cls
        + size_cls
        + w.residual * (heading_res + size_res)
        + w.corner * corner
    )
    terms = {
        "seg": seg,
        "center": center,
        "stage1_center": stage1,
        "heading_cls": heading_cls,
        "heading_res": heading_res,
        "size_cls": size_cls,
        "size_res": size_res,
        "corner": corner,
    }
    terms["loss"] = seg + w.box * box_total
    return terms
