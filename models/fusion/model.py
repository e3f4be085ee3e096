"""JRMOT's fusion MLP: three fully connected layers on [f2D, f3D] -> an L2-normalised embedding."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn


class FusionMLP(nn.Module):
    """(B, dim_2d) appearance + (B, dim_3d) shape features -> (B, out_dim) unit embedding.

    normalize_inputs: L2-normalise each input feature first (a deviation from the paper, which
    says nothing on it: the re-id and F-PointNet features have very different scales).
    """

    def __init__(
        self,
        dim_2d: int,
        dim_3d: int,
        hidden: tuple[int, int] = (512, 256),
        out_dim: int = 128,
        dropout: float = 0.1,
        normalize_inputs: bool = True,
    ) -> None:
        super().__init__()
        self.dim_2d, self.dim_3d = dim_2d, dim_3d
        self.normalize_inputs = normalize_inputs
        h1, h2 = hidden
        self.layers = nn.Sequential(
            nn.Linear(dim_2d + dim_3d, h1),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(h1, h2),
            nn.ReLU(inplace=True),
            nn.Linear(h2, out_dim),
        )

    def forward(self, f2d: Tensor, f3d: Tensor) -> Tensor:
        if f2d.shape[-1] != self.dim_2d or f3d.shape[-1] != self.dim_3d:
            raise ValueError(
                f"FusionMLP: expected f2d (B, {self.dim_2d}) and f3d (B, {self.dim_3d}), "
                f"got {tuple(f2d.shape)} and {tuple(f3d.shape)}"
            )
        if self.normalize_inputs:
            f2d, f3d = F.normalize(f2d, dim=-1), F.normalize(f3d, dim=-1)
        return F.normalize(self.layers(torch.cat([f2d, f3d], dim=-1)), dim=-1)
