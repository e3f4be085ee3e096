"""Frustum PointNet v1 (Qi et al., CVPR 2018) as used by JRMOT for 3D boxes and 3D shape features.

Input: a batch of frustums, ``points (B, N, C)`` float32 in the frustum frame (xyz first, extra
channels such as intensity after), and the 2D detector's class as ``one_hot (B, K)``.
Stages: 3D instance segmentation PointNet -> masked object points -> T-Net centre regression ->
amodal box estimation PointNet (heading bins, size clusters). ``feature`` is the box estimation
net's penultimate layer, the 3D shape feature JRMOT fuses with the 2D appearance feature.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor, nn

from models.fpointnet.box_coder import check_size_clusters, decode_heading


@dataclass
class FPointNetOutput:
    """All heads for a batch of B frustums with N points; M = num_object_points.

    seg_logits: (B, N, 2) background/object. object_indices: (B, M) rows of the input used as
    object points. mask_centroid, stage1_center, center: (B, 3) metres, frustum frame.
    heading_scores, heading_residuals: (B, NH) (residuals in radians). size_scores: (B, K);
    size_residuals: (B, K, 3) metres. feature: (B, F) the 3D shape feature.
    """

    seg_logits: Tensor
    object_indices: Tensor
    mask_centroid: Tensor
    stage1_center: Tensor
    center: Tensor
    heading_scores: Tensor
    heading_residuals_normalized: Tensor
    heading_residuals: Tensor
    size_scores: Tensor
    size_residuals_normalized: Tensor
    size_residuals: Tensor
    feature: Tensor


def _shared_mlp(channels: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for c_in, c_out in zip(channels[:-1], channels[1:], strict=True):
        layers += [nn.Conv1d(c_in, c_out, 1), nn.BatchNorm1d(c_out), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


def _fc(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(c_in, c_out), nn.BatchNorm1d(c_out), nn.ReLU(inplace=True))


def _w(channels: int, width: float) -> int:
    return max(8, int(round(channels * width)))


class InstanceSegNet(nn.Module):
    """Per-point object/background logits from local + global (+ class) features."""

    def __init__(self, in_channels: int, num_classes: int, dropout: float, width: float) -> None:
        super().__init__()
        c64, c128, c1024 = _w(64, width), _w(128, width), _w(1024, width)
        self.local = _shared_mlp([in_channels, c64, c64])
        self.to_global = _shared_mlp([c64, c64, c128, c1024])
        self.head = nn.Sequential(
            _shared_mlp([c64 + c1024 + num_classes, _w(512, width), _w(256, width), c128, c128]),
            nn.Dropout(dropout),
            nn.Conv1d(c128, 2, 1),
        )

    def forward(self, points: Tensor, one_hot: Tensor) -> Tensor:
        x = points.transpose(1, 2)  # (B, C, N)
        local = self.local(x)
        glob = self.to_global(local).max(dim=2).values
        glob = torch.cat([glob, one_hot], dim=1)[:, :, None].expand(-1, -1, x.shape[2])
        return self.head(torch.cat([local, glob], dim=1)).transpose(1, 2)


class CenterTNet(nn.Module):
    """Residual from the masked points' centroid to the box centre (the light T-Net)."""

    def __init__(self, num_classes: int, width: float) -> None:
        super().__init__()
        c128, c256 = _w(128, width), _w(256, width)
        self.mlp = _shared_mlp([3, c128, c128, c256])
        self.fc = nn.Sequential(_fc(c256 + num_classes, c256), _fc(c256, c128), nn.Linear(c128, 3))

    def forward(self, xyz: Tensor, one_hot: Tensor) -> Tensor:
        glob = self.mlp(xyz.transpose(1, 2)).max(dim=2).values
        return self.fc(torch.cat([glob, one_hot], dim=1))


class BoxEstimationNet(nn.Module):
    """Amodal box parameters and the penultimate-layer shape feature."""

    def __init__(
        self, num_classes: int, num_heading_bins: int, feature_dim: int, width: float
    ) -> None:
        super().__init__()
        c128, c512 = _w(128, width), _w(512, width)
        self.mlp = _shared_mlp([3, c128, c128, _w(256, width), c512])
        self.fc = nn.Sequential(_fc(c512 + num_classes, c512), _fc(c512, feature_dim))
        self.out = nn.Linear(feature_dim, 3 + 2 * num_heading_bins + 4 * num_classes)

    def forward(self, xyz: Tensor, one_hot: Tensor) -> tuple[Tensor, Tensor]:
        glob = self.mlp(xyz.transpose(1, 2)).max(dim=2).values
        feature = self.fc(torch.cat([glob, one_hot], dim=1))
        return self.out(feature), feature


class FPointNet(nn.Module):
    """Frustum PointNet v1. ``size_clusters`` (K, 3) mean [l, w, h] per class, metres.

    width: multiplies every hidden layer's channel count (1.0 = the paper's network; a smaller
    value is a deviation for CPU-sized recipes). ``feature_dim`` is not scaled.
    """

    size_clusters: Tensor  # (K, 3) buffer, registered in __init__ (moves with .to(device))

    def __init__(
        self,
        class_names: list[str],
        size_clusters: list[list[float]],
        in_channels: int = 4,
        num_heading_bins: int = 12,
        num_object_points: int = 512,
        feature_dim: int = 256,
        dropout: float = 0.5,
        width: float = 1.0,
    ) -> None:
        super().__init__()
        if not 0 < width <= 4:
            raise ValueError(f"FPointNet: width must be in (0, 4], got {width}")
        self.class_names = list(class_names)
        self.num_classes = len(class_names)
        self.in_channels = in_channels
        self.num_heading_bins = num_heading_bins
        self.num_object_points = num_object_points
        self.feature_dim = feature_dim
        clusters = check_size_clusters(self.class_names, size_clusters)
        self.register_buffer("size_clusters", torch.tensor(clusters, dtype=torch.float32))
        self.seg = InstanceSegNet(in_channels, self.num_classes, dropout, width)
        self.tnet = CenterTNet(self.num_classes, width)
        self.box = BoxEstimationNet(self.num_classes, num_heading_bins, feature_dim, width)

    def forward(self, points: Tensor, one_hot: Tensor) -> FPointNetOutput:
        if points.ndim != 3 or points.shape[2] != self.in_channels:
            raise ValueError(
                f"FPointNet: expected points (B, N, {self.in_channels}), got {tuple(points.shape)}"
            )
        seg_logits = self.seg(points, one_hot)
        xyz = points[..., :3]
        indices, centroid = self._masked_object_points(xyz, seg_logits)
        obj = torch.gather(xyz, 1, indices[..., None].expand(-1, -1, 3)) - centroid[:, None]
        stage1 = centroid + self.tnet(obj, one_hot)
        obj_local = obj + (centroid - stage1)[:, None]
        raw, feature = self.box(obj_local, one_hot)
        return self._split(raw, feature, seg_logits, indices, centroid, stage1)

    def _masked_object_points(self, xyz: Tensor, seg_logits: Tensor) -> tuple[Tensor, Tensor]:
        """(B, M) indices of the predicted object points (all points when none is predicted),
        taken in descending score order and tiled to M; (B, 3) their centroid (no gradient)."""
        with torch.no_grad():
            score = seg_logits[..., 1] - seg_logits[..., 0]
            mask = score > 0
            n = xyz.shape[1]
            count = mask.sum(dim=1)
            none = count == 0
            count = torch.where(none, torch.full_like(count, n), count)
            order = torch.argsort(score, dim=1, descending=True)
            pick = torch.arange(self.num_object_points, device=xyz.device)[None] % count[:, None]
            indices = torch.gather(order, 1, pick)
            weights = (mask | none[:, None]).to(xyz.dtype)
            centroid = (xyz * weights[..., None]).sum(1) / weights.sum(1, keepdim=True)
        return indices, centroid

    def _split(self, raw, feature, seg_logits, indices, centroid, stage1) -> FPointNetOutput:
        nh, k = self.num_heading_bins, self.num_classes
        center_res = raw[:, :3]
        heading_scores = raw[:, 3 : 3 + nh]
        heading_norm = raw[:, 3 + nh : 3 + 2 * nh]
        o = 3 + 2 * nh
        size_scores = raw[:, o : o + k]
        size_norm = raw[:, o + k : o + 4 * k].reshape(-1, k, 3)
        return FPointNetOutput(
            seg_logits=seg_logits,
            object_indices=indices,
            mask_centroid=centroid,
            stage1_center=stage1,
            center=stage1 + center_res,
            heading_scores=heading_scores,
            heading_residuals_normalized=heading_norm,
            heading_residuals=heading_norm * (np.pi / nh),
            size_scores=size_scores,
            size_residuals_normalized=size_norm,
            size_residuals=size_norm * self.size_clusters[None],
            feature=feature,
        )

    @torch.no_grad()
    def decode(self, out: FPointNetOutput) -> tuple[Tensor, Tensor]:
        """(B, 7) boxes [x, y, z, l, w, h, yaw] in the frustum frame; (B,) score in [0, 1]: the
        mean object probability of the predicted object points (0 when none is predicted)."""
        b = torch.arange(out.center.shape[0], device=out.center.device)
        h_cls = out.heading_scores.argmax(dim=1)
        yaw = decode_heading(h_cls, out.heading_residuals[b, h_cls], self.num_heading_bins)
        s_cls = out.size_scores.argmax(dim=1)
        size = self.size_clusters[s_cls] + out.size_residuals[b, s_cls]
        size = size.clamp(min=1e-3)
        prob = out.seg_logits.softmax(dim=2)[..., 1]
        mask = (prob > 0.5).to(prob.dtype)
        score = (prob * mask).sum(1) / mask.sum(1).clamp(min=1.0)
        return torch.cat([out.center, size, yaw[:, None]], dim=1), score
