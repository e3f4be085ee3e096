"""Aligned-ReID (Zhang et al., 2017): a global feature plus horizontal-stripe local features.

Input: images (B, 3, H, W) float, RGB, normalised with the bundle's ``normalisation``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from models.backbones import build_backbone


@dataclass
class ReIDOutput:
    """global_features: (B, C) before normalisation; local_features: (B, S, D) top-to-bottom
    stripes; logits: (B, num_classes) identity scores, ``None`` without a classifier."""

    global_features: torch.Tensor
    local_features: torch.Tensor
    logits: torch.Tensor | None


class AlignedReID(nn.Module):
    """backbone: ``resnet18|resnet34|resnet50|mobilenet_v2``; num_classes: training identities
    (0: no classifier, e.g. a deployed model); num_stripes: rows of the local feature;
    local_dim: channels of each stripe feature after the 1x1 reduction."""

    def __init__(
        self,
        backbone: str = "mobilenet_v2",
        num_classes: int = 0,
        num_stripes: int = 8,
        local_dim: int = 128,
        weights: str | os.PathLike[str] | None = None,
        last_stride: int = 1,
    ) -> None:
        super().__init__()
        trunk = build_backbone(backbone, weights=weights, last_stride=last_stride)
        self.trunk = trunk.trunk
        self.feature_dim = trunk.channels
        self.num_stripes = num_stripes
        self.local_reduction = nn.Sequential(
            nn.Conv2d(trunk.channels, local_dim, kernel_size=1, bias=False),
            nn.BatchNorm2d(local_dim),
            nn.ReLU(inplace=True),
        )
        self.classifier = nn.Linear(trunk.channels, num_classes) if num_classes > 0 else None

    def forward(self, images: torch.Tensor) -> ReIDOutput:
        fmap = self.trunk(images)
        global_features = F.adaptive_avg_pool2d(fmap, 1).flatten(1)
        # Horizontal max pooling of each row band, as in the paper, then a 1x1 reduction.
        rows = F.adaptive_max_pool2d(fmap, (self.num_stripes, 1))
        local_features = self.local_reduction(rows).squeeze(-1).transpose(1, 2)
        logits = None if self.classifier is None else self.classifier(global_features)
        return ReIDOutput(global_features, local_features, logits)

    @torch.no_grad()
    def embed(self, images: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) -> (B, C) unit-length appearance features (the tracker's f2D)."""
        fmap = self.trunk(images)
        return F.normalize(F.adaptive_avg_pool2d(fmap, 1).flatten(1), dim=1)
