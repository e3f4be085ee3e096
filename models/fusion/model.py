"""JRMOT's fusion MLP: three fully connected layers on [f2D, f3D] -> an L2-normalised embedding."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

INPUT_NORMS = ("none", "l2", "standardize_l2")


class FusionMLP(nn.Module):
    """(B, dim_2d) appearance + (B, dim_3d) shape features -> (B, out_dim) unit embedding.

    input_norm (a deviation from the paper, which says nothing on it; the re-id and F-PointNet
    features differ in scale and are both non-negative post-ReLU activations, so raw inputs
    start the MLP near a collapsed embedding):
      "none": raw features; "l2": each input L2-normalised;
      "standardize_l2": each dimension standardised with running training statistics
      (``BatchNorm1d`` without affine parameters, carried in the state dict), then each input
      L2-normalised.
    """

    def __init__(
        self,
        dim_2d: int,
        dim_3d: int,
        hidden: tuple[int, int] = (512, 256),
        out_dim: int = 128,
        dropout: float = 0.1,
        input_norm: str = "standardize_l2",
    ) -> None:
        super().__init__()
        if input_norm not in INPUT_NORMS:
            raise ValueError(
                f"FusionMLP: input_norm must be one of {INPUT_NORMS}, got {input_norm}"
            )
        self.dim_2d, self.dim_3d = dim_2d, dim_3d
        self.input_norm = input_norm
        self.standardize = (
            nn.BatchNorm1d(dim_2d + dim_3d, affine=False)
            if input_norm == "standardize_l2"
            else None
        )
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
        x = torch.cat([f2d, f3d], dim=-1)
        if self.standardize is not None:
            x = self.standardize(x)
        if self.input_norm != "none":
            a, b = x[:, : self.dim_2d], x[:, self.dim_2d :]
            x = torch.cat([F.normalize(a, dim=-1), F.normalize(b, dim=-1)], dim=-1)
        return F.normalize(self.layers(x), dim=-1)
